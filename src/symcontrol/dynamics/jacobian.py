"""Growth bounds derived from f alone: interval Jacobians over a-priori enclosures.

For a cell ``X0 = [x_c - r0, x_c + r0]`` and a constant input ``u``, the growth
bound of SCOTS (Reissig, Weber and Rungger, "Feedback refinement relations for
the synthesis of symbolic controllers", IEEE TAC 62(4), 2017, Section VIII) is
``r = e^{L tau} r0`` with a Metzler matrix ``L(u)`` bounding the Jacobian on a set
``B`` that holds every trajectory from ``X0`` over ``[0, tau]``:
``L_ii >= sup_B df_i/dx_i`` and ``L_ij >= sup_B |df_i/dx_j|`` for ``i != j``.
Everything here is computed from the user's pointwise ``f``, traced per input
(:mod:`symcontrol.lang.tracing`) and run in outward-rounded interval arithmetic
(:mod:`symcontrol.lang.interval`):

1. *A-priori enclosure* (Lohner, "Enclosing the solutions of ordinary initial
   and boundary value problems", 1987; Nedialkov, Jackson and Corliss,
   "Validated solutions of initial value problems for ODEs", Appl. Math. Comput.
   105, 1999, Section 3.1). If a box ``B`` satisfies ``X0 + [0, h] F(B) subset B``,
   ``F`` an interval extension of ``f``, the Picard operator maps the continuous
   curves in ``B`` into themselves, so (Picard-Lindelof) every solution from
   ``X0`` exists on ``[0, h]`` and stays in ``B``; and then also in
   ``X0 + [0, h] F(B)``, which is used to tighten ``B``. The candidate is found
   by iterating ``B_{k+1} = X0 + [0, h] F(inflate(B_k))`` (epsilon-inflation)
   a fixed number of times, first with ``h = tau``; such a ``B`` needs roughly
   ``tau |df/dx| < 1``, so on failure ``[0, tau]`` is split into 2, 4, ... 16
   substeps, each starting from ``X_{k+1} = X_k + h F(B_k)``, and ``B`` is the
   hull of the ``B_k``. Where no candidate passes, or a bound is not finite,
   there is no bound (an infinite radius).
2. *Jacobian bound*: interval forward mode over ``B`` gives ``J(B)``; ``L`` reads
   the upper bound of the diagonal and the largest magnitude off it. For two
   trajectories in the convex ``B``, ``e' = M(t) e`` with ``M(t)`` in ``J(B)`` (mean
   value theorem), so ``D+|e_i| <= sum_j L_ij |e_j|`` and the comparison principle
   for cooperative systems (Kamke-Muller) gives ``|e(tau)| <= e^{L tau} r0``.
3. *The exponential*, bounded from above: ``L = N - s I`` with ``N >= 0``, so
   ``e^{L h} = e^{-s h} e^{N h}`` (``e^{M t}`` grows with the entries of a Metzler
   ``M``, so ``N``'s entries may be rounded up). With ``h = tau / 2^k`` and
   ``||N h||_inf <= 1/2``, ``e^{N h}`` is a Taylor sum of nonnegative terms plus a
   bounded remainder; for ``k = 0`` it is applied to ``r0`` directly in
   round-to-nearest with one rigorous factor for the rounding of nonnegative sums
   and products, else formed as a matrix rounded upward and squared ``k`` times
   (nonnegative, so upper bounds multiply into upper bounds).

Only the coordinates ``f`` reads matter: the enclosure is computed for those
(``f`` restricted to them is a closed subsystem) and the Jacobian's other
columns are zero. A local bound therefore depends on a cell only through its
read coordinates, and cells that agree there share one computation (for the
vehicle: one per heading).

Two flavours, from :func:`symcontrol.dynamics.growth.automatic_growth_bound`:

* global -- one ``L(u)`` per input over the enclosure of the domain's bounding
  box grown by ``r0`` (so it covers every cell), as a
  :class:`~symcontrol.dynamics.growth.GrowthBound`;
* local -- one ``L`` per (cell, input) over the enclosure of the cell, as a
  :class:`LocalGrowthBound` returning radii of shape ``(S, M, n)``; never larger
  than the global bound on the cells of the domain.

The compiled kernels (:mod:`symcontrol.kernels.enclosures`) share the scalar interval arithmetic of
:mod:`symcontrol.kernels.intervals`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from symcontrol.core.checks import sampling_time
from symcontrol.core.errors import BoundError
from symcontrol.dynamics.radii import Radii
from symcontrol.lang.interval import IntervalTape
from symcontrol.kernels.enclosures import (
    MAX_TRIES,
    _exponential_kernel,
    _metzler_kernel,
    _radii_kernel,
)
from symcontrol.kernels.threads import run_split
from symcontrol.space.sets import SetLike, as_union
from symcontrol.lang.tracing import TraceError, group_traces, trace_fix

__all__ = ["JacobianBound", "LocalGrowthBound", "global_radius", "metzler_exponential"]

@dataclass(frozen=True)
class _TapeGroup:
    """Inputs whose traces share one structure: one tape, one row of constants per input."""

    tape: IntervalTape
    constants: np.ndarray  # (len(members), n_slots)
    members: np.ndarray  # indices into the inputs


def _check_radius(r0: np.ndarray, n: int) -> np.ndarray:
    r0 = np.asarray(r0, dtype=float).reshape(-1)
    if r0.shape != (n,) or not np.all(np.isfinite(r0)) or np.any(r0 < 0):
        raise BoundError(f"r0 must be {n} finite numbers >= 0, got {r0.tolist()}")
    return r0


class JacobianBound:
    """Interval enclosures, Jacobian bounds and growth radii of a pointwise ``f(x, u)``.

    Parameters
    ----------
    f
        The user's right-hand side for one state and one input (plain Python,
        traceable by :func:`symcontrol.lang.tracing.trace`).
    state_dim
        ``n``.

    Boxes are given by their corners ``lower, upper`` of shape ``(S, n)``;
    inputs have shape ``(M, m)``. Results are per (box, input) pair.

    Examples
    --------
    >>> import numpy as np
    >>> bound = JacobianBound(lambda x, u: (x[1], -x[0] ** 3 + u[0]), 2)
    >>> b_lo, b_hi, L, ok = bound.enclosure_and_metzler([[0.9, -0.1]], [[1.1, 0.1]], [[0.0]], 0.1)
    >>> bool(ok[0, 0]), L[0, 0].round(2).tolist()     # |d(-x1^3)/dx1| = 3 x1^2 over the enclosure
    (True, [[0.0, 1.0], [3.7, 0.0]])
    """

    def __init__(self, f: Callable, state_dim: int, *, max_tries: int = MAX_TRIES) -> None:
        if isinstance(state_dim, bool) or not isinstance(state_dim, (int, np.integer)) or state_dim < 1:
            raise BoundError(f"state_dim must be an integer >= 1, got {state_dim!r}")
        self.f = f
        self.state_dim = int(state_dim)
        self.max_tries = int(max_tries)
        self._cache: dict[bytes, list[_TapeGroup]] = {}

    def _groups(self, inputs: np.ndarray) -> list[_TapeGroup]:
        """Trace ``f`` at every input and group the inputs by tape structure.

        Raises :class:`~symcontrol.core.errors.BoundError` naming the input where ``f`` cannot be traced.
        """
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        key = inputs.shape[1].to_bytes(4, "little") + inputs.tobytes()
        cached = self._cache.get(key)
        if cached is not None:
            return cached
        try:
            traced = group_traces(self.f, self.state_dim, inputs)
        except TraceError as exc:
            raise BoundError(f"no automatic growth bound: f cannot be traced at the input u={exc.u.tolist()} "
                             f"({exc.reason})", fix=trace_fix(exc)) from exc
        groups = [_TapeGroup(IntervalTape.from_trace(g.representative), g.constants, g.members) for g in traced]
        if len(self._cache) >= 8:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = groups
        return groups

    def read_coordinates(self, inputs: np.ndarray) -> np.ndarray:
        """The state coordinates ``f`` reads at some input (the others never change a bound)."""
        return np.unique(np.concatenate([g.tape.columns for g in self._groups(inputs)] + [np.zeros(0, np.int64)]))

    def _boxes(self, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.state_dim
        lower = np.ascontiguousarray(np.atleast_2d(np.asarray(lower, dtype=float)))
        upper = np.ascontiguousarray(np.atleast_2d(np.asarray(upper, dtype=float)))
        if lower.shape != upper.shape or lower.shape[1] != n:
            raise BoundError(f"boxes must have corners of shape (S, {n}), got {lower.shape} and {upper.shape}")
        if not np.all(lower <= upper):
            raise BoundError("every box needs lower <= upper")
        return lower, upper

    def _run(self, kernel: Callable, lower: np.ndarray, upper: np.ndarray, inputs: np.ndarray, *args) -> None:
        for group in self._groups(inputs):
            t = group.tape
            run_split(kernel, lower.shape[0] * len(group.members), t.codes, t.first, t.second, t.integer,
                      t.outputs, t.columns, group.constants, group.members, lower, upper, *args, min_items=256)

    def enclosure_and_metzler(
        self, lower: np.ndarray, upper: np.ndarray, inputs: np.ndarray, tau: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A-priori enclosures ``B`` and Metzler bounds ``L`` per (box, input).

        Returns ``(b_lower, b_upper, L, ok)`` of shapes ``(S, M, n)``, ``(S, M, n)``,
        ``(S, M, n, n)`` and ``(S, M)``; where ``ok`` is false there is no enclosure
        (``L`` is ``inf``).
        """
        lower, upper = self._boxes(lower, upper)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        S, M, n = lower.shape[0], inputs.shape[0], self.state_dim
        b_lo, b_hi = np.empty((S, M, n)), np.empty((S, M, n))
        L = np.empty((S, M, n, n))
        ok = np.zeros((S, M), dtype=np.bool_)
        self._run(_metzler_kernel, lower, upper, inputs, sampling_time(tau), self.max_tries, b_lo, b_hi, L, ok)
        return b_lo, b_hi, L, ok

    def radii(self, lower: np.ndarray, upper: np.ndarray, r0: np.ndarray, inputs: np.ndarray,
              tau: float) -> np.ndarray:
        """``e^{L tau} r0`` (rounded up) per (box, input), shape ``(S, M, n)``; ``inf`` where no bound."""
        lower, upper = self._boxes(lower, upper)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        r0 = _check_radius(r0, self.state_dim)
        out = np.empty((lower.shape[0], inputs.shape[0], self.state_dim))
        self._run(_radii_kernel, lower, upper, inputs, r0, sampling_time(tau), self.max_tries, out)
        return out


def metzler_exponential(L: np.ndarray, r0: np.ndarray, tau: float) -> np.ndarray:
    """An upper bound of ``e^{L tau} r0`` for Metzler matrices ``L`` (shape ``(P, n, n)``).

    Rigorous in floating point (every operation rounded up, Taylor remainder added);
    ``inf`` where it overflows. Returns shape ``(P, n)``.

    Examples
    --------
    >>> import numpy as np
    >>> r = metzler_exponential(np.array([[[0.0, 1.0], [0.0, 0.0]]]), np.array([0.1, 0.1]), 1.0)
    >>> bool(np.all(r >= [0.2, 0.1])) and bool(np.all(r <= np.array([0.2, 0.1]) * (1 + 1e-13)))
    True
    """
    L = np.ascontiguousarray(np.asarray(L, dtype=float))
    if L.ndim != 3 or L.shape[1] != L.shape[2]:
        raise BoundError(f"L must have shape (P, n, n), got {L.shape}")
    off = L.copy()
    off[:, np.arange(L.shape[1]), np.arange(L.shape[1])] = 0.0
    if np.any(off < 0) or np.any(np.isnan(L)):
        raise BoundError("every L must be Metzler (off-diagonal entries >= 0)")
    r0 = _check_radius(r0, L.shape[1])
    out = np.empty(L.shape[:2])
    run_split(_exponential_kernel, L.shape[0], L, r0, sampling_time(tau), out)
    return out


def _cells(centres: np.ndarray, r0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Corners of the cells ``[c - r0, c + r0]``, rounded outward."""
    return np.nextafter(centres - r0, -np.inf), np.nextafter(centres + r0, np.inf)


class LocalGrowthBound:
    """A growth bound per (cell, input): ``e^{L tau} r0`` with ``L`` over each cell's enclosure.

    Call it as ``bound(centres (S, n), r0 (n,), inputs (M, m), tau)``; it returns
    radii of shape ``(S, M, n)``, ``inf`` for the pairs that get no bound (no
    a-priori enclosure was found, or ``f`` is not finite over it): the abstraction
    must give such a pair no transitions.

    With a ``domain``, cells inside its bounding box also get the global bound of
    the domain (:func:`global_radius`) where that is smaller: both hold for
    such a cell, so their componentwise minimum does, and the local bound is never
    worse than the global one.

    Examples
    --------
    >>> import numpy as np
    >>> bound = LocalGrowthBound(lambda x, u: (-x[0] + u[0],), 1)
    >>> r = bound(np.array([[0.0], [1.0]]), np.array([0.1]), np.array([[0.0]]), 1.0)
    >>> r.shape, bool(np.all(r >= 0.1 * np.exp(-1.0))), bool(np.all(r <= 0.1 * np.exp(-1.0) * (1 + 1e-12)))
    ((2, 1, 1), True, True)
    """

    def __init__(self, f: Callable, state_dim: int, *, domain: SetLike | None = None, description: str = "",
                 max_tries: int = MAX_TRIES) -> None:
        self.jacobian = JacobianBound(f, state_dim, max_tries=max_tries)
        self.state_dim = self.jacobian.state_dim
        self.domain_box = None if domain is None else _bounding_box(domain, self.state_dim)
        self.description = description or "automatic local growth bound (interval Jacobian over each cell's enclosure)"
        self.assumed = self.estimated = None  # proven: interval Jacobians over a-priori enclosures, outward rounding

    def __call__(self, centres: np.ndarray, r0: np.ndarray, inputs: np.ndarray, tau: float) -> np.ndarray:
        n = self.state_dim
        centres = np.atleast_2d(np.asarray(centres, dtype=float))
        if centres.ndim != 2 or centres.shape[1] != n:
            raise BoundError(f"centres must have shape (S, {n}), got {centres.shape}")
        r0 = _check_radius(r0, n)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        read = self.jacobian.read_coordinates(inputs)
        if len(read) < n and len(centres) > 1:
            # The bound depends on a cell only through the coordinates f reads.
            _, first, inverse = np.unique(centres[:, read], axis=0, return_index=True, return_inverse=True)
            radii = self._radii(centres[first], r0, inputs, tau)[inverse.reshape(-1)]
        else:
            radii = self._radii(centres, r0, inputs, tau)
        return radii

    def _radii(self, centres: np.ndarray, r0: np.ndarray, inputs: np.ndarray, tau: float) -> np.ndarray:
        lower, upper = _cells(centres, r0)
        radii = self.jacobian.radii(lower, upper, r0, inputs, tau)
        if self.domain_box is not None:
            box_lo, box_hi = _grown(self.domain_box, r0)
            inside = np.all((lower >= box_lo) & (upper <= box_hi), axis=1)
            if np.any(inside):
                whole = self.jacobian.radii(box_lo[None], box_hi[None], r0, inputs, tau)[0]
                radii[inside] = np.minimum(radii[inside], whole[None])
        return radii

    def radii(self, r0: np.ndarray, inputs: np.ndarray, tau: float) -> Radii:
        """How the abstraction builder calls it: chunk by chunk, on the cell centres."""
        r0 = np.asarray(r0, dtype=float)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        return Radii(per_chunk=lambda centres: self(centres, r0, inputs, tau))

    def __repr__(self) -> str:
        return f"LocalGrowthBound({self.description})"


def _bounding_box(domain: SetLike, n: int) -> tuple[np.ndarray, np.ndarray]:
    box_lo, box_hi = as_union(domain).bounding_box(n)
    if not (np.all(np.isfinite(box_lo)) and np.all(np.isfinite(box_hi))):
        raise BoundError(f"an automatic growth bound over a domain needs a bounded domain, got {domain!r}")
    return box_lo, box_hi


def _grown(box: tuple[np.ndarray, np.ndarray], r0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box grown by ``r0``, rounded outward: it holds every cell of radius r0 centred in the box."""
    return np.nextafter(box[0] - r0, -np.inf), np.nextafter(box[1] + r0, np.inf)


def global_radius(f: Callable, state_dim: int, domain: SetLike) -> Callable[[np.ndarray, np.ndarray, float], np.ndarray]:
    """``r(r0, inputs, tau)``: one bound per input over the enclosure of the domain's bounding box
    grown by ``r0`` (so it covers every cell of radius ``r0`` centred in it), for
    :func:`symcontrol.dynamics.growth.automatic_growth_bound`; a :class:`BoundError` naming the
    inputs whose enclosure fails."""
    bound = JacobianBound(f, state_dim)
    n = bound.state_dim
    domain_box = _bounding_box(domain, n)

    def radius(r0: np.ndarray, inputs: np.ndarray, tau: float) -> np.ndarray:
        r0 = _check_radius(r0, n)
        lower, upper = _grown(domain_box, r0)
        radii = bound.radii(lower[None], upper[None], r0, inputs, tau)[0]
        failed = np.flatnonzero(~np.all(np.isfinite(radii), axis=1))
        if len(failed):
            shown = ", ".join(str(inputs[j].tolist()) for j in failed[:3])
            raise BoundError(
                f"no a-priori enclosure of the domain's bounding box over tau={tau} for {len(failed)} input(s), "
                f"e.g. u={shown} (f is not Lipschitz over the whole domain, or tau times its Jacobian is too large)",
                fix=("use GrowthBound.automatic(system, domain, local=True) (one bound per cell; cells without one "
                     "get no transitions), a shorter tau or a smaller domain",
                     "set [growth_bound] local = true (one bound per cell; cells without one get no transitions), "
                     "a shorter [dynamics] tau or a smaller domain ([states] lower, upper)"))
        return radii

    return radius
