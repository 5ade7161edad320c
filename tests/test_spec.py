"""Specifications on the grid: semantics, measurement error, validation."""

from __future__ import annotations

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.specs.spec import ReachAvoid, Safety
from symcontrol.synthesis.solve import synthesize

GRID = sc.Grid(sc.Box([0], [10]), 1.0)     # cells [k - 0.5, k + 0.5]


def test_semantics_of_target_and_obstacles():
    spec = ReachAvoid(sc.Box([4.5], [6.5]), obstacles=sc.Box([7.8], [8.2]))
    guaranteed = spec.cells(GRID, "guaranteed")
    close = spec.cells(GRID, "epsilon-close")
    assert np.flatnonzero(guaranteed.target).tolist() == [5, 6]
    assert np.flatnonzero(close.target).tolist() == [5, 6]
    assert np.flatnonzero(~guaranteed.safe).tolist() == [8]      # cells 7.5..8.5 touches [7.8, 8.2]
    assert np.flatnonzero(~close.safe).tolist() == [8]
    wide = ReachAvoid(sc.Box([4.4], [6.6]), obstacles=sc.Box([7.3], [7.6]))
    assert np.flatnonzero(wide.cells(GRID, "guaranteed").target).tolist() == [5, 6]
    assert np.flatnonzero(~wide.cells(GRID, "guaranteed").safe).tolist() == [7, 8]
    assert np.flatnonzero(~wide.cells(GRID, "epsilon-close").safe).tolist() == []


def test_measurement_error_grows_the_cells():
    """With z = 0.4 a state measured in cell 6 may be at 6.9: cell 6 touches the obstacle [6.6, 7]."""
    spec = Safety(obstacles=sc.Box([6.6], [7.0]))
    assert spec.cells(GRID, "guaranteed").safe[6]
    assert not spec.cells(GRID, "guaranteed", measurement_error=[0.4]).safe[6]
    target = ReachAvoid(sc.Box([4.5], [5.5]))
    assert target.cells(GRID, "guaranteed").target[5]
    assert not target.cells(GRID, "guaranteed", measurement_error=[0.1]).target.any()


def test_synthesis_uses_the_models_measurement_error():
    system = sc.ControlSystem(lambda x, u: u, 1, 1, input_set=sc.Box([-1], [1]),
                              flow=lambda x, u, t: x + u * t, translation_invariant=(0,))
    stay = sc.GrowthBound(lambda r0, u, t: np.broadcast_to(r0, (u.shape[0], 1)))
    inputs = np.array([[-1.0], [0.0], [1.0]])
    spec = Safety(obstacles=sc.Box([6.6], [7.0]))
    exact = sc.SymbolicModel.growth_bound(system, stay, sc.Box([0], [10]), eta=1.0, inputs=inputs, tau=1.0)
    noisy = sc.SymbolicModel.growth_bound(system, stay, sc.Box([0], [10]), eta=1.0, inputs=inputs, tau=1.0, measurement_error=0.4)
    assert synthesize(exact, spec).winning[6]
    assert not synthesize(noisy, spec).winning[6]


def test_reach_with_only_target_states_is_realizable():
    multi = GRID.multi_index(np.arange(GRID.n_cells))[:, None, :]
    model = sc.SymbolicModel.from_boxes(GRID, np.zeros((1, 1)), multi, multi)
    res = synthesize(model, ReachAvoid(sc.Box([-0.5], [10.5])))
    assert res.status == "realizable" and res.n_winning == 0
    assert res.statistics["n_winning_in_target"] == GRID.n_cells


def test_bad_specifications_are_rejected_clearly():
    with pytest.raises(sc.SpecificationError, match="needs a target set"):
        ReachAvoid(None)
    multi = GRID.multi_index(np.arange(GRID.n_cells))[:, None, :]
    model = sc.SymbolicModel.from_boxes(GRID, np.zeros((1, 1)), multi, multi)
    with pytest.raises(sc.SpecificationError, match="semantics must be one of"):
        synthesize(model, ReachAvoid(sc.Box([1], [2])), semantics="strict")
    with pytest.raises(sc.InvalidSetError, match="one value per dimension"):
        sc.Grid(sc.Box([0, 0], [1, 1]), [0.1, 0.2, 0.3])


def test_synthesize_needs_a_model_and_a_specification():
    multi = GRID.multi_index(np.arange(GRID.n_cells))[:, None, :]
    model = sc.SymbolicModel.from_boxes(GRID, np.zeros((1, 1)), multi, multi)
    with pytest.raises(sc.ArgumentTypeError, match="needs a specification"):
        synthesize(model, sc.Box([1], [2]))
    with pytest.raises(sc.ArgumentTypeError, match="needs a SymbolicModel"):
        synthesize(GRID, ReachAvoid(sc.Box([1], [2])))


def test_safety_without_a_safe_set_keeps_the_state_inside_the_domain():
    """Safety() means 'stay in D': under guaranteed semantics the cells sticking out of D are not safe,
    exactly as Safety(safe=D) reads them; under epsilon-close semantics every grid point in D is."""
    grid = sc.Grid(sc.Box([0.0], [1.0]), 0.25)          # cells centred 0, 0.25, ..., 1: the two end cells stick out
    bare = Safety().cells(grid)
    assert bare.safe.tolist() == [False, True, True, True, False]
    assert np.array_equal(bare.safe, Safety(safe=grid.domain).cells(grid).safe)
    assert Safety().cells(grid, "epsilon-close").safe.all()


def test_inequality_targets_take_inner_cells_and_obstacles_outer_ones():
    """A target {x : x^2 + y^2 <= 1} holds the cells inside the disc only (interval arithmetic over
    each cell, checked by sampling); as an obstacle it removes every cell that touches the disc."""
    import symcontrol as sc

    grid = sc.Grid(sc.Box([-2, -2], [2, 2]), 0.25)
    disc = sc.Inequality.from_expression("x * x + y * y - 1", ["x", "y"])
    target = sc.Reach(disc).cells(grid).target
    safe = sc.Safety(obstacles=disc).cells(grid).safe
    rng = np.random.default_rng(0)
    lattice = grid.first_index + grid.multi_index(np.arange(grid.n_cells))
    for _ in range(30):
        points = (lattice + rng.uniform(-0.5, 0.5, lattice.shape)) * grid.eta
        inside = (points ** 2).sum(axis=1) <= 1
        assert np.all(inside[target]) and not np.any(inside[safe])
    assert 20 < target.sum() < 64 and safe.sum() > 120     # D's own boundary cells are not safe either


def test_an_intersection_decides_its_inequalities_only_where_its_boxes_leave_them_open():
    """Deciding the inequality only inside the box part gives the Kleene conjunction of the full
    readings, cell for cell."""
    import symcontrol as sc
    from symcontrol.space.region import Truth
    from symcontrol.space.regions import Intersection

    grid = sc.Grid(sc.Box([-2, -2], [2, 2]), 0.2)
    box = sc.Box([-1.05, -0.3], [1.3, 1.5])
    disc = sc.Inequality.from_expression("x * x + y * y - 1", ["x", "y"])
    got = Intersection(disc, box).cell_truth(grid)
    a, b = box.cell_truth(grid), disc.cell_truth(grid)
    expected = np.where((a == 0) | (b == 0), 0, np.where((a == 1) & (b == 1), 1, Truth.BORDER))
    assert np.array_equal(got, expected) and (got == 1).sum() > 10 and (got == Truth.BORDER).sum() > 10
