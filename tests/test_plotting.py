"""Figures are written as PNG and SVG and show what they claim."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.io.plotting import (
    break_at_wraps,
    plot_inputs,
    plot_states,
    plot_winning_set,
    plot_workspace,
    save_figure,
)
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
                         labels={"A": disc, "B": sc.Box([6.0, 6.0], [7.0, 12.0], dims=(0, 1))},
                         limits=((0, 10), (0, 10)))
    (obstacle, label), ax = fig.axes[0].patches, fig.axes[0]
    assert (obstacle.get_x(), obstacle.get_y(), obstacle.get_width(), obstacle.get_height()) == (0.0, 2.0, 3.0, 2.0)
    assert (label.get_x(), label.get_y(), label.get_width(), label.get_height()) == (6.0, 6.0, 1.0, 4.0)
    assert [t.get_text() for t in ax.texts] == ["B"] and "region B" in legend_labels(fig)
    flipped = plot_workspace(traj, obstacles=sc.Box([1.0, 2.0], [3.0, 4.0], dims=(0, 1)), limits=((10, 0), (0, 10)))
    (box,) = flipped.axes[0].patches            # reversed limits (a flipped axis) cut nothing away
    assert (box.get_x(), box.get_y(), box.get_width(), box.get_height()) == (1.0, 2.0, 2.0, 2.0)
    assert flipped.axes[0].get_xlim() == (10.0, 0.0)
    with pytest.raises(sc.InvalidSetError, match="contacts are found on the faces of boxes"):
        traj.contacts(disc)


# -- periodic coordinates, missions, units, the controller map, the runner's figures ------------------------

def finite_steps(line) -> np.ndarray:
    """The steps between consecutive points of a plotted line that matplotlib draws (both ends finite)."""
    xy = np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float)
    step = np.diff(xy, axis=0)
    return step[np.isfinite(step).all(axis=1)]


def spinning_run(steps=16):
    """theta' = 1 on a grid periodic in theta (the first coordinate), y' = 0: the run wraps at pi."""
    def velocity(x, u):
        return np.stack([u[..., 0], np.zeros_like(u[..., 0])], axis=-1)

    system = sc.ControlSystem(velocity, 2, 1, flow=lambda x, u, t: x + velocity(x, u) * t)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    model = sc.SymbolicModel.growth_bound(system, same, sc.Box([-np.pi, 0.0], [np.pi, 4.0]), eta=[0.5, 0.5],
                                          inputs=np.array([[1.0]]), tau=0.5, periodic=[0])
    result = synthesize(model, Safety(safe=sc.Box([0.0], [4.0], dims=(1,))))
    return sc.simulate(system, sc.ConcreteController(result), [2.0, 0.5], max_steps=steps)


def test_a_periodic_coordinate_is_cut_where_it_wraps_not_drawn_across():
    traj = spinning_run()
    theta = traj.dense_states[:, 0]
    wraps = np.flatnonzero(np.abs(np.diff(theta)) > np.pi)       # the turns, found from the run itself
    assert len(wraps) == 2 and traj.period[0] == pytest.approx(2 * np.pi)
    fig = plot_workspace(traj, limits=((-np.pi, np.pi), (0, 4)), state_names=("theta", "y"), state_units=("rad", "m"))
    line = next(line for line in fig.axes[0].lines if line.get_label() == "closed loop")
    x = np.asarray(line.get_xdata(), dtype=float)
    # three rows go in at each wrap (the point beyond the edge, the break, the point before the other edge)
    assert np.flatnonzero(np.isnan(x)).tolist() == [i + 2 + 3 * k for k, i in enumerate(wraps)]
    assert np.all(np.abs(finite_steps(line)[:, 0]) < np.pi)       # no stroke runs across the figure
    np.testing.assert_allclose(x[wraps[0] + 1], theta[wraps[0] + 1] + 2 * np.pi)   # runs on past pi
    np.testing.assert_allclose(x[wraps[0] + 3], theta[wraps[0]] - 2 * np.pi)       # and in from -pi
    assert fig.axes[0].get_xlabel() == "theta [rad]" and fig.axes[0].get_ylabel() == "y [m]"
    # against time too, and the panel spans the turn given
    states = plot_states(traj, ("theta", "y"), state_units=("rad", "m"), limits=[(-np.pi, np.pi), None])
    dense = states.axes[0].lines[0]
    assert np.flatnonzero(np.isnan(np.asarray(dense.get_ydata(), float))).tolist() == \
        [i + 2 + 3 * k for k, i in enumerate(wraps)]
    assert np.all(np.abs(finite_steps(dense)[:, 1]) < np.pi)
    assert states.axes[0].get_ylim() == (-np.pi, np.pi) and states.axes[-1].get_xlabel() == "t [s]"
    assert [ax.get_ylabel() for ax in states.axes] == ["theta [rad]", "y [m]"]


def test_break_at_wraps_keeps_every_point_in_order_and_leaves_other_columns_alone():
    rng = np.random.default_rng(3)
    walk = np.cumsum(rng.normal(0, 0.8, (200, 2)), axis=0)
    wrapped = walk.copy()
    wrapped[:, 1] = np.mod(wrapped[:, 1] + np.pi, 2 * np.pi) - np.pi       # column 1 periodic, column 0 not
    cut = break_at_wraps(wrapped, [0.0, 2 * np.pi])
    nan_rows = np.isnan(cut).any(axis=1)
    expected_cuts = int(np.sum(np.abs(np.diff(wrapped[:, 1])) > np.pi))
    assert nan_rows.sum() == expected_cuts and len(cut) == len(wrapped) + 3 * expected_cuts
    ghosts = np.zeros(len(cut), bool)
    ghosts[np.flatnonzero(nan_rows) - 1] = ghosts[np.flatnonzero(nan_rows) + 1] = True
    np.testing.assert_array_equal(cut[~nan_rows & ~ghosts], wrapped)          # the samples, in order
    assert np.all(np.abs(np.diff(cut[:, 1])[np.isfinite(np.diff(cut[:, 1]))]) <= np.pi)
    np.testing.assert_array_equal(break_at_wraps(wrapped, None), wrapped)
    np.testing.assert_array_equal(break_at_wraps(walk, [0.0, 0.0]), walk)


def mission_trajectory():
    """A run in three automaton states (0, 0, 1, 1, 2 at its instants), two dense points per period."""
    t = np.arange(5) * 1.0
    states = np.array([[0.5, 0.5], [1.5, 0.5], [2.5, 1.0], [3.0, 2.0], [3.5, 3.0]])
    dense_t = np.r_[0.0, np.repeat(t[1:], 2) - np.tile([0.5, 0.0], 4)]
    dense = np.vstack([states[:1], *[np.vstack([(a + b) / 2, b]) for a, b in itertools.pairwise(states)]])
    return Trajectory(t, states, np.ones((4, 1)), np.zeros(5, int), np.zeros(5, int), dense_t, dense,
                      "target-reached", tau=1.0, automaton_states=np.array([0, 0, 1, 1, 2]))


def test_a_mission_path_is_one_unbroken_line_per_automaton_state_and_every_region_is_in_the_legend():
    traj = mission_trajectory()
    regions = {"A": sc.Box([1.0, 0.0], [2.0, 1.0]), "B": sc.Box([3.0, 1.5], [4.0, 2.5]),
               "C": sc.Box([3.0, 2.8], [4.0, 3.6])}
    fig = plot_workspace(traj, labels=regions, automaton_states=["want A", "want B", "done"],
                         obstacles=sc.Box([0.0, 2.0], [1.0, 3.0]), safe=sc.Box([0.0, 0.0], [4.0, 4.0]),
                         limits=((0, 4), (0, 4)))
    keys = [line for line in fig.axes[0].lines if line.get_label().startswith("path in automaton state")]
    assert [line.get_label() for line in keys] == [f"path in automaton state {q}" for q in ("want A", "want B")]
    assert [entry for entry in legend_labels(fig) if entry.startswith("path")] == [k.get_label() for k in keys]
    colour = {line.get_label().removeprefix("path in automaton state "): line.get_color() for line in keys}
    assert len(set(colour.values())) == 2
    paths = [line for line in fig.axes[0].lines if len(line.get_xdata()) > 1 and line.get_linestyle() == "-"]
    assert [line.get_color() for line in paths] == [colour["want A"], colour["want B"]]
    # period k is drawn in the colour of memory[k]: periods 0, 1 in state 0, periods 2, 3 in state 1
    first, second = (np.column_stack([line.get_xdata(), line.get_ydata()]) for line in paths)
    np.testing.assert_array_equal(first, traj.dense_states[:5])
    np.testing.assert_array_equal(second, traj.dense_states[4:])        # it starts where the first ended
    legend = legend_labels(fig)
    assert {"region A", "region B", "region C", "obstacles", "safe set"} <= set(legend)
    assert sorted(t.get_text() for t in fig.axes[0].texts) == ["A", "B", "C"]


def test_figures_name_no_vehicle_by_default_and_read_names_and_units():
    traj = toy_trajectory()
    fig = plot_workspace(traj)
    assert "vehicle" not in fig.axes[0].get_title()
    x_lo, x_hi = fig.axes[0].get_xlim()
    assert x_lo < 0.4 and 1.0 < x_hi < 2.0                  # the path's range, not a 10 x 10 workspace
    assert (fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()) == ("x0", "x1")
    inputs = plot_inputs(traj)
    assert [ax.get_ylabel() for ax in inputs.axes] == ["u0", "u1"] and "vehicle" not in texts(inputs)
    pump = plot_inputs(traj, ("q", "valve"), input_units=("m^3/s", ""))
    assert [ax.get_ylabel() for ax in pump.axes] == ["q [m^3/s]", "valve"]
    assert pump.axes[-1].get_xlabel() == "t [s]"


def test_the_winning_set_says_one_thing_in_its_title_and_colour_bar_and_has_a_legend():
    grid = sc.Grid(sc.Box([0, 0, 0], [1, 1, 1]), 0.5)
    multi = grid.multi_index(np.arange(grid.n_cells))[:, None, :]
    model = sc.SymbolicModel.from_boxes(grid, np.zeros((1, 1)), multi, multi)
    obstacle = sc.Box([0, 0, 0], [0.2, 0.2, 0.5])
    res = synthesize(model, Safety(obstacles=obstacle), semantics="epsilon-close")
    fig = plot_winning_set(res, obstacles=obstacle, safe=sc.Box([0, 0], [1, 1], dims=(0, 1)),
                           state_names=("x", "y", "heading"), state_units=("m", "m", "rad"))
    colour_bar = fig.axes[1]
    assert colour_bar.get_ylabel() == "share of winning cells along (heading)"
    assert "projected on (x, y)" in fig.axes[0].get_title() and "heading" not in fig.axes[0].get_title()
    assert {"obstacles", "safe set"} <= set(legend_labels(fig))
    assert fig.axes[0].get_xlabel() == "x [m]"


def plane_model():
    """A 7 x 7 grid of unit cells; five inputs: stay, or one cell right, left, up or down per step."""
    system = sc.ControlSystem(lambda x, u: u, 2, 2, flow=lambda x, u, t: x + u * t)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    moves = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    return sc.SymbolicModel.growth_bound(system, same, sc.Box([0, 0], [6, 6]), eta=1.0, inputs=moves, tau=1.0)


@pytest.mark.parametrize("choose", ["least-value", "least-norm"])
def test_the_controller_map_shows_the_input_the_controller_applies_at_each_cell(choose):
    from symcontrol.io.plotting import plot_controller

    model = plane_model()
    obstacle = sc.Box([2.5, 0.5], [3.5, 4.5])
    result = synthesize(model, sc.ReachAvoid(sc.Box([4.5, 4.5], [5.5, 5.5]), obstacles=obstacle))
    controller = sc.ConcreteController(result, choose=choose)
    for input_dim in (0, 1, None):
        fig = plot_controller(controller, input_dim=input_dim, obstacles=obstacle, state_names=("x", "y"))
        image = np.ma.filled(fig.axes[0].images[0].get_array().astype(float), np.nan)   # [row = y, column = x]
        assert image.shape == (7, 7)
        for cell in range(model.grid.n_cells):
            i, j = model.grid.multi_index(cell)
            shown = image[j, i]
            if not result.winning[cell]:
                assert np.isnan(shown)
                continue
            decision = controller.decide(model.grid.point(cell))
            if decision.input is None:              # the target: no input, marked apart
                assert np.isnan(shown)
            else:
                assert shown == (decision.input_index if input_dim is None else decision.input[input_dim])
    assert "losing (no controller)" in legend_labels(fig) and "target: no input needed" in legend_labels(fig)


def test_the_controller_map_slices_through_the_given_state():
    from symcontrol.io.plotting import plot_controller

    grid = sc.Grid(sc.Box([0, 0, 0], [2, 2, 2]), 1.0)
    multi = grid.multi_index(np.arange(grid.n_cells))
    stay = multi[:, None, :]
    model = sc.SymbolicModel.from_boxes(grid, np.array([[-1.0], [1.0]]), np.repeat(stay, 2, 1), np.repeat(stay, 2, 1))
    res = synthesize(model, Safety(obstacles=sc.Box([0, 0, 2], [0, 0, 2])), semantics="epsilon-close")
    fig = plot_controller(sc.ConcreteController(res), dims=(2, 0), at=[0.0, 1.9, 0.2], state_names=("a", "b", "c"))
    image = np.ma.filled(fig.axes[0].images[0].get_array().astype(float), np.nan)    # [row = a, column = c]
    for c in range(3):
        for a in range(3):
            cell = int(grid.flat_index(np.array([[a, 2, c]]))[0])            # b fixed at its grid point 2
            expected = model.inputs[res.control[cell], 0] if res.winning[cell] else np.nan
            np.testing.assert_equal(image[a, c], expected)
    assert "b = 2" in fig.axes[0].get_title()
    assert (fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()) == ("c", "a")


def plane_mission():
    from symcontrol.specs.automata import sequence
    from symcontrol.specs.mission import Mission

    regions = {"A": sc.Box([5.5, 0.0], [6.0, 0.5]), "B": sc.Box([0.0, 5.5], [0.5, 6.0])}
    return synthesize(plane_model(), Mission(sequence("A", "B"), regions), semantics="epsilon-close"), regions


def test_a_missions_winning_set_has_one_panel_per_automaton_state():
    from symcontrol.io.plotting import plot_winning_by_automaton_state

    result, regions = plane_mission()
    fig = plot_winning_by_automaton_state(result, labels=regions, state_names=("x", "y"))
    panels = [ax for ax in fig.axes if ax.images]
    assert len(panels) == result.automaton.n_states
    for q, ax in enumerate(panels):
        image = np.asarray(ax.images[0].get_array())
        np.testing.assert_array_equal(image.T.ravel(), result.winning[q].astype(float))   # the grid is 2-D
        assert ax.get_title().startswith(result.automaton.states[q])
    assert {"region A", "region B", "winning cells"} <= set(legend_labels(fig))
    with pytest.raises(sc.InvalidSetError, match="plot_winning_set"):
        plot_winning_by_automaton_state(synthesize(plane_model(), Reach(sc.Box([5.5, 5.5], [6.0, 6.0]))))


TANK = """
[problem]
name = "tank"

[states]
names = ["h", "T"]
units = ["m", "K"]
lower = [0, 0]
upper = [6, 6]
eta = 1.0

[inputs]
names = ["q", "p"]
units = ["m^3/s", "W"]
lower = [-1, -1]
upper = [1, 1]
mu = 1.0

[dynamics]
f = ["q", "p"]
flow = ["h + q * t", "T + p * t"]
tau = 1.0

[growth_bound]
kind = "metzler"
L = [[0, 0], [0, 0]]

[regions]
band = { lower = [0.5, 0.5], upper = [5.5, 5.5] }
A = { lower = [3.5, 0], upper = [6, 2.5] }
B = { lower = [0, 3.5], upper = [2.5, 6] }

[specification]
kind = "safety"
safe = "band"

[simulation]
x0 = [3, 3]
max_steps = 2

[output]
audit_pairs = 0
audit_runs = 0
"""


@pytest.mark.parametrize("mission", [False, True])
def test_solve_writes_every_figure_in_the_problems_names_and_units(tmp_path, mission):
    from symcontrol.app.problems import Problem
    from symcontrol.app.problems.runner import solve

    text = TANK.replace('kind = "safety"\nsafe = "band"', 'kind = "sequence"\nlabels = ["A", "B"]').replace(
        "eta = 1.0", "eta = 0.5") if mission else TANK
    solution = solve(Problem.from_text(text), tmp_path)
    names = {p.name for p in solution.files}
    expected = {"figure1_states.png", "figure2_inputs.png", "states_against_time.png", "winning_set.png",
                "controller_map_q.png", "controller_map_p.png"}
    assert expected <= names
    assert ("winning_set_per_automaton_state.png" in names) == mission
    assert solution.trajectory is not None and solution.trajectory.n_steps == 2
    assert all((tmp_path / name).stat().st_size > 1000 for name in names if name.endswith(".png"))


def test_time_plots_draw_the_safe_set_and_the_target_as_bands_along_each_coordinate():
    traj = toy_trajectory()
    safe = sc.Box([0.2, 0.1], [1.2, 0.9], dims=(0, 1))         # says nothing of the third coordinate
    target = sc.Box([0.9], [1.1], dims=(0,))                   # only of the first
    fig = plot_states(traj, ("x", "y", "theta"), safe=safe, target=target)
    spans = [[(p.get_label(), p.get_y(), pytest.approx(p.get_y() + p.get_height())) for p in ax.patches]
             for ax in fig.axes]                                  # axhspan's rectangles, in data units along y
    assert spans[0] == [("safe set", 0.2, 1.2), ("target", 0.9, 1.1)]
    assert spans[1] == [("safe set", 0.1, 0.9)] and spans[2] == []
    assert {"safe set", "target", "closed loop"} <= set(legend_labels(fig))
    # the workspace figure, without limits, shows the regions whole
    workspace = plot_workspace(traj, safe=safe)
    assert workspace.axes[0].get_xlim()[1] >= 1.2 and workspace.axes[0].get_ylim()[0] <= 0.1
