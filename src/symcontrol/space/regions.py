"""Regions beyond boxes: inequality sets ``{x : g(x) <= 0}`` and intersections, decided per cell.

A specification needs, per grid cell, whether the cell lies inside a region,
outside it, or across its boundary. For boxes and unions that is exact
arithmetic on faces (:meth:`~symcontrol.space.grid.Grid.cell_mask`). For an
inequality set ``{x : g(x) <= 0}`` it is interval arithmetic with outward
rounding (:mod:`symcontrol.lang.interval`): with ``[lo, hi]`` enclosing ``g`` over
the closed cell,

* ``hi <= 0``: every point of the cell satisfies ``g <= 0`` -- the cell is **inside**;
* ``lo > 0``: no point does -- the cell is **outside**;
* otherwise (or when the enclosure is not finite) the cell is **unknown**: it
  may touch the region.

Targets take the inside cells and obstacles every cell that is not outside,
as for boxes; labels of missions are three-valued (:mod:`symcontrol.specs.automata`).
``g`` is written like ``f``: plain Python for one state, with ``math`` functions
(:mod:`symcontrol.lang.tracing` records it; a ``g`` that branches on the state is refused).

Examples
--------
>>> import math
>>> from symcontrol import Box, Grid
>>> grid = Grid(Box([0, 0], [2, 2]), 1.0)
>>> disc = Inequality(lambda x: x[0] ** 2 + x[1] ** 2 - 1.0, 2)     # the unit disc
>>> disc.cell_truth(grid).reshape(grid.shape).tolist()               # 1 inside, 0 outside, 2 unknown
[[1, 2, 0], [2, 2, 0], [0, 0, 0]]
"""

from __future__ import annotations

import itertools
import types

from dataclasses import dataclass
from typing import Callable, Sequence, Union

import numpy as np

from symcontrol.specs.automata import UNKNOWN
from symcontrol.core.errors import ArgumentTypeError, SpecificationError
from symcontrol.space.grid import Grid
from symcontrol.space.sets import Box, BoxUnion, SetLike, as_union

__all__ = ["Inequality", "Intersection", "Region", "cell_truth"]

#: Cells evaluated per interval call.
_CHUNK = 1 << 16


class Inequality:
    """The set ``{x : g(x) <= 0}`` of the state space, decided per cell by interval arithmetic.

    Parameters
    ----------
    g
        ``g(x)`` for one state, returning one number (plain Python; ``math``
        functions allowed), e.g. ``lambda x: -0.91 - x[0] * math.sin(x[1])`` for
        "sink rate ``V sin(gamma)`` at least -0.91".
    state_dim
        The dimension ``n`` of the states ``g`` reads.
    description
        Shown in reports.
    """

    def __init__(self, g: Callable, state_dim: int, *, description: str = "") -> None:
        from symcontrol.core.checks import integer
        from symcontrol.lang.tracing import _rebind, trace

        if not callable(g):
            raise ArgumentTypeError(f"Inequality needs a function g(x) returning one number, got {g!r}")
        self.state_dim = integer(state_dim, "state_dim", minimum=1)
        self.description = description or getattr(g, "__name__", "g")
        self.g = g
        self.expression: dict | None = None     # the text it was parsed from (from_expression), if any
        try:
            # the tracer records maps R^n -> R^n: g is the first component, zeros pad the rest
            padding = (0.0,) * (self.state_dim - 1)
            # g's own math functions must be the tracer's: the wrapper alone would leave them plain
            traced_g = _rebind(g) if isinstance(g, types.FunctionType) else g
            self._trace = trace(lambda x, u: (traced_g(x),) + padding, self.state_dim, [0.0])
        except Exception as error:  # noqa: BLE001 -- any failure of the user's g, named
            raise SpecificationError(f"Inequality {self.description!r}: g cannot be recorded: {error}") from None

    @classmethod
    def from_expression(cls, text: str, state_names, parameters=None, *, what: str = "region") -> "Inequality":
        """``{x : g(x) <= 0}`` with ``g`` given as text over the state names and parameters, parsed by
        :mod:`symcontrol.lang.expressions` (a whitelist, never ``eval``). Such a region can be saved in
        files (:mod:`symcontrol.io.storage`).

        Examples
        --------
        >>> region = Inequality.from_expression("-0.91 - V * sin(gamma)", ["V", "gamma", "h"])
        >>> region.contains([[70.0, -0.01, 1.0], [70.0, -0.02, 1.0]]).tolist()
        [True, False]
        """
        from symcontrol.lang.expressions import scalar_function

        names = [str(n) for n in state_names]
        values = {str(k): float(v) for k, v in (parameters or {}).items()}
        region = cls(scalar_function(text, names, values, what), len(names), description=text)
        region.expression = {"text": text, "state_names": names, "parameters": values, "what": what}
        return region

    def __repr__(self) -> str:
        return f"Inequality({self.description}, n={self.state_dim})"

    def contains(self, points) -> np.ndarray:
        """Whether each point (rows of ``points``) satisfies ``g <= 0`` (plain floating point)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        return np.array([float(self.g(p)) <= 0.0 for p in pts], dtype=bool)

    def cell_truth(self, grid: Grid, grow: Sequence[float] | None = None, cells: np.ndarray | None = None
                   ) -> np.ndarray:
        """Per cell of ``grid`` (flat), 1 inside, 0 outside, 2 unknown; cells grown by ``grow``.
        ``cells`` (flat indices): decide only those, the others read 0 (an intersection decides
        its inequalities only where its boxes leave them open)."""
        from symcontrol.lang.interval import evaluate

        if grid.ndim != self.state_dim:
            raise SpecificationError(
                f"Inequality {self.description!r} is over {self.state_dim} dimensions, the grid has {grid.ndim}")
        half = grid.eta / 2 + (0.0 if grow is None else np.asarray(grow, dtype=float))
        turn_lo, _ = grid.domain.bounding_box(grid.ndim)
        out = np.zeros(grid.n_cells, dtype=np.int8)
        chosen = np.arange(grid.n_cells) if cells is None else np.asarray(cells, dtype=np.int64)
        for begin in range(0, chosen.size, _CHUNK):
            flat = chosen[begin:begin + _CHUNK]
            centres = grid.point(flat)
            truth = self._box_truth(evaluate, centres - half, centres + half)
            # A periodic coordinate is read in its turn [a, a + P): a cell across the seam holds
            # points of both ends, so it is also read a turn away -- along every combination of
            # the periodic axes it crosses -- and decided only where all readings agree.
            shifts = []
            for d in grid.periodic:
                below = centres[:, d] - half[d] < turn_lo[d]
                above = centres[:, d] + half[d] > turn_lo[d] + grid.period[d]
                shifts.append((d, np.where(below, grid.period[d], np.where(above, -grid.period[d], 0.0))))
            crossing = np.zeros(flat.size, dtype=bool)
            for _, shift in shifts:
                crossing |= shift != 0
            for combination in itertools.product((False, True), repeat=len(shifts)):
                if not any(combination):
                    continue
                moved = centres.copy()
                rows = crossing.copy()
                for (d, shift), use in zip(shifts, combination):
                    if use:
                        moved[:, d] += shift
                        rows &= shift != 0
                rows = np.flatnonzero(rows)
                if rows.size:
                    other = self._box_truth(evaluate, moved[rows] - half, moved[rows] + half)
                    truth[rows] = np.where(other == truth[rows], truth[rows], UNKNOWN)
            out[flat] = truth
        return out

    def _box_truth(self, evaluate, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """1 / 0 / UNKNOWN per box: ``g <= 0`` on all of it, on none of it, or not decided."""
        # the closed box, rounded outward so the enclosure covers the exact cell
        values = evaluate(self._trace, np.nextafter(lower, -np.inf), np.nextafter(upper, np.inf))
        lo, hi = values.lower[:, 0], values.upper[:, 0]
        truth = np.full(lower.shape[0], UNKNOWN, dtype=np.int8)
        truth[hi <= 0.0] = 1
        truth[lo > 0.0] = 0
        return truth


@dataclass(frozen=True)
class Intersection:
    """The intersection of regions (boxes, unions, inequality sets): inside when inside all."""

    parts: tuple

    def __init__(self, *parts) -> None:
        if not parts:
            raise SpecificationError("Intersection needs at least one region")
        object.__setattr__(self, "parts", tuple(_as_region(p) for p in parts))

    def cell_truth(self, grid: Grid, grow: Sequence[float] | None = None) -> np.ndarray:
        # boxes first (cheap); inequalities then only where the rest is not already false
        parts = sorted(self.parts, key=lambda p: isinstance(p, (Inequality, Intersection)))
        truth = None
        for part in parts:
            if truth is not None and isinstance(part, Inequality):
                t = part.cell_truth(grid, grow, cells=np.flatnonzero(truth != 0))
            else:
                t = cell_truth(part, grid, grow)
            truth = t if truth is None else _kleene_and(truth, t)
        return truth


Region = Union[Box, BoxUnion, Inequality, Intersection]


def _as_region(value) -> Region:
    if isinstance(value, (Inequality, Intersection)):
        return value
    return as_union(value)


def _kleene_and(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.where((a == 0) | (b == 0), 0, np.where((a == 1) & (b == 1), 1, UNKNOWN))
    return out.astype(np.int8)


def contains(region: Region | SetLike, points, period: np.ndarray | None = None) -> np.ndarray:
    """Whether each point (rows of ``points``) is in ``region``: boxes read periodic coordinates
    modulo ``period`` (as the cells do), an inequality reads the points as given (in their turn)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    region = _as_region(region)
    if isinstance(region, Inequality):
        return region.contains(pts)
    if isinstance(region, Intersection):
        inside = np.ones(len(pts), dtype=bool)
        for part in region.parts:
            inside &= contains(part, pts, period)
        return inside
    return np.asarray(region.contains(pts, period), dtype=bool)


def cell_truth(region: Region | SetLike, grid: Grid, grow: Sequence[float] | None = None) -> np.ndarray:
    """Per cell of ``grid`` (flat): 1 inside ``region``, 0 outside, 2 across its boundary (closed cells)."""
    region = _as_region(region)
    if isinstance(region, (Inequality, Intersection)):
        return region.cell_truth(grid, grow)
    inside = grid.cell_mask(region, "inside", grow=grow).reshape(-1)
    touching = grid.cell_mask(region, "touching", grow=grow).reshape(-1)
    truth = np.where(inside, 1, np.where(touching, UNKNOWN, 0)).astype(np.int8)
    return truth

