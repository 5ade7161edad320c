"""Figures are written as PNG and SVG and show what they claim."""

from __future__ import annotations

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.io.plotting import plot_inputs, plot_winning_set, plot_workspace, save_figure
from symcontrol.control.simulation import Trajectory
from symcontrol.specs.spec import Reach, Safety
from symcontrol.synthesis.solve import synthesize
from symcontrol.systems import vehicle
from paths import crossing_trajectory


def toy_trajectory():
    t = np.arange(4) * 0.3
    states = np.array([[0.4, 0.4, 0.0], [0.6, 0.4, 0.0], [0.8, 0.5, 0.3], [1.0, 0.7, 0.5]])
    return Trajectory(t, states, np.array([[0.6, 0.0], [0.6, 0.3], [0.6, 0.3]]), np.zeros(4, int),
                      np.zeros(4, int), t, states, "completed")


def losing_trajectory():
    """What simulate returns when x0 is losing: one instant, no input."""
    states = np.array([[0.4, 0.4, 0.0]])
    return Trajectory(np.zeros(1), states, np.empty((0, 2)), np.array([-1]), np.array([-1]), np.zeros(1), states,
                      "initial-state-losing", tau=0.3)


def texts(fig):
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def legend_labels(fig):
    return [t.get_text() for legend in fig.legends for t in legend.get_texts()]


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
    assert "closed loop" in legend_labels(fig1) and not texts(fig1)


def test_winning_set_projection_is_the_share_of_winning_headings():
    grid = sc.Grid(sc.Box([0, 0, 0], [1, 1, 1]), 0.5)
    multi = grid.multi_index(np.arange(grid.n_cells))[:, None, :]
    model = sc.SymbolicModel.from_boxes(grid, np.zeros((1, 1)), multi, multi)
    res = synthesize(model, Safety(obstacles=sc.Box([0, 0, 0], [0, 0, 0.5])), semantics="epsilon-close")
    fig = plot_winning_set(res)
    image = fig.axes[0].images[0].get_array()
    assert image.shape == (3, 3)
    assert image[0, 0] == 1 / 3 and image[2, 2] == 1.0


def test_contacts_between_instants_are_marked_in_red():
    traj = crossing_trajectory()
    contacts = traj.contacts(vehicle.OBSTACLES)
    assert len(contacts) == 1
    fig = plot_workspace(traj, obstacles=vehicle.OBSTACLES, target=vehicle.TARGET, contacts=contacts)
    red = [line for line in fig.axes[0].lines if line.get_color() == "red"]
    inside = red[0]
    assert inside.get_label() == "path inside an obstacle (between instants)"
    x = np.asarray(inside.get_xdata())
    assert x.min() == pytest.approx(1.0) and x.max() == pytest.approx(1.2)   # the stretch inside the box
    assert "path inside an obstacle (between instants)" in legend_labels(fig)
    markers = [line for line in red[1:] if line.get_marker() == "x"]
    assert markers and markers[0].get_xdata()[0] == pytest.approx(1.1)     # deepest: mid-way through
    # Without contacts nothing is drawn in red.
    clean = plot_workspace(traj, obstacles=vehicle.OBSTACLES, target=vehicle.TARGET, contacts=[])
    assert not [line for line in clean.axes[0].lines if line.get_color() == "red"]


def test_losing_x0_is_said_on_both_figures():
    traj = losing_trajectory()
    fig1 = plot_workspace(traj, obstacles=vehicle.OBSTACLES, target=vehicle.TARGET)
    assert "closed loop" not in legend_labels(fig1)              # nothing of the kind is drawn
    assert any("x0 is losing" in t for t in texts(fig1))
    fig2 = plot_inputs(traj)
    assert any("x0 is losing" in t for t in texts(fig2))
    assert not any(ax.lines for ax in fig2.axes)


def one_dimensional_run():
    system = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    model = sc.SymbolicModel.growth_bound(system, same, sc.Box([0], [6]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.0]]),
                                          tau=1.5)
    result = synthesize(model, Reach(sc.Box([2.5], [5.5])))
    return result, sc.simulate(system, result, [0.1])


def test_plots_of_fewer_than_two_dimensions_say_what_they_support():
    result, traj = one_dimensional_run()
    with pytest.raises(sc.InvalidSetError, match=r"plot_workspace draws two state dimensions \(dims=\(0, 1\)\) "
                                                 r"and supports systems with 2 or more; this trajectory has 1"):
        plot_workspace(traj)
    with pytest.raises(sc.InvalidSetError, match=r"plot_winning_set draws two state dimensions .* this model has 1"):
        plot_winning_set(result)
    plot_inputs(traj, ("u",))                                   # time plots have no such limit
    with pytest.raises(sc.InvalidSetError, match=r"two distinct state dimensions in 0..2, got \(1, 1\)"):
        plot_workspace(toy_trajectory(), dims=(1, 1))
    with pytest.raises(sc.InvalidSetError, match=r"two distinct state dimensions in 0..2, got \(0, 3\)"):
        plot_workspace(toy_trajectory(), dims=(0, 3))


def test_states_against_time_draw_the_chosen_coordinates():
    from symcontrol.io.plotting import plot_states

    traj = crossing_trajectory()
    fig = plot_states(traj, ("x", "y", "theta"), dims=(1, 0))
    axes = fig.axes
    assert [ax.get_ylabel() for ax in axes] == ["y", "x"]
    line = axes[0].get_lines()[1]                  # the sampling instants of y
    assert np.array_equal(line.get_ydata(), traj.states[:, 1])
    with pytest.raises(sc.InvalidSetError, match="dimension 5"):
        plot_states(traj, ("x",), dims=(5,))


def test_any_region_is_drawn_by_its_outline_cut_to_the_limits():
    """A box reaching past the limits is drawn up to them; an intersection with an inequality by its
    box part (an outline that holds it); an inequality alone, which has no outline, is not drawn."""
    traj = toy_trajectory()
    wide = sc.Box([-5.0, 2.0], [3.0, 4.0], dims=(0, 1))
    disc = sc.Inequality(lambda x: (x[0] - 5) ** 2 + (x[1] - 5) ** 2 - 1.0, 3)
    fig = plot_workspace(traj, obstacles=sc.Intersection(wide, disc), target=disc,
                         labels={"A": disc, "B": sc.Box([6.0, 6.0], [7.0, 12.0], dims=(0, 1))})
    (obstacle, label), ax = fig.axes[0].patches, fig.axes[0]
    assert (obstacle.get_x(), obstacle.get_y(), obstacle.get_width(), obstacle.get_height()) == (0.0, 2.0, 3.0, 2.0)
    assert (label.get_x(), label.get_y(), label.get_width(), label.get_height()) == (6.0, 6.0, 1.0, 4.0)
    assert [t.get_text() for t in ax.texts] == ["B"] and "mission regions" in legend_labels(fig)
    flipped = plot_workspace(traj, obstacles=sc.Box([1.0, 2.0], [3.0, 4.0], dims=(0, 1)), limits=((10, 0), (0, 10)))
    (box,) = flipped.axes[0].patches            # reversed limits (a flipped axis) cut nothing away
    assert (box.get_x(), box.get_y(), box.get_width(), box.get_height()) == (1.0, 2.0, 2.0, 2.0)
    assert flipped.axes[0].get_xlim() == (10.0, 0.0)
    with pytest.raises(sc.InvalidSetError, match="contacts are found on the faces of boxes"):
        traj.contacts(disc)
