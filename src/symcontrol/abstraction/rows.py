"""Rows of a grid: the states that agree on some coordinates, numbered by those coordinates.

A system translation invariant in some coordinates is integrated once per value of the others
(:class:`~symcontrol.abstraction.flows.ReducedFlows`), and its tubes are stored once per value of
them (:class:`~symcontrol.abstraction.tubes.Tubes`): both index their rows with :class:`Rows`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Rows"]


@dataclass(frozen=True)
class Rows:
    """The rows over the coordinates ``dims`` of a grid (C order), and each state's row."""

    dims: tuple[int, ...]
    shape: tuple[int, ...]

    @classmethod
    def over(cls, grid, dims) -> "Rows":
        dims = tuple(sorted(int(d) for d in dims))
        return cls(dims, tuple(int(grid.shape[d]) for d in dims))

    @property
    def count(self) -> int:
        return int(np.prod(self.shape)) if self.dims else 1

    @property
    def strides(self) -> np.ndarray:
        strides = np.ones(len(self.dims), dtype=np.int64)
        for k in range(len(self.dims) - 2, -1, -1):
            strides[k] = strides[k + 1] * self.shape[k + 1]
        return strides

    def of(self, multi: np.ndarray) -> np.ndarray:
        """The row of each state (multi-indices ``(S, n)``)."""
        if not self.dims:
            return np.zeros(multi.shape[0], dtype=np.int64)
        return np.ascontiguousarray(multi[:, list(self.dims)] @ self.strides)

    def representatives(self, begin: int, end: int, ndim: int) -> np.ndarray:
        """Multi-indices of one state of each row ``begin .. end - 1`` (0 in the other coordinates)."""
        multi = np.zeros((end - begin, ndim), dtype=np.int64)
        if self.dims:
            multi[:, list(self.dims)] = np.stack(np.unravel_index(np.arange(begin, end), self.shape), axis=1)
        return multi
