"""Closed-loop simulation and the trajectory file."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.simulation import simulate
from symcontrol.spec import Reach
from symcontrol.synthesis import synthesize


def test_trajectory_csv_has_one_row_per_instant(tmp_path):
    system = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    grid = sc.Grid(sc.Box([0], [4]), 1.0)
    idx = np.arange(5)[:, None, None]
    res = synthesize(sc.SymbolicModel.from_boxes(grid, np.array([[1.0]]), idx + 1, idx + 1, tau=1.0),
                     Reach(sc.Box([4], [4])), semantics="epsilon-close")
    traj = simulate(system, res.concrete_controller(), [0.0], max_steps=100)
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
    traj = simulate(system, res.concrete_controller(), [0.0], dense_points=4)
    np.testing.assert_allclose(traj.states[:, 0], [0, 1, 2, 3, 4], atol=1e-9)
    assert len(traj.dense_times) == 1 + 4 * 4
    np.testing.assert_allclose(traj.dense_states[::4, 0], traj.states[:, 0], atol=1e-9)


def line_result(tau=1.0):
    system = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    model = sc.SymbolicModel.growth_bound(system, same, sc.Box([0], [5]), 1.0, np.array([[-1.0], [0.0], [1.0]]), tau)
    return system, synthesize(model, Reach(sc.Box([3.5], [4.5])))


def test_statuses_and_recorded_decisions():
    system, res = line_result()
    traj = simulate(system, res, [0.1])                      # a SynthesisResult is refined on the fly
    assert traj.status == "target-reached" and traj.arrival_index is None
    assert traj.values.tolist() == [4, 3, 2, 1, 0]           # the decision at the last instant is recorded too
    losing = simulate(system, res, [7.0])
    assert losing.status == "initial-state-losing" and losing.n_steps == 0
    short = simulate(system, res, [0.1], max_steps=2)
    assert short.status == "max-steps" and short.n_steps == 2


def test_simulation_checks_its_arguments():
    system, res = line_result(tau=1.0)
    ctrl = res.concrete_controller()
    with pytest.raises(TypeError, match="tau"):
        simulate(system, ctrl, [0.1], tau=0.5)             # tau belongs to the model, not to the run
    grid = res.model.grid
    bare = sc.SymbolicModel.from_boxes(grid, np.zeros((1, 1)), np.zeros((grid.n_cells, 1, 1), int),
                                       np.zeros((grid.n_cells, 1, 1), int))
    with pytest.raises(sc.InvalidSetError, match="has no sampling time"):
        simulate(system, synthesize(bare, Reach(sc.Box([3.5], [4.5]))), [4.0])
    with pytest.raises(sc.InvalidSetError, match="x0 must be 1 finite numbers"):
        simulate(system, ctrl, [np.nan])
    with pytest.raises(sc.InvalidSetError, match="dense_points must be an integer >= 1"):
        simulate(system, ctrl, [0.1], dense_points=0)
    with pytest.raises(sc.InvalidSetError, match="steps_after_arrival must be an integer >= 0"):
        simulate(system, ctrl, [0.1], steps_after_arrival=-1)
    with pytest.raises(sc.ArgumentTypeError, match="needs a ConcreteController"):
        simulate(system, object(), [0.1])
