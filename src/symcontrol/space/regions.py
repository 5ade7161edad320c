"""Regions beyond boxes: inequality sets ``{x : g(x) <= 0}`` and intersections, decided per cell.

Both are :class:`~symcontrol.space.region.Region` types. For boxes and unions a
cell's truth is exact arithmetic on faces (:class:`~symcontrol.space.sets.Box`). For an
inequality set ``{x : g(x) <= 0}`` it is interval arithmetic with outward
rounding (:mod:`symcontrol.lang.interval`): with ``[lo, hi]`` enclosing ``g`` over
the closed cell,

* ``hi <= 0``: every point of the cell satisfies ``g <= 0`` -- the cell is **inside**;
* ``lo > 0``: no point does -- the cell is **outside**;
* otherwise (or when the enclosure is not finite) the cell is **unknown**: it
  may touch the region.

Targets take the inside cells and obstacles every cell that is not outside,
as for boxes; labels of missions are three-valued (:mod:`symcontrol.specs.automata`).
An intersection is inside where all its parts are, outside where one is (Kleene's
three-valued "and"); it decides its inequalities last, only where its boxes leave a
cell open.
``g`` is written like ``f``: plain Python for one state, with ``math`` functions
(:mod:`symcontrol.lang.tracing` records it; a ``g`` that branches on the state is refused).

Examples
--------
>>> import math
>>> from symcontrol import Box, Grid
>>> grid = Grid(Box([0, 0], [2, 2]), 1.0)
>>> disc = Inequality(lambda x: x[0] ** 2 + x[1] ** 2 - 1.0, 2)     # the unit disc
>>> disc.cell_truth(grid).reshape(grid.shape).tolist()               # 1 inside, 0 outside, 2 border
[[1, 2, 0], [2, 2, 0], [0, 0, 0]]
"""

from __future__ import annotations

import types
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from symcontrol.core.checks import integer
from symcontrol.core.errors import ArgumentTypeError, InvalidSetError, SpecificationError
from symcontrol.space.region import Region, Truth, region_from_record
from symcontrol.space.sets import Box, BoxUnion, as_region

__all__ = ["Inequality", "Intersection"]

#: Cells evaluated per interval call.
_CHUNK = 1 << 16


class Inequality(Region):
    """The set ``{x : g(x) <= 0}`` of the state space, decided per cell by interval arithmetic.

    Points are read as given (a periodic coordinate in its turn, as ``g`` is written).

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

    record_key = "inequality"
    per_cell = True

    def __init__(self, g: Callable, state_dim: int, *, description: str = "") -> None:
        from symcontrol.lang.tracing import _rebind, trace  # lazy: the tracer loads for inequalities only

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
        files (:meth:`record`).

        Examples
        --------
        >>> region = Inequality.from_expression("-0.91 - V * sin(gamma)", ["V", "gamma", "h"])
        >>> region.contains([[70.0, -0.01, 1.0], [70.0, -0.02, 1.0]]).tolist()
        [True, False]
        """
        names = [str(n) for n in state_names]
        values = {str(k): float(v) for k, v in (parameters or {}).items()}
        from symcontrol.lang.expressions import scalar_function  # lazy: the parser loads for text regions only

        region = cls(scalar_function(text, names, values, what), len(names), description=text)
        region.expression = {"text": text, "state_names": names, "parameters": values, "what": what}
        return region

    def __repr__(self) -> str:
        return f"Inequality({self.description}, n={self.state_dim})"

    def contains(self, points, period: np.ndarray | None = None) -> np.ndarray:
        """Whether each point (rows of ``points``) satisfies ``g <= 0`` (plain floating point; the
        points are read as given, ``period`` aside)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        return np.array([float(self.g(p)) <= 0.0 for p in pts], dtype=bool)

    def check_dimension(self, ndim: int) -> None:
        if ndim != self.state_dim:
            raise InvalidSetError(f"Inequality {self.description!r} is over {self.state_dim} dimensions, the state "
                                  f"space has {ndim}")

    def record(self) -> dict:
        if self.expression is None:
            raise SpecificationError(
                f"the region {self!r} is a Python function g(x) <= 0, which a file cannot hold; give it as an "
                "expression (symcontrol.space.regions.Inequality.from_expression) to save it")
        return {"inequality": self.expression}

    @classmethod
    def from_record(cls, data) -> "Inequality":
        return cls.from_expression(**data)

    def cell_truth(self, grid, grow: Sequence[float] | None = None, cells: np.ndarray | None = None
                   ) -> np.ndarray:
        """Per cell of ``grid`` (flat), a :class:`~symcontrol.space.region.Truth`; cells grown by
        ``grow``. ``cells`` (flat indices): decide only those, the others read outside (an
        intersection decides its inequalities only where its boxes leave them open)."""
        from symcontrol.lang.interval import evaluate  # lazy: interval arithmetic loads numba

        if grid.ndim != self.state_dim:
            raise SpecificationError(
                f"Inequality {self.description!r} is over {self.state_dim} dimensions, the grid has {grid.ndim}")
        half = grid.eta / 2 + (0.0 if grow is None else np.asarray(grow, dtype=float))
        out = np.zeros(grid.n_cells, dtype=np.int8)
        chosen = np.arange(grid.n_cells) if cells is None else np.asarray(cells, dtype=np.int64)
        for begin in range(0, chosen.size, _CHUNK):
            flat = chosen[begin:begin + _CHUNK]
            centres = grid.point(flat)
            truth = self._box_truth(evaluate, centres - half, centres + half)
            # A periodic coordinate is read in its turn: a cell across the seam is also read a turn
            # away, and decided only where all readings agree.
            for rows, moved in grid.seam_copies(centres, half):
                other = self._box_truth(evaluate, moved - half, moved + half)
                truth[rows] = np.where(other == truth[rows], truth[rows], Truth.BORDER)
            out[flat] = truth
        return out

    def _box_truth(self, evaluate, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """A :class:`~symcontrol.space.region.Truth` per box: ``g <= 0`` on all of it, on none of it, or
        not decided."""
        # the closed box, rounded outward so the enclosure covers the exact cell
        values = evaluate(self._trace, np.nextafter(lower, -np.inf), np.nextafter(upper, np.inf))
        lo, hi = values.lower[:, 0], values.upper[:, 0]
        truth = np.full(lower.shape[0], Truth.BORDER, dtype=np.int8)
        truth[hi <= 0.0] = Truth.INSIDE
        truth[lo > 0.0] = Truth.OUTSIDE
        return truth


@dataclass(frozen=True)
class Intersection(Region):
    """The intersection of regions (boxes, unions, inequality sets): inside when inside all."""

    parts: tuple

    record_key = "intersection"

    def __init__(self, *parts) -> None:
        if not parts:
            raise SpecificationError("Intersection needs at least one region")
        object.__setattr__(self, "parts", tuple(as_region(p) for p in parts))

    @property
    def per_cell(self) -> bool:  # type: ignore[override]
        return any(p.per_cell for p in self.parts)

    def contains(self, points, period: np.ndarray | None = None) -> np.ndarray:
        """Whether each point lies in every part (each part reads ``period`` as it does)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        inside = np.ones(len(pts), dtype=bool)
        for part in self.parts:
            inside &= part.contains(pts, period)
        return inside

    def cell_truth(self, grid, grow: Sequence[float] | None = None, cells: np.ndarray | None = None
                   ) -> np.ndarray:
        # parts decided by face arithmetic first (cheap); the others only where a cell is still open
        parts = sorted(self.parts, key=lambda p: p.per_cell)
        truth = None
        for part in parts:
            if truth is None:
                t = part.cell_truth(grid, grow, cells)
            else:
                t = part.cell_truth(grid, grow, np.flatnonzero(truth != Truth.OUTSIDE))
            truth = t if truth is None else _kleene_and(truth, t)
        return truth

    def check_dimension(self, ndim: int) -> None:
        for part in self.parts:
            part.check_dimension(ndim)

    def projected_boxes(self, lower: np.ndarray, upper: np.ndarray, dims) -> BoxUnion | None:
        """The pairwise intersections of its parts' outlines (parts without one are left out: the
        outline then holds more than the region)."""
        parts = [part for part in (q.projected_boxes(lower, upper, dims) for q in self.parts) if part is not None]
        if not parts:
            return None
        boxes = list(parts[0])
        for part in parts[1:]:
            boxes = [Box(np.maximum(a.lower, b.lower), np.minimum(a.upper, b.upper), dims=dims) for a in boxes
                     for b in part if np.all(np.maximum(a.lower, b.lower) < np.minimum(a.upper, b.upper))]
        return BoxUnion(boxes) if boxes else None

    def record(self) -> dict:
        return {"intersection": [p.record() for p in self.parts]}

    @classmethod
    def from_record(cls, data) -> "Intersection":
        return cls(*[region_from_record(p) for p in data])


def _kleene_and(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.where((a == Truth.OUTSIDE) | (b == Truth.OUTSIDE), Truth.OUTSIDE,
                   np.where((a == Truth.INSIDE) & (b == Truth.INSIDE), Truth.INSIDE, Truth.BORDER))
    return out.astype(np.int8)
