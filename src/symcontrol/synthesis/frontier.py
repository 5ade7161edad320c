"""The frontier solver: each iteration re-tests only the states whose boxes can reach a changed cell.

"Post_u(x) is inside Z" is a constant-time summed-area-table query on the model's boxes
(:mod:`symcontrol.abstraction.boxtests`, run where the boxes are); the frontier's bounding
box, grown by the extreme offsets of all boxes, is dilated separably to mark the candidates
(:mod:`symcontrol.kernels.fixpoint`). The specification-level methods (:meth:`FrontierSolver.safety`,
:meth:`FrontierSolver.reach_avoid`, :meth:`FrontierSolver.reach_and_stay`) are written with two
primitives, :meth:`FrontierSolver.attractor` and :meth:`FrontierSolver.invariant`; the counter
solver (:mod:`symcontrol.synthesis.counters`) replaces only those.
"""

from __future__ import annotations

import math

import numpy as np

from symcontrol.abstraction import boxtests
from symcontrol.abstraction.boxtests import split_shape
from symcontrol.core.progress import Progress
from symcontrol.kernels import fixpoint as _fp
from symcontrol.kernels.threads import run_split
from symcontrol.synthesis.kernel import SynthesisKernel

__all__ = ["FrontierSolver"]


class FrontierSolver:
    """Fixed points on a model's post boxes, frontier by frontier (:data:`SynthesisKernel.FRONTIER`).

    The specification-level methods (:meth:`safety`, :meth:`reach_avoid`,
    :meth:`reach_and_stay`) are written with two primitives, :meth:`attractor`
    and :meth:`invariant`; :class:`~symcontrol.synthesis.counters.CounterSolver` replaces only those.
    """

    kernel = SynthesisKernel.FRONTIER
    #: Elementary steps: box tests (an upper bound: candidates x inputs), region cells swept and,
    #: for counters, pair slots counted, CSR entries written and predecessor pairs visited.
    work = 0

    def __init__(self, model, progress: Progress | None, controllable: np.ndarray | None = None) -> None:
        # every solver takes the controllable states (SOLVERS[kernel](model, progress, controllable)); the
        # frontier finds its candidates from the boxes and needs none
        self.model = model
        self.M = model.n_inputs
        #: The box test of this solve, where the model keeps its post boxes.
        self.tests = model.box_tests()
        self.grid_shape = np.asarray(model.grid.shape, dtype=np.int64)
        self.strides = np.asarray(model.grid.strides, dtype=np.int64)
        self.n = model.grid.ndim
        self.N = model.grid.n_cells
        self.reach_lo = model.reach_lower
        self.reach_hi = model.reach_upper
        self.period = np.ascontiguousarray(model.grid.period_cells, dtype=np.int64)
        #: The extent of a summed-area table over the whole grid (two turns on a periodic axis).
        self.table_shape = np.where(self.period > 0, 2 * self.period - 1, self.grid_shape)
        self.progress = progress
        self.iterations = 0
        self.rounds = 0

    def statistics(self) -> dict:
        return {"synthesis_kernel": self.kernel.value, "work": int(self.work), "post_storage": self.tests.storage,
                **self.tests.statistics()}

    # -- building blocks ----------------------------------------------------------------------
    def _candidates(self, frontier: np.ndarray, flag: np.ndarray) -> np.ndarray:
        """Flagged states whose post boxes can reach a frontier cell."""
        # The region must hold the candidates and the frontier itself (offsets need not contain 0).
        origin, ext = _fp.region_bounds(frontier, self.strides, self.grid_shape,
                                        np.minimum(-self.reach_hi, 0), np.maximum(-self.reach_lo, 0),
                                        self.period, False)
        cells = math.prod(int(v) for v in ext)
        self.work += cells
        if cells < boxtests.PARALLEL_CELLS:
            return _fp.candidates_serial(frontier, self.strides, origin, ext, self.reach_lo, self.reach_hi,
                                         self.period, flag, boxtests.SWEEP_CHUNK)
        mark = _fp.mark_frontier(frontier, self.strides, origin, ext)
        for axis in range(self.n):
            outer, length, inner = split_shape(ext, axis)
            chunk = boxtests.SWEEP_CHUNK
            run_split(_fp.dilate_axis, outer * -(-inner // chunk), mark, outer, length, inner, chunk,
                      self.reach_lo[axis], self.reach_hi[axis], bool(self.period[axis] > 0), min_items=1)
        return _fp.collect_marked(mark, self.strides, origin, ext, flag)

    def _check(self, cands: np.ndarray, bad: np.ndarray, prefer: np.ndarray) -> np.ndarray:
        """Per candidate, an input whose post box holds no bad cell, or -1."""
        out, table_cells = self.tests.first_free(cands, bad, prefer[cands])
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
