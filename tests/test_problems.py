"""Problem files: every file of examples/ solves end to end, the files reproduce their sources' models
(the demo's, SCOTS's, the systems modules'), and malformed files are errors naming the file and the field."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.systems import vehicle
from symcontrol.core.errors import SpecificationError
from symcontrol.app.problems import load_problem, solve

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: Examples that take more than a few seconds: the full aircraft, about a minute and 4.6 GB (its audit),
#: the cut-down aircraft (about 12 s) and the Dubins car's mission (a million states, about 20 s).
SLOW = {"aircraft.toml", "aircraft_coarse.toml", "dubins_sequence.toml"}


def example_params():
    return [pytest.param(path.name, marks=pytest.mark.slow) if path.name in SLOW else path.name
            for path in sorted(EXAMPLES.glob("*.toml"))]


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """``solved(name)``: the solution of an example and its output directory, solved once per module."""
    cache = {}

    def get(name: str):
        if name not in cache:
            out = tmp_path_factory.mktemp(name.removesuffix(".toml"))
            cache[name] = solve(load_problem(EXAMPLES / name), out), out
        return cache[name]

    return get


def test_the_examples_are_there():
    names = {path.name for path in EXAMPLES.glob("*.toml")}
    assert {"vehicle.toml", "vehicle_scots.toml", "dcdc.toml", "aircraft.toml", "aircraft_coarse.toml",
            "unicycle_patrol.toml", "double_integrator.toml"} <= names
    for name in names:   # every example says where its model comes from
        assert load_problem(EXAMPLES / name).citation


def _inside(region, states: np.ndarray, period=None) -> np.ndarray:
    """Membership of the states in a region, computed here from its parts (boxes and g(x) <= 0)."""
    from symcontrol.space.regions import Inequality, Intersection

    if isinstance(region, Intersection):
        return np.all([_inside(part, states, period) for part in region.parts], axis=0)
    if isinstance(region, Inequality):
        return np.array([region.g(x) <= 0 for x in states])
    from symcontrol.space.sets import as_union

    return as_union(region).contains(states, period)


@pytest.mark.parametrize("name", example_params())
def test_every_example_solves_from_x0_and_meets_its_specification(solved, name):
    solution, out = solved(name)
    problem, s, trajectory = solution.problem, solution.summary, solution.trajectory
    assert s["status"] == "realizable" and s["x0_winning"], s["message"]
    assert s["closed_loop_meets_spec"] and s["closed_loop_safe"], s
    assert s["audit"]["post_violations"] == 0 and s["audit"]["run_violations"] == 0, s["audit"]
    assert s["audit"]["n_pairs"] == problem.audit_pairs and s["audit"]["n_runs"] == problem.audit_runs
    # the run itself, read independently of the summary
    states, period = trajectory.states, trajectory.period
    # in the cells of the grid points of D (a cell centred on D's boundary sticks out by eta / 2)
    lo, hi = problem.domain.bounds_in(len(problem.state_names))
    half = solution.model.grid.eta / 2
    free = [d for d in range(len(lo)) if d not in problem.periodic]
    assert np.all(states[:, free] >= (lo - half)[free]) and np.all(states[:, free] <= (hi + half)[free])
    if problem.spec.obstacles is not None:
        assert not _inside(problem.spec.obstacles, states, period).any()
    if problem.spec.safe is not None:
        assert _inside(problem.spec.safe, states, period).all()
    if problem.kind in ("reach", "reach-avoid"):
        # a target that is not made of boxes is solved as the mission "visit it", with one label
        target = next(iter(problem.spec.labels.values())) if problem.spec.kind == "mission" else problem.spec.target
        assert _inside(target, states[-1:], period)[0] and not _inside(target, states[:-1], period).any()
    if problem.kind == "reach-and-stay":
        arrival = trajectory.arrival_index
        assert _inside(problem.spec.target, states[arrival:], period).all()
        assert len(states) - 1 - arrival == problem.steps_after_arrival
    if problem.kind == "safety":
        assert trajectory.n_steps == problem.max_steps
    # the files
    written = json.loads((out / "summary.json").read_text())
    assert written["n_winning"] == s["n_winning"] and written["x0_winning"] and written["audit"] == s["audit"]
    for stem in ("figure1_states", "figure2_inputs", "winning_set"):
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert "<svg" in (out / f"{stem}.svg").read_text()[:2000]
    assert set(written["files"]) >= {"summary.json", "controller.scz", "trajectory.csv", "figure1_states.png"}
    rows = list(csv.reader(open(out / "trajectory.csv")))
    mission = isinstance(solution.result, sc.MissionResult)
    assert rows[0] == ["t", *problem.state_names, *problem.input_names, *(["automaton_state"] if mission else [])]
    assert len(rows) == trajectory.n_steps + 2
    if mission:   # the column replays the automaton on the labels of the written states
        automaton, n = solution.result.automaton, len(problem.state_names)
        state = automaton.index(automaton.initial)
        for row in rows[1:-1]:
            x = np.array([float(v) for v in row[1:1 + n]])
            state = automaton.step(state, [k for k, region in problem.spec.labels.items()
                                           if _inside(region, x[None, :], period)[0]])
            assert row[-1] == automaton.states[state], (row, automaton.states[state])
    np.testing.assert_allclose(np.diff([float(r[0]) for r in rows[1:]]), problem.tau)
    controller = sc.ConcreteController.load(out / "controller.scz")
    assert controller.decide(problem.x0).abstract_state == trajectory.abstract_states[0]


# -- the examples against their sources ------------------------------------------------------------------

def test_vehicle_file_builds_the_demo_model_bit_for_bit(solved, vehicle_inputs):
    """vehicle.toml (f, its closed-form flow and a Metzler bound, all as text) gives the very model of the
    Python API's vehicle (vehicle.py's numpy flow and closed-form growth bound), and the same winning set;
    `symcontrol demo vehicle` solves that file."""
    from symcontrol.app.demo import VehicleDemoConfig, _spec, build_model

    problem = load_problem(EXAMPLES / "vehicle.toml")
    demo = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.PAPER_DOMAIN, eta=0.2,
                                         inputs=vehicle_inputs, tau=0.3, periodic=[2])
    assert np.array_equal(build_model(VehicleDemoConfig()).post, demo.post)
    model = problem.build(avoid=False)
    assert np.array_equal(model.grid.eta, demo.grid.eta) and model.grid.shape == demo.grid.shape
    assert np.array_equal(model.inputs, demo.inputs)
    assert np.array_equal(model.post, demo.post) and np.array_equal(model.active, demo.active)
    assert model.n_transitions == demo.n_transitions == 29_818_600
    solution, _ = solved("vehicle.toml")
    reference = sc.synthesize(demo, _spec("reach-and-stay"))
    assert np.array_equal(solution.result.winning, reference.winning)
    assert solution.summary["n_winning"] == reference.n_winning == 59_418
    # the model solve() uses skips the obstacle cells (avoid=), and only those
    skipped = ~solution.model.active & demo.active
    unsafe = ~solution.result.cells.safe
    assert skipped.any() and np.all(unsafe[skipped])
    assert np.array_equal(solution.model.post[solution.model.active], demo.post[solution.model.active])


def test_vehicle_scots_file_is_scots_v02s_vehicle(solved):
    """SCOTS v0.2's own figures for its vehicle example (benchmarks/vehicle_scots.py)."""
    solution, _ = solved("vehicle_scots.toml")
    model, result = solution.model, solution.result
    assert model.n_states == 91_035 and model.n_transitions == 35_772_302
    assert result.cells.semantics.value == "scots"
    assert result.statistics["n_target_cells"] == 140 and result.n_winning == 48_018
    cell = model.grid.containing_cells([0.6, 0.6, 0.0])
    assert cell.size == 1 and result.value[cell[0]] == 462


def test_dcdc_modes_are_the_converters_matrices():
    """f and L(u), written with `... if mode < 1.5 else ...`, are Girard's x' = A_u x + b and the Metzler bound
    of A_u, and f is traced (the branches on the input resolved)."""
    problem = load_problem(EXAMPLES / "dcdc.toml")
    xc, xl, rc, rl, ro, vs = (problem.parameters[k] for k in ("xc", "xl", "rc", "rl", "ro", "vs"))
    A = {1: np.array([[-rl / xl, 0.0], [0.0, -1 / (xc * (ro + rc))]]),
         2: np.array([[-(rl + ro * rc / (ro + rc)) / xl, -ro / (5 * (ro + rc)) / xl],
                      [5 * ro / (ro + rc) / xc, -1 / ((ro + rc) * xc)]])}
    b = np.array([vs / xl, 0.0])
    assert problem.inputs.tolist() == [[1.0], [2.0]]
    rng = np.random.default_rng(1)
    x = rng.uniform([1.15, 5.45], [1.55, 5.85], size=(50, 2))
    for mode in (1, 2):
        u = np.full((50, 1), float(mode))
        np.testing.assert_allclose(problem.system.rhs(x, u), x @ A[mode].T + b, rtol=1e-13, atol=1e-15)
    radii = problem.growth_bound(np.array([1e-3, 1e-3]), problem.inputs, problem.tau)
    for mode in (1, 2):
        metzler = np.where(np.eye(2, dtype=bool), A[mode], np.abs(A[mode]))
        from scipy.linalg import expm

        np.testing.assert_allclose(radii[mode - 1], expm(metzler * problem.tau) @ [1e-3, 1e-3], rtol=1e-12)
    from symcontrol.lang.tracing import trace

    for mode in (1.0, 2.0):   # no TraceError: the branches are on the input
        trace(problem.system.pointwise, 2, [mode])


def test_aircraft_file_is_the_systems_module_aircraft():
    """aircraft.toml against symcontrol.systems.aircraft (written apart, in Python): f, L(u), w, the grids,
    the measurement error and the target's reading on a grid."""
    from symcontrol.systems import aircraft

    problem = load_problem(EXAMPLES / "aircraft.toml")
    np.testing.assert_allclose(problem.eta, aircraft.ETA, rtol=1e-15)
    np.testing.assert_allclose(problem.measurement_error, aircraft.MEASUREMENT_ERROR, rtol=1e-15)
    order = np.lexsort(aircraft.INPUTS.T[::-1])
    np.testing.assert_allclose(problem.inputs, aircraft.INPUTS[order], rtol=1e-15)
    assert problem.tau == aircraft.TAU
    grid = sc.Grid(problem.domain, problem.eta)
    assert grid.n_states == 362 * 67 * 335
    rng = np.random.default_rng(2)
    lo, hi = aircraft.DOMAIN.bounds_in(3)
    x = rng.uniform(lo, hi, size=(200, 3))
    u = problem.inputs[rng.integers(0, len(problem.inputs), size=200)]
    expected = np.array([aircraft.f(xi, ui) for xi, ui in zip(x, u)])
    np.testing.assert_allclose(problem.system.rhs(x, u), expected, rtol=1e-12, atol=1e-15)
    r0 = np.array([0.01, 1e-4, 0.02])
    np.testing.assert_allclose(problem.growth_bound(r0, problem.inputs, problem.tau),
                               aircraft.growth_bound()(r0, problem.inputs, problem.tau), rtol=1e-13)
    coarse = sc.Grid(problem.domain, 4 * np.asarray(problem.eta))
    np.testing.assert_array_equal(problem.regions["touchdown"].cell_truth(coarse), aircraft.TARGET.cell_truth(coarse))


def test_unicycle_patrols_both_stations(solved):
    """GF A & GF B is read on infinite words (a Büchi automaton): the run visits A and B again and again."""
    solution, _ = solved("unicycle_patrol.toml")
    assert solution.result.automaton.acceptance.value == "buchi"
    s = solution.summary
    assert s["accepting_visits"] >= 3
    visits = {name: np.asarray(steps) for name, steps in s["visit_steps"].items()}
    assert len(visits["A"]) and len(visits["B"])
    # alternation: after the first visit of A there is a visit of B, and after that one a visit of A again
    first_a = visits["A"][0]
    later_b = visits["B"][visits["B"] > first_a]
    assert later_b.size and np.any(visits["A"] > later_b[0])


def test_double_integrator_flow_is_exact():
    """The 4-D example's closed-form flow against an accurate integration of its f."""
    problem = load_problem(EXAMPLES / "double_integrator.toml")
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, size=(20, 4))
    u = problem.inputs[rng.integers(0, len(problem.inputs), size=20)]
    exact = sc.ClosedForm().flow(problem.system, x, u, 0.5)
    np.testing.assert_allclose(exact, sc.SolveIVP().flow(problem.system, x, u, 0.5), rtol=1e-9, atol=1e-10)
    by_hand = np.column_stack([x[:, :2] + x[:, 2:] * 0.5 + u * 0.125, x[:, 2:] + u * 0.5])
    np.testing.assert_allclose(exact, by_hand, rtol=1e-15, atol=1e-15)


@pytest.mark.slow
def test_text_systems_compiled_by_two_processes_stay_apart(tmp_path):
    """numba names compiled functions by qualified name and a counter that restarts in every process, and
    its disk cache keeps the names: two text f's compiled and cached by two processes must still compute
    their own expressions when one process loads both."""
    files = []
    for k, (f0, f1) in enumerate([("u + 0 * x", "2 * u"), ("x - u", "3 * u + y")]):
        path = tmp_path / f"p{k}.toml"
        path.write_text(BASE.replace('f = ["u", "0"]', f'f = ["{f0}", "{f1}"]'))
        files.append(str(path))
    script = ("import sys, numpy as np\nfrom symcontrol.app.problems import load_problem\n"
              "for name in sys.argv[1:]:\n"
              "    s = load_problem(name).system\n"
              "    x, u = np.array([[0.5, 1.5]]), np.array([[0.25]])\n"
              "    assert np.array_equal(s.rhs(x, u)[0], np.array(s.pointwise(x[0], u[0]))), name\n")
    env = {**os.environ, "SYMCONTROL_CACHE_DIR": str(tmp_path / "cache")}
    for arguments in ([files[0]], [files[1]], files, files[::-1]):
        run = subprocess.run([sys.executable, "-c", script, *arguments], env=env, capture_output=True, text=True)
        assert run.returncode == 0, run.stderr[-2000:]


# -- reading: what a file may say ---------------------------------------------------------------------------

BASE = """
[problem]
name = "base"

[parameters]
k = 2.0

[states]
names = ["x", "y"]
lower = [0, 0]
upper = [6, 6]
eta = 1.0

[inputs]
names = ["u"]
lower = [-1]
upper = [1]
mu = 1.0

[dynamics]
f = ["u", "0"]
tau = 1.5

[growth_bound]
kind = "metzler"
L = [[0, 0], [0, 0]]
radius_substeps = 1

[regions]
W = { lower = [2.5], upper = [5.5], dims = ["x"] }

[specification]
kind = "reach-and-stay"
target = "W"

[simulation]
x0 = [0.2, 3]
"""


def write(tmp_path: Path, text: str, name: str = "problem.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(tmp_path: Path, text: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(SpecificationError) as caught:
        load_problem(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: "), message
    return message.removeprefix(f"{path}: ")


def test_the_base_problem_reads_and_solves(tmp_path):
    problem = load_problem(write(tmp_path, BASE))
    assert problem.name == "base" and problem.kind == "reach-and-stay" and problem.parameters == {"k": 2.0}
    result = problem.synthesize(problem.build())
    assert result.realizable and result.is_winning([0.2, 3.0])


@pytest.mark.parametrize("change, expected", [
    (("[problem]", "[problems]"), "unknown section [problems] (known: problem, parameters, states, "),
    (("eta = 1.0", "eta = 1.0\netaa = 2"), "[states] etaa: is not a key of [states] (known: eta, lower, "),
    (('kind = "reach-and-stay"', 'kind = "reach-and-stay"\nlabels = ["W"]'),
     "[specification] labels: is not a key of kind = 'reach-and-stay' (its keys: between_instants, obstacles, safe, target)"),
    (('L = [[0, 0], [0, 0]]', 'L = [[0, 0], [0, 0]]\nlocal = true'),
     "[growth_bound] local: is not a key of kind = 'metzler' (its keys: L, radius_substeps, w)"),
    (("tau = 1.5", ""), "[dynamics] tau: is required"),
    (("[inputs]\nnames", "[input]\nnames"), "unknown section [input]"),
    (('names = ["x", "y"]', 'names = "x"'), "[states] names: must be a list, got 'x'"),
    (("eta = 1.0", "eta = true"), "[states] eta[0]: must be a number or an expression, got True"),
    (('x0 = [0.2, 3]', 'x0 = [0.2, 3]\n[output]\nfigures = "yes"'),
     "[output] figures: must be a boolean (true or false), got 'yes'"),
    (('x0 = [0.2, 3]', 'x0 = [0.2]'), "[simulation] x0: needs 2 values (one per name), got 1"),
    (('f = ["u", "0"]', 'f = ["u +* 2", "0"]'), "[dynamics] f[0]: invalid syntax, at column 4 of 'u +* 2'"),
    (('f = ["u", "0"]', 'f = ["u", "k * z"]'),
     "[dynamics] f[1]: undefined name 'z' (declared: state x, y; input u; parameter k; constants pi, e), "
     "at column 5 of 'k * z'"),
    (("upper = [6, 6]", 'upper = [6, "6 *"]'), "[states] upper[1]: invalid syntax, at column 1 of '6 *'"),
    (("upper = [6, 6]", 'upper = [6, "x"]'), "[states] upper[1]: undefined name 'x'"),
    (('L = [[0, 0], [0, 0]]', 'L = [[0, "x"], [0, 0]]'),
     "[growth_bound] L[0][1]: state 'x' cannot appear here"),
    (('L = [[0, 0], [0, 0]]', 'L = [[0, -1], [0, 0]]'), "[growth_bound] L: "),
    (('target = "W"', 'target = "nowhere"'),
     "[specification] target: must name a region of [regions] (W), got 'nowhere'"),
    (('dims = ["x"]', 'dims = ["z"]'), "[regions] W dims: must be a list of state names (states: x, y), got ['z']"),
    (("upper = [6, 6]", "upper = [6, -1]"), "[states] lower, upper: "),
    (("mu = 1.0", "mu = 0"), "[inputs] mu: "),
    (('[growth_bound]\nkind = "metzler"', '[growth_bound]\nkind = "exact"'),
     "[growth_bound] kind: must be \"automatic\" or \"metzler\", got 'exact'"),
    (('L = [[0, 0], [0, 0]]', 'L = [[0, 0], [0, 0]]\nsubsteps = 5'), "[growth_bound] substeps: are the RK4 steps"),
    (('kind = "reach-and-stay"', 'kind = "reach-around"'), "[specification] kind: must be one of safety, reach"),
    (('W = { lower = [2.5], upper = [5.5], dims = ["x"] }', 'W = { intersection = ["V"] }\nV = { intersection = ["W"] }'),
     "[regions] W: is defined through itself (W -> V -> W)"),
    (('W = { lower = [2.5], upper = [5.5], dims = ["x"] }', 'W = { inequality = "x - 3" }'),
     "[specification] target: region 'W' must be a box or a union of boxes for reach-and-stay"),
    (('W = { lower = [2.5], upper = [5.5], dims = ["x"] }', 'W = { inequality = "x - u" }'),
     "[regions] W inequality: input 'u' cannot appear here: a region is a set of states"),
    (('W = { lower = [2.5], upper = [5.5], dims = ["x"] }', 'W = { lower = [2.5], dims = ["x"] }'),
     "[regions] W: a region is a box"),
])
def test_malformed_files_name_the_file_and_the_field(tmp_path, change, expected):
    old, new = change
    assert old in BASE
    message = error_of(tmp_path, BASE.replace(old, new))
    assert message.startswith(expected), message


def test_toml_syntax_errors_name_the_file(tmp_path):
    message = error_of(tmp_path, BASE.replace("eta = 1.0", "eta = [1.0"))
    assert message.startswith("not valid TOML: ") and "line" in message


def test_unreadable_files_name_the_file(tmp_path):
    missing = tmp_path / "missing.toml"
    with pytest.raises(SpecificationError, match=r"missing\.toml: cannot be read"):
        load_problem(missing)
    path = tmp_path / "latin1.toml"
    path.write_bytes(BASE.encode() + b"# caf\xe9\n")
    with pytest.raises(SpecificationError, match=r"latin1\.toml: is not UTF-8 text"):
        load_problem(path)


def test_a_flow_must_not_rename_time(tmp_path):
    text = BASE.replace('names = ["u"]', 'names = ["t"]').replace('f = ["u", "0"]', 'f = ["t", "0"]')
    message = error_of(tmp_path, text.replace("tau = 1.5", 'tau = 1.5\nflow = ["x + t * t", "y"]'))
    assert message.startswith("[dynamics] flow: the flow's time is named 't'")


def test_a_flow_that_does_not_solve_f_is_refused(tmp_path):
    message = error_of(tmp_path, BASE.replace("tau = 1.5", 'tau = 1.5\nflow = ["x + 2 * u * t", "y"]'))
    assert message.startswith("[dynamics]: ") and "flow" in message


def test_parameters_may_be_expressions_of_earlier_parameters(tmp_path):
    problem = load_problem(write(tmp_path, BASE.replace("k = 2.0", 'k = 2.0\ndeg = "pi / 180"\nh = "k * deg"')))
    assert problem.parameters["h"] == 2.0 * (math.pi / 180)
    message = error_of(tmp_path, BASE.replace("k = 2.0", 'h = "k * 2"\nk = 2.0'))
    assert message.startswith("[parameters] h: undefined name 'k'")


def test_ltl_formulas_are_read_on_finite_or_infinite_words_by_their_form(tmp_path):
    """A co-safe formula is met by a finite prefix (LTLf); GF A is a Büchi condition, not "ends in A"."""
    from symcontrol.specs.automata import Acceptance

    text = BASE.replace('kind = "reach-and-stay"\ntarget = "W"', 'kind = "ltl"\nformula = "{}"')
    cosafe = load_problem(write(tmp_path, text.replace("{}", "F W"), "f.toml"))
    recurrence = load_problem(write(tmp_path, text.replace("{}", "G F W"), "gf.toml"))
    assert cosafe.spec.automaton.acceptance == Acceptance.FINITE
    assert recurrence.spec.automaton.acceptance == Acceptance.BUCHI
    assert error_of(tmp_path, text.replace("{}", "F Q")).startswith(
        "[specification] formula: reads labels ['Q'] that [regions] does not define")


def test_regions_reach_targets_that_are_not_boxes_as_missions(tmp_path):
    """An intersection with an inequality (the aircraft's target) is a reach target: solved as the mission
    "visit it"; regions may name other regions."""
    text = BASE.replace('W = { lower = [2.5], upper = [5.5], dims = ["x"] }',
                        'band = { lower = [2.5], upper = [5.5], dims = ["x"] }\n'
                        'W = { intersection = ["band", { inequality = "x - 5" }] }')
    problem = load_problem(write(tmp_path, text.replace('kind = "reach-and-stay"', 'kind = "reach"')))
    assert problem.kind == "reach" and problem.spec.kind == "mission"
    result = problem.synthesize(problem.build())
    assert result.realizable
    solution = solve(problem, tmp_path / "out")
    assert solution.summary["closed_loop_meets_spec"] and solution.summary["spec"] == "reach"
    assert 2.5 <= solution.trajectory.states[-1, 0] <= 5


def test_a_problem_without_a_controller_still_reports(tmp_path):
    """No cell lies inside a target thinner than a cell: unrealizable is a status, and the files say so."""
    thin = BASE.replace("lower = [2.5], upper = [5.5]", "lower = [2.6], upper = [3.4]")
    problem = load_problem(write(tmp_path, thin))
    solution = solve(problem, tmp_path / "out")
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "unrealizable" and not s["x0_winning"] and s["n_winning"] == 0
    assert "no abstract state counts as target" in s["message"]
    assert solution.trajectory is None and "closed_loop_status" not in s
    assert s["files"] == ["summary.json", "winning_set.png", "winning_set.svg"]
