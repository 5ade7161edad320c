"""The region protocol: every region type answers for points, cells and files, soundly.

Ground truth is the region's own ``contains`` on many points of each closed cell (its corners,
its faces' midpoints and random points), read in the grid's turn: a cell may be called inside
only if every sampled point is in the region, outside only if none is.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.space.region import Reading, Region, Truth, region_from_record
from symcontrol.specs.semantics import Role, Semantics, read, truth

PI = math.pi


def regions():
    disc = sc.Inequality.from_expression("x ** 2 + y ** 2 - 1.2", ["x", "y"])
    band = sc.Inequality.from_expression("sin(y) - 0.3", ["x", "y"])          # periodic in y
    joint = sc.BoxUnion([sc.Box([-1.0, -1.0], [0.05, 1.0]), sc.Box([0.05, -1.0], [1.0, 1.0])])
    return {
        "box": sc.Box([-0.7, -2.0], [0.9, 0.4]),
        "cylinder": sc.Box([0.3], [1.4], dims=(0,)),
        "union with a cell covered jointly": joint,
        "disc": disc,
        "band": band,
        "intersection": sc.Intersection(sc.Box([-2.0, -1.0], [0.5, 3.0]), disc),
        "nested intersection": sc.Intersection(sc.Intersection(band, sc.Box([-1.0], [1.0], dims=(0,))), joint),
    }


def grids():
    return {"line": sc.Grid(sc.Box([-2.0, -2.0], [2.0, 2.0]), 0.25),
            "periodic": sc.Grid(sc.Box([-2.0, -PI], [2.0, PI]), 0.3, periodic=[1])}


def cell_points(grid, flat, count, rng):
    """Points of each closed cell: corners, face midpoints and random points (shape (cells, k, n))."""
    centres = grid.point(flat)
    half = grid.eta / 2
    unit = np.stack(np.meshgrid(*[[-1.0, 0.0, 1.0]] * grid.ndim, indexing="ij"), axis=-1).reshape(-1, grid.ndim)
    random = rng.uniform(-1.0, 1.0, size=(count, grid.ndim))
    offsets = np.concatenate([unit, random]) * half
    return centres[:, None, :] + offsets[None, :, :]


@pytest.mark.parametrize("grid_name", list(grids()))
@pytest.mark.parametrize("name", list(regions()))
def test_cell_truth_is_sound_against_the_points_of_each_cell(grid_name, name):
    grid, region = grids()[grid_name], regions()[name]
    truth = region.cell_truth(grid)
    assert truth.dtype == np.int8 and truth.shape == (grid.n_cells,)
    flat = np.arange(grid.n_cells)
    pts = cell_points(grid, flat, 40, np.random.default_rng(1))
    wrapped = grid.wrap(pts.reshape(-1, grid.ndim))          # read in the turn, as the grid reads states
    inside = region.contains(wrapped, grid.period).reshape(grid.n_cells, -1)
    assert inside[truth == Truth.INSIDE].all()
    assert not inside[truth == Truth.OUTSIDE].any()
    # every kind of answer occurs, so the check has teeth
    assert (truth == Truth.INSIDE).any() and (truth == Truth.OUTSIDE).any()


@pytest.mark.parametrize("grid_name", list(grids()))
@pytest.mark.parametrize("name", list(regions()))
def test_readings_follow_from_the_truth_and_the_grid_points(grid_name, name):
    grid, region = grids()[grid_name], regions()[name]
    truth = region.cell_truth(grid).reshape(grid.shape)
    assert np.array_equal(region.cells(grid, Reading.INNER), truth == Truth.INSIDE)
    assert np.array_equal(region.cells(grid, Reading.OUTER), truth != Truth.OUTSIDE)
    centre = region.contains(grid.all_points(), grid.period).reshape(grid.shape)
    if region.as_boxes() is None:        # boxes decide centres in lattice units: the same up to LATTICE_TOL
        assert np.array_equal(region.cells(grid, Reading.CENTRE), centre)


def test_a_jointly_covered_cell_is_inside_the_union_and_no_single_box_says_so():
    grid = grids()["line"]
    union = regions()["union with a cell covered jointly"]
    joint = union.cells(grid, Reading.INNER) & ~union.boxes[0].cells(grid, Reading.INNER) \
        & ~union.boxes[1].cells(grid, Reading.INNER)
    assert joint.any()
    centres = grid.all_points()[joint.reshape(-1)]
    assert np.allclose(centres[:, 0], 0.0)               # the cells across x = 0.05


@pytest.mark.parametrize("name", list(regions()))
def test_records_round_trip_to_a_region_that_decides_the_same_cells(name):
    region = regions()[name]
    again = region_from_record(region.record())
    assert isinstance(again, Region) and type(again) is type(region)
    grid = grids()["periodic"]
    assert np.array_equal(again.cell_truth(grid), region.cell_truth(grid))


def test_a_python_function_region_cannot_be_written_and_an_unknown_record_cannot_be_read():
    with pytest.raises(sc.SpecificationError, match="a Python function g\\(x\\) <= 0, which a file cannot hold"):
        sc.Inequality(lambda x: x[0], 1).record()
    with pytest.raises(sc.FileFormatError, match="unknown region"):
        region_from_record({"ellipse": [1, 2]})


def test_scots_rules_read_boxes_only():
    grid = grids()["line"]
    box, disc = regions()["box"], regions()["disc"]
    scots = read(box, grid, Semantics.SCOTS, Role.AVOID)
    exact = read(box, grid, Semantics.GUARANTEED, Role.AVOID)
    assert np.array_equal(scots, exact)          # equal up to SCOTS's 1e-10 slack on this grid
    with pytest.raises(sc.SpecificationError, match="not by SCOTS v0.2's floating-point rule"):
        read(disc, grid, Semantics.SCOTS, Role.AVOID)
    with pytest.raises(sc.SpecificationError, match="not by SCOTS v0.2's floating-point rule"):
        sc.ReachAvoid(box, obstacles=disc).cells(grid, Semantics.SCOTS)


def test_regions_say_when_they_are_not_of_the_state_space():
    for region in (sc.Box([0, 0, 0], [1, 1, 1]), sc.BoxUnion([sc.Box([0], [1], dims=(2,))]),
                   sc.Inequality(lambda x: x[0], 3), sc.Intersection(sc.Box([0], [1]), sc.Inequality(lambda x: x[0], 3))):
        with pytest.raises(sc.InvalidSetError):
            region.check_dimension(2)
        region.check_dimension(3)


def test_outlines_for_figures_hold_the_region():
    lower, upper = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    grid = grids()["line"]
    for name, region in regions().items():
        outline = region.projected_boxes(lower, upper, (0, 1))
        if outline is None:
            assert region.as_boxes() is None and name in ("disc", "band")
            continue
        pts = grid.all_points()
        assert not (region.contains(pts) & ~outline.contains(pts)).any(), name


@pytest.mark.parametrize("name", ["box", "inequality"])
def test_an_unknown_reading_names_the_readings(name):
    region = {"box": sc.Box([0], [1]), "inequality": sc.Inequality(lambda x: x[0] - 1.0, 1)}[name]
    with pytest.raises(sc.InvalidSetError, match=r"'insde' is not a way to read a region.*'inside', 'touching'"):
        region.cells(sc.Grid(sc.Box([0], [2]), 1.0), "insde")


def test_an_epsilon_close_label_is_read_across_the_seam_like_a_target():
    """A mission label and a target of the same box, on a grid periodic in y, stand for the same cells:
    the grid points whose y, read modulo 2 pi, lies in [3.0, 3.5] (the box runs past pi)."""
    grid = grids()["periodic"]
    box = sc.Box([3.0], [3.5], dims=(1,))
    y = grid.all_points()[:, 1]
    by_hand = np.mod(y - 3.0, 2 * PI) <= 0.5
    assert by_hand.any() and (y < 0)[by_hand].any()         # some of them only across the seam
    label = truth(box, grid, Semantics.EPSILON_CLOSE)
    assert np.array_equal(label == Truth.INSIDE, by_hand) and set(np.unique(label)) <= {Truth.INSIDE, Truth.OUTSIDE}
    assert np.array_equal(read(box, grid, Semantics.EPSILON_CLOSE, Role.KEEP).reshape(-1), by_hand)
