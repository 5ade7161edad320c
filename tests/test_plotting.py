"""Figures are written as PNG and SVG and show what they claim."""

from __future__ import annotations

import numpy as np

import symcontrol as sc
from symcontrol.plotting import plot_inputs, plot_winning_set, plot_workspace, save_figure
from symcontrol.simulation import Trajectory
from symcontrol.spec import Safety
from symcontrol.synthesis import synthesize
from symcontrol.systems import vehicle


def toy_trajectory():
    t = np.arange(4) * 0.3
    states = np.array([[0.4, 0.4, 0.0], [0.6, 0.4, 0.0], [0.8, 0.5, 0.3], [1.0, 0.7, 0.5]])
    return Trajectory(t, states, np.array([[0.6, 0.0], [0.6, 0.3], [0.6, 0.3]]), np.zeros(4, int),
                      np.zeros(4, int), t, states, "completed")


def test_figures_are_written(tmp_path):
    traj = toy_trajectory()
    fig1 = plot_workspace(traj, obstacles=vehicle.OBSTACLES, target=vehicle.TARGET)
    fig2 = plot_inputs(traj)
    paths = save_figure(fig1, tmp_path / "f1") + save_figure(fig2, tmp_path / "f2")
    assert [p.suffix for p in paths] == [".png", ".svg", ".png", ".svg"]
    assert all(p.stat().st_size > 1000 for p in paths)
    ax = fig1.axes[0]
    assert len(ax.patches) == len(vehicle.OBSTACLES) + 1        # 15 blue obstacles and the red target
    line = ax.lines[0]
    np.testing.assert_allclose(line.get_xdata(), traj.dense_states[:, 0])


def test_winning_set_projection_is_the_share_of_winning_headings():
    grid = sc.Grid(sc.Box([0, 0, 0], [1, 1, 1]), 0.5)
    multi = grid.multi_index(np.arange(grid.n_cells))[:, None, :]
    model = sc.SymbolicModel.from_boxes(grid, np.zeros((1, 1)), multi, multi)
    res = synthesize(model, Safety(obstacles=sc.Box([0, 0, 0], [0, 0, 0.5])), semantics="epsilon-close")
    fig = plot_winning_set(res)
    image = fig.axes[0].images[0].get_array()
    assert image.shape == (3, 3)
    assert image[0, 0] == 1 / 3 and image[2, 2] == 1.0
