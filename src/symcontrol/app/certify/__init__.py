"""An independent certificate of a symbolic model: its posts re-checked by validated integration.

:func:`certify` takes a model (a :class:`~symcontrol.abstraction.model.SymbolicModel`, e.g. read
from a saved model, result or controller with :func:`load_model`) and the system it was built
for, and checks every enabled (state, input) pair -- or, for a model of more than
:data:`EXHAUSTIVE_PAIRS` pairs, a uniform sample of ``samples`` of them -- by
:func:`~symcontrol.app.certify.check.check_pair`:

(a) the successors ``xi_{x,u}(tau)`` of the cell's centre, its ``2^n`` corners and two random
    interior points, each enclosed by the certificate's own validated integrator, lie in the post's
    closed cells;
(b) where the model was built with the validated ``Taylor`` integrator (``symcontrol.dynamics.taylor``,
    named in ``model.provenance["integrator"]``), the builder's enclosure of the centre's successor
    holds the certificate's.

The certificate shares no code with the builder's integration: not ``symcontrol.kernels``, not
``symcontrol.dynamics`` (integrators, Jacobians, growth bounds), not ``symcontrol.lang.interval``. Its
arithmetic is mpmath's interval arithmetic at 60 digits (:mod:`~symcontrol.app.certify.intervals`),
its derivatives its own Taylor recurrences (:mod:`~symcontrol.app.certify.series`), its integrator the
interval Taylor method with a Picard-Lindelöf a-priori enclosure (:mod:`~symcontrol.app.certify.flow`).
What it does share is ``f`` itself: the trace of ``f`` (:func:`symcontrol.lang.tracing.trace`) that the
builder compiles is the model's ``f``, assumed, and the certificate interprets it on its own numbers.

Examples
--------
>>> import numpy as np
>>> import symcontrol as sc
>>> system = sc.ControlSystem(lambda x, u: (-x[0] + u[0],), 1, 1)
>>> same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))      # |d r / d x| <= 1
>>> model = sc.SymbolicModel.growth_bound(system, same, sc.Box([-1], [1]), eta=0.5,
...                                       inputs=np.array([[-0.5], [0.5]]), tau=0.5)
>>> report = certify(model, system)
>>> report.pairs, len(report.failures)
(10, 0)
"""

from __future__ import annotations

import ast
import time
from dataclasses import dataclass, field

import numpy as np

from symcontrol.app.certify.check import INTERIOR_POINTS, check_pair, traced_field
from symcontrol.app.certify.flow import ORDER
from symcontrol.app.certify.intervals import DIGITS
from symcontrol.core.errors import ArgumentTypeError, InvalidSetError, SymcontrolError
from symcontrol.core.progress import Progress
# the builder's validated integrator, whose enclosures check (b) re-checks (it is not used to certify)
from symcontrol.dynamics import taylor as _builder_taylor
from symcontrol.io.files import load

__all__ = ["EXHAUSTIVE_PAIRS", "CertifyReport", "certify", "check_pair", "load_model", "builder_integrator"]

#: Models with at most this many enabled pairs are checked pair by pair, all of them.
EXHAUSTIVE_PAIRS = 2000
#: Models of at most this many pairs (enabled or not) are sampled from the list of their enabled pairs.
SMALL_MODEL_PAIRS = 1 << 24


@dataclass
class CertifyReport:
    """What :func:`certify` checked and found.

    Attributes
    ----------
    pairs
        (state, input) pairs checked.
    failures
        One dict per failed check, with a reproducer (``kind`` ``"post"``: an enclosure outside the
        post's cells; ``"builder"``: the builder's enclosure does not hold the certificate's).
    seconds
        Time of the check.
    undecided
        Pairs whose solutions the certificate could not enclose (``f`` undefined or not smooth along
        them): neither certified nor refuted.
    enabled_pairs
        Enabled pairs of the model; ``exhaustive`` says whether all were checked.
    builder
        What check (b) did: the integrator compared, or why it was not run.
    """

    pairs: int
    failures: list[dict]
    seconds: float
    undecided: list[dict] = field(default_factory=list)
    enabled_pairs: int = 0
    exhaustive: bool = True
    starts_per_pair: int = 0
    builder: str = ""
    notes: list[str] = field(default_factory=list)

    @property
    def certified(self) -> bool:
        """No failure and nothing undecided."""
        return not self.failures and not self.undecided

    def summary(self) -> dict:
        """The report as plain numbers and strings (the CLI's ``--json``)."""
        return {"certify_pairs": self.pairs, "certify_failures": len(self.failures),
                "failed_pairs": len({(f["state"], f["input_index"]) for f in self.failures}),
                "certify_undecided": len(self.undecided), "seconds": self.seconds,
                "pairs_per_second": self.pairs / self.seconds if self.seconds > 0 else None,
                "enabled_pairs": self.enabled_pairs, "exhaustive": self.exhaustive,
                "starts_per_pair": self.starts_per_pair, "digits": DIGITS, "taylor_order": ORDER,
                "builder_check": self.builder, "notes": self.notes,
                "failures": self.failures[:20], "undecided": self.undecided[:20]}


def load_model(path):
    """The symbolic model a saved file holds: a model, or the model of a result or controller."""
    saved = load(path, expect=("model", "result", "mission-result", "controller"))
    saved = getattr(saved, "result", saved)
    return getattr(saved, "model", saved)


def builder_integrator(model):
    """``(integrator, note)``: the builder's validated integrator, rebuilt from
    ``model.provenance["integrator"]`` (a repr such as ``Taylor(order=12, substeps=8)``, read as a
    call with literal keyword arguments only, never evaluated), or ``None`` and why there is none."""
    text = str(model.provenance.get("integrator", ""))
    if not text.startswith("Taylor("):
        return None, f"not applicable: the model's integrator {text or '(not recorded)'} gives no enclosure"
    try:
        call = ast.parse(text, mode="eval").body
        if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id == "Taylor"
                and not call.args and all(k.arg for k in call.keywords)):
            raise ValueError("not a call Taylor(name=value, ...)")
        options = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
        return _builder_taylor.Taylor(**options), f"{text}: its enclosure of the centre's successor"
    except (SyntaxError, ValueError, TypeError) as error:
        raise InvalidSetError(f"the model's integrator {text!r} cannot be read: {error}") from None


def _enabled_pairs(model) -> np.ndarray:
    """``(P, 2)``: (state, input) of the enabled pairs of active states."""
    enabled = model.enabled_mask() & np.asarray(model.active, dtype=bool)[:, None]
    return np.argwhere(enabled)


def _chosen_pairs(model, samples: int, seed: int) -> tuple[np.ndarray, int, bool]:
    """The pairs to check, how many pairs are enabled, and whether all of them are checked. A sample is
    drawn uniformly without replacement; from a large model by rejection (uniform pairs, the disabled
    ones dropped), so that no list of all enabled pairs is made."""
    n_cells, n_inputs = model.post.shape[:2]
    if model.n_enabled_pairs <= max(EXHAUSTIVE_PAIRS, samples) or n_cells * n_inputs <= SMALL_MODEL_PAIRS:
        pairs = _enabled_pairs(model)
        if len(pairs) <= max(EXHAUSTIVE_PAIRS, samples):
            return pairs, len(pairs), True
        chosen = np.random.default_rng(seed).choice(len(pairs), size=samples, replace=False)
        return pairs[np.sort(chosen)], len(pairs), False
    rng = np.random.default_rng(seed)
    active = np.asarray(model.active, dtype=bool)
    found: dict[int, None] = {}
    for _ in range(1000):
        flat = rng.integers(0, n_cells * n_inputs, size=4 * samples)
        states, inputs = np.divmod(flat, n_inputs)
        boxes = model.post[states, inputs]
        enabled = (boxes[:, 0, 0] <= boxes[:, 1, 0]) & active[states]
        found.update(dict.fromkeys(int(v) for v in flat[enabled]))
        if len(found) >= samples:
            break
    if len(found) < samples:             # so sparse that rejection is slow: list them after all
        pairs = _enabled_pairs(model)
        chosen = np.random.default_rng(seed).choice(len(pairs), size=min(samples, len(pairs)), replace=False)
        return pairs[np.sort(chosen)], len(pairs), False
    chosen = np.sort(np.fromiter(found, dtype=np.int64)[:samples])
    return np.column_stack(np.divmod(chosen, n_inputs)), int(model.n_enabled_pairs), False


def _check_inputs(model, system, samples: int) -> None:
    if model.tau is None:
        raise InvalidSetError("the model has no sampling time tau (made from explicit boxes?): there are no "
                              "successors xi(tau) to certify")
    n, m = model.grid.ndim, model.inputs.shape[1]
    if getattr(system, "state_dim", None) != n or getattr(system, "input_dim", None) != m:
        raise InvalidSetError(f"the system has {getattr(system, 'state_dim', '?')} states and "
                              f"{getattr(system, 'input_dim', '?')} inputs, the model {n} and {m}: it was built "
                              "for another system")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ArgumentTypeError(f"samples must be an integer >= 1, got {samples!r}")


def certify(model, system, *, samples: int = 1000, seed: int = 0, progress: Progress | None = None,
            files: tuple[str, str] = ("MODEL.scz", "PROBLEM.toml")) -> CertifyReport:
    """Check the posts of ``model`` against certified enclosures of the successors of ``system``.

    Parameters
    ----------
    model
        The symbolic model (``tau``, grid, inputs and post boxes are read).
    system
        The :class:`~symcontrol.dynamics.system.ControlSystem` it was built for, with a pointwise ``f``
        that traces.
    samples, seed
        A model of more than :data:`EXHAUSTIVE_PAIRS` (and ``samples``) enabled pairs is checked on
        ``samples`` of them drawn uniformly (by ``seed``, which also draws the interior points).
    progress
        Called as ``progress("certify", done, total)`` every few pairs.
    files
        The model and problem files, as the reproducers should name them.
    """
    start = time.perf_counter()
    _check_inputs(model, system, samples)
    pairs, n_enabled, exhaustive = _chosen_pairs(model, int(samples), int(seed))
    notes = []
    recorded = model.provenance.get("system")
    if recorded is not None and recorded != getattr(system, "name", recorded):
        notes.append(f"the model records the system {recorded!r}, the given one is named {system.name!r}")
    if model.grid.periodic:
        notes.append("periodic dimensions are compared modulo the turn; a post a whole turn wide holds everything")
    fields = {int(j): traced_field(system, model.inputs[j], model.grid.ndim) for j in np.unique(pairs[:, 1])}
    integrator, builder_note = builder_integrator(model)
    builder_boxes = None
    if integrator is not None and len(pairs):
        try:
            builder_boxes = integrator.enclose(system, model.grid.point(pairs[:, 0]), model.inputs[pairs[:, 1]],
                                               float(model.tau))
        except SymcontrolError as error:     # e.g. the system given is not one it can enclose
            builder_note = f"not run: {model.provenance['integrator']} refused the system: {error}"
    failures: list[dict] = []
    undecided: list[dict] = []
    for p, (state, j) in enumerate(pairs):
        builder = None if builder_boxes is None else (builder_boxes[0][p], builder_boxes[1][p])
        for entry in check_pair(model, fields[j], int(state), int(j), seed=seed, builder=builder, files=files):
            (undecided if entry["kind"] == "undecided" else failures).append(entry)
        if progress is not None and (p % 10 == 9 or p == len(pairs) - 1):
            progress("certify", p + 1, len(pairs))
    return CertifyReport(pairs=len(pairs), failures=failures, seconds=time.perf_counter() - start,
                         undecided=undecided, enabled_pairs=n_enabled, exhaustive=exhaustive,
                         starts_per_pair=1 + 2 ** model.grid.ndim + INTERIOR_POINTS, builder=builder_note,
                         notes=notes)
