"""The question every fixed point asks of a model: "which input's post box holds no bad cell?"

The frontier solver (:mod:`symcontrol.synthesis.frontier`) tests, per iteration, a batch of
candidate states: for each, the first input (``first`` tried first) whose successor box
contains no cell marked bad. :class:`BoxTester` answers it with a summed-area table of the
bad cells over the candidates' reach: 2^n lookups per box, whatever its size.

Where the post boxes are decides how the test runs, and the model owns that
(:meth:`~symcontrol.abstraction.model.SymbolicModel.box_tests`): :class:`LocalBoxTests` for
boxes in memory or mapped from disk (read a chunk at a time), a remote version for boxes
kept on the workers of a cluster (:mod:`symcontrol.scale.dask`). The solvers see only the
:class:`BoxTests` interface.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from symcontrol.abstraction.poststore import PostChunks
from symcontrol.kernels import fixpoint as _fp
from symcontrol.kernels.threads import run_split

__all__ = ["BoxTests", "BoxTester", "LocalBoxTests", "ascending", "in_given_order", "PARALLEL_CELLS", "SWEEP_CHUNK",
           "split_shape"]

#: Columns one task of an axis sweep handles together (contiguous in memory).
SWEEP_CHUNK = 256
#: Regions smaller than this are swept on one thread (threads would cost more than they save).
PARALLEL_CELLS = 1 << 17


class BoxTests(Protocol):
    """The box test of one solve, on wherever a model's post boxes are."""

    #: Where the boxes are, for the statistics (``"memory"``, ``"disk"``, ``"2 dask workers"``).
    storage: str

    def first_free(self, cands: np.ndarray, bad: np.ndarray, first: np.ndarray) -> tuple[np.ndarray, int]:
        """Per candidate, an input whose post box holds no bad cell, or -1 (``first[q]`` tried first
        for ``cands[q]``); and the cells of the summed-area tables built (work)."""
        ...

    def statistics(self) -> dict:
        """What the test cost beyond the solver's own figures (network traffic, ...)."""
        ...


def split_shape(shape: np.ndarray, axis: int) -> tuple[int, int, int]:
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

    @staticmethod
    def arguments(model) -> tuple:
        """What the tester of ``model`` is made of: its grid's strides, shape and periods and the
        model's reach window (sent as they are to the workers that hold a chunk)."""
        grid = model.grid
        return grid.strides, grid.shape, grid.period_cells, model.reach_lower, model.reach_upper

    @classmethod
    def of(cls, model) -> "BoxTester":
        return cls(*cls.arguments(model))

    def sat(self, bad: np.ndarray, origin: np.ndarray, ext: np.ndarray):
        """Padded summed-area table of ``bad`` over the region ``[origin, origin + ext)``."""
        padded = ext + 1
        cells = math.prod(int(v) for v in padded)
        if cells < PARALLEL_CELLS:
            return _fp.sat_serial(bad, self.strides, origin, ext, self.period, SWEEP_CHUNK)
        sat_strides = _fp.local_strides(padded)
        sat = np.zeros(cells, dtype=np.int32)
        run_split(_fp.sat_fill, math.prod(int(v) for v in ext[:-1]), bad, self.strides, origin, ext,
                  sat_strides, self.period, sat, min_items=1)
        for axis in range(self.n):
            outer, length, inner = split_shape(padded, axis)
            run_split(_fp.sweep_sum, outer * -(-inner // SWEEP_CHUNK), sat, outer, length, inner, SWEEP_CHUNK, min_items=1)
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


class LocalBoxTests:
    """:class:`BoxTests` on post boxes in this process: in memory, or mapped from disk a chunk at a time."""

    def __init__(self, model) -> None:
        self.tester = BoxTester.of(model)
        #: The post boxes chunk by chunk (one chunk in memory; mapped a chunk at a time on disk).
        self.posts = PostChunks(model.post)
        self.storage = "disk" if self.posts.disk else "memory"

    def first_free(self, cands: np.ndarray, bad: np.ndarray, first: np.ndarray) -> tuple[np.ndarray, int]:
        return self.tester.check(self.posts, cands, bad, first)

    def statistics(self) -> dict:
        return {}
