"""The uniform grid ``[D]_eta``: abstract states as grid points and as cells.

A :class:`Grid` is the lattice ``[R^n]_eta`` (points ``k * eta``, Section 2.1)
restricted to the bounding box of a domain ``D = D_1 u ... u D_M``. Grid points
outside D (possible when D is a union) are kept in the index space but masked
out by :attr:`Grid.domain_mask`; they are never states of the symbolic model.

Every grid point ``x_q`` also stands for its closed *cell*
``B_{eta/2}(x_q)`` (infinity norm). Both constructions of symcontrol refine
controllers through the relation "the concrete state lies in the cell of the
abstract state" (see :mod:`symcontrol.control.controller`). Regions decide which
cells stand for them themselves (:mod:`symcontrol.space.region`); the grid gives them
its geometry: per-axis readings of a box's faces (:meth:`Grid.axis_cells`), grown
cells (:meth:`Grid.half_widths`) and, at the seam of a periodic dimension, the copies
of a cell a turn away (:meth:`Grid.seam_copies`).

Flat indices are C-ordered over :attr:`Grid.shape` (last dimension fastest).

A dimension can be *periodic* (an angle): the domain's extent ``[a, a + P]`` there is one
turn of period ``P``, the grid has ``n = ceil(P / eta)`` points ``k eta'`` with the spacing
refined to ``eta' = P / n`` (never coarser than asked) so that the cells tile the circle,
and indices wrap modulo ``n`` (:attr:`Grid.period_cells`). States, sets and post boxes are
read modulo ``P``; see :meth:`Grid.containing_cells` for the exact rule at the seam.

Examples
--------
>>> from symcontrol import Box, Grid
>>> from symcontrol.space.region import Reading, region_from_record
>>> g = Grid(Box([0, 0], [1, 1]), 0.5)
>>> g.shape, g.n_cells
((3, 3), 9)
>>> g.point(4).tolist()
[0.5, 0.5]
>>> int(Box([0, 0], [0.75, 0.75]).cells(g, Reading.INNER).sum())
1
"""

from __future__ import annotations

import itertools
import math
import operator
import warnings
from fractions import Fraction
from typing import Iterator, Sequence

import numpy as np

from symcontrol.core.checks import float_array, show
from symcontrol.core.errors import FileFormatError, InvalidSetError, ModelSizeError
from symcontrol.core.resources import check_memory
from symcontrol.space.region import Reading, as_reading, region_from_record
from symcontrol.space.sets import LATTICE_TOL, BoxUnion, SetLike, as_region, as_union, lattice_range

__all__ = ["Grid"]

#: Least ratio eta / |coordinate|: a cell spans at least 2^22 (about 4 million) floats, so that a
#: motion lost to rounding (below half an ulp) is below 2^-23 cells (see kernels.posts).
FLOAT_RESOLUTION = 2.0**-30

#: Distance to a cell face, in cells, beyond which containing_cells decides in floating point
#: (its rounding stays below 2^-20 cells within 2^30 cells of the grid's origin); nearer, it is exact.
QUICK_MARGIN = 1e-5

#: Slack SCOTS v0.2 examples add to obstacle bounds beside eta/2.
SCOTS_OBSTACLE_SLACK = 1e-10


class Grid:
    """Uniform grid of spacing ``eta`` over the bounding box of a domain D.

    Parameters
    ----------
    domain
        The compact set D (a box or a union of full-dimensional boxes).
    eta
        State quantization, scalar (the paper) or one value per dimension.
    scots_rounding
        Determine the first and last grid points with SCOTS v0.2's formula
        (``llround(|lb|/eta +- 0.5)``) instead of ``ceil``/``floor`` with
        :data:`~symcontrol.space.sets.LATTICE_TOL`. The two agree unless a bound of D
        is an exact positive multiple of eta.

    Notes
    -----
    Coordinates are computed as ``first + i * eta`` with ``first = k_first * eta``
    (as SCOTS does), so the grids of both profiles agree bit for bit.
    """

    def __init__(
        self,
        domain: SetLike,
        eta: float | Sequence[float],
        *,
        scots_rounding: bool = False,
        periodic: Sequence[int] = (),
    ) -> None:
        union = as_union(domain)
        ndim = max(max(b.constrained_dims) for b in union) + 1
        for b in union:
            if sorted(b.constrained_dims) != list(range(ndim)):
                raise InvalidSetError(f"the domain D must constrain all {ndim} dimensions; {b!r} does not")
        try:
            eta_arr = np.broadcast_to(float_array(eta, "eta", InvalidSetError), (ndim,)).astype(float)
        except ValueError:
            raise InvalidSetError(
                f"eta must be a number or one value per dimension ({ndim}), got {show(eta)}"
            ) from None
        if np.any(~np.isfinite(eta_arr)) or np.any(eta_arr <= 0):
            raise InvalidSetError(f"the state quantization eta must be positive, got {eta_arr.tolist()}")
        lo, hi = union.bounding_box(ndim)
        self._periodic = _periodic_dims(periodic, ndim, union, lo, hi, scots_rounding)
        self._period = np.zeros(ndim)
        self._period_cells = np.zeros(ndim, dtype=np.int64)
        for d in self._periodic:
            self._period[d] = hi[d] - lo[d]
            cells = math.ceil(self._period[d] / eta_arr[d] - LATTICE_TOL)
            self._period_cells[d] = cells
            eta_arr[d] = self._period[d] / cells
        first_index = np.empty(ndim, dtype=np.int64)
        last_index = np.empty(ndim, dtype=np.int64)
        for d in range(ndim):
            if d in self._periodic:
                # one turn [a, a + P): its n lattice points k eta (k eta = a + P is the first again)
                first_index[d] = math.ceil(lo[d] / eta_arr[d] - LATTICE_TOL)
                last_index[d] = first_index[d] + self._period_cells[d] - 1
            elif scots_rounding:
                first_index[d], last_index[d] = _scots_range(lo[d], hi[d], eta_arr[d])
            else:
                first_index[d], last_index[d] = lattice_range(lo[d], hi[d], eta_arr[d])
            if last_index[d] < first_index[d]:
                raise InvalidSetError(
                    f"no multiple of eta={eta_arr[d]} lies in [{lo[d]}, {hi[d]}] (dimension {d}): "
                    "[D]_eta would be empty"
                )
        self._domain = union
        self._eta = eta_arr
        self._eta.setflags(write=False)
        self._first_index = first_index
        self._first_index.setflags(write=False)
        self._shape = tuple(int(v) for v in last_index - first_index + 1)
        self._scots_rounding = scots_rounding
        self._first = first_index * eta_arr
        self._first.setflags(write=False)
        strides = np.ones(ndim, dtype=np.int64)
        for d in range(ndim - 2, -1, -1):
            strides[d] = strides[d + 1] * self._shape[d + 1]
        self._strides = strides
        self._strides.setflags(write=False)
        magnitude = np.maximum(np.abs(self._first), np.abs(self._first + (np.asarray(self._shape) - 1) * eta_arr))
        too_fine = np.flatnonzero(eta_arr < FLOAT_RESOLUTION * magnitude)
        if too_fine.size:
            d = int(too_fine[0])
            raise InvalidSetError(
                f"eta={eta_arr[d]} is too fine for coordinates of magnitude {magnitude[d]:g} in dimension {d}: "
                f"a cell must span at least {1 / FLOAT_RESOLUTION:.3g} floating-point numbers "
                f"(eta >= {FLOAT_RESOLUTION:.3g} x |coordinate|), or motions within a cell are lost to rounding; "
                "shift the coordinates closer to 0 or use a coarser eta"
            )
        self._seam = np.zeros(ndim)
        for d in self._periodic:
            # P - n eta in exact arithmetic: the gap (> 0) or overlap (< 0) of the cells at the seam,
            # a few ulps; containing_cells and the construction's grid-point rounding account for it.
            seam = Fraction(float(hi[d])) - Fraction(float(lo[d])) - self._period_cells[d] * Fraction(eta_arr[d])
            self._seam[d] = abs(float(seam))
        self._period.setflags(write=False)
        self._period_cells.setflags(write=False)
        if math.prod(self._shape) >= 2**62:
            raise ModelSizeError(f"grid of shape {self._shape} has too many points to index")
        self._domain_mask: np.ndarray | None = None
        if union.n_boxes > 1:
            def mask_bytes(spacing: list[float]) -> float:
                return 3 * math.prod(max(1, b - a + 1) for a, b in
                                     (lattice_range(lo[d], hi[d], spacing[d]) for d in range(ndim)))

            check_memory(f"the domain mask of a grid of {math.prod(self._shape):,} cells", 3 * math.prod(self._shape),
                         spacing_name="eta", spacing=eta_arr.tolist(), estimate=mask_bytes)
            mask = union.cells(self, Reading.CENTRE)
            self._domain_mask = None if mask.all() else mask

    # -- basic geometry -------------------------------------------------------------
    @property
    def ndim(self) -> int:
        return len(self._shape)

    @property
    def eta(self) -> np.ndarray:
        """Spacing per dimension."""
        return self._eta

    @property
    def shape(self) -> tuple[int, ...]:
        return self._shape

    @property
    def n_cells(self) -> int:
        """Number of grid points of the bounding box (states outside D included)."""
        return math.prod(self._shape)

    @property
    def n_states(self) -> int:
        """Number of grid points in D: ``|[D]_eta|``."""
        if self._domain_mask is None:
            return self.n_cells
        return int(self._domain_mask.sum())

    @property
    def first_index(self) -> np.ndarray:
        """Lattice index ``k`` of the first grid point in each dimension (point = ``k * eta``)."""
        return self._first_index

    @property
    def first(self) -> np.ndarray:
        """Coordinates of the first grid point (SCOTS's ``lower_left``)."""
        return self._first

    @property
    def last(self) -> np.ndarray:
        """Coordinates of the last grid point (SCOTS's ``upper_right``)."""
        return self._first + (np.asarray(self._shape) - 1) * self._eta

    @property
    def strides(self) -> np.ndarray:
        """Flat-index strides (C order)."""
        return self._strides

    @property
    def domain(self) -> BoxUnion:
        return self._domain

    @property
    def domain_mask(self) -> np.ndarray | None:
        """Boolean array over :attr:`shape` of the grid points in D, or ``None`` when all are."""
        return self._domain_mask

    @property
    def scots_rounding(self) -> bool:
        return self._scots_rounding

    @property
    def periodic(self) -> tuple[int, ...]:
        """The periodic dimensions (sorted)."""
        return self._periodic

    @property
    def period(self) -> np.ndarray:
        """Period ``P`` per dimension (0 where the dimension is not periodic)."""
        return self._period

    @property
    def period_cells(self) -> np.ndarray:
        """Cells per turn (``shape[d]``) where dimension ``d`` is periodic, else 0: what kernels wrap by."""
        return self._period_cells

    @property
    def seam(self) -> np.ndarray:
        """``|P - n eta|`` per periodic dimension (0 elsewhere): how far apart, at most, the last
        cell's upper face and the first cell's lower face lie after one turn (a few ulps)."""
        return self._seam

    def nearest_turn(self, points: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """``points`` with each periodic coordinate moved by whole turns to lie within half a turn of
        ``reference`` (same shape): to compare an unwrapped successor with a box around a cell."""
        out = np.array(points, dtype=float, copy=True)
        for d in self._periodic:
            out[..., d] -= self._period[d] * np.round((out[..., d] - reference[..., d]) / self._period[d])
        return out

    def wrap(self, x: np.ndarray) -> np.ndarray:
        """States with their periodic coordinates reduced into ``[a, a + P)`` (the domain's turn),
        in floating point: for reading and drawing. The controller reduces exactly
        (:meth:`containing_cells`)."""
        out = np.array(x, dtype=float, copy=True)
        if not self._periodic:
            return out
        lo, _ = self._domain.bounding_box(self.ndim)
        for d in self._periodic:
            out[..., d] = lo[d] + np.mod(out[..., d] - lo[d], self._period[d])
        return out

    def axis(self, dim: int) -> np.ndarray:
        """Coordinates of the grid points along one dimension."""
        return self._first[dim] + np.arange(self._shape[dim]) * self._eta[dim]

    def lattice_axis(self, dim: int) -> np.ndarray:
        """Lattice indices ``k`` (point = ``k * eta``) along one dimension."""
        return self._first_index[dim] + np.arange(self._shape[dim])

    # -- index conversions ------------------------------------------------------------
    def multi_index(self, flat: int | np.ndarray) -> np.ndarray:
        """Multi-indices, shape ``(..., n)``, of flat indices."""
        flat_arr = np.asarray(flat, dtype=np.int64)
        return np.stack(np.unravel_index(flat_arr, self._shape), axis=-1)

    def flat_index(self, multi: Sequence[int] | np.ndarray) -> np.ndarray:
        """Flat indices of multi-indices (shape ``(..., n)``)."""
        m = np.asarray(multi, dtype=np.int64)
        return m @ self._strides

    def point(self, flat: int | np.ndarray) -> np.ndarray:
        """Coordinates of grid points given by flat index."""
        return self._first + self.multi_index(flat) * self._eta

    def points_of_multi(self, multi: np.ndarray) -> np.ndarray:
        return self._first + np.asarray(multi) * self._eta

    def all_points(self) -> np.ndarray:
        """Coordinates of every grid point of the bounding box, shape ``(n_cells, n)``."""
        return self.point(np.arange(self.n_cells))

    def in_domain(self, flat: np.ndarray) -> np.ndarray:
        flat = np.asarray(flat, dtype=np.int64)
        if self._domain_mask is None:
            return np.ones(flat.shape, dtype=bool)
        return self._domain_mask.ravel()[flat]

    def containing_cells(self, x: Sequence[float] | np.ndarray) -> np.ndarray:
        """Flat indices of the grid cells that contain ``x``, decided exactly.

        The cell of lattice index ``k`` is the closed box ``[(k - 1/2) eta, (k + 1/2) eta]``
        in real arithmetic, with ``eta`` the floating-point spacing: the cells tile the
        space with no gap, and the floating-point grid point is the rounding of ``k eta``.
        Membership is decided in exact rational arithmetic (``x`` and ``eta`` are
        floats, hence rationals), with no tolerance: a state ``1e-12`` outside a face is
        outside. Usually one cell; two or more when ``x`` lies exactly on a face. Cells
        outside D are left out; the result is empty when ``x`` is outside the grid.
        """
        xv = np.asarray(x, dtype=float)
        if xv.shape != (self.ndim,):
            raise InvalidSetError(f"expected a state of dimension {self.ndim}, got shape {xv.shape}")
        if not np.all(np.isfinite(xv)):
            raise InvalidSetError(f"a state must be finite, got {xv.tolist()}")
        axes = []
        for d in range(self.ndim):
            axes.append(self._containing_axis(d, float(xv[d])))
            if axes[-1].size == 0:
                return np.empty(0, dtype=np.int64)
        if all(axis.size == 1 for axis in axes):   # the usual case, one cell: no mesh (a closed loop asks each period)
            flat = int(sum(int(axis[0]) * int(stride) for axis, stride in zip(axes, self._strides)))
            inside = self._domain_mask is None or bool(self._domain_mask.ravel()[flat])
            return np.asarray([flat] if inside else [], dtype=np.int64)
        mesh = np.meshgrid(*axes, indexing="ij")
        multi = np.stack([m.ravel() for m in mesh], axis=1)
        flat = self.flat_index(multi)
        return flat[self.in_domain(flat)]

    def locate(self, points: np.ndarray) -> np.ndarray:
        """Vectorized :meth:`containing_cells` for the common case: per row of ``points`` (shape
        ``(N, n)``), the flat index of the one cell that holds it, -1 when it lies outside the grid
        or D, and -2 when it lies within :data:`QUICK_MARGIN` cells of a face (or at a seam): there
        :meth:`containing_cells` decides exactly (it may find two cells)."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != self.ndim:
            raise InvalidSetError(f"expected states of shape (N, {self.ndim}), got shape {pts.shape}")
        flat = np.zeros(pts.shape[0], dtype=np.int64)
        outside = ~np.all(np.isfinite(pts), axis=1)
        near = np.zeros(pts.shape[0], dtype=bool)
        for d in range(self.ndim):
            x = np.where(outside, 0.0, pts[:, d])
            eta = self._eta[d]
            if d in self._periodic:
                lower_face = (self._first_index[d] - 0.5) * eta
                turns = np.floor((x - lower_face) / self._period[d])
                near |= ~(np.abs(turns) * self._shape[d] < 2.0**30)
                x = x - turns * self._period[d]
            t = x / eta - self._first_index[d]
            far = ~(np.abs(t) < 2.0**30)
            t = np.where(far, 0.0, t)
            i = np.floor(t + 0.5)
            near |= (np.abs(t - i) > 0.5 - QUICK_MARGIN) | far
            inside = (i >= 0) & (i < self._shape[d])
            near |= (d in self._periodic) & ~inside
            outside |= ~inside
            flat += np.clip(i, 0, self._shape[d] - 1).astype(np.int64) * self._strides[d]
        if self._domain_mask is not None:
            outside |= ~self._domain_mask.reshape(-1)[flat]
        return np.where(near, -2, np.where(outside, -1, flat))

    def _containing_axis(self, d: int, x: float) -> np.ndarray:
        """Grid indices along ``d`` whose closed cells contain ``x`` exactly (at most two)."""
        quick = self._containing_quick(d, x)
        if quick is not None:
            return quick
        if d in self._periodic:
            return self._containing_periodic(d, x)
        eta = self._eta[d]
        t = x / eta - self._first_index[d]  # approximate index; the exact test below decides
        if not abs(t) < 2.0**62:  # far outside the grid (or beyond float range)
            return np.empty(0, dtype=np.int64)
        found = []
        for i in range(math.floor(t - 0.5) - 1, math.ceil(t + 0.5) + 2):
            if 0 <= i < self._shape[d] and _in_lattice_cell(x, int(self._first_index[d]) + i, eta):
                found.append(i)
        return np.asarray(found, dtype=np.int64)

    def _containing_quick(self, d: int, x: float) -> np.ndarray | None:
        """The one cell holding ``x`` along ``d`` when ``x`` is far from every face (more than
        :data:`QUICK_MARGIN` cells, far beyond the rounding of this float arithmetic); ``None``
        near a face (and at the seam), where the exact test decides."""
        eta = self._eta[d]
        if d in self._periodic:
            lower_face = (self._first_index[d] - 0.5) * eta
            period = self._period[d]
            turns = math.floor((x - lower_face) / period)
            if not abs(turns) * self._shape[d] < 2.0**30:   # the reduction loses under 2^-22 cells
                return None
            x = x - turns * period
        t = x / eta - self._first_index[d]
        if not abs(t) < 2.0**30:           # so t is off by under 2^-22 cells (grids are refused finer)
            return None
        i = math.floor(t + 0.5)
        if abs(t - i) > 0.5 - QUICK_MARGIN:
            return None
        if d in self._periodic and not 0 <= i < self._shape[d]:
            return None
        return np.asarray([i] if 0 <= i < self._shape[d] else [], dtype=np.int64)

    def _containing_periodic(self, d: int, x: float) -> np.ndarray:
        """:meth:`_containing_axis` on a turn: the cells holding ``x - m P`` for some integer ``m``,
        in exact arithmetic. The cells' span ``n eta`` misses ``P`` by :attr:`seam` (a few ulps):
        a point in that sliver lies in neither neighbouring cell, and gets both (the cells'
        radius in every construction includes the seam, see
        :func:`~symcontrol.abstraction.constructions.grid_point_rounding`)."""
        n = int(self._period_cells[d])
        k0 = int(self._first_index[d])
        eta = Fraction(float(self._eta[d]))
        lo, hi = self._domain.bounding_box(self.ndim)
        period = Fraction(float(hi[d])) - Fraction(float(lo[d]))
        lower_face = (k0 - Fraction(1, 2)) * eta
        turns = math.floor((Fraction(x) - lower_face) / period)
        found = set()
        for m in (turns - 1, turns, turns + 1):
            scaled = 2 * (Fraction(x) - m * period) / eta - 2 * k0   # 2 (position / eta - k0)
            base = math.floor(scaled / 2)
            for i in (base - 1, base, base + 1):
                if 0 <= i < n and 2 * i - 1 <= scaled <= 2 * i + 1:
                    found.add(i)
        if not found:  # in the seam's sliver: between the last cell and the first
            found = {0, n - 1}
        return np.asarray(sorted(found), dtype=np.int64)

    # -- cell geometry: what regions read (see symcontrol.space.region) ------------------------
    def cell_mask(self, region, relation, *, grow: Sequence[float] | None = None) -> np.ndarray:
        """Deprecated: ``region.cells(grid, reading, grow)`` (:meth:`symcontrol.space.region.Region.cells`)."""
        warnings.warn("Grid.cell_mask(region, relation) is deprecated and will be removed: use "
                      "region.cells(grid, Reading(relation), grow) (symcontrol.space.region.Reading)",
                      DeprecationWarning, stacklevel=2)
        return as_region(region).cells(self, as_reading(relation), grow)

    def half_widths(self, grow: Sequence[float] | None) -> np.ndarray:
        """Half-widths of the cells in grid spacings, per dimension: 0.5, plus ``grow / eta`` (a cell
        grown by a measurement error ``grow``)."""
        if grow is None:
            return np.full(self.ndim, 0.5)
        g = np.broadcast_to(np.asarray(grow, dtype=float), (self.ndim,))
        if np.any(~np.isfinite(g)) or np.any(g < 0):
            raise InvalidSetError(f"cell growth must be finite and >= 0, got {g.tolist()}")
        return 0.5 + g / self._eta

    def axis_cells(self, d: int, lo: float, hi: float, reading: Reading, half: float) -> np.ndarray:
        """Boolean array over axis ``d``: the cells (of half-width ``half`` spacings) that stand in
        ``reading`` to the interval ``[lo, hi]``, exactly in lattice units (bounds within
        :data:`~symcontrol.space.sets.LATTICE_TOL` of a face or point count as on it). On a periodic
        axis the interval is read modulo the period (its copies whole turns away)."""
        if d in self._periodic:
            return self._periodic_axis_cells(d, lo, hi, reading, half)
        return self._line_axis_cells(d, lo, hi, reading, half)

    def _periodic_axis_cells(self, d: int, lo: float, hi: float, reading: Reading, half: float) -> np.ndarray:
        """:meth:`_line_axis_cells` on a turn: the set ``[lo, hi]`` read modulo ``P`` (its copies
        shifted by whole turns); a set at least a turn wide holds every cell."""
        period = self._period[d]
        if hi - lo >= period - LATTICE_TOL * self._eta[d]:
            return np.ones(self._shape[d], dtype=bool)
        axis = self.axis(d)
        reach = half * self._eta[d]
        # the turns m for which [lo - m P, hi - m P] can meet a cell
        first_turn = math.floor((lo - axis[-1] - reach) / period)
        last_turn = math.ceil((hi - axis[0] + reach) / period)
        mask = np.zeros(self._shape[d], dtype=bool)
        for m in range(first_turn, last_turn + 1):
            mask |= self._line_axis_cells(d, lo - m * period, hi - m * period, reading, half)
        return mask

    def _line_axis_cells(self, d: int, lo: float, hi: float, reading: Reading, half: float) -> np.ndarray:
        if reading.scots:
            # SCOTS v0.2 examples compare floating coordinates directly.
            x = self.axis(d)
            radius = self._eta[d] / 2.0
            if reading == Reading.SCOTS_INNER:
                return (lo <= x - radius) & (x + radius <= hi)
            slack = radius + SCOTS_OBSTACLE_SLACK
            return ((lo - slack) <= x) & (x <= (hi + slack))
        k = self.lattice_axis(d).astype(float)
        lo_u = lo / self._eta[d]
        hi_u = hi / self._eta[d]
        if reading == Reading.INNER:
            return (k - half >= lo_u - LATTICE_TOL) & (k + half <= hi_u + LATTICE_TOL)
        if reading == Reading.OUTER:
            return (k + half >= lo_u - LATTICE_TOL) & (k - half <= hi_u + LATTICE_TOL)
        return (k >= lo_u - LATTICE_TOL) & (k <= hi_u + LATTICE_TOL)   # Reading.CENTRE

    def seam_copies(self, centres: np.ndarray, half: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """For cells read in the domain's turn: the copies a whole turn away of the cells (centres
        ``centres``, half-widths ``half`` in coordinates) that reach across the seam of a periodic
        dimension. A cell across the seam holds points of both ends of the turn, so a region read on
        points of the turn must decide it on each copy too -- along every combination of the
        periodic axes it crosses. Yields ``(rows, moved_centres)``: the rows of ``centres`` concerned
        and their centres shifted by whole turns."""
        if not self._periodic:
            return
        turn_lo, _ = self._domain.bounding_box(self.ndim)
        shifts = []
        for d in self._periodic:
            below = centres[:, d] - half[d] < turn_lo[d]
            above = centres[:, d] + half[d] > turn_lo[d] + self._period[d]
            shifts.append((d, np.where(below, self._period[d], np.where(above, -self._period[d], 0.0))))
        crossing = np.zeros(centres.shape[0], dtype=bool)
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
                yield rows, moved[rows]

    # -- files ----------------------------------------------------------------------------------
    def record(self) -> dict:
        """The grid as JSON-ready data: how to rebuild it, and what it must then be."""
        return {"domain": self._domain.record(), "eta": self._eta.tolist(), "scots_rounding": self._scots_rounding,
                "periodic": list(self._periodic), "shape": list(self._shape),
                "first_index": self._first_index.tolist()}

    @classmethod
    def from_record(cls, data: dict) -> "Grid":
        """The grid a :meth:`record` describes; a :class:`~symcontrol.core.errors.FileFormatError` when the
        grid rebuilt from it is not the one recorded."""
        grid = cls(region_from_record(data["domain"]), data["eta"], scots_rounding=data["scots_rounding"],
                   periodic=data["periodic"])
        if list(grid.shape) != data["shape"] or grid.first_index.tolist() != data["first_index"] \
                or grid.eta.tolist() != data["eta"]:
            raise FileFormatError(f"the grid rebuilt from the file ({grid!r}) is not the grid saved "
                                  f"(shape {data['shape']}, first index {data['first_index']}, eta {data['eta']})")
        return grid

    def __repr__(self) -> str:
        periodic = f", periodic={self._periodic}" if self._periodic else ""
        return f"Grid(shape={self._shape}, eta={self._eta.tolist()}, first={self._first.tolist()}{periodic})"


def _periodic_dims(periodic, ndim: int, union: BoxUnion, lo: np.ndarray, hi: np.ndarray,
                   scots_rounding: bool) -> tuple[int, ...]:
    """The periodic dimensions, checked: distinct indices of the state, each spanned by every box
    of D (one turn ``[a, a + P]``, the same in every box)."""
    if isinstance(periodic, (int, np.integer)) and not isinstance(periodic, bool):
        periodic = (periodic,)
    try:
        dims = [operator.index(d) for d in periodic]
    except TypeError:
        raise InvalidSetError(f"periodic must be a sequence of dimension indices, got {show(periodic)}") from None
    for d in dims:
        if not 0 <= d < ndim:
            raise InvalidSetError(f"periodic dimension {d} is not a dimension of the {ndim}-dimensional state")
    if len(set(dims)) != len(dims):
        raise InvalidSetError(f"periodic dimensions must be distinct, got {list(dims)}")
    if dims and scots_rounding:
        raise InvalidSetError("SCOTS v0.2 has no periodic dimensions: use the exact cover (profile=None) "
                              f"with periodic={list(dims)}")
    for d in dims:
        for b in union:
            b_lo, b_hi = b.bounds_in(ndim)
            if b_lo[d] != lo[d] or b_hi[d] != hi[d]:
                raise InvalidSetError(
                    f"periodic dimension {d}: every box of D must span the same turn [{lo[d]}, {hi[d]}], "
                    f"{b!r} spans [{b_lo[d]}, {b_hi[d]}]")
        if not hi[d] > lo[d]:
            raise InvalidSetError(f"periodic dimension {d}: the domain's extent [{lo[d]}, {hi[d]}] must be one "
                                  "turn of positive length (its period)")
    return tuple(sorted(dims))


def _scots_range(lower: float, upper: float, eta: float) -> tuple[int, int]:
    """First and last lattice index as SCOTS v0.2's UniformGrid computes them:
    ``llround(|lb|/eta + sign(lb) (0.5 - eta/1e10))`` and ``llround(|ub|/eta - sign(ub) (0.5 - eta/1e10))``
    (``delta = eta/1e10`` is SCOTS's rounding heuristic, in the units of eta as SCOTS writes it)."""
    delta = eta / 1e10
    sign_l = 1 if lower > 0 else (-1 if lower < 0 else 0)
    no_l = int(_llround(abs(lower) / eta + sign_l * (0.5 - delta)))
    sign_u = 1 if upper > 0 else (-1 if upper < 0 else 0)
    no_u = int(_llround(abs(upper) / eta - sign_u * (0.5 - delta)))
    return sign_l * no_l, sign_u * no_u


def _llround(value: float) -> int:
    """C's llround: round half away from zero."""
    return int(math.floor(value + 0.5)) if value >= 0 else -int(math.floor(-value + 0.5))


def _in_lattice_cell(x: float, k: int, eta: float) -> bool:
    """Whether ``(k - 1/2) eta <= x <= (k + 1/2) eta`` in exact arithmetic."""
    scaled = 2 * Fraction(x) / Fraction(eta)  # exact: floats are dyadic rationals
    return 2 * k - 1 <= scaled <= 2 * k + 1
