"""The plan of a build: everything one chunk needs, prepared once, and the chunks it computes.

:meth:`BuildPlan.prepare` checks the system, grid and inputs against each other, asks the
construction for its covering rule and margin, detects translation invariance, and picks the
path that computes the nominal successors (:mod:`symcontrol.abstraction.compiled` or
:mod:`symcontrol.abstraction.flows`). Each chunk is then a pure function of its bounds
(:meth:`BuildPlan.compute_chunk`: states in, post boxes and per-state counts out), so chunks
can run anywhere: a :class:`BuildRecipe` carries what a worker needs to prepare the same plan.

A nominal successor that is not finite (NaN or inf from ``f`` or from a flow) is
never a silent "no transition": by default the build stops with a
:class:`~symcontrol.core.errors.DynamicsError` naming the state and the input;
``nonfinite="unsafe"`` disables those pairs instead (the controller never uses
them) and the model records how many there were in
``parameters["n_nonfinite_pairs"]``. An infinite growth-bound radius is not such a
pair: :meth:`~symcontrol.dynamics.growth.GrowthBound.automatic` uses it on purpose to
disable pairs whose enclosure it cannot find.
"""

from __future__ import annotations

import collections
import math
import time
import uuid
import zlib
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

import numpy as np

from symcontrol.abstraction.compiled import CompiledDynamics
from symcontrol.abstraction.constructions import Covering, exact_lattice
from symcontrol.abstraction.flows import ReducedFlows, chunk_flows, invariant_positions, with_detected_invariance
from symcontrol.abstraction.offsets import fitting_dtype
from symcontrol.abstraction.poststore import PostSink
from symcontrol.abstraction.sizing import check_model_size
from symcontrol.core.checks import NonFinite, check_nonfinite
from symcontrol.core.errors import DynamicsError, InvalidSetError, ModelSizeError
from symcontrol.core.progress import Progress
from symcontrol.kernels.rules import RULE_SCOTS
from symcontrol.space.grid import Grid

__all__ = ["BuildPlan", "BuildRecipe", "BuildResult", "Tally"]

#: Ranges of states, computed: ``(begin, (rows, tally, n_nonfinite))`` in order (an executor's output).
ComputedRanges = Iterator[tuple[int, tuple]]


@dataclass
class BuildResult:
    """What the builder hands to :class:`~symcontrol.abstraction.model.SymbolicModel`."""

    post: np.ndarray
    active: np.ndarray
    statistics: tuple
    seconds: float
    path: str
    n_nonfinite: int = 0


class BuildPlan:
    """Everything one chunk of the build needs, prepared once (arrays, the kernel, the rule)."""

    def __init__(self, sampled, grid, inputs, covering: Covering, margin, active,
                 nonfinite: NonFinite = "error") -> None:
        self.sampled = sampled
        self.nonfinite = check_nonfinite(nonfinite)
        self.grid = grid
        self.inputs = inputs
        self.covering = covering
        self.margin = margin
        self.active = active
        self.active_u8 = active.astype(np.uint8)
        self.domain_sat, self.domain_sat_strides = _outside_domain_table(grid)
        self.first = np.ascontiguousarray(grid.first, dtype=float)
        self.eta = np.ascontiguousarray(grid.eta, dtype=float)
        self.shape = np.asarray(grid.shape, dtype=np.int64)
        self.period = np.ascontiguousarray(grid.period_cells, dtype=np.int64)
        # A validated enclosure that is a point is the successor itself: where the grid points are
        # exact too, the exact cover may drop its guard (kernels.posts.exact_faces).
        # Only for an integrator that encloses (its zero margin is a point proven) and no measurement
        # error (a cell grown by z has a radius rounded to nearest, not proven exact).
        integ = sampled.integrator
        proven = (getattr(integ, "verified", False) and getattr(integ, "enclose", None) is not None
                  and covering.rule != RULE_SCOTS)
        no_error = np.ones(grid.ndim, dtype=bool) if covering.pad is None else np.asarray(covering.pad) == 0
        self.exact_dims = (exact_lattice(grid) & no_error if proven
                           else np.zeros(grid.ndim, dtype=bool)).astype(np.uint8)
        if covering.cell_enclosure and getattr(sampled.integrator, "enclose", None) is None:
            raise InvalidSetError(f"cell_enclosure=True encloses each cell by validated integration: it needs "
                                  f"integrator=sc.Taylor() (the default for an f that traces), not {sampled.integrator!r}")
        self.compiled = CompiledDynamics.prepare(sampled, inputs, covering, margin)
        self.reduced = None
        self._reduced_bad_rows: np.ndarray | None = None
        if self.compiled is None and sampled.system.translation_invariant:
            self.reduced = ReducedFlows.compute(sampled, grid, inputs, list(sampled.system.translation_invariant),
                                                 margin, covering)
        if self.compiled is None and covering.radius is None and covering.radii.pointwise is not None:
            raise InvalidSetError(
                "a PointwiseGrowthBound is compiled into the kernel of a pointwise f integrated by RK4 (or a "
                f"CompiledFlow); {sampled.system.name!r} with {sampled.integrator!r} takes the numpy path"
            )

    @classmethod
    def prepare(cls, sampled, grid, inputs, construction, avoid_mask, *,
                nonfinite: NonFinite = "error") -> "BuildPlan":
        system = sampled.system
        inputs = np.ascontiguousarray(np.atleast_2d(np.asarray(inputs, dtype=float)))
        if system.state_dim != grid.ndim or inputs.shape[1] != system.input_dim:
            raise InvalidSetError(
                f"grid dimension {grid.ndim} / input dimension {inputs.shape[1]} do not match {system!r}"
            )
        if inputs.shape[0] == 0:
            raise InvalidSetError("the input grid is empty")
        bad_rows = np.flatnonzero(~np.all(np.isfinite(inputs), axis=1))
        if bad_rows.size:
            raise InvalidSetError(f"inputs must be finite; row {int(bad_rows[0])} is {inputs[bad_rows[0]].tolist()}")
        _check_periodic(system, grid, inputs)
        covering = construction.covering(grid, inputs, sampled.tau)
        if grid.periodic and covering.rule == RULE_SCOTS:
            raise InvalidSetError(f"SCOTS's cover does not wrap around: a grid with periodic dimensions "
                                  f"{list(grid.periodic)} needs the exact cover (Cover.EXACT)")
        margin = construction.margin_for(sampled)
        sampled = with_detected_invariance(sampled, grid, inputs, covering)
        return cls(sampled, grid, inputs, covering, margin, _active_states(grid, avoid_mask), nonfinite)

    @property
    def path(self) -> str:
        if self.compiled is not None:
            return f"compiled ({self.compiled.kind})"
        if self.reduced is None:
            return "numpy"
        detected = " detected" if self.sampled.system.invariance_detected else ""
        return f"numpy (translation invariant in {list(self.sampled.system.translation_invariant)}{detected})"

    def chunk_states(self, chunk_pairs: int) -> int:
        """States per chunk of about ``chunk_pairs`` pairs."""
        return max(1, min(self.grid.n_cells, chunk_pairs // self.inputs.shape[0]))

    def ranges(self, chunk_pairs: int) -> tuple[list[tuple[int, int]], int]:
        """The build's ranges of states, about ``chunk_pairs`` pairs each, and their number of states."""
        N, chunk_states = self.grid.n_cells, self.chunk_states(chunk_pairs)
        return [(b, min(N, b + chunk_states)) for b in range(0, N, chunk_states)], chunk_states

    def run(self, compute: Callable[["BuildPlan", list, int], ComputedRanges], *, progress: Progress | None = None,
            chunk_pairs: int = 1 << 20, directory=None, temporary: bool = True) -> BuildResult:
        """All chunks, stored here in memory or (``directory`` given) written to a ``.npy`` file there as
        they come. ``compute(plan, ranges, chunk_states)`` computes the ranges (here, or on an
        executor's workers: :mod:`symcontrol.abstraction.executors`) and yields them in order."""
        start = time.perf_counter()
        grid, n, M = self.grid, self.grid.ndim, self.inputs.shape[0]
        N = grid.n_cells
        if max(grid.shape) >= 2**31:
            raise ModelSizeError(f"grid of shape {grid.shape} has an axis too long for 32-bit offsets")

        def check_widen(dtype) -> None:
            check_model_size(grid, M, widened_bytes=np.dtype(dtype).itemsize)

        # Offsets are computed into an int32 buffer per chunk and stored in the smallest type that
        # holds every offset seen so far (int8 for most models: 1 byte per corner coordinate).
        sink = PostSink((N, M, 2, n), np.int8, directory, temporary=temporary, check_widen=check_widen)
        ranges, chunk_states = self.ranges(chunk_pairs)
        tally = Tally(n)
        n_nonfinite, done = 0, 0
        try:
            for begin, (rows, part, nonfinite) in compute(self, ranges, chunk_states):
                n_nonfinite += nonfinite
                sink.put(begin, rows)
                tally.merge(part)
                done += rows.shape[0]
                if progress is not None:
                    progress("abstraction", done, N)
        except BaseException:
            sink.discard()
            raise
        post = sink.finish()
        return BuildResult(post, self.active, tally.result(), time.perf_counter() - start, self.path, n_nonfinite)

    def compute_range(self, begin: int, end: int, chunk_states: int):
        """Post boxes of the states ``begin .. end - 1`` in the smallest integer type that holds them,
        computed ``chunk_states`` at a time: ``(rows, tally, n_nonfinite)``."""
        n, M = self.grid.ndim, self.inputs.shape[0]
        rows = np.empty((end - begin, M, 2, n), dtype=np.int8)
        scratch = np.empty((min(chunk_states, end - begin), M, 2, n), dtype=np.int32)
        tally = Tally(n)
        n_nonfinite = 0
        for b in range(begin, end, chunk_states):
            e = min(end, b + chunk_states)
            buffer = scratch[: e - b]
            stats, nonfinite = self.compute_chunk(b, e, buffer)
            n_nonfinite += int(nonfinite.sum())
            needed = fitting_dtype(stats, rows.dtype, n)
            if needed != rows.dtype:
                rows = rows.astype(needed)
            rows[b - begin:e - begin] = buffer
            tally.add(stats)
        return rows, tally, n_nonfinite

    def compute_chunk(self, begin: int, end: int, out: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Post boxes of the states ``begin .. end - 1`` into ``out`` (int32 offsets, shape
        ``(end - begin, M, 2, n)``). Returns the per-state counts ``(end - begin, 2 + 2 n)``:
        enabled inputs, successors, least lower and largest upper offset per dimension; and per
        state the number of pairs whose nominal successor is not finite (disabled; under
        ``nonfinite="error"`` the first one raises :class:`~symcontrol.core.errors.DynamicsError`)."""
        n = self.grid.ndim
        multi = np.ascontiguousarray(self.grid.multi_index(np.arange(begin, end, dtype=np.int64)))
        stats = np.empty((end - begin, 2 + 2 * n), dtype=np.int64)
        cov = self.covering
        if self.compiled is not None:
            nonfinite = self.compiled.run(self, multi, self.active_u8[begin:end], out, stats)
            return stats, nonfinite
        from symcontrol.kernels import posts as _posts  # lazy: numba loads with the first build
        from symcontrol.kernels.threads import run_split

        final, inc, margin, rep_row = self._numpy_flows(multi)
        nonfinite = self._numpy_nonfinite(multi, final, inc, margin, rep_row)
        radius = cov.radius
        if radius is None:
            # A growth bound per cell rides in the kernel's per-pair margin (radius + margin is all it uses).
            local = cov.radii.per_chunk(self.grid.points_of_multi(multi)) + cov.pad
            margin = np.ascontiguousarray(margin + local.reshape(end - begin, -1, n))
            rep_row = np.arange(end - begin, dtype=np.int64) if self.reduced is None else rep_row
            radius = np.zeros((self.inputs.shape[0], n))
            if self.reduced is not None:
                raise InvalidSetError("a growth bound per cell cannot be combined with a translation-invariance hint")
        run_split(
            _posts.compute_post_boxes, end - begin,
            multi, rep_row, self.active_u8[begin:end], final, inc, invariant_positions(self.sampled, n),
            radius, margin, 0 if margin.shape[0] == 1 else 1,
            self.first, self.eta, self.shape, self.period, cov.rule, cov.z, self.domain_sat,
            self.domain_sat_strides, out, stats, self.exact_dims, min_items=256,
        )
        return stats, nonfinite

    def _numpy_nonfinite(self, multi, final, inc, margin, rep_row) -> np.ndarray:
        """Per state of the chunk, the active pairs whose successor (or integration margin) is not
        finite; raises on the first under ``nonfinite="error"`` (see :meth:`nonfinite_found`)."""
        if self.reduced is not None:
            # the reduced flows are the same for every chunk: their bad rows are found once
            if self._reduced_bad_rows is None:
                r = self.reduced
                self._reduced_bad_rows = r.nonfinite | np.isnan(r.margin).any(axis=2)
            bad_rows = self._reduced_bad_rows
            if not bad_rows.any():
                return np.zeros(multi.shape[0], dtype=np.int64)
        else:
            bad_rows = ~np.isfinite(final).all(axis=2)
            if inc.size:
                bad_rows |= ~np.isfinite(inc).all(axis=(2, 3))
            # A NaN margin (step doubling of a NaN flow) disables its pair as surely as a NaN successor.
            bad_rows = bad_rows | np.isnan(margin).any(axis=2)
        bad = bad_rows[rep_row] & self.active[self.grid.flat_index(multi)][:, None]
        counts = bad.sum(axis=1)
        if counts.any() and self.nonfinite == "error":
            p = int(np.flatnonzero(counts)[0])
            j = int(np.argmax(bad[p]))
            xi = final[rep_row[p], j].copy()
            if self.reduced is not None:
                dims = list(self.sampled.system.translation_invariant)
                xi[dims] = self.grid.points_of_multi(multi[p])[dims] + inc[rep_row[p], j].sum(axis=0)
            self.nonfinite_found(multi[p], j, xi, int(counts.sum()), bad.size)
        return counts

    def nonfinite_found(self, state_multi: np.ndarray, input_index: int, xi: np.ndarray, count: int,
                        n_pairs: int) -> None:
        """Raise :class:`~symcontrol.core.errors.DynamicsError` for a pair whose successor is not finite."""
        system = self.sampled.system
        x = self.grid.points_of_multi(np.asarray(state_multi, dtype=np.int64))
        u = self.inputs[input_index]
        at_x = _rhs_at(system, x, u)
        raise DynamicsError(
            f"the successor xi_{{x,u}}(tau) of {system.name!r} is not finite at the state x = {x.tolist()} with "
            f"the input u = {u.tolist()}: {self.sampled.integrator!r} over tau = {self.sampled.tau} gives "
            f"{np.asarray(xi).tolist()}{at_x} ({count} of the {n_pairs} pairs of this chunk are not finite). "
            "Successors must be finite on the domain (f undefined there, or a solution escaping to infinity "
            "within tau, gives none)",
            fix=("pass nonfinite='unsafe' to disable those pairs instead (no controller then uses them)",
                 "set [dynamics] nonfinite = \"unsafe\" to disable those pairs instead (no controller then uses them)"))

    def _numpy_flows(self, multi):
        if self.reduced is not None:
            r = self.reduced
            return r.final, r.inc, r.margin, r.rows(multi)
        active = self.active[self.grid.flat_index(multi)]
        final, inc, margin = chunk_flows(self.sampled, self.grid, self.inputs, multi, active, self.margin,
                                         self.covering)
        return final, inc, margin, np.arange(multi.shape[0], dtype=np.int64)


#: Relative difference between ``f(x, u)`` and ``f(x + P e_d, u)`` above which a dimension
#: declared periodic is refused (the check runs on sampled states and inputs).
PERIODIC_TOLERANCE = 1e-9


def _check_periodic(system, grid: Grid, inputs: np.ndarray, samples: int = 256) -> None:
    """Refuse a periodic dimension along which ``f`` is not periodic: a model read modulo the
    period would then not over-approximate the system. Checked on sampled grid points and inputs
    (a necessary condition, cheap; the user's declaration is what the guarantee rests on)."""
    if not grid.periodic:
        return
    rng = np.random.default_rng(0)
    states = grid.point(rng.integers(0, grid.n_cells, size=samples))
    states += (rng.random(states.shape) - 0.5) * grid.eta
    u = inputs[rng.integers(0, inputs.shape[0], size=samples)]
    base = np.asarray(system.rhs(states, u), dtype=float)
    for d in grid.periodic:
        for turns in (1.0, -1.0):
            moved = states.copy()
            moved[:, d] += turns * grid.period[d]
            other = np.asarray(system.rhs(moved, u), dtype=float)
            scale = 1.0 + np.maximum(np.abs(base), np.abs(other))
            same = (np.abs(other - base) <= PERIODIC_TOLERANCE * scale) | (np.isnan(base) & np.isnan(other)) \
                | (base == other)                        # also NaN or infinite at the same places
            bad = np.flatnonzero(np.any(~same, axis=1))
            if bad.size:
                k = int(bad[0])
                raise DynamicsError(
                    f"dimension {d} is declared periodic with period {grid.period[d]:.17g}, but f is not periodic "
                    f"along it: f(x, u) = {base[k].tolist()} at x = {states[k].tolist()}, u = {u[k].tolist()}, and "
                    f"{other[k].tolist()} at x {'+' if turns > 0 else '-'} {grid.period[d]:.17g} e_{d}")


def _rhs_at(system, x: np.ndarray, u: np.ndarray) -> str:
    """``", while f(x, u) = [...]"`` when ``f`` itself is not finite at ``x``, for a message; else ``""``."""
    try:
        if system.pointwise is not None:
            value = np.asarray(system.pointwise(x, u), dtype=float).reshape(-1)
        else:
            value = np.asarray(system.rhs(x[None], u[None]), dtype=float)[0]
    except Exception:   # only a message is at stake; the error being raised is the one that matters
        return ""
    return "" if np.all(np.isfinite(value)) else f", while f(x, u) = {value.tolist()}"


def _active_states(grid: Grid, avoid_mask: np.ndarray | None) -> np.ndarray:
    """States with outgoing transitions: in D and not avoided (flat boolean array)."""
    active = np.ones(grid.n_cells, dtype=bool) if grid.domain_mask is None else grid.domain_mask.reshape(-1).copy()
    if avoid_mask is not None:
        active &= ~np.asarray(avoid_mask, dtype=bool).reshape(-1)
    return active


def _outside_domain_table(grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Summed-area table of the grid points outside D (empty when D fills its bounding box)."""
    if grid.domain_mask is None:
        return np.zeros(0, dtype=np.int32), np.zeros(grid.ndim, dtype=np.int64)
    from symcontrol.kernels import fixpoint as _fp  # lazy: numba loads with the first build

    outside = (~grid.domain_mask).astype(np.uint8).reshape(-1)
    shape = np.asarray(grid.shape, dtype=np.int64)
    return _fp.sat_serial(outside, np.asarray(grid.strides, dtype=np.int64), np.zeros_like(shape), shape,
                          np.zeros_like(shape), 256)


class Tally:
    """Model statistics accumulated over chunks from the kernel's per-state figures."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.n_enabled = 0
        self.n_transitions = 0
        self.lower = np.full(n, np.iinfo(np.int64).max, dtype=np.int64)
        self.upper = np.full(n, np.iinfo(np.int64).min, dtype=np.int64)

    def add(self, stats: np.ndarray) -> None:
        n = self.n
        self.n_transitions += int(stats[:, 1].sum())
        some = stats[:, 0] > 0
        if some.any():
            self.n_enabled += int(stats[:, 0].sum())
            self.lower = np.minimum(self.lower, stats[some, 2 : 2 + n].min(axis=0))
            self.upper = np.maximum(self.upper, stats[some, 2 + n :].max(axis=0))

    def merge(self, other: "Tally") -> None:
        self.n_transitions += other.n_transitions
        if other.n_enabled:
            self.n_enabled += other.n_enabled
            self.lower = np.minimum(self.lower, other.lower)
            self.upper = np.maximum(self.upper, other.upper)

    def result(self) -> tuple[int, int, np.ndarray, np.ndarray]:
        if self.n_enabled == 0:
            return 0, self.n_transitions, np.zeros(self.n, dtype=np.int64), np.zeros(self.n, dtype=np.int64)
        return self.n_enabled, self.n_transitions, self.lower, self.upper


#: Plans prepared in this process, by recipe token (a worker prepares each recipe once).
PLANS: "collections.OrderedDict[str, Any]" = collections.OrderedDict()


@dataclass
class BuildRecipe:
    """What a worker needs to compute any chunk of a model: the inputs of
    :meth:`BuildPlan.prepare` (picklable with the
    system's ``f``: a module-level function for ``pickle``, anything for Dask's cloudpickle)."""

    sampled: Any
    grid: Any
    inputs: np.ndarray
    construction: Any
    avoid_mask: np.ndarray | None
    nonfinite: str
    token: str = field(default_factory=lambda: uuid.uuid4().hex)

    # The avoided cells travel as compressed bits (a few boxes of obstacles: a few kB), not N bytes.
    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        mask = state.pop("avoid_mask")
        state["_avoid"] = None if mask is None else \
            (mask.shape, zlib.compress(np.packbits(np.asarray(mask, dtype=bool).reshape(-1)).tobytes()))
        return state

    def __setstate__(self, state: dict) -> None:
        packed = state.pop("_avoid")
        mask = None
        if packed is not None:
            shape, data = packed
            bits = np.unpackbits(np.frombuffer(zlib.decompress(data), dtype=np.uint8))
            mask = bits[: math.prod(shape)].astype(bool).reshape(shape)
        self.__dict__.update(state)
        self.avoid_mask = mask

    def plan(self):
        """The prepared plan, once per process."""
        plan = PLANS.get(self.token)
        if plan is None:
            plan = BuildPlan.prepare(self.sampled, self.grid, self.inputs, self.construction, self.avoid_mask,
                                     nonfinite=self.nonfinite)
            PLANS[self.token] = plan
            while len(PLANS) > 4:
                PLANS.popitem(last=False)
        return plan
