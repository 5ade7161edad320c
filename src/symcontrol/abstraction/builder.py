"""Building a :class:`~symcontrol.abstraction.model.SymbolicModel`: from a system and a construction to post boxes.

The builder needs the user's callables (the system, the growth bound); the
model it returns holds none of them. The work is split into chunks of states,
and each chunk is a pure function of its bounds (:meth:`BuildPlan.compute_chunk`:
states in, post boxes and per-state counts out), so chunks can run anywhere.

Two paths compute the nominal successors ``xi_{x,u}(tau)``:

compiled (the default for a pointwise ``f`` with :class:`~symcontrol.dynamics.system.RK4`, and for a :class:`~symcontrol.dynamics.system.CompiledFlow`)
    one generated numba kernel (:mod:`symcontrol.kernels.templates`) integrates
    each active (cell, input) pair, adds the growth bound and the integration
    margin and writes the post box; avoided cells are never integrated;
numpy
    a :class:`~symcontrol.dynamics.system.Vectorized` right-hand side, a closed-form
    flow or ``solve_ivp`` integrate a chunk at a time; a declared translation
    invariance integrates once per value of the other coordinates.

Both give the same bits for the same arithmetic (tested against each other).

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

import copy
import logging
import math
import time
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np

from symcontrol.abstraction.constructions import Construction, Covering
from symcontrol.kernels.rules import RULE_SCOTS
from symcontrol.core.errors import ArgumentTypeError, BoundError, DynamicsError, InvalidSetError, ModelSizeError
from symcontrol.space.grid import Grid
from symcontrol.dynamics.growth import AbsoluteMargin, IntegrationMargin, NoMargin, StepDoublingMargin
from symcontrol.dynamics.system import RK4, CompiledFlow, SampledSystem
from symcontrol.lang.tracing import TraceError, trace

__all__ = ["build_symbolic_model", "BuildPlan", "NonFinite", "NONFINITE_CHOICES"]

log = logging.getLogger(__name__)

Progress = Callable[[str, float, float], None]

#: What a pair whose nominal successor is not finite does: stop the build, or become unsafe (disabled).
NonFinite = Literal["error", "unsafe"]
NONFINITE_CHOICES: tuple[str, ...] = ("error", "unsafe")

_OFFSET_DTYPES = (np.int8, np.int16, np.int32)


def narrow(post: np.ndarray) -> np.ndarray:
    """Smallest signed integer type holding every offset."""
    lo, hi = (int(post.min()), int(post.max())) if post.size else (0, 0)
    for dtype in _OFFSET_DTYPES:
        info = np.iinfo(dtype)
        if info.min <= lo and hi <= info.max:
            return post.astype(dtype, copy=False)
    raise ModelSizeError(f"post-box offsets {lo}..{hi} do not fit 32-bit integers")


@dataclass
class BuildResult:
    """What the builder hands to :class:`~symcontrol.abstraction.model.SymbolicModel`."""

    post: np.ndarray
    active: np.ndarray
    statistics: tuple
    seconds: float
    path: str
    n_nonfinite: int = 0


def build_symbolic_model(
    sampled: SampledSystem,
    grid: Grid,
    inputs: np.ndarray,
    construction: Construction,
    *,
    avoid_mask: np.ndarray | None = None,
    progress: Progress | None = None,
    chunk_pairs: int = 1 << 20,
    nonfinite: NonFinite = "error",
    storage=None,
    executor=None,
):
    """Compute a :class:`~symcontrol.abstraction.model.SymbolicModel` chunk by chunk.

    Parameters
    ----------
    sampled
        ``S_tau``: the system, the sampling time and the integrator of the nominal
        successors ``xi_{x,u}(tau)``.
    grid, inputs
        Abstract states and inputs.
    construction
        :class:`~symcontrol.abstraction.constructions.PaperConstruction` or
        :class:`~symcontrol.abstraction.constructions.GrowthBoundConstruction`.
    avoid_mask
        Boolean array over the grid: states given no outgoing transitions (never integrated).
    progress
        Called as ``progress("abstraction", done, total)`` after each chunk.
    chunk_pairs
        Approximate number of (state, input) pairs per chunk.
    nonfinite
        ``"error"`` (the default): a pair whose nominal successor ``xi_{x,u}(tau)`` is not
        finite raises :class:`~symcontrol.core.errors.DynamicsError` naming the state and the
        input. ``"unsafe"``: such pairs are disabled (no transitions, so no controller
        uses them) and counted in ``model.parameters["n_nonfinite_pairs"]``.
    storage
        Where the post boxes go: ``None`` (memory if the model fits the memory budget, else a
        temporary file), ``"memory"`` or a directory (see :mod:`symcontrol.abstraction.poststore`).
    executor
        ``None`` (this process), any ``concurrent.futures``-style executor (its workers compute
        the chunks, stored here), or a ``dask.distributed.Client`` (the chunks are computed on
        its workers and stay there: a :class:`~symcontrol.scale.dask.DistributedModel`); see
        :mod:`symcontrol.scale.dask`.
    """
    from symcontrol.abstraction.model import SymbolicModel, storage_for

    nonfinite = check_nonfinite(nonfinite)
    dask = executor is not None and _is_dask_client(executor)
    if dask:   # the post boxes go to the workers: this process holds the per-cell arrays only
        from symcontrol.abstraction.model import check_cells_fit

        if storage is not None:
            raise ArgumentTypeError(f"storage={storage!r} does not apply with a Dask client: the post boxes stay on "
                                    "its workers (model.gather(storage=...) brings them here, on disk if need be)")
        M = np.atleast_2d(inputs).shape[0]
        check_cells_fit(grid, M, f"a model of {grid.n_cells:,} cells x {M:,} inputs, its post boxes on the workers,")
        directory = None
    else:
        directory, chunk_pairs = storage_for(grid, np.atleast_2d(inputs).shape[0], storage, chunk_pairs)
    plan = BuildPlan.prepare(sampled, grid, inputs, construction, avoid_mask, nonfinite=nonfinite)
    recipe = None
    if executor is not None:
        from symcontrol.scale.dask import BuildRecipe

        recipe = BuildRecipe(sampled, grid, plan.inputs, construction, avoid_mask, nonfinite)
    parameters = construction.parameters()
    parameters["nonfinite"] = nonfinite
    common = dict(tau=sampled.tau, measurement_error=construction.measurement(grid.eta),
                  construction=construction.name, parameters=parameters,
                  provenance=_provenance(sampled, construction, plan.path))
    if dask:
        from symcontrol.scale.dask import build_on_dask, make_distributed_model

        chunk_states = max(1, min(grid.n_cells, chunk_pairs // plan.inputs.shape[0]))
        chunks, futures, statistics, n_nonfinite, seconds = build_on_dask(executor, plan, recipe, chunk_states,
                                                                          progress=progress)
        parameters["n_nonfinite_pairs"] = n_nonfinite
        model = make_distributed_model(grid, plan.inputs, plan.active, chunks, futures, statistics,
                                       seconds=seconds, **common)
        log.info("built %r in %.2f s on %d Dask workers", model, seconds, len(chunks))
        return model
    built = plan.run(progress=progress, chunk_pairs=chunk_pairs, directory=directory,
                     temporary=storage is None, executor=executor, recipe=recipe)
    parameters["n_nonfinite_pairs"] = built.n_nonfinite
    model = SymbolicModel(grid, plan.inputs, built.post, built.active, statistics=built.statistics,
                          seconds=built.seconds, **common)
    log.info("built %r in %.2f s (%s path)", model, built.seconds, built.path)
    if built.n_nonfinite:
        log.warning("%d (state, input) pairs of %r have a successor that is not finite; they are disabled "
                    "(nonfinite='unsafe')", built.n_nonfinite, sampled.system.name)
    return model


def _is_dask_client(executor) -> bool:
    from symcontrol.scale.dask import is_dask_client

    return is_dask_client(executor)


def check_nonfinite(value) -> str:
    """``value`` if it is one of :data:`NONFINITE_CHOICES`, else :class:`ArgumentTypeError`."""
    if not isinstance(value, str) or value not in NONFINITE_CHOICES:
        raise ArgumentTypeError(
            f"nonfinite must be 'error' (stop at a successor that is not finite) or 'unsafe' (disable those "
            f"pairs), got {value!r}"
        )
    return value


def _provenance(sampled: SampledSystem, construction: Construction, path: str) -> dict[str, str]:
    from symcontrol.core.version import __version__

    return {
        "symcontrol": __version__,
        "system": sampled.system.name,
        "integrator": repr(sampled.integrator),
        "construction": construction.name,
        "build_path": path,
    }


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
        self.compiled = _CompiledDynamics.prepare(sampled, inputs, covering, margin)
        self.reduced = None
        self._reduced_bad_rows: np.ndarray | None = None
        if self.compiled is None and sampled.system.translation_invariant:
            self.reduced = _ReducedFlows.compute(sampled, grid, inputs, list(sampled.system.translation_invariant),
                                                 margin)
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
        sampled = _with_detected_invariance(sampled, grid, inputs, covering)
        return cls(sampled, grid, inputs, covering, margin, _active_states(grid, avoid_mask), nonfinite)

    @property
    def path(self) -> str:
        if self.compiled is not None:
            return f"compiled ({self.compiled.kind})"
        if self.reduced is None:
            return "numpy"
        detected = " detected" if self.sampled.system.invariance_detected else ""
        return f"numpy (translation invariant in {list(self.sampled.system.translation_invariant)}{detected})"

    def run(self, *, progress: Progress | None = None, chunk_pairs: int = 1 << 20, directory=None,
            temporary: bool = True, executor=None, recipe=None) -> BuildResult:
        """All chunks, in memory or (``directory`` given) written to a ``.npy`` file there as they
        come; with ``executor`` (any ``concurrent.futures``-style executor) the chunks are computed
        by its workers from ``recipe`` (:class:`symcontrol.scale.dask.BuildRecipe`)."""
        from symcontrol.abstraction.poststore import PostSink

        start = time.perf_counter()
        grid, n, M = self.grid, self.grid.ndim, self.inputs.shape[0]
        N = grid.n_cells
        if max(grid.shape) >= 2**31:
            raise ModelSizeError(f"grid of shape {grid.shape} has an axis too long for 32-bit offsets")

        def check_widen(dtype) -> None:
            from symcontrol.abstraction.model import check_model_size

            check_model_size(grid, M, widened_bytes=np.dtype(dtype).itemsize)

        # Offsets are computed into an int32 buffer per chunk and stored in the smallest type that
        # holds every offset seen so far (int8 for most models: 1 byte per corner coordinate).
        sink = PostSink((N, M, 2, n), np.int8, directory, temporary=temporary, check_widen=check_widen)
        chunk_states = max(1, min(N, chunk_pairs // M))
        ranges = [(b, min(N, b + chunk_states)) for b in range(0, N, chunk_states)]
        if executor is None:
            parts = ((b, self.compute_range(b, e, chunk_states)) for b, e in ranges)
        else:
            from symcontrol.scale.dask import map_ranges

            parts = map_ranges(executor, recipe, ranges, chunk_states)
        tally = _Tally(n)
        n_nonfinite, done = 0, 0
        try:
            for begin, (rows, part, nonfinite) in parts:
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
        tally = _Tally(n)
        n_nonfinite = 0
        for b in range(begin, end, chunk_states):
            e = min(end, b + chunk_states)
            buffer = scratch[: e - b]
            stats, nonfinite = self.compute_chunk(b, e, buffer)
            n_nonfinite += int(nonfinite.sum())
            needed = _fitting_dtype(stats, rows.dtype, n)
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
        from symcontrol.kernels import posts as _posts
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
            multi, rep_row, self.active_u8[begin:end], final, inc, _invariant_positions(self.sampled, n),
            radius, margin, 0 if margin.shape[0] == 1 else 1,
            self.first, self.eta, self.shape, self.period, cov.rule, cov.z, self.domain_sat,
            self.domain_sat_strides, out, stats, min_items=256,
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
            "within tau, gives none); pass nonfinite='unsafe' to disable those pairs instead (no controller "
            "then uses them)"
        )

    def _numpy_flows(self, multi):
        if self.reduced is not None:
            r = self.reduced
            return r.final, r.inc, r.margin, r.rows(multi)
        active = self.active[self.grid.flat_index(multi)]
        final, inc, margin = _chunk_flows(self.sampled, self.grid, self.inputs, multi, active, self.margin)
        return final, inc, margin, np.arange(multi.shape[0], dtype=np.int64)


def _fitting_dtype(stats: np.ndarray, current: np.dtype, n: int) -> np.dtype:
    """The smallest offset type, no narrower than ``current``, holding the chunk's offsets."""
    some = stats[:, 0] > 0
    if not some.any():
        return np.dtype(current)
    lo = int(stats[some, 2 : 2 + n].min())
    hi = int(stats[some, 2 + n :].max())
    for dtype in _OFFSET_DTYPES:
        info = np.iinfo(dtype)
        if info.min <= lo and hi <= info.max and np.dtype(dtype).itemsize >= np.dtype(current).itemsize:
            return np.dtype(dtype)
    raise ModelSizeError(f"post-box offsets {lo}..{hi} do not fit 32-bit integers")


#: Least factor by which detected translation invariance must cut the integrations (cells of the
#: grid over rows of its other coordinates) before the build uses it.
INVARIANCE_GAIN = 64


def _with_detected_invariance(sampled: SampledSystem, grid: Grid, inputs: np.ndarray, covering: Covering):
    """``sampled`` with the state coordinates its ``f`` never reads declared translation invariant,
    when the user gave no hint and that cuts the integrations by :data:`INVARIANCE_GAIN` or more.

    A coordinate ``f`` does not read (found on the traces of every input) moves by an increment
    that depends on the others only, which is what the hint means: the flows are integrated once
    per value of the other coordinates (:class:`_ReducedFlows`). Only for a pointwise ``f`` that
    traces, integrated by RK4, with the exact or lattice cover and a radius per input; SCOTS's
    profile keeps its own arithmetic (bit-exact parity).
    """
    system = sampled.system
    if (not system.detect_invariance or system.translation_invariant or system.pointwise is None
            or not isinstance(sampled.integrator, RK4) or covering.rule == RULE_SCOTS or covering.radius is None):
        return sampled
    traces = _trace_inputs(system, inputs)
    if traces is None:
        return sampled
    read = {node.arg for t in traces[0] for node in t.nodes if node.op == "x"}
    unread = tuple(d for d in range(system.state_dim) if d not in read)
    if not unread or math.prod(grid.shape[d] for d in unread) < INVARIANCE_GAIN:
        return sampled
    detected = copy.copy(system)
    detected.translation_invariant = unread
    detected.invariance_detected = True
    log.info("f of %r reads no coordinate %s: integrated once per value of the others", system.name, list(unread))
    return SampledSystem(detected, sampled.tau, sampled.integrator)


def _invariant_positions(sampled: SampledSystem, n: int) -> np.ndarray:
    inv_pos = np.full(n, -1, dtype=np.int64)
    for k, d in enumerate(sampled.system.translation_invariant):
        inv_pos[d] = k
    return inv_pos


class _CompiledDynamics:
    """The generated kernel of a pointwise ``f`` (or compiled flow) and the arrays it reads."""

    def __init__(self, kind, module, groups, constants, h, substeps, margin_mode, margin_value, safety):
        self.kind = kind
        self.module = module
        self.groups = groups
        self.constants = constants
        self.h = h
        self.substeps = substeps
        self.margin_mode = margin_mode
        self.margin_value = margin_value
        self.safety = safety

    @classmethod
    def prepare(cls, sampled: SampledSystem, inputs: np.ndarray, covering: Covering,
                margin: IntegrationMargin) -> "_CompiledDynamics | None":
        system, integ = sampled.system, sampled.integrator
        n = system.state_dim
        if isinstance(integ, CompiledFlow):
            kind, objects, traces = "flow", {"flow": _jit(integ.post)}, None
            h, substeps = sampled.tau, 1
        elif isinstance(integ, RK4) and system.pointwise is not None and not system.translation_invariant:
            h, substeps = sampled.tau / integ.substeps, integ.substeps
            traces = _trace_inputs(system, inputs)
            if traces is None:
                kind, objects = "direct", {"f": _jit(system.pointwise)}
            else:
                kind, objects = "traced", {}
        else:
            return None
        if kind == "flow" and isinstance(margin, StepDoublingMargin):
            raise BoundError(f"StepDoublingMargin needs an RK4 integrator, got {integ!r}")
        modes = _margin_mode(margin, n)
        if modes is None:   # a user's own margin function: the numpy path calls it
            return None
        margin_mode, margin_value, safety = modes
        pointwise_radius = covering.radius is None and covering.radii.pointwise is not None
        if pointwise_radius:
            objects["radius"] = _jit(covering.radii.pointwise)
        from symcontrol.kernels.generated import load_module
        from symcontrol.kernels.templates import module_source

        if kind == "traced":
            representatives, groups, constants = traces
        else:
            representatives, groups = None, np.zeros(inputs.shape[0], dtype=np.int64)
            constants = np.zeros((inputs.shape[0], 1))
        module = load_module(module_source(n, kind, representatives, pointwise_radius), objects)
        return cls(kind, module, groups, constants, h, substeps, margin_mode, margin_value, safety)

    def run(self, plan: BuildPlan, multi, active, out, stats) -> np.ndarray:
        """Post boxes of the chunk into ``out`` and ``stats``; returns the non-finite pairs per state."""
        cov = plan.covering
        n = plan.grid.ndim
        if cov.radius is not None:
            radius, rows = cov.radius[None], 0
        elif cov.radii.per_chunk is not None:
            radius = cov.radii.per_chunk(plan.grid.points_of_multi(multi)) + cov.pad
            radius, rows = np.ascontiguousarray(radius.reshape(multi.shape[0], -1, n)), 1
        else:
            radius, rows = np.zeros((1, 1, n)), 0
        from numba.core.errors import NumbaError

        bad_radius = np.zeros(multi.shape[0], dtype=np.uint8)
        # Per state: pairs whose successor is not finite and the first such input; that pair's successor.
        nonfinite = np.zeros((multi.shape[0], 2), dtype=np.int64)
        nonfinite_xi = np.zeros((multi.shape[0], n))
        pad = np.zeros(n) if cov.pad is None else np.ascontiguousarray(cov.pad, dtype=float)
        try:
            self._posts(plan, multi, active, out, stats, radius, rows, pad, bad_radius, nonfinite, nonfinite_xi)
        except NumbaError as exc:
            raise ArgumentTypeError(
                f"numba cannot compile the user function(s) of {plan.sampled.system.name!r} ({self.kind} path): "
                f"{str(exc).splitlines()[0]}. Write f (and a pointwise growth bound) with math and numpy "
                "functions only, or give the system as Vectorized(rhs)"
            ) from exc
        if bad_radius.any():
            p = int(np.flatnonzero(bad_radius)[0])
            centre = plan.grid.points_of_multi(multi[p])
            raise BoundError(
                f"the pointwise growth bound returned a negative or NaN radius at the cell centred at "
                f"{centre.tolist()}: a growth bound must be a radius >= 0"
            )
        counts = nonfinite[:, 0]
        if plan.nonfinite == "error" and counts.any():
            p = int(np.flatnonzero(counts)[0])
            plan.nonfinite_found(multi[p], int(nonfinite[p, 1]), nonfinite_xi[p], int(counts.sum()),
                                 multi.shape[0] * plan.inputs.shape[0])
        return counts

    def _posts(self, plan, multi, active, out, stats, radius, rows, pad, bad_radius, nonfinite,
               nonfinite_xi) -> None:
        from symcontrol.kernels.threads import run_split

        cov = plan.covering
        run_split(
            self.module.posts, multi.shape[0],
            multi, active, self.groups, self.constants, plan.inputs, plan.first, plan.eta, plan.shape,
            plan.period, plan.sampled.tau, self.h, self.substeps, self.margin_mode, self.margin_value, self.safety,
            radius, rows, cov.r0, pad, cov.rule, cov.z, plan.domain_sat, plan.domain_sat_strides, out, stats,
            bad_radius, nonfinite, nonfinite_xi, min_items=64, balance=8,
        )


def _jit(func):
    from numba import njit

    return func if hasattr(func, "py_func") else njit(func)


def _trace_inputs(system, inputs: np.ndarray):
    """Trace ``f`` once per input: representatives per structure, each input's group and constants;
    ``None`` when ``f`` cannot be traced (it is then compiled as written)."""
    structures: dict[tuple, int] = {}
    representatives = []
    groups = np.empty(inputs.shape[0], dtype=np.int64)
    rows = []
    for j, u in enumerate(inputs):
        try:
            t = trace(system.pointwise, system.state_dim, u)
        except TraceError as exc:
            log.info("f of %r is compiled as written (%s)", system.name, exc)
            return None
        g = structures.setdefault(t.structure, len(structures))
        if g == len(representatives):
            representatives.append(t)
        groups[j] = g
        rows.append(t.constants)
    width = max(1, max(len(r) for r in rows))
    constants = np.zeros((inputs.shape[0], width))
    for j, r in enumerate(rows):
        constants[j, : len(r)] = r
    return representatives, groups, constants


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


def _margin_mode(margin: IntegrationMargin, n: int) -> tuple[int, np.ndarray, float] | None:
    """The compiled kernel's margin: 0 none, 1 fixed, 2 step doubling; ``None`` for any other margin."""
    if isinstance(margin, NoMargin):
        return 0, np.zeros(n), 0.0
    if isinstance(margin, AbsoluteMargin):
        value = np.broadcast_to(np.asarray(margin.value, dtype=float), (n,)).copy()
        if np.any(value < 0) or not np.all(np.isfinite(value)):
            raise InvalidSetError(f"an integration margin must be finite and >= 0, got {margin.value}")
        return 1, value, 0.0
    if isinstance(margin, StepDoublingMargin):
        return 2, np.zeros(n), float(margin.safety)
    return None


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
    from symcontrol.kernels import fixpoint as _fp

    outside = (~grid.domain_mask).astype(np.uint8).reshape(-1)
    shape = np.asarray(grid.shape, dtype=np.int64)
    return _fp.sat_serial(outside, np.asarray(grid.strides, dtype=np.int64), np.zeros_like(shape), shape,
                          np.zeros_like(shape), 256)


class _Tally:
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

    def merge(self, other: "_Tally") -> None:
        self.n_transitions += other.n_transitions
        if other.n_enabled:
            self.n_enabled += other.n_enabled
            self.lower = np.minimum(self.lower, other.lower)
            self.upper = np.maximum(self.upper, other.upper)

    def result(self) -> tuple[int, int, np.ndarray, np.ndarray]:
        if self.n_enabled == 0:
            return 0, self.n_transitions, np.zeros(self.n, dtype=np.int64), np.zeros(self.n, dtype=np.int64)
        return self.n_enabled, self.n_transitions, self.lower, self.upper


def _chunk_flows(
    sampled: SampledSystem, grid: Grid, inputs: np.ndarray, multi: np.ndarray, active: np.ndarray,
    margin_fn: IntegrationMargin,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nominal successors of the (state, input) pairs of a chunk ``(S, M, n)``, no increments, margins.

    Only active states are integrated; the others get NaN (the kernel disables them anyway)."""
    S, M, n = multi.shape[0], inputs.shape[0], grid.ndim
    rows = np.flatnonzero(active)
    x_pairs = np.repeat(grid.points_of_multi(multi[rows]), M, axis=0)
    u_pairs = np.tile(inputs, (rows.size, 1))
    final = np.full((S, M, n), np.nan)
    margin = np.zeros((S, M, n))
    if rows.size:
        computed = sampled.post(x_pairs, u_pairs)
        final[rows] = computed.reshape(rows.size, M, n)
        pair_margin = np.asarray(margin_fn(sampled, x_pairs, u_pairs, computed), dtype=float)
        if pair_margin.shape[0] == rows.size * M:
            margin[rows] = pair_margin.reshape(rows.size, M, n)
        else:
            margin[:] = pair_margin.reshape(1, 1, n)
    inc = np.zeros((S, M, 0, 0))
    return final, inc, margin


@dataclass
class _ReducedFlows:
    """Flows of a translation-invariant system, one per value of the other coordinates."""

    final: np.ndarray  # (R, M, n)
    inc: np.ndarray  # (R, M, K, n_inv)
    margin: np.ndarray  # (R or 1, M, n)
    x_rep: np.ndarray  # (R, n): the representative states integrated
    other_dims: list[int]
    other_strides: np.ndarray
    nonfinite: np.ndarray  # (R, M): a successor or increment that is not finite

    @classmethod
    def compute(cls, sampled, grid, inputs, invariant, margin_fn) -> "_ReducedFlows":
        n, M = grid.ndim, inputs.shape[0]
        other = [d for d in range(n) if d not in invariant]
        other_shape = [grid.shape[d] for d in other]
        R = int(np.prod(other_shape)) if other else 1
        reduced_multi = np.zeros((R, n), dtype=np.int64)
        if other:
            mesh = np.meshgrid(*[np.arange(s) for s in other_shape], indexing="ij")
            for k, d in enumerate(other):
                reduced_multi[:, d] = mesh[k].ravel()
        x = grid.points_of_multi(reduced_multi)
        x_pairs = np.repeat(x, M, axis=0)
        u_pairs = np.tile(inputs, (R, 1))
        final, inc = sampled.post_increments(x_pairs, u_pairs)
        margin = np.asarray(margin_fn(sampled, x_pairs, u_pairs, final), dtype=float)
        margin = margin.reshape(R, M, n) if margin.shape[0] == R * M else margin.reshape(1, 1, n).repeat(M, axis=1)
        strides = np.ones(len(other), dtype=np.int64)
        for k in range(len(other) - 2, -1, -1):
            strides[k] = strides[k + 1] * other_shape[k + 1]
        final = np.ascontiguousarray(final.reshape(R, M, n))
        inc = np.ascontiguousarray(inc.reshape(R, M, inc.shape[1], inc.shape[2]))
        nonfinite = ~np.isfinite(final).all(axis=2) | ~np.isfinite(inc).all(axis=(2, 3))
        return cls(final, inc, np.ascontiguousarray(margin), x, other, strides, nonfinite)

    def rows(self, multi: np.ndarray) -> np.ndarray:
        if not self.other_dims:
            return np.zeros(multi.shape[0], dtype=np.int64)
        return np.ascontiguousarray(multi[:, self.other_dims] @ self.other_strides)
