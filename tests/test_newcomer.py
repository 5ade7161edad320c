"""Issue 18: a newcomer's own problem -- the automatic bound is no trap, bad input is refused in the
user's terms, and the words of the summary mean what they say.

Ground truth: the hand-written Metzler bound of the Dubins car (|d f_xy / d theta| <= |v|, the
heading's row 0), exact radii (a stationary coordinate keeps r0 bit for bit), and problem files
written to break one rule each.
"""

from __future__ import annotations

import csv
import json
import math
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

import symcontrol as sc
from symcontrol.app.cli import app
from symcontrol.app.problems import Problem
from symcontrol.dynamics.jacobian import metzler_exponential
from symcontrol.space.placement import RegionOutsideDomainWarning

DOMAIN = sc.Box([0, 0, -math.pi], [10, 10, math.pi])
INPUT_SET = sc.Box([1, -1], [1, 1])


def dubins(x, u):
    return (u[0] * math.cos(x[2]), u[0] * math.sin(x[2]), u[1])


def turning_with_heading(x, u):   # stationary in theta at omega = 0 only through 0 * (1 + cos(theta) / 10)
    return (u[0] * math.cos(x[2]), u[0] * math.sin(x[2]), u[1] * (1 + math.cos(x[2]) / 10))


# -- 1. the automatic growth bound keeps a stationary coordinate's cell ------------------------------------------
@pytest.mark.parametrize("f", [dubins, turning_with_heading])
@pytest.mark.parametrize("local", [False, True])
def test_a_stationary_heading_keeps_its_radius_bit_for_bit(f, local):
    system = sc.ControlSystem(f, 3, 2, input_set=INPUT_SET)
    bound = sc.GrowthBound.automatic(system, DOMAIN, local=local)
    r0 = np.array([0.1, 0.1, math.pi / 32])
    inputs = np.array([[1.0, 0.0], [1.0, 0.5]])
    radii = bound.radii(r0, inputs, 0.3)
    r = radii.per_input if radii.per_chunk is None else radii.per_chunk(np.array([[5.0, 5.0, 0.3]]))[0]
    assert r[0, 2] == r0[2]                       # omega = 0: theta' = 0, exactly
    # x, y still grow with the heading: |d f_x / d theta| = |sin theta|, up to 1 over the domain, and at least
    # sin(0.3 - r0) over the local cell
    slope = math.sin(0.3 - r0[2]) if local else 1.0
    assert r[0, 0] >= r0[0] + 0.3 * slope * r0[2]
    if f is turning_with_heading:
        assert r[1, 2] != r0[2]                   # omega != 0: theta' depends on theta (it contracts near 0.3)
    else:
        assert r[1, 2] == r0[2]                   # a constant turn rate translates the heading


def test_the_matrix_exponential_of_zero_is_the_identity_exactly():
    r0 = np.array([0.1, 1 / 3, math.pi / 32])
    assert metzler_exponential(np.zeros((1, 3, 3)), r0, 0.7)[0].tolist() == r0.tolist()
    L = np.zeros((1, 3, 3))
    L[0, 0, 2] = 1.0                              # the vehicle's nilpotent L: rows 1 and 2 are zero
    r = metzler_exponential(L, r0, 0.3)[0]
    assert r[1] == r0[1] and r[2] == r0[2] and r[0] >= r0[0] + 0.3 * r0[2]


def test_the_automatic_bound_wins_as_much_as_the_hand_written_metzler_bound():
    """The issue's goal: within 5 % of the Metzler bound's winning set (here it is the same set)."""
    system = sc.ControlSystem(dubins, 3, 2, input_set=INPUT_SET)
    inputs = sc.lattice_points(INPUT_SET, [1, 0.5])
    walls = sc.BoxUnion([sc.Box([3, 0], [3.4, 6], dims=[0, 1]), sc.Box([6.6, 4], [7, 10], dims=[0, 1])])
    spec = sc.ReachAvoid(sc.Box([4.5, 8], [5.5, 9], dims=[0, 1]), obstacles=walls)
    hand = sc.GrowthBound.metzler(lambda u: np.array([[0, 0, abs(u[0])], [0, 0, abs(u[0])], [0, 0, 0]]))
    winning = {}
    for name, bound in (("hand", hand), ("automatic", sc.GrowthBound.automatic(system, DOMAIN))):
        model = sc.SymbolicModel.growth_bound(system, bound, DOMAIN, eta=[0.2, 0.2, 2 * math.pi / 32],
                                              inputs=inputs, tau=0.3, periodic=[2], avoid=spec)
        winning[name] = sc.synthesize(model, spec).n_winning
    assert winning["hand"] > 100
    assert winning["automatic"] >= 0.95 * winning["hand"]


# -- 4. refuse or warn instead of running on ---------------------------------------------------------------------
BASE = """
[states]
names = ["theta", "omega"]
lower = ["-pi", -2]
upper = ["pi", 2]
eta = [0.2, 0.2]
{periodic}
[inputs]
names = ["torque"]
lower = [-1]
upper = [1]
mu = {mu}
[dynamics]
f = ["omega", "-sin(theta) + torque"]
tau = 0.2
[growth_bound]
kind = "automatic"
[regions]
goal = {{ lower = [{goal_lo}, -0.5], upper = [{goal_hi}, 0.5] }}
[specification]
kind = "reach"
target = "goal"
[simulation]
x0 = [{x0}, 0]
"""


def _problem(periodic="", mu=0.5, goal_lo=2.5, goal_hi=3.0, x0=0.0):
    return BASE.format(periodic=periodic, mu=mu, goal_lo=goal_lo, goal_hi=goal_hi, x0=x0)


def test_a_well_formed_file_is_read_without_a_word():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RegionOutsideDomainWarning)
        Problem.from_text(_problem(), "ok.toml")


def test_mu_wider_than_the_input_range_is_an_error_naming_the_range():
    with pytest.raises(sc.SpecificationError, match=r"wide\.toml: \[inputs\] mu: the lattice spacing 3 .*"
                                                    r"range \[-1, 1\] \(width 2\).*spacing <= 2"):
        Problem.from_text(_problem(mu=3.0), "wide.toml")
    with pytest.raises(sc.InvalidSetError, match="wider than its range"):     # the same rule in Python
        sc.lattice_points(sc.Box([-1], [1]), 3.0)
    assert sc.lattice_points(sc.Box([1, -1], [1, 1]), [1, 1]).tolist() == [[1, -1], [1, 0], [1, 1]]  # fixed v = 1


def test_grid_inputs_outside_the_input_set_are_an_error():
    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, input_set=sc.Box([-1], [1]))
    bound = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    with pytest.raises(sc.InvalidSetError, match=r"1 of the 3 inputs lie outside the system's input_set.*\[1\.5\]"):
        sc.SymbolicModel.growth_bound(system, bound, sc.Box([0], [4]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.5]]),
                                      tau=1.0)


def test_regions_that_miss_the_domain_are_errors_and_those_that_stick_out_warnings():
    with pytest.raises(sc.SpecificationError, match=r"missed\.toml: \[regions\] goal misses the domain"):
        Problem.from_text(_problem(goal_lo=5, goal_hi=6), "missed.toml")
    with pytest.warns(RegionOutsideDomainWarning, match=r"\[regions\] goal sticks out of the domain in theta"):
        Problem.from_text(_problem(goal_lo=3.0, goal_hi=3.5), "out.toml")
    # in Python, synthesize says it in the specification's terms
    model = sc.SymbolicModel.from_boxes(sc.Grid(sc.Box([0], [4]), 1.0), np.zeros((1, 1)),
                                        np.arange(5)[:, None, None], np.arange(5)[:, None, None])
    with pytest.raises(sc.InvalidSetError, match="the specification's target misses the domain"):
        sc.synthesize(model, sc.Reach(sc.Box([7], [8])))
    with pytest.warns(RegionOutsideDomainWarning, match="the specification's obstacles sticks out"):
        sc.synthesize(model, sc.ReachAvoid(sc.Box([0], [1]), obstacles=sc.Box([3.5], [9])))


def test_a_region_written_past_the_seam_of_a_periodic_angle_is_neither_refused_nor_warned_about():
    """The grid reads a periodic coordinate modulo its turn: [2.8, 3.5] on [-pi, pi] is the wrapped box
    [2.8, pi] u [-pi, 3.5 - 2 pi], and [3.5, 4.0] lies wholly past pi, yet holds cells."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RegionOutsideDomainWarning)
        for lo, hi in ((2.8, 3.5), (3.5, 4.0)):
            problem = Problem.from_text(_problem(periodic='periodic = ["theta"]', goal_lo=lo, goal_hi=hi), "p.toml")
            grid = sc.Grid(problem.domain, problem.eta, periodic=problem.periodic)
            assert problem.spec.target_set.cells(grid, "inside").any()
    with pytest.warns(RegionOutsideDomainWarning, match="sticks out of the domain in theta"):   # not periodic
        Problem.from_text(_problem(goal_lo=2.8, goal_hi=3.5), "p.toml")


def test_a_region_on_the_rim_of_cells_past_the_domain_counts_and_is_not_refused():
    """Cells reach half a cell past D: an obstacle at [6.2, 6.4] on D = [0, 6] (eta 1) makes cell 6
    ([5.5, 6.5]) unsafe, as it did before these checks; it is no error."""
    stay = np.arange(7)[:, None, None]          # each cell's one successor is itself
    model = sc.SymbolicModel.from_boxes(sc.Grid(sc.Box([0], [6]), 1.0), np.zeros((1, 1)), stay, stay)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RegionOutsideDomainWarning)
        cells = sc.Box([-0.5], [6.5])               # the cells' extent, past D = [0, 6] by half a cell
        result = sc.synthesize(model, sc.Safety(cells, obstacles=sc.Box([6.2], [6.4])))
        free = sc.synthesize(model, sc.Safety(cells))
    assert free.winning.all() and result.winning.tolist() == [True] * 6 + [False]


def test_input_lattices_whose_last_point_rounds_past_the_bound_are_accepted():
    """k_first mu + i mu may land an ulp past a bound that is a lattice point (0.30000000000000004 for
    0.3): such an input is U's, and must not be refused."""
    for upper in (0.3, 0.7, 0.9, 1.3):
        U = sc.Box([-1], [upper])
        inputs = sc.lattice_points(U, 0.1)
        system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, input_set=U)
        bound = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
        model = sc.SymbolicModel.growth_bound(system, bound, sc.Box([0], [4]), eta=1.0, inputs=inputs, tau=1.0)
        assert model.n_inputs == len(inputs) >= 14


def test_x0_outside_the_domain_is_an_error_when_the_file_is_read_with_the_periodic_hint():
    with pytest.raises(sc.SpecificationError, match=r"\[simulation\] x0: x0 = \[5\.0, 0\.0\] is outside the grid: "
                                                    r"theta = 5\.0 is outside its cells, which cover \[-3\.1, 3\.1\]"):
        Problem.from_text(_problem(x0=5.0), "far.toml")
    # pi on a non-periodic [-pi, pi] with eta 0.2: the last cell ends at 3.1 + 0.1 < pi
    with pytest.raises(sc.SpecificationError, match=r"spans a full turn: if theta is an angle, make it periodic "
                                                    r"\(\[states\] periodic = \[\"theta\"\]\)"):
        Problem.from_text(_problem(x0='"pi"'), "edge.toml")
    Problem.from_text(_problem(periodic='periodic = ["theta"]', x0='"pi"'), "angle.toml")   # the fix reads
    # the cells reach half a cell past D (omega's last cell is [1.9, 2.1]) and are the model's states:
    # 2.05 is in one, 2.15 in none
    Problem.from_text(_problem().replace("x0 = [0.0, 0]", "x0 = [0.0, 2.05]"), "rim.toml")
    with pytest.raises(sc.SpecificationError, match=r"omega = 2\.15 is outside its cells, which cover \[-2\.1, 2\.1\]"):
        Problem.from_text(_problem().replace("x0 = [0.0, 0]", "x0 = [0.0, 2.15]"), "edge.toml")


# -- 5. advice in the user's language ----------------------------------------------------------------------------
TANKS = """
[states]
names = ["h1", "h2"]
lower = [0, 0]
upper = [1, 1]
eta = 0.05
[inputs]
names = ["q"]
lower = [0]
upper = [1]
mu = 0.25
[dynamics]
f = ["q - 0.5 * {sqrt}(h1)", "0.5 * sqrt(h1) - 0.4 * sqrt(h2)"]
tau = 0.2
[growth_bound]
kind = "automatic"
{local}
[regions]
band = {{ lower = [0.2, 0.2], upper = [0.8, 0.8] }}
[specification]
kind = "safety"
safe = "band"
"""


def test_the_global_bound_that_fails_advises_the_file_key_and_the_key_then_works():
    problem = Problem.from_text(TANKS.format(sqrt="sqrt", local=""), "tanks.toml")
    with pytest.raises(sc.BoundError) as caught:
        problem.build()
    message = str(caught.value)
    assert "set [growth_bound] local = true" in message and "local=True" not in message
    assert "automatic_growth_bound" not in message and "GrowthBound.automatic" not in message
    fixed = Problem.from_text(TANKS.format(sqrt="sqrt", local="local = true"), "tanks.toml")
    assert fixed.synthesize(fixed.build()).n_winning > 0
    # from Python the same failure names the Python argument
    with pytest.raises(sc.BoundError, match=r"GrowthBound.automatic\(system, domain, local=True\)"):
        problem.growth_bound(np.array([0.025, 0.025]), problem.inputs, 0.2)


def test_an_expression_error_suggests_the_allowed_spelling():
    with pytest.raises(sc.SpecificationError, match=r"attribute access \(np\.sqrt\) is not allowed: write sqrt\(\.\.\.\)"):
        Problem.from_text(TANKS.format(sqrt="np.sqrt", local=""), "np.toml")


def test_a_nonfinite_successor_advises_the_file_key_that_exists():
    text = """
[states]
names = ["x"]
lower = [-1]
upper = [1]
eta = 0.25
[inputs]
names = ["u"]
lower = [0]
upper = [1]
mu = 1
[dynamics]
f = ["sqrt(x) + u"]
tau = 0.1
{nonfinite}
[growth_bound]
kind = "metzler"
L = [[0]]
[regions]
safe = {{ lower = [-1], upper = [1] }}
[specification]
kind = "safety"
safe = "safe"
"""
    problem = Problem.from_text(text.format(nonfinite=""), "nan.toml")
    with pytest.raises(sc.DynamicsError, match=r'set \[dynamics\] nonfinite = "unsafe"') as caught:
        problem.build()
    assert "nonfinite='unsafe'" not in str(caught.value)
    unsafe = Problem.from_text(text.format(nonfinite='nonfinite = "unsafe"'), "nan.toml")
    model = unsafe.build()
    assert model.parameters["n_nonfinite_pairs"] > 0
    with pytest.raises(sc.SpecificationError, match=r'\[dynamics\] nonfinite: must be "error" .* or "unsafe"'):
        Problem.from_text(text.format(nonfinite='nonfinite = "skip"'), "nan.toml")


def test_a_slip_in_f_is_not_answered_with_write_a_growth_bound():
    box = sc.Box([0, 0], [1, 1])
    slip = sc.ControlSystem(lambda x, u: (x[1], u - x[0]), 2, 1, input_set=sc.Box([0], [1]))
    with pytest.raises(sc.BoundError, match=r"where a number belongs: is u or x written where u\[0\] or x\[0\]") as caught:
        sc.GrowthBound.automatic(slip, box)(np.array([0.1, 0.1]), np.array([[0.5]]), 0.1)
    assert "Write a GrowthBound" not in str(caught.value) and "write x[0], u[0]" in str(caught.value)
    branch = sc.ControlSystem(lambda x, u: (x[1] if x[0] > 0 else 0.0, u[0]), 2, 1, input_set=sc.Box([0], [1]))
    with pytest.raises(sc.BoundError, match="branches on the state.*write a GrowthBound for this system"):
        sc.GrowthBound.automatic(branch, box)(np.array([0.1, 0.1]), np.array([[0.5]]), 0.1)


def test_every_error_pickles_with_its_advice():
    """Errors travel to and from Dask workers: each class, its message, its fix and its own attributes."""
    import pickle

    from tblib import pickling_support   # as Dask and pytest-xdist pickle errors

    from symcontrol.core import errors

    pickling_support.install()

    for name in errors.__all__:
        cls = getattr(errors, name)
        error = cls("no bound", ["an estimate"]) if cls is sc.NotVerifiedError else cls("no bound")
        error.fix = ("pass local=True", "set [growth_bound] local = true")
        again = pickle.loads(pickle.dumps(error))
        assert type(again) is cls and str(again) == "no bound: pass local=True", name
        assert again.in_file_terms() == "no bound: set [growth_bound] local = true", name
        if cls is sc.NotVerifiedError:
            assert again.estimated == ["an estimate"]


# -- 6. words ----------------------------------------------------------------------------------------------------
SAFE_LINE = """
[states]
names = ["x"]
lower = [0]
upper = [4]
eta = 1.0
[inputs]
names = ["u"]
lower = [-1]
upper = [1]
mu = 1.0
[dynamics]
f = ["u"]
tau = 1.0
flow = ["x + u * t"]
[growth_bound]
kind = "metzler"
L = [["0"]]
[regions]
band = { lower = [0.5], upper = [3.5] }
[specification]
kind = "safety"
safe = "band"
[simulation]
x0 = [2.2]
max_steps = 7
[output]
figures = false
audit_pairs = 0
audit_runs = 0
"""


def test_a_safety_run_says_it_stayed_safe_and_arrives_nowhere(tmp_path):
    path = tmp_path / "line.toml"
    path.write_text(SAFE_LINE)
    ran = CliRunner().invoke(app, ["solve", str(path), "--out", str(tmp_path / "out"), "-q"])
    assert ran.exit_code == 0, ran.output
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["closed_loop"] == "stayed safe for all 7 sampling periods (7 s)"
    assert "arrival_step" not in summary
    assert "stayed safe for all 7 sampling periods" in " ".join(ran.output.split())
    assert "arrival step" not in ran.output and "max-steps" not in ran.output
    states = [float(row[1]) for row in list(csv.reader(open(tmp_path / "out" / "trajectory.csv")))[1:]]
    assert len(states) == 8 and all(0.5 <= x <= 3.5 for x in states)


def test_simulate_takes_the_controller_first_and_x0_as_expressions(tmp_path):
    path = tmp_path / "line.toml"
    path.write_text(SAFE_LINE)
    runner = CliRunner()
    assert runner.invoke(app, ["solve", str(path), "--out", str(tmp_path / "out"), "-q"]).exit_code == 0
    controller = tmp_path / "out" / "controller.scz"
    ran = runner.invoke(app, ["simulate", str(controller), "--system", str(path), "--x0", "pi - 1/2",
                              "--out", str(tmp_path / "sim")])
    assert ran.exit_code == 0, ran.output
    first = list(csv.reader(open(tmp_path / "sim" / "trajectory.csv")))[1]
    assert float(first[1]) == math.pi - 0.5
    old = runner.invoke(app, ["simulate", str(path), str(controller), "--out", str(tmp_path / "old")])
    assert old.exit_code == 0 and "the order is now" in old.output
    bad = runner.invoke(app, ["simulate", str(controller), "--system", str(path), "--x0", "1, 2"])
    assert bad.exit_code == 2 and "--x0 needs 1 values (x)" in bad.output


def test_verify_keeps_to_its_time_budget_and_says_how_many_runs_it_made(tmp_path):
    path = tmp_path / "line.toml"
    path.write_text(SAFE_LINE.replace("max_steps = 7", "max_steps = 7\n"))
    runner = CliRunner()
    assert runner.invoke(app, ["solve", str(path), "--out", str(tmp_path / "out"), "-q"]).exit_code == 0
    controller = tmp_path / "out" / "controller.scz"
    ran = runner.invoke(app, ["verify", str(controller), "--system", str(path), "--runs", "5", "--pairs", "50",
                              "--max-steps", "20", "--seconds", "0", "-q", "--json", str(tmp_path / "r.json")])
    assert ran.exit_code == 0, ran.output
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["n_runs"] == 5 == report["n_runs_asked"]
    short = sc.audit(sc.load(controller).result, Problem.from_file(path).system, n_pairs=10, n_runs=1000,
                     max_steps=2000, seconds=1e-6)
    assert short.n_runs == 1 and short.n_runs_asked == 1000   # one run at least, then the budget stops it


def test_dir_lists_the_api_not_the_modules_helpers():
    names = dir(sc)
    assert {"Any", "TYPE_CHECKING", "importlib", "warnings"}.isdisjoint(names)
    assert {"ControlSystem", "synthesize", "SymbolicModel", "__version__"} <= set(names)


def test_help_texts_print_what_they_mean():
    shown = " ".join(CliRunner().invoke(app, ["solve", "--help"], env={"COLUMNS": "200"}).output.split())
    assert "60% of the available memory" in shown and "%%" not in shown
    assert "pip install 'symcontrol[dask]'" in shown


def test_the_demo_banner_is_one_line(tmp_path):
    ran = CliRunner().invoke(app, ["demo", "vehicle", "--out", str(tmp_path / "d"), "-q", "--audit-pairs", "0",
                                   "--audit-runs", "0", "--eta", "0.4"])
    banner = ran.output.splitlines()[0]
    assert banner.startswith("symcontrol demo vehicle: reach-and-stay") and banner.endswith("guaranteed semantics")


PATROL_LINE = """
[states]
names = ["x"]
lower = [0]
upper = [6]
eta = 1.0
[inputs]
names = ["u"]
lower = [-1]
upper = [1]
mu = 1.0
[dynamics]
f = ["u"]
tau = 1.5
flow = ["x + u * t"]
[growth_bound]
kind = "metzler"
L = [["0"]]
[regions]
A = { lower = [0], upper = [1.5] }
B = { lower = [4.5], upper = [6] }
W = { lower = [2.5], upper = [5.5] }
[specification]
kind = "@KIND@"
@KEYS@
[simulation]
x0 = [0.2]
max_steps = @STEPS@
[output]
figures = false
audit_pairs = 0
audit_runs = 0
"""


def _line(kind: str, keys: str, steps: int) -> str:
    return PATROL_LINE.replace("@KIND@", kind).replace("@KEYS@", keys).replace("@STEPS@", str(steps))


def test_a_patrol_counts_every_winning_product_state_and_says_so(tmp_path):
    path = tmp_path / "patrol.toml"
    text = _line(kind="patrol", keys='labels = ["A", "B"]', steps=20)
    path.write_text(text.replace("eta = 1.0", "eta = 0.5").replace("mu = 1.0", "mu = 0.5"))
    ran = CliRunner().invoke(app, ["solve", str(path), "--out", str(tmp_path / "out"), "-q"], env={"COLUMNS": "200"})
    assert ran.exit_code == 0, ran.output
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["acceptance"] == "buchi"
    assert summary["n_winning"] == sum(summary["n_winning_per_automaton_state"].values())   # accepting ones too
    assert "winning product states " in ran.output and "not yet accepted" not in ran.output
    assert summary["closed_loop"].startswith("entered an accepting automaton state")


@pytest.mark.parametrize("steps, stayed", [(30, True), (3, False)])
def test_a_reach_and_stay_run_says_whether_it_stayed(tmp_path, steps, stayed):
    path = tmp_path / "stay.toml"
    text = _line(kind="reach-and-stay", keys='target = "W"', steps=steps)
    path.write_text(text.replace("max_steps", "steps_after_arrival = 5\nmax_steps"))
    ran = CliRunner().invoke(app, ["solve", str(path), "--out", str(tmp_path / "out"), "-q"])
    assert ran.exit_code == 0, ran.output
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    states = [float(row[1]) for row in list(csv.reader(open(tmp_path / "out" / "trajectory.csv")))[1:]]
    arrival = next(k for k, x in enumerate(states) if 2.5 <= x <= 5.5)   # from the written run itself
    after = len(states) - 1 - arrival
    assert all(2.5 <= x <= 5.5 for x in states[arrival:])
    head = f"reached the target at step {arrival} (t = {1.5 * arrival:g} s)"
    if stayed:
        assert after == 5 and summary["closed_loop"] == f"{head} and stayed in it for the 5 steps simulated after"
    else:
        assert after < 5 and summary["closed_loop"] == (f"{head} and was in it for the {after} steps simulated "
                                                        "after (max_steps ended the run)")
