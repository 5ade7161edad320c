"""Refinement: the concrete controller and the rule 'winning cell of least value'."""

from __future__ import annotations

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.simulation import simulate
from symcontrol.spec import Reach, ReachAndStay
from symcontrol.synthesis import synthesize
from symcontrol.systems import vehicle


def line_model():
    """States 0..4 on a line, input 0 moves right by one cell, input 1 stays."""
    grid = sc.Grid(sc.Box([0], [4]), 1.0)
    idx = np.arange(5)[:, None, None]
    lower = np.concatenate([idx + 1, idx], axis=1)
    return sc.SymbolicModel.from_boxes(grid, np.array([[1.0], [0.0]]), lower, lower)


def test_least_value_cell_is_chosen_on_a_face():
    res = synthesize(line_model(), Reach(sc.Box([4], [4])), semantics="epsilon-close")
    ctrl = res.concrete_controller()
    decision = ctrl.decide(np.array([2.5]))        # on the face between cells 2 (value 2) and 3 (value 1)
    assert decision.abstract_state == 3 and decision.value == 1
    assert ctrl.decide(np.array([2.4])).abstract_state == 2
    assert ctrl.decide(np.array([4.2])).in_target


def test_states_outside_the_winning_set_raise():
    res = synthesize(line_model(), Reach(sc.Box([4], [4])), semantics="epsilon-close")
    ctrl = res.concrete_controller()
    with pytest.raises(sc.ControllerDomainError, match="not in the cell of any winning"):
        ctrl(np.array([7.0]))
    with pytest.raises(sc.ControllerDomainError, match="needs no input"):
        ctrl(np.array([4.0]))


def test_admissible_inputs_contain_the_chosen_one(exact_model):
    res = synthesize(exact_model, ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    ctrl = res.concrete_controller()
    rng = np.random.default_rng(0)
    for s in rng.choice(np.flatnonzero(res.winning), size=30, replace=False):
        admissible = ctrl.admissible_inputs(s)
        assert res.control[s] in admissible


@pytest.fixture(scope="module")
def stay_result(exact_model):
    return synthesize(exact_model, ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))


def test_closed_loop_refinement_reaches_and_stays(stay_result):
    """From random winning states -- half of them exactly on cell faces -- the real vehicle (closed-form
    flow) reaches W, never touches an obstacle at a sampling instant, and stays in W; the abstract value
    never increases and strictly decreases until the stay set is reached."""
    res = stay_result
    grid = res.model.grid
    rng = np.random.default_rng(7)
    starts = rng.choice(np.flatnonzero(res.winning & ~res.stay), size=12, replace=False)
    system = vehicle.system()
    for k, s in enumerate(starts):
        x0 = grid.point(s) + grid.eta / 2 * rng.uniform(-1, 1, size=3)
        if k % 2:
            x0[k % 3] = grid.point(s)[k % 3] + grid.eta[k % 3] / 2      # exactly on a face
        traj = simulate(system, res.concrete_controller(), x0, max_steps=2000,
                        target=vehicle.TARGET, steps_after_arrival=30)
        assert traj.status == "stayed-after-arrival" and traj.arrival_index is not None
        assert not traj.collides(vehicle.OBSTACLES)
        assert traj.inside(vehicle.TARGET)[traj.arrival_index:].all()
        values = traj.values[: traj.n_steps]
        stays = res.stay[traj.abstract_states[: traj.n_steps]]
        assert np.all(np.diff(values) <= 0)
        assert np.all(np.diff(values)[~stays[:-1]] < 0)


def test_stationary_refinement_on_a_face_stays_in_w(stay_result):
    """A state on the face between two target cells: the stationary input keeps it there, and the
    least-value rule keeps choosing a winning target cell."""
    res = stay_result
    grid = res.model.grid
    a = grid.containing_cells([9.2, 0.2, 0.0])[0]
    x0 = grid.point(a).copy()
    x0[0] += grid.eta[0] / 2                                    # face between x = 9.2 and x = 9.4
    assert len(grid.containing_cells(x0)) == 2
    traj = simulate(vehicle.system(), res.concrete_controller(), x0, max_steps=20)
    assert traj.status == "max-steps" and traj.n_steps == 20
    assert traj.inside(vehicle.TARGET).all()
    assert np.all(traj.inputs[:, 0] == 0.0)
