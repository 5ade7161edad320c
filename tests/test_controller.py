"""Refinement: the concrete controller and the rule 'winning cell of least value'."""

from __future__ import annotations

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.control.simulation import simulate
from symcontrol.specs.spec import Reach, ReachAndStay
from symcontrol.synthesis.solve import synthesize
from symcontrol.systems import vehicle


def line_model():
    """States 0..4 on a line, input 0 moves right by one cell, input 1 stays."""
    grid = sc.Grid(sc.Box([0], [4]), 1.0)
    idx = np.arange(5)[:, None, None]
    lower = np.concatenate([idx + 1, idx], axis=1)
    return sc.SymbolicModel.from_boxes(grid, np.array([[1.0], [0.0]]), lower, lower)


def test_least_value_cell_is_chosen_on_a_face():
    res = synthesize(line_model(), Reach(sc.Box([4], [4])), semantics="epsilon-close")
    ctrl = sc.ConcreteController(res)
    decision = ctrl.decide(np.array([2.5]))        # on the face between cells 2 (value 2) and 3 (value 1)
    assert decision.abstract_state == 3 and decision.value == 1
    assert ctrl.decide(np.array([2.4])).abstract_state == 2
    assert ctrl.decide(np.array([4.2])).in_target


def test_states_outside_the_winning_set_raise():
    res = synthesize(line_model(), Reach(sc.Box([4], [4])), semantics="epsilon-close")
    ctrl = sc.ConcreteController(res)
    with pytest.raises(sc.ControllerDomainError, match="not in the cell of any winning"):
        ctrl(np.array([7.0]))

def test_target_reached_is_a_value_not_an_exception():
    res = synthesize(line_model(), Reach(sc.Box([4], [4])), semantics="epsilon-close")
    ctrl = sc.ConcreteController(res)
    assert ctrl(np.array([4.0])) is None
    decision = ctrl.decide(np.array([4.0]))
    assert decision.target_reached and decision.in_target and decision.input_index == -1
    assert not ctrl.decide(np.array([3.0])).target_reached


def test_admissible_inputs_contain_the_chosen_one(exact_model):
    res = synthesize(exact_model, ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    ctrl = sc.ConcreteController(res)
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
            x0[k % 3] = grid.point(s)[k % 3] + grid.eta[k % 3] / 2      # on a face, up to its rounding
        traj = simulate(system, sc.ConcreteController(res), x0, max_steps=2000,
                        target=vehicle.TARGET, steps_after_arrival=30)
        assert traj.status == "stayed-after-arrival" and traj.arrival_index is not None
        assert not traj.collides(vehicle.OBSTACLES)
        assert traj.inside(vehicle.TARGET)[traj.arrival_index:].all()
        values = traj.values[: traj.n_steps]
        stays = res.stay[traj.abstract_states[: traj.n_steps]]
        assert np.all(np.diff(values) <= 0)
        assert np.all(np.diff(values)[~stays[:-1]] < 0)


def test_stationary_refinement_on_a_face_stays_in_w(stay_result):
    """A state exactly on the face between two target cells: the stationary input keeps it there, and the
    least-value rule keeps choosing a winning target cell. The heading face -eta/2 is a float exactly
    (most faces (k + 1/2) eta are not: their nearest floats lie in one cell only)."""
    res = stay_result
    grid = res.model.grid
    x0 = np.array([9.2, 0.2, -grid.eta[2] / 2])                 # face between theta = 0 and theta = -0.2
    assert len(grid.containing_cells(x0)) == 2
    traj = simulate(vehicle.system(), sc.ConcreteController(res), x0, max_steps=20)
    assert traj.status == "max-steps" and traj.n_steps == 20
    assert traj.inside(vehicle.TARGET).all()
    assert np.all(traj.inputs[:, 0] == 0.0)


def test_a_state_just_outside_a_target_face_is_steered_into_the_target(stay_result):
    """Issue 7: x0 = (9.2, 0.50000000001, -2.6) lies 1e-11 inside the winning cell centred at y = 0.6,
    not in the target cell centred at y = 0.4; a tolerance on faces picked the target cell (value 0) and
    applied its stop input forever. The exact rule must pick the cell that contains x0 and reach W."""
    res = stay_result
    x0 = np.array([9.2, 0.50000000001, -2.6])
    decision = sc.ConcreteController(res).decide(x0)
    assert np.allclose(res.model.grid.point(decision.abstract_state), [9.2, 0.6, -2.6])
    assert not decision.in_target and decision.value > 0
    traj = simulate(vehicle.system(), res, x0, max_steps=200, target=vehicle.TARGET, steps_after_arrival=5)
    assert traj.status == "stayed-after-arrival"


def test_states_just_outside_target_faces_all_enter_w(stay_result):
    """States 1e-12 to 1e-8 outside target cells' faces (on W's edge), on the side of a winning non-target
    cell: each belongs to that cell only, and the closed loop enters W (compared with W itself)."""
    res = stay_result
    grid = res.model.grid
    target = res.cells.target
    rng = np.random.default_rng(3)
    edge = [s for s in np.flatnonzero(target & res.winning)
            if not target[s - grid.strides[1]] and res.winning[s - grid.strides[1]]]
    assert len(edge) > 5
    for s in rng.choice(edge, size=6, replace=False):
        centre = grid.point(s)
        for delta in (1e-12, 1e-10, 1e-8):
            x0 = centre.copy()
            x0[1] = centre[1] - grid.eta[1] / 2 - delta     # below the target cell's lower y face
            cells = grid.containing_cells(x0)
            assert s not in cells and cells.size >= 1
            traj = simulate(vehicle.system(), res, x0, max_steps=300, target=vehicle.TARGET, steps_after_arrival=3)
            assert traj.status == "stayed-after-arrival", (x0.tolist(), traj.status)


@pytest.mark.parametrize("choose", ["least-norm", "smooth", "user"])
def test_every_determinization_keeps_the_guarantee(stay_result, choose):
    """Each choice applies an admissible input (checked here against the model's successors and the
    values), and the closed loop still reaches W and stays there; smooth changes the input less."""
    res = stay_result
    picks = []

    def prefer_slow(x, inputs):          # a user's rule: the slowest admissible input
        picks.append(len(inputs))
        return int(np.argmin(np.abs(inputs[:, 0])))

    ctrl = sc.ConcreteController(res, choose=prefer_slow if choose == "user" else choose)
    traj = simulate(vehicle.system(), ctrl, vehicle.X0, target=vehicle.TARGET, steps_after_arrival=10,
                    max_steps=2000)
    assert traj.status == "stayed-after-arrival" and not traj.collides(vehicle.OBSTACLES)
    for k, s in enumerate(traj.abstract_states[:-1]):
        j = int(np.flatnonzero((res.model.inputs == traj.inputs[k]).all(axis=1))[0])
        succ = res.model.successors(s, j)
        assert res.winning[succ].all()
        v = res.value[s]
        assert (res.value[succ] <= v).all() if res.stay[s] else (res.value[succ] < v).all()
    if choose == "smooth":
        default = simulate(vehicle.system(), res, vehicle.X0, target=vehicle.TARGET, steps_after_arrival=10,
                           max_steps=2000)
        variation = lambda t: np.abs(np.diff(t.inputs, axis=0)).sum()       # noqa: E731
        assert variation(traj) < variation(default)
    if choose == "user":
        assert picks and max(picks) > 1
    with pytest.raises(sc.ArgumentTypeError, match="choose must be one of"):
        sc.ConcreteController(res, choose="fastest")
