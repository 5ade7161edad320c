"""Sets in continuous space: boxes, boxes over chosen dimensions, finite unions.

The paper (Section 2.1) works with sets of the form ``A = A_1 u ... u A_M``
where each ``A_j = prod_i [c_i^j, d_i^j]`` is a closed box with ``c < d``. The
state domain D and the input set U of Section 4 have this shape, and so do the
targets and obstacles of a specification.

A :class:`Box` may constrain only some state dimensions (``dims``): an obstacle
in (x, y) "for every heading" is ``Box([1, 0], [1.2, 9], dims=(0, 1))``. Such a
box is the cylinder ``{x : lower <= x[dims] <= upper}``.

The quantization ``[A]_eta`` of the paper is :func:`lattice_points`; the
constants ``eta_hat`` and ``mu_hat`` are :func:`min_width`.

Grid comparisons are made in units of the lattice spacing, where grid points
sit on integers and cell faces on half-integers exactly; a set bound within
:data:`LATTICE_TOL` (a fraction of one spacing) of such a point or face counts
as lying on it. This recovers the intended decimal geometry (``9.5`` is a
multiple of ``0.05``) from floating-point division, which is otherwise off by
one unit in the last place.

Examples
--------
>>> from symcontrol.space.sets import Box, BoxUnion, lattice_points
>>> D = Box([0, 0], [1, 1])
>>> lattice_points(D, 0.5).shape
(9, 2)
>>> obstacle = Box([0.2], [0.4], dims=(1,))
>>> bool(obstacle.contains([5.0, 0.3]))
True
>>> (D | obstacle).n_boxes
2
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence, Union

import numpy as np

from symcontrol.core.checks import float_array, integer, show
from symcontrol.core.errors import InvalidSetError
from symcontrol.core.resources import check_memory
from symcontrol.space.region import Reading, Region, Truth, as_reading

__all__ = [
    "LATTICE_TOL",
    "Box",
    "BoxUnion",
    "SetLike",
    "as_union",
    "as_region",
    "lattice_range",
    "lattice_points",
    "min_width",
    "sample_points",
]

#: Slack, in units of the lattice spacing, under which a set bound is taken to
#: lie exactly on a grid point or a cell face (see the module docstring).
LATTICE_TOL = 1e-9


def _as_float_tuple(values: Sequence[float] | np.ndarray | float, name: str) -> tuple[float, ...]:
    array = np.atleast_1d(float_array(values, name, InvalidSetError))
    if array.ndim != 1:
        raise InvalidSetError(f"{name} must be a 1-D sequence of numbers, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidSetError(f"{name} must be finite, got {array.tolist()}")
    return tuple(float(v) for v in array)


class _FaceDecided(Region):
    """Boxes and unions of boxes: cells decided exactly by arithmetic on the grid's faces (a cell is
    inside when its inner reading holds, outside when not even its outer one does)."""

    __slots__ = ()

    def cell_truth(self, grid, grow=None, cells: np.ndarray | None = None) -> np.ndarray:
        """Per cell (flat): inside, outside or across the border, exactly (``cells`` is not needed:
        deciding every cell by face arithmetic costs less than picking some)."""
        inside = self.cells(grid, Reading.INNER, grow).reshape(-1)
        touching = self.cells(grid, Reading.OUTER, grow).reshape(-1)
        return np.where(inside, Truth.INSIDE, np.where(touching, Truth.BORDER, Truth.OUTSIDE)).astype(np.int8)


@dataclass(frozen=True)
class Box(_FaceDecided):
    """Closed box ``{x : lower <= x[dims] <= upper}``.

    Parameters
    ----------
    lower, upper
        Bounds of the constrained coordinates, ``lower <= upper`` componentwise.
    dims
        State dimensions the bounds refer to; ``None`` means ``0 .. len(lower)-1``.
        Dimensions not listed are unconstrained (the box is a cylinder).

    Examples
    --------
    >>> Box([0, 0], [10, 10]).widths
    (10.0, 10.0)
    >>> Box([9, 0], [9.5, 0.5], dims=(0, 1)).contains([[9.2, 0.1, 3.0], [8.0, 0.1, 0.0]]).tolist()
    [True, False]
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    dims: tuple[int, ...] | None = None

    def __init__(
        self,
        lower: Sequence[float] | np.ndarray | float,
        upper: Sequence[float] | np.ndarray | float,
        dims: Sequence[int] | None = None,
    ) -> None:
        lo = _as_float_tuple(lower, "Box lower")
        hi = _as_float_tuple(upper, "Box upper")
        if len(lo) != len(hi):
            raise InvalidSetError(
                f"Box lower and upper must have the same length, got {len(lo)} and {len(hi)}"
            )
        for i, (a, b) in enumerate(zip(lo, hi)):
            if a > b:
                raise InvalidSetError(f"Box needs lower <= upper, but component {i} has {a} > {b}")
        if dims is not None:
            if isinstance(dims, (str, bytes)) or not isinstance(dims, Iterable):
                raise InvalidSetError(f"Box dims must be a sequence of dimension indices, got {show(dims)}")
            dims_t = tuple(integer(d, "Box dims", minimum=0, error=InvalidSetError) for d in dims)
            if len(dims_t) != len(lo):
                raise InvalidSetError(
                    f"Box dims {dims_t} must list one dimension per bound ({len(lo)} bounds)"
                )
            if len(set(dims_t)) != len(dims_t) or any(d < 0 for d in dims_t):
                raise InvalidSetError(f"Box dims must be distinct non-negative integers, got {dims_t}")
        else:
            dims_t = None
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "dims", dims_t)

    # -- geometry -----------------------------------------------------------------
    @property
    def constrained_dims(self) -> tuple[int, ...]:
        """State dimensions this box constrains."""
        return self.dims if self.dims is not None else tuple(range(len(self.lower)))

    @property
    def widths(self) -> tuple[float, ...]:
        """Side lengths ``upper - lower`` of the constrained coordinates."""
        return tuple(b - a for a, b in zip(self.lower, self.upper))

    def bounds_in(self, ndim: int) -> tuple[np.ndarray, np.ndarray]:
        """Full-dimensional bounds in ``R^ndim``; unconstrained dimensions get -inf, +inf."""
        dims = self.constrained_dims
        if max(dims) >= ndim:
            raise InvalidSetError(
                f"{self!r} constrains dimension index {max(dims)} (counting from 0), but the space has "
                f"{ndim} dimension{'s' if ndim != 1 else ''}"
            )
        lo = np.full(ndim, -np.inf)
        hi = np.full(ndim, np.inf)
        lo[list(dims)] = self.lower
        hi[list(dims)] = self.upper
        return lo, hi

    def contains(self, points: Sequence[float] | np.ndarray, period: np.ndarray | None = None) -> np.ndarray:
        """Membership of points (shape ``(..., n)``) in the closed box. ``period`` (per dimension,
        0 where a dimension is not periodic) reads periodic coordinates modulo their period: a
        point is inside when a copy of it a whole number of turns away is (floating point: for
        checks and labels; the abstraction decides cells exactly)."""
        pts = np.asarray(points, dtype=float)
        ndim = pts.shape[-1]
        lo, hi = self.bounds_in(ndim)
        if period is None or not np.any(period):
            return np.all((pts >= lo) & (pts <= hi), axis=-1)
        inside = np.ones(pts.shape[:-1], dtype=bool)
        for d in range(ndim):
            x = pts[..., d]
            if period[d] > 0 and np.isfinite(lo[d]) and np.isfinite(hi[d]):
                width = hi[d] - lo[d]
                inside &= (width >= period[d]) | (np.mod(x - lo[d], period[d]) <= width)
            else:
                inside &= (x >= lo[d]) & (x <= hi[d])
        return inside

    record_key = "box"

    def cells(self, grid, reading: Reading, grow=None) -> np.ndarray:
        """Boolean array over ``grid.shape``: the cells of ``reading``, exactly, as the product of the
        grid's per-axis readings of the box's faces (:meth:`~symcontrol.space.grid.Grid.axis_cells`;
        periodic axes, grown cells and SCOTS's floating-point rules included)."""
        return self._cells_at(grid, as_reading(reading), grid.half_widths(grow))

    def _cells_at(self, grid, reading: Reading, half: np.ndarray) -> np.ndarray:
        """:meth:`cells` for cells of half-widths ``half`` (in grid spacings)."""
        lo, hi = self.bounds_in(grid.ndim)
        mask = grid.axis_cells(0, lo[0], hi[0], reading, half[0])
        for d in range(1, grid.ndim):
            mask = np.logical_and.outer(mask, grid.axis_cells(d, lo[d], hi[d], reading, half[d]))
        return mask.reshape(grid.shape)

    def check_dimension(self, ndim: int) -> None:
        self.bounds_in(ndim)

    def as_boxes(self) -> "BoxUnion":
        return BoxUnion([self])

    def projected_boxes(self, lower: np.ndarray, upper: np.ndarray, dims) -> "BoxUnion | None":
        return BoxUnion([self]).projected_boxes(lower, upper, dims)

    def record(self) -> dict:
        return {"box": {"lower": list(self.lower), "upper": list(self.upper),
                        "dims": None if self.dims is None else list(self.dims)}}

    @classmethod
    def from_record(cls, data) -> "Box":
        return cls(data["lower"], data["upper"], dims=data["dims"])

    def __or__(self, other: "SetLike") -> "BoxUnion":
        return BoxUnion([self]) | other

    def __repr__(self) -> str:
        dims = "" if self.dims is None else f", dims={self.dims}"
        return f"Box({list(self.lower)}, {list(self.upper)}{dims})"


class BoxUnion(_FaceDecided):
    """Finite union ``A_1 u ... u A_M`` of :class:`Box` objects (Section 2.1).

    Examples
    --------
    >>> U = BoxUnion([Box([-1], [0]), Box([0.5], [1])])
    >>> U.contains([[-0.5], [0.25], [0.75]]).tolist()
    [True, False, True]
    """

    __slots__ = ("_boxes",)

    def __init__(self, boxes: Iterable[Box]) -> None:
        if isinstance(boxes, (str, bytes, Box)) or not isinstance(boxes, Iterable):
            raise InvalidSetError(f"BoxUnion needs an iterable of Box objects, got {show(boxes)}")
        boxes_t = tuple(boxes)
        if not boxes_t:
            raise InvalidSetError("BoxUnion needs at least one box")
        for b in boxes_t:
            if not isinstance(b, Box):
                raise InvalidSetError(f"BoxUnion members must be Box objects, got {b!r}")
        self._boxes = boxes_t

    @property
    def boxes(self) -> tuple[Box, ...]:
        return self._boxes

    @property
    def n_boxes(self) -> int:
        return len(self._boxes)

    def contains(self, points: Sequence[float] | np.ndarray, period: np.ndarray | None = None) -> np.ndarray:
        """Membership of points (shape ``(..., n)``) in the union (``period``: see :meth:`Box.contains`)."""
        pts = np.asarray(points, dtype=float)
        result = np.zeros(pts.shape[:-1], dtype=bool)
        for b in self._boxes:
            result |= b.contains(pts, period)
        return result

    record_key = "union"

    def cells(self, grid, reading: Reading, grow=None) -> np.ndarray:
        """Boolean array over ``grid.shape``: the cells of ``reading``. The inner reading is exact for
        unions too: a cell covered only jointly by several boxes counts as inside."""
        reading = as_reading(reading)
        half = grid.half_widths(grow)
        mask = np.zeros(grid.shape, dtype=bool)
        for b in self._boxes:
            mask |= b._cells_at(grid, reading, half)
        if reading == Reading.INNER and self.n_boxes > 1:
            self._add_jointly_covered(grid, mask, half)
        return mask

    def _add_jointly_covered(self, grid, mask: np.ndarray, half: np.ndarray) -> None:
        """Mark cells that no single box contains but the union does (exact inner test)."""
        touched = np.zeros(grid.shape, dtype=np.int32)
        for b in self._boxes:
            touched += b._cells_at(grid, Reading.OUTER, half)
        candidates = np.flatnonzero((touched >= 2) & ~mask)
        if candidates.size == 0:
            return
        bounds = [b.bounds_in(grid.ndim) for b in self._boxes]
        flat_mask = mask.reshape(-1)
        for flat in candidates:
            k = grid.first_index + grid.multi_index(flat)
            pieces = []
            for d in range(grid.ndim):
                a, c = k[d] - half[d], k[d] + half[d]
                cuts = {a, c}
                turn = grid.period[d] / grid.eta[d]
                for lo, hi in bounds:
                    for v in (lo[d] / grid.eta[d], hi[d] / grid.eta[d]):
                        if turn > 0 and np.isfinite(v):   # a bound's copies whole turns away
                            v = a + (v - a) % turn
                        if a < v < c:
                            cuts.add(v)
                edges = np.array(sorted(cuts))
                pieces.append((edges[:-1] + edges[1:]) / 2.0)
            mids = np.stack([m.ravel() for m in np.meshgrid(*pieces, indexing="ij")], axis=1)
            flat_mask[flat] = bool(self.contains(mids * grid.eta, grid.period).all())

    def check_dimension(self, ndim: int) -> None:
        for b in self._boxes:
            b.check_dimension(ndim)

    def as_boxes(self) -> "BoxUnion":
        return self

    def projected_boxes(self, lower: np.ndarray, upper: np.ndarray, dims) -> "BoxUnion | None":
        n = len(lower)
        pick = list(dims)
        lo_d, hi_d = np.asarray(lower)[pick], np.asarray(upper)[pick]
        boxes = []
        for box in self._boxes:
            lo, hi = box.bounds_in(n)
            lo, hi = np.maximum(lo[pick], lo_d), np.minimum(hi[pick], hi_d)
            if np.all(lo < hi):
                boxes.append(Box(lo, hi, dims=dims))
        return BoxUnion(boxes) if boxes else None

    def record(self) -> dict:
        return {"union": [b.record() for b in self._boxes]}

    @classmethod
    def from_record(cls, data) -> "BoxUnion":
        return cls([Box.from_record(b["box"]) for b in data])

    def bounding_box(self, ndim: int) -> tuple[np.ndarray, np.ndarray]:
        """Smallest box containing the union, in ``R^ndim`` (may be infinite)."""
        lows, highs = zip(*(b.bounds_in(ndim) for b in self._boxes))
        return np.min(lows, axis=0), np.max(highs, axis=0)

    def __or__(self, other: "SetLike") -> "BoxUnion":
        return BoxUnion(self._boxes + as_union(other).boxes)

    def __iter__(self):
        return iter(self._boxes)

    def __len__(self) -> int:
        return len(self._boxes)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, BoxUnion) and self._boxes == other._boxes

    def __hash__(self) -> int:
        return hash(self._boxes)

    def __repr__(self) -> str:
        return f"BoxUnion({list(self._boxes)!r})"


SetLike = Union[Box, BoxUnion, Sequence[Box]]


def as_union(value: SetLike) -> BoxUnion:
    """Turn a box, a union or a sequence of boxes into a :class:`BoxUnion`."""
    if isinstance(value, BoxUnion):
        return value
    if isinstance(value, Box):
        return BoxUnion([value])
    try:
        return BoxUnion(list(value))
    except TypeError:
        raise InvalidSetError(f"expected a Box, a BoxUnion or a sequence of boxes, got {value!r}") from None


def as_region(value) -> Region:
    """A region as specifications store it: a box, a union or a sequence of boxes as a
    :class:`BoxUnion`, any other :class:`~symcontrol.space.region.Region` as itself; an
    :class:`~symcontrol.core.errors.InvalidSetError` for anything else."""
    if isinstance(value, (Box, BoxUnion)) or not isinstance(value, Region):
        return as_union(value)
    return value


def _full_boxes(value: SetLike, ndim: int | None, what: str) -> tuple[BoxUnion, int]:
    union = as_union(value)
    if ndim is None:
        ndim = max(max(b.constrained_dims) for b in union) + 1
    for b in union:
        if sorted(b.constrained_dims) != list(range(ndim)):
            raise InvalidSetError(
                f"{what} must constrain every one of its {ndim} dimensions; {b!r} does not"
            )
    return union, ndim


def sample_points(
    value: SetLike,
    count: int,
    rng: np.random.Generator,
    ndim: int,
    *,
    vertex_share: float = 0.0,
    every_box: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Uniform samples from a union of bounded boxes (boxes drawn in proportion to volume).

    With ``every_box`` half of the samples are shared equally among the boxes first,
    so that thin or degenerate boxes are sampled too. A share ``vertex_share`` of the
    samples is put on a random vertex of its box. Returns the points, shape
    ``(count, ndim)``, and the index of each one's box.
    """
    boxes = list(as_union(value))
    bounds = [b.bounds_in(ndim) for b in boxes]
    for (lo, hi), b in zip(bounds, boxes):
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise InvalidSetError(f"cannot sample from the unbounded {b!r}")
    volumes = np.array([np.prod(hi - lo) for lo, hi in bounds])
    weights = volumes / volumes.sum() if volumes.sum() > 0 else np.full(len(boxes), 1.0 / len(boxes))
    fixed = np.arange(len(boxes)).repeat(count // (2 * len(boxes))) if every_box else np.empty(0, dtype=np.int64)
    which = np.concatenate([fixed, rng.choice(len(boxes), size=count - len(fixed), p=weights)])
    lows = np.array([lo for lo, _ in bounds])[which]
    highs = np.array([hi for _, hi in bounds])[which]
    points = rng.uniform(lows, highs)
    vertex = rng.random(count) < vertex_share
    corners = np.where(rng.random((count, ndim)) < 0.5, lows, highs)
    points[vertex] = corners[vertex]
    return points, which


def min_width(value: SetLike, what: str = "set") -> float:
    """The paper's ``eta_hat`` (or ``mu_hat``): the least side length over all boxes.

    For ``A = A_1 u ... u A_M`` this is ``min_j min_i |d_i^j - c_i^j|`` (Section 2.1
    for D, Section 4 for U). The quantization ``[A]_eta`` is guaranteed non-empty
    for every ``eta <= eta_hat``.

    Examples
    --------
    >>> min_width(Box([-1, -1], [1, 1]))
    2.0
    """
    union, _ = _full_boxes(value, None, what)
    return float(min(min(b.widths) for b in union))


def lattice_range(lower: float, upper: float, eta: float) -> tuple[int, int]:
    """Integer range ``k_lo..k_hi`` of the multiples ``k * eta`` inside ``[lower, upper]``.

    Bounds within :data:`LATTICE_TOL` spacings of a multiple count as that multiple.
    The range is empty (``k_lo > k_hi``) when no multiple lies in the interval.
    """
    if not eta > 0:
        raise InvalidSetError(f"lattice spacing must be positive, got {eta}")
    with np.errstate(all="ignore"):
        t_lo, t_hi = lower / eta - LATTICE_TOL, upper / eta + LATTICE_TOL
    if not (math.isfinite(t_lo) and math.isfinite(t_hi)) or max(abs(t_lo), abs(t_hi)) >= 2.0**62:
        raise InvalidSetError(
            f"lattice spacing eta={eta} is too small for the bounds [{lower}, {upper}]: "
            "the lattice indices do not fit 64-bit integers"
        )
    return int(math.ceil(t_lo)), int(math.floor(t_hi))


def lattice_points(value: SetLike, eta: float | Sequence[float], ndim: int | None = None) -> np.ndarray:
    """The quantization ``[A]_eta = {a in A : a_i = k_i eta, k_i in Z}`` of Section 2.1.

    Parameters
    ----------
    value
        A union of full-dimensional boxes.
    eta
        Lattice spacing, scalar or one per dimension.

    Returns
    -------
    numpy.ndarray
        Distinct points, shape ``(K, n)``, sorted lexicographically. Coordinates are
        computed as ``k_first * eta + i * eta`` so that they agree bit for bit with
        the points of a :class:`symcontrol.space.grid.Grid` of the same spacing.

    Examples
    --------
    >>> lattice_points(Box([-1, -1], [1, 1]), 0.3)[:, 0].round(12).tolist()[:7]
    [-0.9, -0.9, -0.9, -0.9, -0.9, -0.9, -0.9]
    >>> len(lattice_points(Box([-1, -1], [1, 1]), 0.3))
    49
    """
    union, n = _full_boxes(value, ndim, "a quantized set")
    raw = float_array(eta, "lattice spacing eta", InvalidSetError)
    try:
        spacing = np.broadcast_to(raw, (n,)).copy()
    except ValueError:
        raise InvalidSetError(f"lattice spacing eta must be a number or {n} numbers, got {show(eta)}") from None
    if np.any(spacing <= 0):
        raise InvalidSetError(f"lattice spacing must be positive, got {spacing.tolist()}")
    if np.any(~np.isfinite(spacing)):
        raise InvalidSetError(f"lattice spacing must be finite, got {spacing.tolist()}")
    bounds = [b.bounds_in(n) for b in union]
    low, high = np.min([b[0] for b in bounds], axis=0), np.max([b[1] for b in bounds], axis=0)
    # a spacing wider than a range of positive width (beyond rounding) leaves one value of it at most
    wide = np.flatnonzero((high > low) & (spacing > (high - low) * (1 + 1e-9)))
    if len(wide):
        d = int(wide[0])
        width = float(high[d] - low[d])
        raise InvalidSetError(
            f"the lattice spacing {float(spacing[d]):g} of dimension {d} is wider than its range "
            f"[{float(low[d]):g}, {float(high[d]):g}] (width {width:g}): the lattice would hold at most one value "
            f"there; use a spacing <= {width:g}, or a range of one point (lower = upper) for a fixed value")

    def count_at(sp) -> int:
        return sum(math.prod(max(0, k_hi - k_lo + 1) for k_lo, k_hi in
                             (lattice_range(lo[d], hi[d], sp[d]) for d in range(n))) for lo, hi in bounds)

    # meshgrid, stacking and sorting hold about four int64 copies of the points
    count = count_at(spacing)
    check_memory(f"the {count:,} lattice points", 4 * 8 * n * count, spacing_name="eta",
                 spacing=spacing.tolist(), estimate=lambda sp: 4 * 8 * n * count_at(sp))
    all_ranges = [[lattice_range(lo[d], hi[d], spacing[d]) for d in range(n)] for lo, hi in bounds]
    index_sets = []
    for ranges in all_ranges:
        if any(k_lo > k_hi for k_lo, k_hi in ranges):
            continue
        axes = [np.arange(k_lo, k_hi + 1) for k_lo, k_hi in ranges]
        mesh = np.meshgrid(*axes, indexing="ij")
        index_sets.append(np.stack([m.ravel() for m in mesh], axis=1))
    if not index_sets:
        return np.empty((0, n))
    indices = np.unique(np.concatenate(index_sets), axis=0)
    k_first = indices.min(axis=0)
    return k_first * spacing + (indices - k_first) * spacing
