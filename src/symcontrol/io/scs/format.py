"""SCOTS v0.2's uniform grids and index orders, shared by the writer and the reader of ``.scs`` files."""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Sequence

import numpy as np

from symcontrol.core.errors import ArgumentTypeError, SpecificationError
from symcontrol.space.grid import Grid

#: The SCOTS file version written and read (``#SCOTS:v0.2``).
SCOTS_VERSION = "v0.2"

_VERSION_LINE = "#SCOTS:" + SCOTS_VERSION
_WD_TEXT = "#SCOTS:i (state) j_0 ... j_n (valid inputs)"

@dataclass(frozen=True)
class _UniformGrid:
    """A SCOTS ``UniformGrid`` as written: spacing, first grid point and number of points per
    dimension. ``negative_zero[d]``: SCOTS's first point is ``-0.0`` there (printed ``-0``)."""

    eta: np.ndarray
    lower_left: np.ndarray
    n_points: np.ndarray
    negative_zero: np.ndarray

    def upper_right(self, fma: bool) -> list[float]:
        """SCOTS's ``get_upper_right``, ``m_first[i]+m_eta[i]*(m_no_grid_points[i]-1)``: rounded twice,
        or once where the compiler fuses it into a multiply-add (``fma``)."""
        if fma:
            return [float(Fraction(first) + Fraction(eta) * int(n - 1))
                    for first, eta, n in zip(self.lower_left, self.eta, self.n_points)]
        return (self.lower_left + self.eta * (self.n_points - 1)).tolist()

    def lines(self, fma: bool) -> list[str]:
        """The lines SCOTS's ``FileWriter`` writes for it (``add_MEMBER``, ``add_VECTOR``)."""
        n = self.eta.size
        lower = ["-0" if neg else _double(v) for v, neg in zip(self.lower_left, self.negative_zero)]
        out = ["#TYPE:UNIFORMGRID", "#MEMBER:DIM", str(n)]
        for name, values in (("ETA", [_double(v) for v in self.eta]), ("LOWER_LEFT", lower),
                             ("UPPER_RIGHT", [_double(v) for v in self.upper_right(fma)])):
            out += [f"#VECTOR:{name}", f"#BEGIN:{n}", *values, "#END"]
        return out


def _double(value: float) -> str:
    """A double as SCOTS's stream prints it: ``std::setprecision(max_digits10)`` (17) in the default
    float field, which is C's ``%.17g``."""
    return "%.17g" % value


def _state_grid(grid: Grid) -> _UniformGrid:
    if not isinstance(grid, Grid):
        raise ArgumentTypeError(f"expected a Grid, got {type(grid).__name__}")
    if grid.periodic:
        raise SpecificationError(
            f"SCOTS v0.2 has no periodic dimensions, and this grid's dimensions {list(grid.periodic)} are "
            "periodic: a SCOTS file cannot hold it (build the model without periodic=, as SCOTS would, to export)")
    lower, _ = grid.domain.bounding_box(grid.ndim)
    # SCOTS computes the first point as sign(lb) * no_l * eta: -0.0 for a lower bound in (-eta, 0)
    negative_zero = (grid.first_index == 0) & (lower < 0)
    return _UniformGrid(np.array(grid.eta), np.array(grid.first), np.asarray(grid.shape, dtype=np.int64),
                        negative_zero)


def _input_grid(inputs: np.ndarray) -> tuple[_UniformGrid, np.ndarray]:
    """The SCOTS input grid whose points are exactly ``inputs`` (``(M, m)``, any order), and each
    input's SCOTS index; a :class:`SpecificationError` when the inputs are not such a lattice. (The
    input set's bounds are not known here: a first point 0 is written ``0``, where SCOTS prints ``-0``
    for a negative lower bound.)"""
    inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
    n_inputs, m = inputs.shape
    if not np.all(np.isfinite(inputs)):
        raise SpecificationError("the inputs must be finite to be written as SCOTS's input grid")
    axes = [np.unique(inputs[:, d]) for d in range(m)]
    shape = [axis.size for axis in axes]
    multi = np.stack([np.searchsorted(axes[d], inputs[:, d]) for d in range(m)], axis=1)
    strides = np.cumprod([1] + shape[:-1]).astype(np.int64)       # SCOTS: the first dimension fastest
    scots_index = multi @ strides
    if math.prod(shape) != n_inputs or np.unique(scots_index).size != n_inputs:
        raise SpecificationError(
            f"SCOTS's input space is a grid, but these {n_inputs} inputs are not all the points of a lattice box "
            f"(their coordinates take {' x '.join(map(str, shape))} values per dimension): a SCOTS file cannot hold "
            "them; quantize the input set with lattice_points(box, mu)")
    eta, first = np.empty(m), np.empty(m)
    for d, axis in enumerate(axes):
        spacing = _lattice_spacing(axis)
        if spacing is None:
            raise SpecificationError(
                f"input coordinate {d} takes the values {axis.tolist()}, which are not the points k mu, "
                "k = k0 .. k1, of a lattice through 0 (SCOTS's grids contain the origin): a SCOTS file cannot "
                "hold them")
        eta[d], first[d] = spacing
    return _UniformGrid(eta, first, np.asarray(shape, dtype=np.int64), np.zeros(m, dtype=bool)), scots_index


def _lattice_spacing(values: np.ndarray) -> tuple[float, float] | None:
    """``(mu, k0 mu)`` with ``k0 mu + i mu == values[i]`` exactly (how SCOTS and :func:`lattice_points`
    compute grid points), or ``None``. Tried: the mean and the first step, and their roundings to
    1 .. 17 significant digits (the shortest first: most likely the mu a user wrote). A single value
    ``v`` is its own spacing (1 for 0)."""
    if values.size == 1:
        v = float(values[0])
        return (abs(v), v) if v != 0 else (1.0, 0.0)
    steps = np.arange(values.size)
    raw = [(values[-1] - values[0]) / (values.size - 1), values[1] - values[0]]
    candidates = [float(f"{c:.{p}g}") for p in range(1, 18) for c in raw] + [float(c) for c in raw]
    for mu in dict.fromkeys(candidates):
        if not mu > 0:
            continue
        k0 = round(values[0] / mu)
        if np.array_equal(k0 * mu + steps * mu, values):
            return mu, k0 * mu
    return None


def _scots_order(flat: np.ndarray, shape: Sequence[int]) -> np.ndarray:
    """SCOTS's flat indices (first dimension fastest) of C-ordered flat indices."""
    return np.ravel_multi_index(np.unravel_index(flat, shape), shape, order="F").astype(np.int64)


def _c_order(flat: np.ndarray, shape: Sequence[int]) -> np.ndarray:
    """C-ordered flat indices of SCOTS's flat indices."""
    return np.ravel_multi_index(np.unravel_index(flat, shape, order="F"), shape).astype(np.int64)
