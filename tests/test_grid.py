"""The grid [D]_eta, its cells, and the relations that turn sets into cells."""

from __future__ import annotations

import itertools
import math

import numpy as np

from symcontrol.space.region import Reading
from symcontrol.space.sets import as_region
import pytest

from symcontrol import Box, BoxUnion, Grid, InvalidSetError
from symcontrol.systems import vehicle


def test_paper_grid_sizes():
    """|[D]_eta| for D = [0,10]^2 x [-pi,pi]: 51*51*31 at 0.2 and 201*201*125 at 0.05."""
    assert Grid(vehicle.PAPER_DOMAIN, 0.2).n_states == 51 * 51 * 31
    grid = Grid(vehicle.PAPER_DOMAIN, 0.05)
    assert grid.shape == (201, 201, 125)
    assert grid.n_states == 5_050_125
    assert grid.axis(2)[0] == pytest.approx(-3.1) and grid.axis(2)[-1] == pytest.approx(3.1)


def test_scots_grid_matches_scots():
    """SCOTS v0.2: first grid point sign*llround(|lb|/eta + sign/2)*eta, points first + i*eta."""
    grid = Grid(vehicle.SCOTS_DOMAIN, 0.2, scots_rounding=True)
    assert grid.shape == (51, 51, 35) and grid.n_cells == 91_035
    assert grid.first[2] == -17 * 0.2 == -3.4000000000000004
    assert grid.last[2] == -3.4000000000000004 + 34 * 0.2


@pytest.mark.parametrize("lower, upper, first, last", [
    # SCOTS: llround(|lb|/eta + sign*(0.5 - eta/1e10)); for lb = 0.2 that is llround(1.49999999998) = 1, so the
    # bounds that are exact multiples of eta are grid points: 0.2, 0.4, ..., 1.0 (5 points, as SCOTS prints).
    (0.2, 1.0, 0.2, 1.0),
    (-1.0, -0.2, -1.0, -0.2),
    (-0.2, 1.0, -0.2, 1.0),
    (0.1, 0.9, 0.2, 0.8),          # not multiples: the inner points, as without the heuristic
])
def test_scots_rounding_keeps_exact_multiples(lower, upper, first, last):
    grid = Grid(Box([lower], [upper]), 0.2, scots_rounding=True)
    assert grid.first[0] == pytest.approx(first) and grid.last[0] == pytest.approx(last)
    assert grid.shape == (round((last - first) / 0.2) + 1,)


def test_index_round_trip():
    grid = Grid(Box([0, -1, 2], [1, 1, 3]), [0.25, 0.5, 0.2])
    flat = np.arange(grid.n_cells)
    assert np.array_equal(grid.flat_index(grid.multi_index(flat)), flat)
    pts = grid.point(flat)
    assert np.allclose(pts[1] - pts[0], [0, 0, 0.2])


def cell_corners(grid, flat):
    c = grid.point(flat)
    half = grid.eta / 2
    return np.array([c + np.array(s) * half for s in itertools.product((-1, 1), repeat=grid.ndim)])


def test_cell_relations_against_definitions():
    grid = Grid(Box([0, 0], [2, 2]), 0.25)
    region = Box([0.3, 0.55], [1.37, 1.125])
    inside = as_region(region).cells(grid, Reading.INNER).ravel()
    touching = as_region(region).cells(grid, Reading.OUTER).ravel()
    centre = as_region(region).cells(grid, Reading.CENTRE).ravel()
    lo, hi = np.array(region.lower), np.array(region.upper)
    for flat in range(grid.n_cells):
        corners = cell_corners(grid, flat)
        cmin, cmax = corners.min(axis=0), corners.max(axis=0)
        assert inside[flat] == bool(np.all(cmin >= lo - 1e-12) and np.all(cmax <= hi + 1e-12))
        assert touching[flat] == bool(np.all(cmax >= lo - 1e-12) and np.all(cmin <= hi + 1e-12))
        assert centre[flat] == bool(region.contains(grid.point(flat)))


def test_cells_on_decimal_boundaries_count_as_inside():
    """W = [9, 9.5] x [0, 0.5] at eta = 0.2: cells [9.1,9.3], [9.3,9.5] and [0.1,0.3], [0.3,0.5] lie in W."""
    grid = Grid(Box([0, 0], [10, 10]), 0.2)
    mask = as_region(vehicle.TARGET).cells(grid, Reading.INNER)
    assert mask.sum() == 4
    assert set(map(tuple, np.round(grid.point(np.flatnonzero(mask.ravel())), 9))) == {
        (9.2, 0.2), (9.2, 0.4), (9.4, 0.2), (9.4, 0.4)}


def test_inside_is_exact_for_unions():
    """A cell covered only by two adjacent boxes together is inside their union."""
    grid = Grid(Box([0], [2]), 0.5)
    union = BoxUnion([Box([-0.25], [1.1]), Box([0.9], [2.25])])
    assert as_region(union).cells(grid, Reading.INNER).all()
    assert not as_region(Box([0], [2])).cells(grid, Reading.INNER)[[0, -1]].any()   # edge cells stick out of [0, 2]
    gap = BoxUnion([Box([-0.25], [0.9]), Box([1.1], [2.25])])
    assert as_region(gap).cells(grid, Reading.INNER).tolist() == [True, True, False, True, True]


def test_union_domain_masks_grid_points():
    D = BoxUnion([Box([0, 0], [1, 1]), Box([1, 0], [2, 0.5])])
    grid = Grid(D, 0.5)
    assert grid.shape == (5, 3)
    mask = grid.domain_mask
    pts = grid.all_points()
    assert np.array_equal(mask.ravel(), D.contains(pts))
    assert grid.n_states == int(D.contains(pts).sum())


def test_containing_cells():
    grid = Grid(Box([0, 0], [1, 1]), 0.5)
    assert grid.containing_cells([0.1, 0.2]).tolist() == [0]
    on_face = grid.containing_cells([0.25, 0.1])
    assert sorted(on_face.tolist()) == [0, 3]
    corner = grid.containing_cells([0.75, 0.75])
    assert len(corner) == 4
    assert grid.containing_cells([5.0, 5.0]).size == 0


def test_grid_rejects_empty_quantization():
    with pytest.raises(InvalidSetError, match="no multiple of eta"):
        Grid(Box([0.05], [0.15]), 0.2)
    with pytest.raises(InvalidSetError, match="positive"):
        Grid(Box([0], [1]), 0.0)


def test_grid_coordinates_are_bitwise_first_plus_i_eta():
    grid = Grid(vehicle.PAPER_DOMAIN, 0.05)
    k0 = math.ceil(-math.pi / 0.05)
    assert grid.first_index[2] == k0
    assert grid.axis(2)[7] == k0 * 0.05 + 7 * 0.05


@pytest.mark.parametrize("delta", [1e-12, 1e-11, 1e-10, 1e-9, 1e-8])
def test_containing_cells_is_exact_near_faces(delta):
    """No tolerance: a state delta outside a face is outside the cell; exactly on the face it is in both.
    The faces are the exact lattice faces (k +- 1/2) eta, checked here with fractions."""
    from fractions import Fraction

    grid = Grid(Box([0, 0], [10, 10]), 0.2)
    for k in (3, 17, 42):
        face = float(Fraction(2 * k + 1, 2) * Fraction(0.2))      # nearest float to the face of cell k
        below, above = face - delta, face + delta
        assert grid.containing_cells([below, 5.0]).tolist() == [k * grid.shape[1] + 25]
        assert grid.containing_cells([above, 5.0]).tolist() == [(k + 1) * grid.shape[1] + 25]
    exact = 0.5  # 0.5 = 2.5 * 0.2 is not exact in floats: decide by the rational value
    inside = [int(i) // grid.shape[1] for i in grid.containing_cells([exact, 5.0])]
    for i in inside:
        assert abs(Fraction(exact) - i * Fraction(0.2)) <= Fraction(0.2) / 2
