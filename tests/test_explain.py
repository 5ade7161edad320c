"""result.explain(x0): each diagnosis on a model built to show it, against ground truth worked out by hand
(and, for the suggested fixes, by rebuilding with them and seeing x0 win)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.app.problems import Problem
from symcontrol.specs.automata import sequence
from symcontrol.synthesis.explanation import Code
from symcontrol.synthesis.measures import covers_source, scan_posts, sure_progress

#: x' = u, integrated exactly; a growth bound of zero growth (the cell moves rigidly).
LINE = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
RIGID = sc.GrowthBound.metzler(np.zeros((1, 1)))
STEPS = np.array([[-1.0], [0.0], [1.0]])
REACH = sc.ReachAvoid(sc.Box([3.0], [4.0]))


def line_model(tau: float, eta, growth=RIGID, inputs=STEPS, domain=(0.0, 4.0)):
    return sc.SymbolicModel.growth_bound(LINE, growth, sc.Box([domain[0]], [domain[1]]), eta=eta, inputs=inputs,
                                         tau=tau)


def right_moves(n: int, top_disabled: bool = True):
    """States 0..n-1 on a line of unit cells, one input that moves one cell right (off the end: disabled)."""
    grid = sc.Grid(sc.Box([0], [n - 1]), 1.0)
    idx = np.arange(n)[:, None, None]
    lower, upper = idx + 1, idx + 1
    if top_disabled:
        lower[-1], upper[-1] = 1, 0
    return sc.SymbolicModel.from_boxes(grid, np.zeros((1, 1)), lower, upper)


# -- self-covering posts: the move per period is too short -------------------------------------------

def test_self_covering_posts_name_the_tau_and_the_eta_that_then_win():
    # one period moves |u| tau = 0.05, a quarter of a cell of 0.2: every post holds its own cell
    result = sc.synthesize(line_model(0.05, 0.2), REACH, x0=[1.0])
    assert not result.realizable
    why = result.explain(system=LINE, names=["position"])
    assert not why.wins and why.codes[0] == Code.SELF_COVERING
    found = why.finding("self-covering").numbers
    assert found["x0_self_covering_pairs"] == found["x0_enabled_pairs"] == 3
    assert found["model_self_covering_pairs"] == found["model_enabled_pairs"]        # all of them
    assert found["x0_move"] == pytest.approx(0.25) and found["median_move"] == pytest.approx(0.25)
    # 2.5 cells of 0.2 in one period at |u| = 1: tau = 0.5; or eta = 0.05 / 2.5 = 0.02 at tau = 0.05
    assert found["suggested_tau"] == pytest.approx(0.5) and found["suggested_eta"] == pytest.approx([0.02])
    assert found["x0_move_there"] == pytest.approx(2.5)
    assert why.finding("self-covering").suggestion == "eta=0.02, or tau=0.5"
    # the acceptance of issue 18: the fix explain names then wins
    assert sc.synthesize(line_model(found["suggested_tau"], 0.2), REACH, x0=[1.0]).realizable
    assert sc.synthesize(line_model(0.05, found["suggested_eta"]), REACH, x0=[1.0]).realizable


def test_suggestions_speak_the_problem_files_keys():
    result = sc.synthesize(line_model(0.05, 0.2), REACH, x0=[1.0])
    finding = result.explain(system=LINE, keys="file").finding(Code.SELF_COVERING)
    assert finding.suggestion == "[states] eta = 0.02, or [dynamics] tau = 0.5"
    assert finding.fix == ("eta=0.02, or tau=0.5", finding.suggestion)


def test_without_the_system_no_tau_is_guessed():
    result = sc.synthesize(line_model(0.05, 0.2), REACH, x0=[1.0])
    finding = result.explain().finding(Code.SELF_COVERING)
    assert "suggested_tau" not in finding.numbers and "system=" in finding.suggestion


PENDULUM = """
[problem]
name = "pendulum swing-up, coarse in omega"
[parameters]
g = 9.81
l = 1.0
b = 0.2
[states]
names = ["theta", "omega"]
lower = ["-pi", -6]
upper = ["pi", 6]
eta = [0.05, 0.2]
periodic = ["theta"]
[inputs]
names = ["torque"]
lower = [-3]
upper = [3]
mu = 1.0
[dynamics]
f = ["omega", "-g / l * sin(theta) - b * omega + torque"]
tau = 0.1
[growth_bound]
kind = "automatic"
[regions]
up = { union = [ { lower = [2.8, -1], upper = ["pi", 1] }, { lower = ["-pi", -1], upper = [-2.8, 1] } ] }
[specification]
kind = "reach"
target = "up"
[simulation]
x0 = [0, 0]
"""


def test_a_slow_pendulum_is_told_the_finer_eta_that_then_wins():
    # from rest, torque 3 for 0.1 s gives omega at most 0.3 (gravity and damping only take away): 1.5
    # cells of 0.2 a period; the best post of x0's cell starts one cell away, and the swing-up is lost
    problem = Problem.from_text(PENDULUM)
    result = problem.synthesize(problem.build())
    assert not result.realizable
    why = result.explain(system=problem.system, names=problem.state_names, input_names=problem.input_names,
                         keys="file")
    slow = why.finding(Code.SLOW)
    assert slow.numbers["x0_sure_progress"] == 1
    assert 1.4 < slow.numbers["x0_move"] <= 1.5
    eta = slow.numbers["suggested_eta"]
    assert slow.suggestion.startswith(f"[states] eta = [{eta[0]:.3g}, {eta[1]:.3g}]")
    finer = Problem.from_text(PENDULUM.replace("eta = [0.05, 0.2]", f"eta = {eta}"))
    assert finer.synthesize(finer.build()).realizable


def test_a_target_narrower_than_every_post_is_measured_and_a_finer_eta_fits_one():
    # 1.5 cells a period, never stationary: every post is 2 cells wide; the target [3.0, 3.4] holds one
    # whole cell of 0.2 (the cell [3.1, 3.3]), so no post fits in it
    inputs = np.array([[-1.0], [1.0]])
    spec = sc.ReachAvoid(sc.Box([3.0], [3.4]))
    result = sc.synthesize(line_model(0.3, 0.2, inputs=inputs), spec, x0=[1.0])
    assert not result.realizable
    narrow = result.explain(names=["position"]).findings[0]
    assert narrow.code == Code.TARGET_NARROW
    assert (narrow.numbers["target_runs"], narrow.numbers["narrowest_post"]) == ([1], [2])
    assert "at most 1 cell across in position, where no post is narrower than 2" in narrow.sentence
    assert narrow.suggestion.startswith("eta=0.066")                 # 0.2 * 1 / (2 + 1), rounded down
    assert sc.synthesize(line_model(0.3, 0.066, inputs=inputs), spec, x0=[1.0]).realizable


# -- wide posts: a loose growth bound ------------------------------------------------------------------

def test_wide_posts_are_measured_against_the_width_worked_out_by_hand():
    # L = ln 5 / tau: the radius grows five-fold, 0.5 -> 2.5 cells. u = 3.25 moves 3.25 cells, so the
    # box [3.25 - 2.5, 3.25 + 2.5] = [0.75, 5.75] in cell units covers cells 1 .. 6: six cells.
    tau = 1.0
    loose = sc.GrowthBound.metzler(np.array([[math.log(5.0) / tau]]))
    model = line_model(tau, 1.0, growth=loose, inputs=np.array([[3.25]]), domain=(0.0, 40.0))
    assert (int(model.post[10, 0, 0, 0]), int(model.post[10, 0, 1, 0])) == (1, 6)     # the hand computation
    spec = sc.ReachAvoid(sc.Box([37.2], [37.8]))
    result = sc.synthesize(model, spec, x0=[2.0])
    assert not result.realizable
    why = result.explain(names=["position"])
    wide = why.finding(Code.WIDE_POSTS)
    assert wide.numbers["median_width"] == [6] and wide.numbers["x0_median_width"] == [6.0]
    assert "6 cells wide in position" in wide.sentence
    assert "GrowthBound.metzler" in wide.suggestion
    assert "[growth_bound] L" in result.explain(keys="file").finding(Code.WIDE_POSTS).suggestion


def test_an_automatic_global_bound_is_told_to_go_local_which_then_wins():
    # x' = 2 sin(2x) + u on [-1.6, 1.6]: the global Jacobian bound 4 widens a cell e^(4 * 0.3) = 3.3-fold
    # in a period, from 1 cell to a box 3.3 cells wide, which covers 4 or 5 cells
    system = sc.ControlSystem(lambda x, u: (2 * math.sin(2 * x[0]) + u[0],), 1, 1)
    domain, inputs = sc.Box([-1.6], [1.6]), np.array([[-1.0], [1.0]])
    spec = sc.ReachAvoid(sc.Box([1.3], [1.6]))
    model = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, domain), domain, eta=0.05,
                                          inputs=inputs, tau=0.3)
    result = sc.synthesize(model, spec, x0=[0.05])
    assert not result.realizable
    wide = result.explain(keys="file").finding(Code.WIDE_POSTS)
    assert wide.numbers["median_width"][0] in (4, 5)
    assert wide.suggestion.startswith("[growth_bound] local = true")
    assert "GrowthBound.automatic(system, domain, local=True)" in wide.fix[0]
    local = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, domain, local=True), domain,
                                          eta=0.05, inputs=inputs, tau=0.3)
    assert sc.synthesize(local, spec, x0=[0.05]).realizable


# -- where x0 is -----------------------------------------------------------------------------------------

def test_x0_outside_the_domain():
    result = sc.synthesize(line_model(0.5, 0.2), REACH, x0=[1.0])
    why = result.explain([5.0], names=["position"])
    assert why.codes == (Code.OUTSIDE_DOMAIN,) and not why.wins
    assert "position = 5 is above 4" in why.findings[0].sentence


def test_x0_inside_an_obstacle_and_a_cell_touching_one():
    spec = sc.ReachAvoid(sc.Box([3.0], [4.0]), obstacles=sc.Box([1.95], [2.05]))
    model = line_model(0.5, 0.2)
    result = sc.synthesize(model, spec, x0=[0.5])
    inside = result.explain([2.0])
    assert inside.codes == (Code.IN_OBSTACLE,) and inside.findings[0].sentence == "x0 is inside an obstacle."
    # x0 = 1.83 lies in the cell [1.7, 1.9] (centre 1.8), which does not touch [1.95, 2.05]: the cell
    # [1.9, 2.1] does. x0 = 1.91 lies in that one, 0.04 from the obstacle.
    near = result.explain([1.91])
    finding = near.finding(Code.IN_OBSTACLE)
    assert finding.numbers["distance"] == pytest.approx(0.04)
    eta = finding.numbers["eta_limit"]
    assert eta == pytest.approx(0.04)
    fixed = line_model(0.5, 0.038)            # the suggestion: eta <= 0.95 * 0.04, rounded down
    assert "eta=0.038" in finding.suggestion
    cells = fixed.grid.containing_cells(np.array([1.91]))
    assert not spec.avoided(fixed.grid, "guaranteed").reshape(-1)[cells].any()


def test_x0_in_an_unsafe_cell():
    spec = sc.ReachAvoid(sc.Box([3.0], [4.0]), safe=sc.Box([0.5], [4.0]))
    result = sc.synthesize(line_model(0.5, 0.2), spec, x0=[1.0])
    assert result.explain([0.4]).codes == (Code.UNSAFE,)


def test_x0_whose_every_post_leaves_the_domain():
    model = right_moves(5)
    result = sc.synthesize(model, sc.Safety(), semantics="epsilon-close", x0=[4.0])
    why = result.explain()
    assert why.codes[0] == Code.NO_INPUT
    leaving = why.finding(Code.LEAVES_DOMAIN)                 # 1 of the 5 pairs: the last cell's
    assert (leaving.numbers["disabled_pairs"], leaving.numbers["pairs"]) == (1, 5) and not leaving.cause


def test_the_best_post_from_x0_counts_its_losing_cells():
    # right moves onto an obstacle at 3: from 2 the only post is the obstacle's cell
    model = right_moves(6)
    spec = sc.ReachAvoid(sc.Box([5], [5]), obstacles=sc.Box([3], [3]))
    result = sc.synthesize(model, spec, semantics="epsilon-close", x0=[1.0])
    finding = result.explain().finding(Code.POSTS_LOSE)
    assert (finding.numbers["post_cells"], finding.numbers["losing_cells"], finding.numbers["unsafe_cells"]) == (1, 1, 0)
    assert result.explain([2.0]).finding(Code.POSTS_LOSE).numbers["unsafe_cells"] == 1


# -- a winning x0 ------------------------------------------------------------------------------------------

def test_a_winning_x0_says_its_value_and_what_it_counts():
    result = sc.synthesize(right_moves(5), sc.Reach(sc.Box([4], [4])), semantics="epsilon-close")
    why = result.explain([1.0])
    assert why.wins and why.codes == (Code.WINS,)
    assert why.findings[0].numbers["value"] == 3                      # 1 -> 2 -> 3 -> 4
    assert "worst-case sampling periods to the target" in str(why)
    json.dumps(why.to_dict())


# -- missions: an automaton stuck behind a wall -------------------------------------------------------------

MOVES = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])


def grid_walk(n: int = 10):
    """An n x n grid of unit cells, inputs that move one cell east, west, north, south (off the grid: disabled)."""
    grid = sc.Grid(sc.Box([0, 0], [n - 1, n - 1]), 1.0)
    multi = grid.multi_index(np.arange(grid.n_cells))
    lower = multi[:, None, :] + MOVES[None, :, :]
    enabled = np.all((lower >= 0) & (lower <= n - 1), axis=2)
    return sc.SymbolicModel.from_boxes(grid, np.arange(len(MOVES), dtype=float)[:, None], lower, lower.copy(),
                                       enabled)


def test_a_mission_names_the_stuck_automaton_state_and_the_label_behind_the_wall():
    # B is the point (8, 8); the wall is the points x = 7 or y = 7 with both >= 7 (the grid ends at 9):
    # no move of one cell enters B. A at (1, 1) and C at (1, 8) are open.
    wall = sc.BoxUnion([sc.Box([6.9, 6.9], [7.1, 9.0]), sc.Box([6.9, 6.9], [9.0, 7.1])])
    labels = {"A": sc.Box([0.9, 0.9], [1.1, 1.1]), "B": sc.Box([7.9, 7.9], [8.1, 8.1]), "C": sc.Box([0.9, 7.9], [1.1, 8.1])}
    mission = sc.Mission(sequence("A", "B", "C"), labels, obstacles=wall)
    result = sc.synthesize(grid_walk(), mission, x0=[0.0, 0.0], semantics="epsilon-close")
    assert not result.realizable
    why = result.explain()
    stuck = why.finding(Code.AUTOMATON_STUCK)
    assert stuck.numbers["stuck_state"] == "visited 1" and stuck.numbers["labels"] == "B"
    assert stuck.numbers["n_winning_per_automaton_state"]["visited 1"] == 0
    assert stuck.numbers["n_winning_per_automaton_state"]["visited 2"] > 0       # C is reachable, from elsewhere
    assert stuck.numbers["entry_cells"] == 1 and stuck.numbers["entry_cells_winning"] == 0   # B's one cell, walled in
    assert "stuck in 'visited 1'" in stuck.sentence and "stuck between B and C" in stuck.sentence
    assert stuck.numbers["x0_automaton_states"] == ["visited 0"]
    # without the wall the same mission wins, and says so
    open_result = sc.synthesize(grid_walk(), sc.Mission(sequence("A", "B", "C"), labels), x0=[0.0, 0.0],
                                semantics="epsilon-close")
    won = open_result.explain()
    assert won.wins and "until the mission is done" in won.findings[0].sentence


# -- the measures themselves -----------------------------------------------------------------------------------

def test_periodic_boxes_read_modulo_the_turn():
    period = np.array([8], dtype=np.int32)
    lo = np.array([[7], [1], [-9], [5], [-3]], dtype=np.int32)
    hi = np.array([[9], [3], [-7], [6], [-2]], dtype=np.int32)
    assert covers_source(lo, hi, period).tolist() == [True, False, True, False, False]
    # [1, 3]: one cell past 0; [5, 6]: two cells short of 8; [-3, -2]: two cells short of 0
    assert sure_progress(lo, hi, period).tolist() == [0, 1, 0, 2, 2]
    line = np.array([0], dtype=np.int32)
    assert sure_progress(np.array([[2], [-4]]), np.array([[3], [-2]]), line).tolist() == [2, 2]


def test_large_models_are_scanned_on_a_sample_and_say_so():
    model = line_model(0.05, 0.01)                                # 401 cells x 3 inputs
    full, sample = scan_posts(model), scan_posts(model, pair_limit=300)
    assert not full.sampled and full.n_pairs == 401 * 3
    assert sample.sampled and sample.n_pairs == 300 and "sample" in sample.note()


def test_bad_arguments_are_refused_by_name():
    result = sc.synthesize(right_moves(5), sc.Reach(sc.Box([4], [4])), semantics="epsilon-close")
    with pytest.raises(sc.ArgumentTypeError, match="x0"):
        result.explain()
    with pytest.raises(sc.ArgumentTypeError, match="keys"):
        result.explain([1.0], keys="toml")
    with pytest.raises(sc.ArgumentTypeError, match="names"):
        result.explain([1.0], names=["a", "b"])


def test_a_label_on_no_safe_cell_is_named_when_no_automaton_state_wins():
    """Patrol A and B, with B drawn inside the wall: nothing wins in any automaton state, and the
    reason is that B holds on no safe cell (counted here from the label's own cells)."""
    walls = sc.Box([2.0], [3.0])
    model = sc.SymbolicModel.growth_bound(LINE, RIGID, sc.Box([0.0], [6.0]), eta=0.5, inputs=STEPS, tau=0.5,
                                          avoid=sc.ReachAvoid(sc.Box([5.0], [6.0]), obstacles=walls))
    from symcontrol.specs.automata import patrol

    mission = sc.Mission(patrol("A", "B"), {"A": sc.Box([0.0], [1.5]), "B": sc.Box([2.2], [2.6])}, obstacles=walls)
    result = sc.synthesize(model, mission, x0=[0.7])
    assert result.n_winning == 0
    stuck = result.explain(names=["position"]).finding("automaton-stuck")
    assert stuck is not None and stuck.numbers["labels_on_no_safe_cell"] == ["B"]
    assert "B holds on no safe cell" in stuck.sentence and "widen the region of B" in stuck.suggestion


def test_posts_three_cells_wide_from_an_exact_bound_are_not_blamed_on_the_growth_bound():
    """x' = u + 2 with L = 0 (exact): a cell moved by 1, 2 or 3 cells lands on faces and covers 3 cells;
    that is the cover of a rigid move, not a wide growth bound."""
    line = sc.ControlSystem(lambda x, u: (u[0] + 2,), 1, 1, flow=lambda x, u, t: x + (u + 2) * t)
    model = sc.SymbolicModel.growth_bound(line, RIGID, sc.Box([0.0], [4.0]), eta=1.0, inputs=STEPS, tau=1.0)
    result = sc.synthesize(model, sc.Safety(sc.Box([0.5], [3.5])), x0=[2.2])
    assert not result.realizable
    widths = [hi - lo + 1 for c in range(model.n_states) for j in model.enabled_inputs(c)
              for lo, hi in [model.post_box(c, j)] if model.post_box(c, j) is not None]
    assert max(np.ravel(widths)) <= 3
    assert result.explain(system=line).finding("wide-posts") is None
