"""Predecessor counters: the same fixed points touching each transition at most once.

Gallo et al.'s hyperpath counters, SCOTS's ``GameSolver``: every call of a primitive counts,
for each pair of a live state, the bad cells of its box with one summed-area table of the
whole grid; then the compiled queue (:mod:`symcontrol.kernels.counters`) flips cells and
updates the counters of their predecessor pairs. The predecessors come from a CSR table over
the controllable states (built on first use) or from window scans, whichever
:meth:`CounterSolver.estimate` finds cheaper. It needs the post boxes in this process
(in memory, or mapped whole from disk).
"""

from __future__ import annotations

import enum
import math

import numpy as np

from symcontrol.abstraction.boxtests import BoxTester
from symcontrol.core.progress import Progress
from symcontrol.core.resources import memory_budget
from symcontrol.kernels import counters as _ct
from symcontrol.kernels.threads import run_split
from symcontrol.synthesis.frontier import FrontierSolver
from symcontrol.synthesis.kernel import SynthesisKernel

__all__ = ["CounterSolver", "CSR_BUDGET_BYTES", "COST"]


class _Predecessors(str, enum.Enum):
    """How the counter solver finds the pairs whose boxes hold a cell (``statistics["predecessors"]``)."""

    CSR = "csr"
    WINDOW_SCAN = "window-scan"


class CounterSolver(FrontierSolver):
    """The same fixed points with predecessor counters (:data:`SynthesisKernel.COUNTERS`).

    Every call of a primitive counts, for each pair of a live state, the bad cells
    of its box with one summed-area table of the whole grid; then the compiled
    queue (:mod:`symcontrol.kernels.counters`) flips cells and updates the
    counters of their predecessor pairs, each transition at most once. The
    predecessors come from a CSR table over the controllable states (built on
    first use) or from window scans, whichever :meth:`estimate` finds cheaper.
    """

    kernel = SynthesisKernel.COUNTERS

    def __init__(self, model, progress: Progress | None, controllable: np.ndarray) -> None:
        super().__init__(model, progress)
        self.post = model.post
        self.tester = BoxTester.of(model)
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
        starting counters there and the cost per state they decide, in box tests (:data:`COST`).

        The enumeration is the cheaper one should half the undecided states be decided; the
        live share of a cell's predecessor pairs falls from ``n_live / n_active`` to about 0
        over the rest of the run, so half of it is the mean.
        """
        setup = self.model.n_enabled_pairs * n_live / self.n_active * COST["count_pair"] \
            + self.N * COST["grid_cell"]
        share = n_live / self.n_active / 2
        scan = self.window * (COST["scan_cell"] + COST["scan_pair"] * self.M * share)
        csr = self.model.n_transitions / self.n_active * share * COST["csr_visit"] + COST["csr_cell"]
        csr_setup = 0.0
        if self.csr is None:
            controllable = self.n_controllable / self.n_active
            if self.period.any():  # boxes wrap: predecessors come from (wrapping) window scans
                return _Predecessors.WINDOW_SCAN, setup, scan
            csr_bytes = self.model.n_transitions * controllable * _pair_id_dtype(self.N * self.M).itemsize
            # at most 1 GiB, and at most a quarter of the memory budget (the model holds the rest)
            if csr_bytes + 8 * self.N > min(CSR_BUDGET_BYTES, memory_budget() // 4):
                return _Predecessors.WINDOW_SCAN, setup, scan
            csr_setup = controllable * (self.model.n_transitions * COST["csr_entry"]
                                        + self.model.n_enabled_pairs * COST["csr_pair"])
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
        sat, sat_strides = self.tester.sat(bad, np.zeros(self.n, dtype=np.int64), self.table_shape)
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


#: Largest CSR table of predecessor pairs the counter solver builds, in bytes (4 or 8 per
#: transition, 8 per cell); above it, predecessors are found by scanning windows of states.
CSR_BUDGET_BYTES = 1 << 30

#: Costs of the counter solver's steps in box tests of the frontier solver (``work``; about
#: 12 ns each on one thread), measured on one thread on the vehicle, wide-box and long-jump
#: models: counting a pair's bad cells, a grid cell of the summed-area table, a CSR entry
#: written (both passes) and a pair's overhead there, a CSR entry read and a decided cell's
#: overhead, a window cell scanned and a pair tested in a scan.
COST = {"count_pair": 2.0, "grid_cell": 0.2, "csr_entry": 0.7, "csr_pair": 4.0, "csr_visit": 0.35,
         "csr_cell": 10.0, "scan_cell": 0.1, "scan_pair": 0.3}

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
