"""Closed-loop simulation, the check between sampling instants, and the trajectory file."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.core.errors import DynamicsError
from symcontrol.control.simulation import Trajectory, simulate
from symcontrol.specs.spec import Reach
from symcontrol.synthesis.solve import synthesize
from symcontrol.systems import vehicle


def test_trajectory_csv_has_one_row_per_instant(tmp_path):
    system = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    grid = sc.Grid(sc.Box([0], [4]), 1.0)
    idx = np.arange(5)[:, None, None]
    res = synthesize(sc.SymbolicModel.from_boxes(grid, np.array([[1.0]]), idx + 1, idx + 1, tau=1.0),
                     Reach(sc.Box([4], [4])), semantics="epsilon-close")
    traj = simulate(system, sc.ConcreteController(res), [0.0], max_steps=100)
    assert traj.status == "target-reached"
    path = tmp_path / "t.csv"
    traj.write_csv(path, ["x"], ["u"])
    rows = list(csv.reader(open(path)))
    assert rows[0] == ["t", "x", "u"]
    assert len(rows) == len(traj.times) + 1 == 6
    assert [float(r[0]) for r in rows[1:]] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert [float(r[1]) for r in rows[1:]] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert all(r[2] == "1" for r in rows[1:-1]) and rows[-1][2] == ""


def test_dense_path_and_sampling_instants_agree():
    system = sc.ControlSystem(lambda x, u: u, 1, 1)     # no closed form: solve_ivp
    grid = sc.Grid(sc.Box([0], [4]), 1.0)
    idx = np.arange(5)[:, None, None]
    res = synthesize(sc.SymbolicModel.from_boxes(grid, np.array([[1.0]]), idx + 1, idx + 1, tau=1.0),
                     Reach(sc.Box([4], [4])), semantics="epsilon-close")
    traj = simulate(system, sc.ConcreteController(res), [0.0], dense_points=4)
    np.testing.assert_allclose(traj.states[:, 0], [0, 1, 2, 3, 4], atol=1e-9)
    assert len(traj.dense_times) == 1 + 4 * 4
    np.testing.assert_allclose(traj.dense_states[::4, 0], traj.states[:, 0], atol=1e-9)
    # x' = 1 from 0: the state at time t is t, between instants too (solve_ivp's dense output).
    t = np.array([0.0, 0.25, 1.5, 2.999, 4.0])
    np.testing.assert_allclose(traj.states_at(t)[:, 0], t, atol=1e-9)


def line_system(sign=1.0, name="system"):
    return sc.ControlSystem(lambda x, u: sign * u, 1, 1, flow=lambda x, u, t: x + sign * u * t, name=name)


def line_result(system=None):
    """x' = u on [0, 6] with eta = 1 and tau = 1.5: a move of 1.5 cells, so successor boxes end on
    grid points (never exactly on a cell face) and each move covers two cells."""
    system = system or line_system()
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    model = sc.SymbolicModel.growth_bound(system, same, sc.Box([0], [6]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.0]]),
                                          tau=1.5)
    return system, synthesize(model, Reach(sc.Box([2.5], [5.5])))


def test_statuses_and_recorded_decisions():
    system, res = line_result()
    traj = simulate(system, res, [0.1])                      # a SynthesisResult is refined on the fly
    assert traj.status == "target-reached" and traj.arrival_index is None
    np.testing.assert_allclose(traj.states[:, 0], [0.1, 1.6, 3.1])
    assert traj.values.tolist() == [3, 1, 0]                 # the decision at the last instant is recorded too
    losing = simulate(system, res, [7.0])
    assert losing.status == "initial-state-losing" and losing.n_steps == 0
    short = simulate(system, res, [0.1], max_steps=1)
    assert short.status == "max-steps" and short.n_steps == 1


def test_simulation_checks_its_arguments():
    system, res = line_result()
    ctrl = sc.ConcreteController(res)
    with pytest.raises(TypeError, match="tau"):
        simulate(system, ctrl, [0.1], tau=0.5)             # tau belongs to the model, not to the run
    grid = res.model.grid
    bare = sc.SymbolicModel.from_boxes(grid, np.zeros((1, 1)), np.zeros((grid.n_cells, 1, 1), int),
                                       np.zeros((grid.n_cells, 1, 1), int))
    with pytest.raises(sc.InvalidSetError, match="has no sampling time"):
        simulate(system, synthesize(bare, Reach(sc.Box([3.5], [4.5]))), [4.0])
    with pytest.raises(sc.InvalidSetError, match="x0 must be 1 finite numbers"):
        simulate(system, ctrl, [np.nan])
    with pytest.raises(sc.InvalidSetError, match="x0 must be 1 finite numbers, got 'abc'"):
        simulate(system, ctrl, "abc")
    with pytest.raises(sc.InvalidSetError, match="target must be a region of the 1-dimensional state space"):
        simulate(system, ctrl, [0.1], target="a")
    with pytest.raises(sc.InvalidSetError, match="target must be a region of the .*dimension index 1"):
        simulate(system, ctrl, [0.1], target=sc.Box([0, 0], [1, 1]))
    with pytest.raises(sc.InvalidSetError, match="dense_points must be an integer >= 1"):
        simulate(system, ctrl, [0.1], dense_points=0)
    with pytest.raises(sc.InvalidSetError, match="steps_after_arrival must be an integer >= 0"):
        simulate(system, ctrl, [0.1], steps_after_arrival=-1)
    with pytest.raises(sc.ArgumentTypeError, match="needs a ConcreteController"):
        simulate(system, object(), [0.1])


# -- the system must be the model's ----------------------------------------------------------------

def test_another_system_of_the_same_dimension_is_refused():
    _, res = line_result(line_system(1.0))
    mirrored = line_system(-1.0)                             # same dimensions, same (default) name
    with pytest.raises(DynamicsError, match=r"the system 'system' does not match the controller's model "
                                               r"\(built from 'system'\).*outside the model's successor cells"):
        simulate(mirrored, res, [0.1])


def test_a_system_of_another_name_is_refused():
    _, res = line_result(line_system(1.0, name="right"))
    assert res.model.provenance["system"] == "right"
    with pytest.raises(DynamicsError, match=r"given the system 'left', but the controller's model was built "
                                               r"from 'right'"):
        simulate(line_system(1.0, name="left"), res, [0.1])
    simulate(line_system(1.0, name="right"), res, [0.1])     # a fresh instance of the same system is fine


def test_a_system_of_another_dimension_is_refused():
    _, res = line_result()
    plane = sc.ControlSystem(lambda x, u: (u[0], u[0]), 2, 1)
    with pytest.raises(DynamicsError, match=r"model \(built from 'system'\) has 1 states and 1 inputs"):
        simulate(plane, res, [0.1, 0.1])


# -- between sampling instants --------------------------------------------------------------------

def straight_trajectory():
    """One period of tau = 1 from (0, 0.5) to (2, 0.5) at unit speed 2 in x: exact path by hand."""
    start, end = np.array([0.0, 0.5]), np.array([2.0, 0.5])
    states = np.stack([start, end])

    def segment(s):
        return start + np.asarray(s, dtype=float)[:, None] * (end - start)

    return Trajectory(np.array([0.0, 1.0]), states, np.array([[2.0]]), np.zeros(2, int), np.zeros(2, int),
                      np.array([0.0, 1.0]), states, "max-steps", tau=1.0, segments=(segment,))


def test_contacts_of_a_straight_path_are_exact():
    traj = straight_trajectory()
    wall = sc.Box([0.9, 0.0], [1.1, 1.0])                   # crossed for x in [0.9, 1.1]: t in [0.45, 0.55]
    far = sc.Box([5.0, 5.0], [6.0, 6.0])
    assert not traj.collides(wall | far)                     # both instants are outside
    (contact,) = traj.contacts(wall | far)
    assert contact.box == wall
    assert contact.entry_time == pytest.approx(0.45, abs=1e-10)
    assert contact.exit_time == pytest.approx(0.55, abs=1e-10)
    assert contact.depth == pytest.approx(0.1, abs=1e-8)     # at x = 1, 0.1 from the faces x = 0.9 and 1.1
    assert contact.deepest_time == pytest.approx(0.5, abs=1e-6)
    # A wall thinner than the sample spacing is found between samples (no sample lies in it).
    thin = sc.Box([1.0, 0.0], [1.002, 1.0])
    (contact,) = traj.contacts(thin, samples=4)
    assert (contact.entry_time, contact.exit_time) == (pytest.approx(0.5, abs=1e-9), pytest.approx(0.501, abs=1e-9))
    assert traj.collides(thin, dense=True)
    assert traj.contacts(sc.Box([0.0, 0.6], [2.0, 1.0])) == []    # runs 0.1 below it


def test_contacts_need_the_path_between_instants():
    traj = straight_trajectory()
    traj.segments = ()
    with pytest.raises(sc.InvalidSetError, match="needs the real path between sampling instants"):
        traj.contacts(sc.Box([0.9, 0.0], [1.1, 1.0]))


def clipping_vehicle_run(integrator=None):
    """The issue's case: from (5.7, 5.9, 0.1) under u = (0.9, 0.9) held for tau = 0.3 the vehicle clips
    the corner of the obstacle [5.8, 6] x [0, 6] between the two instants. A model with that input only
    and a target the successor lies in makes the controller apply it for one period."""
    system = vehicle.system()
    x0 = np.array([5.7, 5.9, 0.09999999999999964])
    u = np.array([[0.9, 0.9]])
    model = sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), sc.Box([5.0, 5.0, -1.0], [7.0, 7.0, 1.6]),
                                          eta=0.2, inputs=u, tau=0.3)
    target = sc.Box([5.5, 5.5, 0.1], [6.5, 6.5, 1.0])
    res = synthesize(model, Reach(target), x0=x0)
    traj = simulate(system, res, x0, target=target, integrator=integrator)
    assert traj.status == "target-reached" and traj.n_steps == 1
    np.testing.assert_array_equal(traj.inputs, u)
    return traj, x0, u[0]


def reference_contact(x0, u, box_lower=(5.8, 0.0), box_upper=(6.0, 6.0)):
    """Entry, exit and depth from solve_ivp at 1e-12 sampled every 1e-6 s (independent of the check)."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda t, y: vehicle.rhs(y[None, :], u[None, :])[0], (0.0, 0.3), x0, method="DOP853",
                    rtol=1e-12, atol=1e-13, dense_output=True)
    t = np.linspace(0.0, 0.3, 300_001)
    xy = sol.sol(t).T[:, :2]
    lo, hi = np.array(box_lower), np.array(box_upper)
    depth = np.minimum(xy - lo, hi - xy).min(axis=1)         # > 0 inside, distance to the nearest face
    inside = depth >= 0
    return t[inside].min(), t[inside].max(), depth.max()


@pytest.mark.parametrize("integrator", [None, sc.SolveIVP()], ids=["closed-form", "solve_ivp"])
def test_the_issue_contact_between_instants_is_found(integrator):
    traj, x0, u = clipping_vehicle_run(integrator)
    assert not traj.collides(vehicle.OBSTACLES)                  # both sampling instants are clear
    assert not vehicle.OBSTACLES.contains(traj.dense_states).any()   # and so are the 10 plotted points per period
    assert traj.collides(vehicle.OBSTACLES, dense=True)
    (contact,) = traj.contacts(vehicle.OBSTACLES)
    entry, exit_, depth = reference_contact(x0, u)
    assert contact.box == sc.Box([5.8, 0.0], [6.0, 6.0], dims=(0, 1))
    assert contact.entry_time == pytest.approx(entry, abs=2e-6)     # about 0.127
    assert contact.exit_time == pytest.approx(exit_, abs=2e-6)      # about 0.139
    # The sampled reference is a lower bound within the path's travel in 1e-6 s (speed about 1.1).
    assert depth - 1e-12 <= contact.depth <= depth + 2e-6          # about 0.00476
    assert 0.126 < contact.entry_time < 0.128 and 0.138 < contact.exit_time < 0.140
    assert vehicle.OBSTACLES.contains(contact.deepest_state)


def test_run_lengths_must_be_integers_and_fit_the_memory_budget():
    system, res = line_result()
    for name, value in (("max_steps", 1e308), ("max_steps", float("inf")), ("max_steps", True),
                        ("dense_points", "abc"), ("dense_points", 2.0), ("steps_after_arrival", float("nan"))):
        with pytest.raises(sc.InvalidSetError, match=f"{name} must be an integer"):
            simulate(system, res, [0.1], **{name: value})
    with pytest.raises(sc.ModelSizeError, match=r"a run of max_steps=~10\^400 sampling periods .* above the memory "
                                                r"budget .*; max_steps=\d+ or fewer would fit"):
        simulate(system, res, [0.1], max_steps=10**400)


@pytest.mark.parametrize("tau", [0.3, 3.0])
def test_thin_walls_anywhere_in_a_period_are_found(tau):
    """A straight path x = 1 + t crosses a wall 3e-9 wide (depth 1.5e-9) wherever it stands in the
    period: bounded Brent's tolerance is relative to t, so the search runs over the bracket's [0, 1]."""
    from symcontrol.control.contacts import Segment

    system = vehicle.system()
    segment = Segment(system, sc.ClosedForm(), np.array([1.0, 1.0, 0.0]), np.array([1.0, 0.0]), tau)
    traj = sc.Trajectory(times=np.array([0.0, tau]), states=np.array([[1.0, 1.0, 0.0], segment.end]),
                         inputs=np.array([[1.0, 0.0]]), abstract_states=np.zeros(2, int), values=np.zeros(2, int),
                         dense_times=np.zeros(1), dense_states=np.array([[1.0, 1.0, 0.0]]), status="x", tau=tau,
                         segments=(segment,))
    missed = [xw for xw in np.linspace(1.001, 1 + tau - 0.001, 60)
              if not traj.collides(sc.Box([xw, 0.0], [xw + 3e-9, 3.0], dims=(0, 1)), dense=True)]
    assert missed == []


def test_a_run_that_never_starts_still_reports_x0_inside_an_obstacle():
    traj = sc.Trajectory(times=np.array([0.0]), states=np.array([[1.1, 4.0, 0.0]]), inputs=np.zeros((0, 2)),
                         abstract_states=np.array([-1]), values=np.array([-1]), dense_times=np.zeros(1),
                         dense_states=np.array([[1.1, 4.0, 0.0]]), status="initial-state-losing", tau=0.3)
    contacts = traj.contacts(vehicle.OBSTACLES)          # x0 lies in the wall [1, 1.2] x [0, 9]
    assert len(contacts) == 1 and contacts[0].depth == pytest.approx(0.1)
    assert traj.collides(vehicle.OBSTACLES, dense=True) and traj.collides(vehicle.OBSTACLES)


def test_runs_in_lock_step_are_the_runs_one_by_one():
    """simulate_many integrates all running loops in one solve_ivp call a period (tolerances divided by
    sqrt(runs)): each run must be the run simulate makes alone -- the same decisions, the same status,
    the same states to the solver's accuracy -- here on a periodic pendulum, and exactly for a closed form."""
    from pathlib import Path

    from symcontrol.app.problems import load_problem
    from symcontrol.control.simulation import simulate_many
    from symcontrol.dynamics.integrators import SolveIVP

    problem = load_problem(Path(__file__).resolve().parents[1] / "examples" / "pendulum_swingup.toml")
    result = problem.synthesize(problem.build())
    rng = np.random.default_rng(3)
    winning = np.flatnonzero(result.winning)
    starts = result.model.grid.point(winning[rng.integers(0, winning.size, 6)])
    integ = SolveIVP(rtol=1e-10, atol=1e-12)      # DOP853, its steps accepted row by row: the runs share one call
    target = problem.spec.target_set
    together = simulate_many(problem.system, [sc.ConcreteController(result) for _ in starts], starts,
                             max_steps=[40, 40, 40, 40, 40, 3], target=target, integrator=integ)
    assert together[0].segments[0]._dense.stack is together[1].segments[0]._dense.stack   # one call per period
    for x0, steps, run in zip(starts, [40] * 5 + [3], together):
        alone = sc.simulate(problem.system, sc.ConcreteController(result), x0, max_steps=steps, target=target,
                            integrator=integ)
        assert run.status == alone.status and run.n_steps == alone.n_steps
        assert np.array_equal(run.abstract_states, alone.abstract_states)
        np.testing.assert_allclose(run.states, alone.states, rtol=0, atol=1e-8)
        np.testing.assert_allclose(run.states_at([run.n_steps * run.tau / 2]), alone.states_at([alone.n_steps * alone.tau / 2]),
                                   rtol=0, atol=1e-8)
    # a closed form: one flow call for all rows, bit for bit what each run computes alone
    line = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    model = sc.SymbolicModel.growth_bound(line, same, sc.Box([0], [6]), eta=1.0,
                                          inputs=np.array([[-1.0], [0.0], [1.0]]), tau=1.5)
    res = sc.synthesize(model, sc.Reach(sc.Box([2.5], [5.5])))
    starts = np.array([[0.2], [5.9], [1.7], [0.0]])
    for x0, run in zip(starts, simulate_many(line, [sc.ConcreteController(res) for _ in starts], starts)):
        alone = sc.simulate(line, sc.ConcreteController(res), x0)
        assert run.status == alone.status and np.array_equal(run.states, alone.states)
    # one controller object for several runs would carry one run's memory into the next
    shared = sc.ConcreteController(res, choose="smooth")
    with pytest.raises(sc.ArgumentTypeError, match="a controller object of its own for each run"):
        simulate_many(line, [shared, shared], starts[:2])
    with pytest.raises(sc.ArgumentTypeError, match=r"max_steps must be one number, or one per start \(2\)"):
        simulate_many(line, [sc.ConcreteController(res) for _ in range(2)], starts[:2], max_steps=[3, 4, 5])
