"""The fixed-point solvers behind :func:`symcontrol.synthesis.solve.synthesize`: frontier, counters, automatic.

``_Solver`` (the frontier kernel) re-tests, per iteration, the states whose
boxes can reach a changed cell, with summed-area-table box tests;
``_CounterSolver`` keeps per-pair counters of unwon successors and touches each
transition at most once; ``_AutoSolver`` starts with the frontier and hands
over to counters when they are estimated cheaper (see :class:`SynthesisKernel`).
"""

from __future__ import annotations

import enum
import logging
import math
from typing import Callable

import numpy as np

from symcontrol.abstraction.model import SymbolicModel
from symcontrol.kernels import counters as _ct
from symcontrol.kernels import fixpoint as _fp
from symcontrol.kernels.threads import n_threads, run_split
from symcontrol.abstraction.poststore import PostChunks, on_disk
from symcontrol.core.resources import memory_budget

__all__ = ["SynthesisKernel", "CSR_BUDGET_BYTES"]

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
        :data:`CSR_BUDGET_BYTES` and is estimated cheaper, else from scanning the
        reach window of each cell.
    ``AUTO``
        ``FRONTIER``, handing over to ``COUNTERS`` once it has spent at least their
        setup and twice their estimated work per state decided (so wide boxes and
        small reach windows stay with the frontier; narrow boxes with a wide
        reach window and many iterations go to counters).
        ``statistics["synthesis_kernel"]`` is the kernel that finished,
        ``statistics["frontier_iterations"]`` the iteration of the hand-over
        (``None`` if none).
    """

    AUTO = "auto"
    FRONTIER = "frontier"
    COUNTERS = "counters"


class _Predecessors(str, enum.Enum):
    """How the counter solver finds the pairs whose boxes hold a cell (``statistics["predecessors"]``)."""

    CSR = "csr"
    WINDOW_SCAN = "window-scan"


#: Columns one task of an axis sweep handles together (contiguous in memory).
_CHUNK = 256
#: Regions smaller than this are swept on one thread (threads would cost more than they save).
_PARALLEL_CELLS = 1 << 17


def _split_shape(shape: np.ndarray, axis: int) -> tuple[int, int, int]:
    """A C-ordered array of ``shape`` seen as ``(outer, shape[axis], inner)``."""
    dims = [int(v) for v in shape]
    return math.prod(dims[:axis]), dims[axis], math.prod(dims[axis + 1 :])


def ascending(cands: np.ndarray, first: np.ndarray):
    """``cands`` in ascending order with ``first`` along, and the order taken (``None``: already)."""
    if cands.size < 2 or bool(np.all(cands[1:] > cands[:-1])):
        return cands, first, None
    order = np.argsort(cands, kind="stable")
    return cands[order], first[order], order


def in_given_order(out: np.ndarray, order: np.ndarray | None) -> np.ndarray:
    """Results computed in :func:`ascending` order, back in the candidates' own order."""
    if order is not None:
        out[order] = out.copy()
    return out


class BoxTester:
    """"Is the post box of ``(s, u)`` free of bad cells?" for a batch of candidate states, by a
    summed-area table of the bad cells over the candidates' reach (the frontier solver's test).

    It needs the grid's shape, strides and periods and the model's reach window, plus the post
    boxes of the candidates as :class:`~symcontrol.abstraction.poststore.PostChunks`, so it runs where the
    boxes are: in this process, or on a worker holding a chunk of them (:mod:`symcontrol.scale.dask`).
    """

    def __init__(self, strides, grid_shape, period, reach_lo, reach_hi) -> None:
        self.strides = np.asarray(strides, dtype=np.int64)
        self.grid_shape = np.asarray(grid_shape, dtype=np.int64)
        self.period = np.ascontiguousarray(period, dtype=np.int64)
        self.reach_lo = np.asarray(reach_lo, dtype=np.int64)
        self.reach_hi = np.asarray(reach_hi, dtype=np.int64)
        self.n = self.strides.shape[0]

    def sat(self, bad: np.ndarray, origin: np.ndarray, ext: np.ndarray):
        """Padded summed-area table of ``bad`` over the region ``[origin, origin + ext)``."""
        padded = ext + 1
        cells = math.prod(int(v) for v in padded)
        if cells < _PARALLEL_CELLS:
            return _fp.sat_serial(bad, self.strides, origin, ext, self.period, _CHUNK)
        sat_strides = _fp.local_strides(padded)
        sat = np.zeros(cells, dtype=np.int32)
        run_split(_fp.sat_fill, math.prod(int(v) for v in ext[:-1]), bad, self.strides, origin, ext,
                  sat_strides, self.period, sat, min_items=1)
        for axis in range(self.n):
            outer, length, inner = _split_shape(padded, axis)
            run_split(_fp.sweep_sum, outer * -(-inner // _CHUNK), sat, outer, length, inner, _CHUNK, min_items=1)
        return sat, sat_strides

    def check(self, posts: PostChunks, cands: np.ndarray, bad: np.ndarray, first: np.ndarray):
        """Per candidate, an input whose post box holds no bad cell, or -1 (``first[q]`` is tried
        first for ``cands[q]``); and the cells of the table built."""
        out = np.empty(cands.shape[0], dtype=np.int32)
        if cands.size == 0:
            return out, 0
        origin, ext = _fp.region_bounds(cands, self.strides, self.grid_shape, self.reach_lo, self.reach_hi,
                                        self.period, True)
        sat, sat_strides = self.sat(bad, origin, ext)
        order = None
        if posts.disk:      # chunks are read in order
            cands, first, order = ascending(cands, first)
        for q0, q1, base, rows in posts.split(cands):
            run_split(_fp.check_states, q1 - q0, cands[q0:q1], rows, base, self.strides, self.period, sat,
                      sat_strides, origin, bad, first[q0:q1], out[q0:q1], min_items=256)
        return in_given_order(out, order), sat.size


class _Solver:
    """Fixed points on a model's post boxes, frontier by frontier (:data:`SynthesisKernel.FRONTIER`).

    The specification-level methods (:meth:`safety`, :meth:`reach_avoid`,
    :meth:`reach_and_stay`) are written with two primitives, :meth:`attractor`
    and :meth:`invariant`; :class:`_CounterSolver` replaces only those.
    """

    kernel = SynthesisKernel.FRONTIER
    #: Elementary steps: box tests (an upper bound: candidates x inputs), region cells swept and,
    #: for counters, pair slots counted, CSR entries written and predecessor pairs visited.
    work = 0

    def __init__(self, model: SymbolicModel, progress: Progress | None) -> None:
        self.model = model
        self.M = model.n_inputs
        self._attach_posts(model)
        self.grid_shape = np.asarray(model.grid.shape, dtype=np.int64)
        self.strides = np.asarray(model.grid.strides, dtype=np.int64)
        self.n = model.grid.ndim
        self.N = model.grid.n_cells
        self.reach_lo = model.reach_lower
        self.reach_hi = model.reach_upper
        self.period = np.ascontiguousarray(model.grid.period_cells, dtype=np.int64)
        self.tester = BoxTester(self.strides, self.grid_shape, self.period, self.reach_lo, self.reach_hi)
        #: The extent of a summed-area table over the whole grid (two turns on a periodic axis).
        self.table_shape = np.where(self.period > 0, 2 * self.period - 1, self.grid_shape)
        self.progress = progress
        self.iterations = 0
        self.rounds = 0

    def _attach_posts(self, model: SymbolicModel) -> None:
        self.post = model.post
        #: The post boxes chunk by chunk (one chunk in memory; mapped a chunk at a time on disk).
        self.posts = PostChunks(model.post)
        self.post_storage = "disk" if self.posts.disk else "memory"

    def statistics(self) -> dict:
        return {"synthesis_kernel": self.kernel.value, "work": int(self.work), "post_storage": self.post_storage}

    # -- building blocks ----------------------------------------------------------------------
    def _candidates(self, frontier: np.ndarray, flag: np.ndarray) -> np.ndarray:
        """Flagged states whose post boxes can reach a frontier cell."""
        # The region must hold the candidates and the frontier itself (offsets need not contain 0).
        origin, ext = _fp.region_bounds(frontier, self.strides, self.grid_shape,
                                        np.minimum(-self.reach_hi, 0), np.maximum(-self.reach_lo, 0),
                                        self.period, False)
        cells = math.prod(int(v) for v in ext)
        self.work += cells
        if cells < _PARALLEL_CELLS:
            return _fp.candidates_serial(frontier, self.strides, origin, ext, self.reach_lo, self.reach_hi,
                                         self.period, flag, _CHUNK)
        mark = _fp.mark_frontier(frontier, self.strides, origin, ext)
        for axis in range(self.n):
            outer, length, inner = _split_shape(ext, axis)
            run_split(_fp.dilate_axis, outer * -(-inner // _CHUNK), mark, outer, length, inner, _CHUNK,
                      self.reach_lo[axis], self.reach_hi[axis], bool(self.period[axis] > 0), min_items=1)
        return _fp.collect_marked(mark, self.strides, origin, ext, flag)

    def _sat(self, bad: np.ndarray, origin: np.ndarray, ext: np.ndarray):
        """Padded summed-area table of ``bad`` over the region ``[origin, origin + ext)``."""
        return self.tester.sat(bad, origin, ext)

    def _check(self, cands: np.ndarray, bad: np.ndarray, prefer: np.ndarray) -> np.ndarray:
        """Per candidate, an input whose post box holds no bad cell, or -1."""
        out, table_cells = self.tester.check(self.posts, cands, bad, prefer[cands])
        self.work += table_cells + cands.shape[0] * self.M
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
        n_live = int(np.count_nonzero(eligible))
        work_before, n_decided = self.work, 0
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
            n_live -= new.size
            n_decided += new.size
            if self._hand_over(n_live, n_decided, self.work - work_before):
                return self.attractor(bad, eligible, value, control, frontier, k)
        return k

    def invariant(self, member, bad, control) -> None:
        """Greatest subset Z of ``member`` whose states have an input keeping them in
        the cells where ``bad == 0``; ``member`` cells must start with ``bad == 0``.
        Removed states get ``member = 0`` and ``bad = 1``; survivors keep a witness in
        ``control``."""
        cands = np.flatnonzero(member).astype(np.int64)
        n_live = cands.size
        work_before, n_decided = self.work, 0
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
            n_live -= removed.size
            n_decided += removed.size
            if self._hand_over(n_live, n_decided, self.work - work_before):
                self.invariant(member, bad, control)
                return
            cands = self._candidates(removed, member)

    def _hand_over(self, n_live: int, n_decided: int, spent: int) -> bool:
        """Whether to finish the fixed point under way with counters, given the states still
        undecided, those decided so far in it and the work that took (only :class:`_AutoSolver`
        ever says yes)."""
        return False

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
    counters of their predecessor pairs, each transition at most once. The
    predecessors come from a CSR table over the controllable states (built on
    first use) or from window scans, whichever :meth:`estimate` finds cheaper.
    """

    kernel = SynthesisKernel.COUNTERS

    def __init__(self, model: SymbolicModel, progress: Progress | None, controllable: np.ndarray) -> None:
        super().__init__(model, progress)
        self.controllable = controllable
        self.M = model.n_inputs
        self.n_controllable = int(np.count_nonzero(controllable))
        self.n_active = max(int(np.count_nonzero(model.active)), 1)
        self.predecessors: _Predecessors | None = None
        self.counters: np.ndarray | None = None
        self.n_good: np.ndarray | None = None
        self.csr: tuple[np.ndarray, np.ndarray] | None = None

    def statistics(self) -> dict:
        stats = super().statistics()
        if self.predecessors is not None:
            stats["predecessors"] = self.predecessors.value
        return stats

    # -- cost model -------------------------------------------------------------------------------
    def estimate(self, n_live: int) -> tuple[_Predecessors, float, float]:
        """How to enumerate predecessors once ``n_live`` states are undecided, with the cost of
        starting counters there and the cost per state they decide, in box tests (:data:`_COST`).

        The enumeration is the cheaper one should half the undecided states be decided; the
        live share of a cell's predecessor pairs falls from ``n_live / n_active`` to about 0
        over the rest of the run, so half of it is the mean.
        """
        setup = self.model.n_enabled_pairs * n_live / self.n_active * _COST["count_pair"] \
            + self.N * _COST["grid_cell"]
        share = n_live / self.n_active / 2
        scan = self.window * (_COST["scan_cell"] + _COST["scan_pair"] * self.M * share)
        csr = self.model.n_transitions / self.n_active * share * _COST["csr_visit"] + _COST["csr_cell"]
        csr_setup = 0.0
        if self.csr is None:
            controllable = self.n_controllable / self.n_active
            if self.period.any():  # boxes wrap: predecessors come from (wrapping) window scans
                return _Predecessors.WINDOW_SCAN, setup, scan
            csr_bytes = self.model.n_transitions * controllable * _pair_id_dtype(self.N * self.M).itemsize
            # at most 1 GiB, and at most a quarter of the memory budget (the model holds the rest)
            if csr_bytes + 8 * self.N > min(CSR_BUDGET_BYTES, memory_budget() // 4):
                return _Predecessors.WINDOW_SCAN, setup, scan
            csr_setup = controllable * (self.model.n_transitions * _COST["csr_entry"]
                                        + self.model.n_enabled_pairs * _COST["csr_pair"])
        if csr_setup + csr * n_live / 2 <= scan * n_live / 2:
            return _Predecessors.CSR, setup + csr_setup, csr
        return _Predecessors.WINDOW_SCAN, setup, scan

    @property
    def window(self) -> int:
        """States whose boxes can hold a given cell, at most (the model's reach window)."""
        width = self.reach_hi - self.reach_lo + 1
        return math.prod(int(v) for v in np.where(self.period > 0, np.minimum(width, self.period), width))

    # -- building blocks ----------------------------------------------------------------------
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

    def _count(self, live: np.ndarray, bad: np.ndarray, cap: int | None) -> tuple[np.ndarray, np.ndarray]:
        """Live states and, per live state, its first input with no bad cell (or -1); ``counters``
        (the bad cells, clipped to ``cap``) and ``n_good`` are filled for them."""
        states = np.flatnonzero(live).astype(np.int64)
        if self.predecessors is None:
            self.predecessors = self.estimate(self.n_controllable)[0]
        if self.counters is None:
            # Dense over pairs (p = s * M + j), written only for live states' enabled pairs.
            largest = int(_ct.largest_volume(self.post))
            self.counters = np.empty(self.N * self.M, dtype=_counter_dtype(largest))
            self.n_good = np.empty(self.N, dtype=_counter_dtype(self.M))
        if cap is None:
            cap = int(np.iinfo(self.counters.dtype).max)
        sat, sat_strides = self._sat(bad, np.zeros(self.n, dtype=np.int64), self.table_shape)
        first = np.empty(states.size, dtype=np.int32)
        run_split(_ct.count_bad, states.size, states, self.post, self.strides, self.period, sat, sat_strides,
                  cap, self.counters, self.n_good, first, min_items=256)
        self.work += sat.size + states.size * self.M
        return states, first

    def _propagate(self, reach: bool, queue, tail, level, live, bad, value, control) -> int:
        if self.predecessors == _Predecessors.CSR:
            offsets, entries = self._csr()
            tail, level, visited = _ct.propagate_csr(reach, queue, tail, level, offsets, entries, self.M,
                                                     self.counters, self.n_good, live, bad, value, control)
        else:
            tail, level, visited = _ct.propagate_scan(reach, queue, tail, level, self.post, self.strides,
                                                      self.grid_shape, self.period, self.reach_lo,
                                                      self.reach_hi, self.counters, self.n_good, live, bad, value, control)
        self.work += visited
        return level

    # -- the two primitives ---------------------------------------------------------------------
    def attractor(self, bad, eligible, value, control, frontier, start_value) -> int:
        # ``frontier`` is not needed: the counts start from ``bad`` as it is.
        states, first = self._count(eligible, bad, None)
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
        states, _ = self._count(member, bad, 1)   # only "no bad cell" matters: the set only shrinks
        removed = states[self.n_good[states] == 0]
        member[removed] = 0
        bad[removed] = 1
        control[removed] = -1
        queue = np.empty(states.size, dtype=np.int64)
        queue[: removed.size] = removed
        levels = 1      # the removals' levels: about the iterations the frontier solver takes
        if removed.size:
            levels += self._propagate(False, queue, removed.size, 0, member, bad, _NO_VALUES, control)
        self._tick(levels)
        survivors = np.flatnonzero(member).astype(np.int64)
        run_split(_ct.pick_good, survivors.size, survivors, self.post, self.counters, control, min_items=4096)


class _AutoSolver(_CounterSolver):
    """:data:`SynthesisKernel.AUTO`: the frontier solver, handing over to counters when they
    look clearly cheaper for the rest.

    The frontier's cost depends on the number of iterations and on how far the
    model's reach window dilates each frontier, neither known up front; so it is
    measured as it goes: the work per state decided so far, against what counters
    would spend per state (:meth:`_CounterSolver.estimate`). It hands over only once
    it has spent at least the counters' setup (a ski-rental rule: a model where
    the frontier finishes cheaply never pays for counting or a CSR table).
    """

    def __init__(self, model: SymbolicModel, progress: Progress | None, controllable: np.ndarray) -> None:
        super().__init__(model, progress, controllable)
        self.handed_over_at: int | None = None

    @property
    def kernel(self) -> SynthesisKernel:
        return SynthesisKernel.FRONTIER if self.handed_over_at is None else SynthesisKernel.COUNTERS

    def statistics(self) -> dict:
        return {**super().statistics(), "frontier_iterations": self.handed_over_at}

    def _hand_over(self, n_live: int, n_decided: int, spent: int) -> bool:
        if self.handed_over_at is None:
            predecessors, setup, per_state = self.estimate(n_live)
            # The frontier's kernels run on all threads, the counters' queue on one.
            spent /= math.sqrt(n_threads())
            if self.work < setup or spent < _HAND_OVER_MARGIN * per_state * n_decided:
                return False
            self.predecessors = predecessors
            self.handed_over_at = self.iterations
            log.debug("synthesis hands over to counters (%s) after %d iterations", predecessors.value,
                      self.iterations)
        return True

    def attractor(self, *args) -> int:
        if self.handed_over_at is None:
            return _Solver.attractor(self, *args)
        return super().attractor(*args)

    def invariant(self, *args) -> None:
        if self.handed_over_at is None:
            return _Solver.invariant(self, *args)
        return super().invariant(*args)


#: Largest CSR table of predecessor pairs the counter solver builds, in bytes (4 or 8 per
#: transition, 8 per cell); above it, predecessors are found by scanning windows of states.
CSR_BUDGET_BYTES = 1 << 30

#: Costs of the counter solver's steps in box tests of the frontier solver (``work``; about
#: 12 ns each on one thread), measured on one thread on the vehicle, wide-box and long-jump
#: models: counting a pair's bad cells, a grid cell of the summed-area table, a CSR entry
#: written (both passes) and a pair's overhead there, a CSR entry read and a decided cell's
#: overhead, a window cell scanned and a pair tested in a scan.
_COST = {"count_pair": 2.0, "grid_cell": 0.2, "csr_entry": 0.7, "csr_pair": 4.0, "csr_visit": 0.35,
         "csr_cell": 10.0, "scan_cell": 0.1, "scan_pair": 0.3}

#: How much more work per decided state the frontier must spend before AUTO hands over.
_HAND_OVER_MARGIN = 2.0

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


def make_solver(model: SymbolicModel, kernel: SynthesisKernel, controllable: np.ndarray,
                 progress: Progress | None) -> _Solver:
    if getattr(model, "distributed", False):
        from symcontrol.scale.dask import distributed_solver

        return distributed_solver(model, kernel, progress)
    # Post boxes on disk are read a chunk at a time by the frontier kernel; the counters visit
    # predecessors all over the model (AUTO stays with the frontier; COUNTERS, asked for, maps it all).
    if kernel == SynthesisKernel.FRONTIER or (kernel == SynthesisKernel.AUTO and on_disk(model.post)):
        return _Solver(model, progress)
    if kernel == SynthesisKernel.COUNTERS:
        return _CounterSolver(model, progress, controllable)
    return _AutoSolver(model, progress, controllable)
