"""Controller synthesis on a symbolic model by fixed points.

With ``Cpre(Z) = {x : exists u in U(x), Post_u(x) subset of Z}`` (the controllable
predecessor; the controller picks u, the environment any successor):

* safety (invariance):  ``nu Z. Safe n Cpre(Z)``;
* reach-avoid:          ``mu X. (T n Safe) u (Safe n Cpre(X))`` -- reach is the case Safe = D;
* reach-and-stay (``<>[] T`` while always safe):
  ``mu X. nu Y. (T n Safe n Cpre(Y)) u (Safe n Cpre(X))``.

The reach-and-stay fixed point is evaluated round by round: round r computes
the largest set ``Z_r`` of not-yet-winning target states that can be kept in
``Z_r u X_{r-1}`` (an inner greatest fixed point), then the attractor ``X_r`` of
``X_{r-1} u Z_r``; it stops when a round adds nothing. This is the same least
fixed point (checked against the textbook iteration in the tests), but each
state is touched by few rounds. It differs from "reach the largest controlled
invariant subset of T": a target state from which the environment may push the
system out of T, but only into states that surely come back and stay, wins
``<>[] T`` without being in any invariant subset of T.

All solvers work on the post boxes: "Post_u(x) subset of Z" is a constant-time
summed-area-table query, and each iteration re-tests only the states whose
boxes can reach the cells that changed (:mod:`symcontrol.kernels.fixpoint`).

Values: for reach-avoid, ``value[x]`` is the worst-case number of steps to the
target (0 on the target); the controller's input makes it decrease strictly.
For reach-and-stay, ``value`` is a rank that never increases along closed-loop
runs and strictly decreases outside the sets ``Z_r`` (where it stays constant
and the state stays in T). Losing states have value -1.

Examples
--------
>>> import numpy as np
>>> from symcontrol import Box, Grid, SymbolicModel
>>> from symcontrol.spec import Reach
>>> from symcontrol.synthesis import synthesize
>>> g = Grid(Box([0], [4]), 1.0)                      # states 0..4, one input: move right
>>> idx = np.arange(5)[:, None, None]
>>> model = SymbolicModel.from_boxes(g, np.zeros((1, 1)), idx + 1, idx + 1)
>>> synthesize(model, Reach(Box([4], [4])), semantics="epsilon-close").value.tolist()
[4, 3, 2, 1, 0]
"""

from __future__ import annotations

import enum
import logging
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .abstraction import SymbolicModel
from .errors import ArgumentTypeError, SpecificationError
from .kernels import counters as _ct
from .kernels import fixpoint as _fp
from .kernels.threads import run_split
from .spec import CellSpec, Semantics, Specification

__all__ = ["SynthesisKernel", "SynthesisResult", "synthesize"]

log = logging.getLogger(__name__)

Progress = Callable[[str, float, float | None], None]


class SynthesisKernel(str, enum.Enum):
    """How :func:`synthesize` evaluates the fixed points (same results, different cost).

    ``FRONTIER``
        Each iteration re-tests the states whose boxes can reach a changed cell,
        with summed-area-table box tests: cost per iteration ~ candidates x inputs,
        whatever the box size.
    ``COUNTERS``
        Predecessor counters: each transition is touched at most once, whatever
        the number of iterations; predecessors come from a CSR table when it fits
        :data:`CSR_BUDGET_BYTES`, else from scanning windows of states.
    ``AUTO``
        Choose per model (:func:`choose_kernel`).
    """

    AUTO = "auto"
    FRONTIER = "frontier"
    COUNTERS = "counters"


@dataclass
class SynthesisResult:
    """Outcome of :func:`synthesize`.

    Attributes
    ----------
    status
        ``"realizable"`` or ``"unrealizable"``. For reach specifications the target
        cells win trivially, so the status counts only states outside the target:
        it is ``"unrealizable"`` when nothing can be steered into the target.
    winning
        Boolean array over the grid's cells (flat): the winning states.
    value
        int32 array: steps to the target (reach-avoid), rank (reach-and-stay), 0
        (safety); -1 on losing states.
    control
        int32 array: index into ``model.inputs`` of the input chosen at each winning
        state; -1 where no input is needed (target states of reach specifications)
        or the state is losing.
    stay
        Boolean array: winning states whose input keeps the value constant (all of
        them for safety, the sets ``Z_r`` for reach-and-stay, none for reach).
    statistics
        Counts and timings (``iterations``, ``seconds``, ``n_winning``, ...).
    message
        Why the result is what it is, in words.
    """

    status: str
    spec: Specification
    cells: CellSpec
    model: SymbolicModel
    winning: np.ndarray
    value: np.ndarray
    control: np.ndarray
    stay: np.ndarray
    statistics: dict = field(default_factory=dict)
    message: str = ""

    @property
    def realizable(self) -> bool:
        return self.status == "realizable"

    @property
    def n_winning(self) -> int:
        return int(self.winning.sum())

    def winning_cells_containing(self, x) -> np.ndarray:
        """Winning abstract states whose cells contain the concrete state ``x``."""
        cells = self.model.grid.containing_cells(np.asarray(x, dtype=float))
        return cells[self.winning[cells]]

    def is_winning(self, x) -> bool:
        """Whether the concrete state ``x`` is related to a winning abstract state."""
        return self.winning_cells_containing(x).size > 0

    def concrete_controller(self):
        """The refined controller for the real system (:class:`~symcontrol.controller.ConcreteController`)."""
        from .controller import ConcreteController

        return ConcreteController(self)

    def summary(self) -> dict:
        """Status, specification, semantics, statistics and message, as plain values."""
        return {"status": self.status, "spec": self.spec.kind, "semantics": self.cells.semantics.value,
                **self.statistics, "message": self.message}


def synthesize(
    model: SymbolicModel,
    spec: Specification,
    *,
    semantics: Semantics | str = Semantics.GUARANTEED,
    solver: SynthesisKernel | str = SynthesisKernel.AUTO,
    progress: Progress | None = None,
) -> SynthesisResult:
    """Synthesize a controller for ``spec`` on ``model`` by fixed points.

    Parameters
    ----------
    model
        A symbolic model.
    spec
        :class:`~symcontrol.spec.Safety`, :class:`~symcontrol.spec.Reach`,
        :class:`~symcontrol.spec.ReachAvoid` or :class:`~symcontrol.spec.ReachAndStay`.
    semantics
        How the specification's sets become abstract states (:mod:`symcontrol.spec`).
    solver
        A :class:`SynthesisKernel` (or its value): the frontier solver, predecessor
        counters, or ``AUTO`` (chosen per model by :func:`choose_kernel`). The
        results are the same; ``statistics["synthesis_kernel"]`` says which ran and
        ``statistics["work"]`` how many elementary steps it took.
    progress
        Called as ``progress("synthesis", iteration, None)``.

    Returns
    -------
    SynthesisResult
        Never ``None``; an impossible specification has status ``"unrealizable"``.

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box, ControlSystem, GrowthBound, SymbolicModel
    >>> from symcontrol.spec import ReachAndStay
    >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))        # |x - x'| is preserved
    >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [5]), 1.0, np.array([[-1.0], [0.0], [1.0]]), 1.0)
    >>> result = synthesize(model, ReachAndStay(Box([3.5], [4.5])))
    >>> result.status, result.value.tolist()
    ('realizable', [4, 3, 2, 1, 0, 1])
    """
    if not isinstance(model, SymbolicModel):
        raise ArgumentTypeError(f"synthesize needs a SymbolicModel, got {type(model).__name__}")
    if not isinstance(spec, Specification):
        raise ArgumentTypeError(
            f"synthesize needs a specification (Safety, Reach, ReachAvoid, ReachAndStay), got {type(spec).__name__}"
        )
    kernel = _as_kernel(solver)
    start = time.perf_counter()
    cells = spec.cells(model.grid, semantics, measurement_error=model.measurement_error)
    safe = cells.safe
    # States that can take part in Cpre: safe, and with outgoing transitions (in D, not avoided).
    controllable = safe & model.active
    solver = _make_solver(model, kernel, controllable, progress)
    if cells.kind == "safety":
        winning, value, control, stay = solver.safety(controllable)
    elif cells.kind in ("reach", "reach-avoid"):
        winning, value, control, stay = solver.reach_avoid(cells.target & safe, controllable)
    elif cells.kind == "reach-and-stay":
        winning, value, control, stay = solver.reach_and_stay(cells.target & safe, controllable)
    else:
        raise SpecificationError(f"unsupported specification kind {cells.kind!r}")
    seconds = time.perf_counter() - start
    n_win = int(winning.sum())
    n_target = None if cells.target is None else int((cells.target & safe).sum())
    stats = {
        "seconds": seconds,
        "iterations": solver.iterations,
        "rounds": solver.rounds,
        "n_winning": n_win,
        "n_target_cells": n_target,
        "n_safe_cells": int(safe.sum()),
        "max_value": int(value.max()) if n_win else -1,
        **solver.statistics(),
    }
    n_steered = n_win if cells.target is None else n_win - int((winning & cells.target).sum())
    stats["n_winning_outside_target"] = n_steered
    # For reach the target wins trivially: realizable means something outside it wins too,
    # unless nothing lies outside it.
    nothing_to_steer = cells.target is not None and not (controllable & ~cells.target).any()
    if n_win == 0 or (cells.kind in ("reach", "reach-avoid") and n_steered == 0 and not nothing_to_steer):
        status = "unrealizable"
        message = _explain_empty(cells, n_target)
    else:
        status = "realizable"
        message = f"{n_win} winning abstract states"
        if n_target is not None:
            message += f" ({n_steered} outside the {n_target} target cells)"
    log.info("synthesis %s: %s in %.3f s", spec.kind, message, seconds)
    return SynthesisResult(status, spec, cells, model, winning, value, control, stay, stats, message)


def _explain_empty(cells: CellSpec, n_target: int | None) -> str:
    if n_target == 0:
        return (f"no abstract state counts as target under {cells.semantics.value} semantics "
                "(the target holds no safe cell of this grid)")
    if cells.kind == "reach-and-stay":
        return "no nonempty set of target states can be kept in the target (no controlled invariant part)"
    if cells.kind == "safety":
        return "no safe abstract state can be kept safe forever"
    return ("no abstract state outside the target can be steered into it: every post box that would "
            "enter the target also sticks out of it")


#: Columns one task of an axis sweep handles together (contiguous in memory).
_CHUNK = 256
#: Regions smaller than this are swept on one thread (threads would cost more than they save).
_PARALLEL_CELLS = 1 << 17


def _split_shape(shape: np.ndarray, axis: int) -> tuple[int, int, int]:
    """A C-ordered array of ``shape`` seen as ``(outer, shape[axis], inner)``."""
    dims = [int(v) for v in shape]
    return math.prod(dims[:axis]), dims[axis], math.prod(dims[axis + 1 :])


class _Solver:
    """Fixed points on a model's post boxes, frontier by frontier (:data:`SynthesisKernel.FRONTIER`).

    The specification-level methods (:meth:`safety`, :meth:`reach_avoid`,
    :meth:`reach_and_stay`) are written with two primitives, :meth:`attractor`
    and :meth:`invariant`; :class:`_CounterSolver` replaces only those.
    """

    kernel = SynthesisKernel.FRONTIER

    def __init__(self, model: SymbolicModel, progress: Progress | None) -> None:
        self.model = model
        self.post = model.post
        self.grid_shape = np.asarray(model.grid.shape, dtype=np.int64)
        self.strides = np.asarray(model.grid.strides, dtype=np.int64)
        self.n = model.grid.ndim
        self.N = model.grid.n_cells
        self.reach_lo = model.reach_lower
        self.reach_hi = model.reach_upper
        self.progress = progress
        self.iterations = 0
        self.rounds = 0
        #: Elementary steps: box tests (an upper bound: candidates x inputs) plus region cells swept.
        self.work = 0

    def statistics(self) -> dict:
        return {"synthesis_kernel": self.kernel.value, "work": int(self.work)}

    # -- building blocks ----------------------------------------------------------------------
    def _candidates(self, frontier: np.ndarray, flag: np.ndarray) -> np.ndarray:
        """Flagged states whose post boxes can reach a frontier cell."""
        # The region must hold the candidates and the frontier itself (offsets need not contain 0).
        origin, ext = _fp.region_bounds(frontier, self.strides, self.grid_shape,
                                        np.minimum(-self.reach_hi, 0), np.maximum(-self.reach_lo, 0))
        cells = math.prod(int(v) for v in ext)
        self.work += cells
        if cells < _PARALLEL_CELLS:
            return _fp.candidates_serial(frontier, self.strides, origin, ext, self.reach_lo, self.reach_hi,
                                         flag, _CHUNK)
        mark = _fp.mark_frontier(frontier, self.strides, origin, ext)
        for axis in range(self.n):
            outer, length, inner = _split_shape(ext, axis)
            run_split(_fp.dilate_axis, outer * -(-inner // _CHUNK), mark, outer, length, inner, _CHUNK,
                      self.reach_lo[axis], self.reach_hi[axis], min_items=1)
        return _fp.collect_marked(mark, self.strides, origin, ext, flag)

    def _sat(self, bad: np.ndarray, origin: np.ndarray, ext: np.ndarray):
        """Padded summed-area table of ``bad`` over the region ``[origin, origin + ext)``."""
        padded = ext + 1
        cells = math.prod(int(v) for v in padded)
        if cells < _PARALLEL_CELLS:
            return _fp.sat_serial(bad, self.strides, origin, ext, _CHUNK)
        sat_strides = _fp.local_strides(padded)
        sat = np.zeros(cells, dtype=np.int32)
        run_split(_fp.sat_fill, math.prod(int(v) for v in ext[:-1]), bad, self.strides, origin, ext,
                  sat_strides, sat, min_items=1)
        for axis in range(self.n):
            outer, length, inner = _split_shape(padded, axis)
            run_split(_fp.sweep_sum, outer * -(-inner // _CHUNK), sat, outer, length, inner, _CHUNK, min_items=1)
        return sat, sat_strides

    def _check(self, cands: np.ndarray, bad: np.ndarray, prefer: np.ndarray) -> np.ndarray:
        """Per candidate, an input whose post box holds no bad cell, or -1."""
        origin, ext = _fp.region_bounds(cands, self.strides, self.grid_shape, self.reach_lo, self.reach_hi)
        sat, sat_strides = self._sat(bad, origin, ext)
        self.work += sat.size + cands.shape[0] * self.post.shape[1]
        out = np.empty(cands.shape[0], dtype=np.int32)
        run_split(_fp.check_states, cands.shape[0],
                  cands, self.post, self.strides, sat, sat_strides, origin, bad, prefer, out, min_items=256)
        return out

    def _tick(self, count: int = 1) -> None:
        self.iterations += count
        if self.progress is not None:
            self.progress("synthesis", self.iterations, None)

    def attractor(self, bad, eligible, value, control, frontier, start_value) -> int:
        """Add eligible states whose boxes avoid ``bad`` until nothing changes.

        ``bad`` marks the cells not (yet) winning; it, ``eligible``, ``value`` and
        ``control`` are updated in place. Returns the last value assigned.
        """
        k = start_value
        while frontier.size:
            cands = self._candidates(frontier, eligible)
            if cands.size == 0:
                break
            self._tick()
            found = self._check(cands, bad, control)
            new = cands[found >= 0]
            if new.size == 0:
                break
            k += 1
            bad[new] = 0
            eligible[new] = 0
            value[new] = k
            control[new] = found[found >= 0]
            frontier = new
        return k

    def invariant(self, member, bad, control) -> None:
        """Greatest subset Z of ``member`` whose states have an input keeping them in
        the cells where ``bad == 0``; ``member`` cells must start with ``bad == 0``.
        Removed states get ``member = 0`` and ``bad = 1``; survivors keep a witness in
        ``control``."""
        cands = np.flatnonzero(member).astype(np.int64)
        while cands.size:
            self._tick()
            found = self._check(cands, bad, control)
            ok = found >= 0
            control[cands[ok]] = found[ok]
            removed = cands[~ok]
            if removed.size == 0:
                break
            member[removed] = 0
            bad[removed] = 1
            control[removed] = -1
            cands = self._candidates(removed, member)

    # -- specifications -------------------------------------------------------------------------
    def _arrays(self):
        value = np.full(self.N, -1, dtype=np.int32)
        control = np.full(self.N, -1, dtype=np.int32)
        return value, control

    def safety(self, safe: np.ndarray):
        value, control = self._arrays()
        member = safe.astype(np.uint8)
        bad = (1 - member).astype(np.uint8)
        self.invariant(member, bad, control)
        self.rounds = 1
        winning = member.astype(bool)
        value[winning] = 0
        return winning, value, control, winning.copy()

    def reach_avoid(self, target: np.ndarray, eligible_mask: np.ndarray):
        value, control = self._arrays()
        win = target.copy()
        bad = (~win).astype(np.uint8)
        eligible = (eligible_mask & ~win).astype(np.uint8)
        value[win] = 0
        frontier = np.flatnonzero(win).astype(np.int64)
        self.attractor(bad, eligible, value, control, frontier, 0)
        self.rounds = 1
        return bad == 0, value, control, np.zeros(self.N, dtype=bool)

    def reach_and_stay(self, target: np.ndarray, eligible_mask: np.ndarray):
        value, control = self._arrays()
        bad = np.ones(self.N, dtype=np.uint8)
        stays = np.zeros(self.N, dtype=bool)
        in_target = (target & eligible_mask).astype(np.uint8)
        base = 0
        while True:
            self.rounds += 1
            member = in_target & bad  # target states not yet winning
            if not member.any():
                break
            bad[member.astype(bool)] = 0
            self.invariant(member, bad, control)
            stay = np.flatnonzero(member).astype(np.int64)
            if stay.size == 0:
                break
            value[stay] = base
            stays[stay] = True
            eligible = (eligible_mask & (bad == 1)).astype(np.uint8)
            base = self.attractor(bad, eligible, value, control, stay, base) + 1
        return bad == 0, value, control, stays


class _CounterSolver(_Solver):
    """The same fixed points with predecessor counters (:data:`SynthesisKernel.COUNTERS`).

    Every call of a primitive counts, for each pair of a live state, the bad cells
    of its box with one summed-area table of the whole grid; then the compiled
    queue (:mod:`symcontrol.kernels.counters`) flips cells and updates the
    counters of their predecessor pairs, each transition at most once.
    ``predecessors`` is ``"csr"`` (a table built on first use over the
    ``controllable`` states) or ``"window-scan"``.
    """

    kernel = SynthesisKernel.COUNTERS

    def __init__(self, model: SymbolicModel, progress: Progress | None, controllable: np.ndarray,
                 predecessors: str) -> None:
        super().__init__(model, progress)
        self.controllable = controllable
        self.predecessors = predecessors
        self.M = model.n_inputs
        self.cap = int(_ct.largest_volume(model.post))
        # Dense over pairs (p = s * M + j), written only for live states' enabled pairs.
        self.counters = np.empty(self.N * self.M, dtype=_counter_dtype(self.cap))
        self.n_good = np.empty(self.N, dtype=_counter_dtype(self.M))
        self.csr: tuple[np.ndarray, np.ndarray] | None = None

    def statistics(self) -> dict:
        return {**super().statistics(), "predecessors": self.predecessors}

    def _csr(self) -> tuple[np.ndarray, np.ndarray]:
        """Predecessor pairs of the controllable cells among the controllable states' pairs."""
        if self.csr is None:
            listed = self.controllable.astype(np.uint8)
            flat_lo = int(self.reach_lo @ self.strides)
            flat_hi = int(self.reach_hi @ self.strides)
            offsets = np.zeros(self.N + 1, dtype=np.int64)
            run_split(_ct.csr_count, self.N, self.post, self.strides, listed, flat_lo, flat_hi, offsets,
                      min_items=4096)
            np.cumsum(offsets, out=offsets)
            entries = np.empty(int(offsets[-1]), dtype=_pair_id_dtype(self.N * self.M))
            run_split(_ct.csr_fill, self.N, self.post, self.strides, listed, flat_lo, flat_hi, offsets, entries,
                      min_items=4096)
            self.work += 2 * entries.size
            self.csr = offsets, entries
        return self.csr

    def _count(self, live: np.ndarray, bad: np.ndarray, cap: int) -> tuple[np.ndarray, np.ndarray]:
        """Live states and, per live state, its first input with no bad cell (or -1);
        ``counters`` and ``n_good`` are filled for them."""
        states = np.flatnonzero(live).astype(np.int64)
        sat, sat_strides = self._sat(bad, np.zeros(self.n, dtype=np.int64), self.grid_shape)
        first = np.empty(states.size, dtype=np.int32)
        run_split(_ct.count_bad, states.size, states, self.post, self.strides, sat, sat_strides, cap,
                  self.counters, self.n_good, first, min_items=256)
        self.work += sat.size + states.size * self.M
        return states, first

    def _propagate(self, reach: bool, queue, tail, level, live, bad, value, control) -> int:
        if self.predecessors == "csr":
            offsets, entries = self._csr()
            tail, level, visited = _ct.propagate_csr(reach, queue, tail, level, offsets, entries, self.M,
                                                     self.counters, self.n_good, live, bad, value, control)
        else:
            tail, level, visited = _ct.propagate_scan(reach, queue, tail, level, self.post, self.strides,
                                                      self.grid_shape, self.reach_lo, self.reach_hi,
                                                      self.counters, self.n_good, live, bad, value, control)
        self.work += visited
        return level

    def attractor(self, bad, eligible, value, control, frontier, start_value) -> int:
        states, first = self._count(eligible, bad, self.cap)
        won = first >= 0
        queue = np.empty(states.size, dtype=np.int64)
        tail = int(won.sum())
        if tail == 0:
            return start_value
        queue[:tail] = states[won]
        bad[queue[:tail]] = 0
        eligible[queue[:tail]] = 0
        value[queue[:tail]] = start_value + 1
        control[queue[:tail]] = first[won]
        last = self._propagate(True, queue, tail, start_value + 1, eligible, bad, value, control)
        self._tick(last - start_value)
        return last

    def invariant(self, member, bad, control) -> None:
        states, _ = self._count(member, bad, 1)
        self._tick()
        removed = states[self.n_good[states] == 0]
        member[removed] = 0
        bad[removed] = 1
        control[removed] = -1
        queue = np.empty(states.size, dtype=np.int64)
        queue[: removed.size] = removed
        if removed.size:
            self._propagate(False, queue, removed.size, 0, member, bad, _NO_VALUES, control)
        survivors = np.flatnonzero(member).astype(np.int64)
        run_split(_ct.pick_good, survivors.size, survivors, self.post, self.counters, control, min_items=4096)


#: Largest CSR table of predecessor pairs the counter solver builds, in bytes (4 or 8 per
#: transition); above it, predecessors are found by scanning windows of states.
CSR_BUDGET_BYTES = 1 << 30

#: Stands for the value array where a kernel writes none (greatest fixed points).
_NO_VALUES = np.empty(0, dtype=np.int32)


def _counter_dtype(largest: int) -> np.dtype:
    """Smallest unsigned type holding ``0 .. largest``."""
    for dtype in (np.uint8, np.uint16, np.uint32):
        if largest <= np.iinfo(dtype).max:
            return np.dtype(dtype)
    return np.dtype(np.uint64)


def _pair_id_dtype(n_pairs: int) -> np.dtype:
    return np.dtype(np.int32 if n_pairs <= np.iinfo(np.int32).max else np.int64)


def _as_kernel(value: SynthesisKernel | str) -> SynthesisKernel:
    try:
        return SynthesisKernel(value)
    except ValueError:
        names = ", ".join(repr(k.value) for k in SynthesisKernel)
        raise ArgumentTypeError(f"solver must be a SynthesisKernel ({names}), got {value!r}") from None


def _make_solver(model: SymbolicModel, kernel: SynthesisKernel, controllable: np.ndarray,
                 progress: Progress | None) -> _Solver:
    if kernel == SynthesisKernel.AUTO:
        kernel = SynthesisKernel.FRONTIER
    if kernel == SynthesisKernel.FRONTIER:
        return _Solver(model, progress)
    csr_bytes = model.n_transitions * _pair_id_dtype(model.grid.n_cells * model.n_inputs).itemsize
    predecessors = "csr" if csr_bytes <= CSR_BUDGET_BYTES else "window-scan"
    return _CounterSolver(model, progress, controllable, predecessors)
