"""The independent certificate (symcontrol.app.certify): its arithmetic against mpmath's own functions,
its enclosures against mpmath's ODE solver, and its verdicts on a sound and on broken models."""

from __future__ import annotations

import ast
import json
import math
import types
import zlib
from pathlib import Path

import mpmath
import numpy as np
import pytest
from typer.testing import CliRunner

import symcontrol as sc
import symcontrol.app.certify as certify_module
from symcontrol.app.certify import CertifyReport, builder_integrator, certify, check_pair
from symcontrol.app.certify import series
from symcontrol.app.certify.flow import enclose_flow
from symcontrol.app.certify.intervals import VALUES, Undefined, interval, outward, width
from symcontrol.app.cli import app
from symcontrol.app.problems import load_problem
from symcontrol.core.errors import ArgumentTypeError, InvalidSetError
from symcontrol.lang.tracing import trace

runner = CliRunner()

DECAY_PROBLEM = """
[problem]
name = "decay"
[states]
names = ["x", "y"]
lower = [-1, -1]
upper = [1, 1]
eta = 0.5
[inputs]
names = ["u"]
lower = [-0.5]
upper = [0.5]
mu = 0.5
[dynamics]
f = ["-0.5 * x + u", "-y + 0.25 * u"]
tau = 0.4
[growth_bound]
kind = "metzler"
L = [[-0.5, 0], [0, -1]]
[regions]
W = { lower = [-0.25, -0.25], upper = [0.25, 0.25] }
[specification]
kind = "reach"
target = "W"
"""


@pytest.fixture(scope="module")
def decay(tmp_path_factory):
    """The decoupled linear problem, its file and its model (exact Metzler bound: the corners' successors
    lie in the post's outermost cells, so a post one cell short is caught)."""
    folder = tmp_path_factory.mktemp("decay")
    path = folder / "decay.toml"
    path.write_text(DECAY_PROBLEM)
    problem = load_problem(path)
    model = problem.build(avoid=False)
    return problem, model, path


def _shrunk(model, state: int, input_index: int, dim: int) -> sc.SymbolicModel:
    """``model`` with the post of one pair one cell shorter at its upper end along ``dim``."""
    post = np.array(model.post)
    post[state, input_index, 1, dim] -= 1
    return sc.SymbolicModel(model.grid, model.inputs, post, model.active, tau=model.tau,
                            measurement_error=model.measurement_error, construction=model.construction,
                            parameters=model.parameters, provenance=model.provenance)


# -- (1) a sound model certifies, every pair of it or a sample -------------------------------------------

def test_a_sound_model_certifies_with_every_enabled_pair_checked(decay):
    problem, model, _ = decay
    report = certify(model, problem.system)
    assert isinstance(report, CertifyReport)
    assert report.pairs == model.n_enabled_pairs > 50 and report.exhaustive
    assert report.failures == [] and report.undecided == [] and report.certified
    assert report.starts_per_pair == 1 + 4 + 2
    summary = report.summary()
    assert summary["certify_pairs"] == model.n_enabled_pairs and summary["certify_failures"] == 0
    assert summary["seconds"] > 0 and summary["builder_check"] == report.builder != ""


def test_a_large_model_is_checked_on_a_uniform_sample(decay, monkeypatch):
    problem, model, _ = decay
    monkeypatch.setattr(certify_module, "EXHAUSTIVE_PAIRS", 10)
    report = certify(model, problem.system, samples=12, seed=3)
    assert report.pairs == 12 and not report.exhaustive and report.enabled_pairs == model.n_enabled_pairs
    assert report.failures == []
    monkeypatch.setattr(certify_module, "SMALL_MODEL_PAIRS", 0)              # drawn by rejection instead
    again = certify(model, problem.system, samples=12, seed=3)
    assert again.pairs == 12 and not again.exhaustive and again.failures == []
    with pytest.raises(ArgumentTypeError, match="samples must be an integer >= 1"):
        certify(model, problem.system, samples=0)


# -- (2) broken models are caught, with a reproducer ---------------------------------------------------------

def test_a_post_one_cell_short_is_caught_by_the_cli_with_a_reproducer(decay, tmp_path):
    problem, model, problem_file = decay
    broken = None
    for state, j in np.argwhere(model.enabled_mask()):
        lo, hi = model.post_box(int(state), int(j))
        if hi[0] > lo[0]:
            candidate = _shrunk(model, int(state), int(j), 0)
            if check_pair(candidate, problem.system, int(state), int(j)):
                broken, pair = candidate, (int(state), int(j))
                break
    assert broken is not None
    path = broken.save(tmp_path / "broken.scz")
    result = runner.invoke(app, ["certify", str(path), "--system", str(problem_file)])
    assert result.exit_code == 1, result.output
    text = " ".join(result.output.split())
    assert f"failure (post): state {pair[0]} " in text and f"input {pair[1]} " in text
    assert f"{pair[0]}, {pair[1]}))" in text and "check_pair(load_model(" in text and "proven outside" in text
    # the snippet runs as printed and finds the same failure
    snippet = result.output[result.output.index("from symcontrol.app.certify import"):].splitlines()[:3]
    scope: dict = {}
    exec("\n".join(snippet).replace("print(", "found = ("), scope)  # noqa: S102 -- the reproducer, as printed
    assert scope["found"] and {(f["state"], f["input_index"]) for f in scope["found"]} == {pair}
    assert all(f["kind"] == "post" and f["proven"] for f in scope["found"])
    # the sound model's file passes, and --json prints one object
    sound = model.save(tmp_path / "sound.scz")
    clean = runner.invoke(app, ["certify", str(sound), "--system", str(problem_file), "--json"])
    assert clean.exit_code == 0, clean.output
    summary = json.loads(clean.output)
    assert summary["certify_pairs"] == model.n_enabled_pairs and summary["certify_failures"] == 0
    assert summary["seconds"] > 0
    shown = runner.invoke(app, ["certify", str(sound), "--system", str(problem_file)])
    assert shown.exit_code == 0 and "every checked post holds" in shown.output


def test_a_model_built_with_growth_bound_zero_is_caught(decay, tmp_path):
    """Radius 0: the post covers the centre's successor only, and the corners' successors of most
    cells lie outside it (not all: the flow contracts, a cell's image may fit in one cell)."""
    problem, _, problem_file = decay
    zero = sc.GrowthBound(lambda r0, u, t: np.zeros((len(u), 2)), description="zero")
    model = sc.SymbolicModel.growth_bound(problem.system, zero, problem.domain, eta=problem.eta,
                                          inputs=problem.inputs, tau=problem.tau)
    path = model.save(tmp_path / "zero.scz")
    result = runner.invoke(app, ["certify", str(path), "--system", str(problem_file), "--json"])
    assert result.exit_code == 1
    summary = json.loads(result.output)
    assert summary["certify_pairs"] > summary["failed_pairs"] > summary["certify_pairs"] / 2
    assert summary["failures"][0]["snippet"].startswith("from symcontrol.app.certify import")


def test_the_builders_enclosure_must_hold_the_certified_one(decay, monkeypatch):
    """Check (b) with a stand-in for symcontrol.dynamics.taylor: the options are read from the
    provenance without evaluating it, and an enclosure that misses the solution is a failure."""
    problem, model, _ = decay
    made = []

    class Taylor:
        def __init__(self, **options):
            made.append(options)
            self.shift = options.get("shift", 0.0)

        def enclose(self, system, x, u, t):
            exact = np.column_stack([(x[:, 0] - 2 * u[:, 0]) * math.exp(-0.5 * t) + 2 * u[:, 0],
                                     (x[:, 1] - 0.25 * u[:, 0]) * math.exp(-t) + 0.25 * u[:, 0]])
            return exact - 1e-12 + self.shift, exact + 1e-12 + self.shift

    monkeypatch.setattr(certify_module, "_builder_taylor", types.SimpleNamespace(Taylor=Taylor))
    monkeypatch.setattr(certify_module, "EXHAUSTIVE_PAIRS", 10)          # 25 pairs of the model, quicker
    provenance = dict(model.provenance, integrator="Taylor(order=12, substeps=4)")
    built = sc.SymbolicModel(model.grid, model.inputs, model.post, model.active, tau=model.tau,
                             provenance=provenance)
    report = certify(built, problem.system, samples=25)
    assert made[-1] == {"order": 12, "substeps": 4} and report.failures == [] and report.pairs == 25
    assert report.builder.startswith("Taylor(order=12, substeps=4)")
    built.provenance["integrator"] = "Taylor(order=12, shift=1e-9)"
    report = certify(built, problem.system, samples=25)
    assert len(report.failures) == report.pairs and {f["kind"] for f in report.failures} == {"builder"}
    assert all(f["proven"] for f in report.failures)
    built.provenance["integrator"] = "Taylor(order=__import__('os').getpid())"
    with pytest.raises(InvalidSetError, match="cannot be read"):
        builder_integrator(built)
    built.provenance["integrator"] = "RK4(substeps=10)"
    assert builder_integrator(built) == (
        None, "not applicable: the model's integrator RK4(substeps=10) gives no enclosure")


def test_an_f_that_does_not_trace_is_refused(decay):
    _, model, _ = decay

    def branching(x, u):
        return (-x[0] if x[0] > 0 else x[0], -x[1])

    for system in (sc.ControlSystem(branching, 2, 1),
                   sc.ControlSystem(sc.Vectorized(lambda x, u: -x), 2, 1)):
        with pytest.raises(ArgumentTypeError, match="certify needs a traceable f"):
            certify(model, system)
    with pytest.raises(InvalidSetError, match="another system"):
        certify(model, sc.ControlSystem(lambda x, u: (-x[0],), 1, 1))


# -- (3) the Taylor arithmetic against mpmath's functions ----------------------------------------------------

ORDER = 7
FUNCTIONS = [  # (name, series function, mpmath function, lower, upper end of the sampled points)
    ("sin", series.sin, mpmath.sin, -4, 4), ("cos", series.cos, mpmath.cos, -4, 4),
    ("tan", series.tan, mpmath.tan, -1.4, 1.4), ("exp", series.exp, mpmath.exp, -3, 3),
    ("log", series.log, mpmath.log, 0.1, 5), ("sqrt", series.sqrt, mpmath.sqrt, 0.1, 5),
    ("atan", series.atan, mpmath.atan, -3, 3), ("asin", series.asin, mpmath.asin, -0.9, 0.9),
    ("acos", series.acos, mpmath.acos, -0.9, 0.9), ("sinh", series.sinh, mpmath.sinh, -3, 3),
    ("cosh", series.cosh, mpmath.cosh, -3, 3), ("tanh", series.tanh, mpmath.tanh, -3, 3),
    ("abs", series.fabs, abs, -3, 3), ("pow 2.5", lambda a: a ** 2.5, lambda v: v ** mpmath.mpf(2.5), 0.1, 3),
    ("pow -3", lambda a: a ** -3, lambda v: v ** -3, 0.2, 3), ("powi 5", lambda a: a ** 5, lambda v: v ** 5, -2, 2),
    ("1 / a", lambda a: 1 / a, lambda v: 1 / v, 0.2, 3),
    ("atan2", lambda a: series.atan2(a, 2 * a * a - 3), lambda v: mpmath.atan2(v, 2 * v * v - 3), -2, 2),
    ("a ** a", lambda a: a ** a, lambda v: v ** v, 0.2, 2),
    ("composite", lambda a: series.exp(-a * a) * series.sin(3 * a) / (2 + series.cos(a)),
     lambda v: mpmath.exp(-v * v) * mpmath.sin(3 * v) / (2 + mpmath.cos(v)), -2, 2),
]


@pytest.mark.parametrize("name, function, reference, low, high", FUNCTIONS, ids=[f[0] for f in FUNCTIONS])
def test_taylor_coefficients_hold_mpmaths_at_random_points(name, function, reference, low, high):
    """The interval coefficients of ``g(x0 + t)`` hold mpmath's Taylor coefficients of ``g`` at ``x0``
    (at 90 digits), and are narrow."""
    rng = np.random.default_rng(zlib.crc32(name.encode()))   # the same points in every process
    for x0 in rng.uniform(low, high, size=3):
        graph = series.SeriesGraph()
        t = graph.variable()
        y = function(t)
        t.c.extend([interval(float(x0)), interval(1)] + [interval(0)] * ORDER)
        for _ in range(ORDER + 1):
            graph.advance()
        with mpmath.workdps(90):
            expected = mpmath.taylor(reference, mpmath.mpf(float(x0)), ORDER)
            for k, (coefficient, value) in enumerate(zip(y.c, expected)):
                lo, hi = lower_upper(coefficient)
                # mpmath.taylor differentiates numerically: right to about 85 of its 90 digits, which
                # matters where the interval is a point (x0^5 is exact at 60 digits for many floats)
                slack = mpmath.mpf(10) ** -80 * (1 + abs(value))
                assert lo - slack <= value <= hi + slack, (name, float(x0), k)
                assert hi - lo <= 1e-45 * (1 + abs(value)), (name, float(x0), k)


@pytest.mark.parametrize("name", sorted(VALUES))
def test_function_values_hold_every_point_of_an_interval(name):
    """Over a wide interval (monotone pieces, the minimum of cosh, the turn of sin), each value holds
    mpmath's value at random points of it."""
    span = {"log": (0.2, 3.0), "sqrt": (0.0, 3.0), "asin": (-1.0, 0.5), "acos": (-0.5, 1.0),
            "tan": (-1.2, 1.4), "atan2": None}.get(name, (-2.0, 1.5))
    if span is None:
        box_y, box_x = interval((-1.0, 2.0)), interval((0.5, 2.0))
        value = VALUES["atan2"](box_y, box_x)
        for y, x in np.random.default_rng(1).uniform([-1, 0.5], [2, 2], size=(50, 2)):
            assert lower_upper(value)[0] <= mpmath.atan2(y, x) <= lower_upper(value)[1]
        with pytest.raises(Undefined):
            VALUES["atan2"](interval((-1.0, 1.0)), interval((-2.0, -1.0)))     # across the cut
        return
    box = interval(span)
    value = VALUES[name](box)
    reference = {"abs": abs, "log": mpmath.log}.get(name) or getattr(mpmath, name)
    with mpmath.workdps(70):
        for point in [*span, *np.random.default_rng(0).uniform(*span, size=50)]:
            assert lower_upper(value)[0] <= reference(mpmath.mpf(float(point))) <= lower_upper(value)[1], point


def lower_upper(x) -> tuple:
    """The two ends of an interval as mpmath numbers, exactly."""
    return tuple(mpmath.mp.make_mpf(end) for end in x._mpi_)


def test_undefined_coefficients_are_refused():
    """Where a function or its derivatives do not exist on the interval, no coefficient is given."""
    for function, start in ((series.log, (-0.1, 0.1)), (series.fabs, (-0.1, 0.1)), (lambda a: 1 / a, (0.0, 0.1)),
                            (series.sqrt, (0.0, 0.1)), (series.tan, (1.5, 1.7)), (series.asin, (0.5, 1.0))):
        graph = series.SeriesGraph()
        t = graph.variable()
        function(t)
        t.c.extend([interval(start), interval(1), interval(0)])
        with pytest.raises(Undefined):
            graph.advance()
            graph.advance()


# -- (4) certified enclosures hold mpmath.odefun's solution ----------------------------------------------

def _pendulum(x, u):
    return (x[1], -9.81 * math.sin(x[0]) - 0.3 * x[1] + u[0])


def rhs(t, y):
    """The pendulum at u = 0.7 in mpmath's numbers, for mpmath.odefun."""
    return [y[1], -mpmath.mpf(9.81) * mpmath.sin(y[0]) - mpmath.mpf(0.3) * y[1] + mpmath.mpf(0.7)]


def test_enclosures_hold_mpmaths_high_precision_solution_of_the_pendulum():
    field = series.TracedField(trace(_pendulum, 2, [0.7]), 2)
    starts = [[1.0, 0.0], [-2.5, 1.5], [0.3, -3.0]]
    tau = 0.6
    enclosure = enclose_flow(field, starts, tau)
    assert enclosure.steps >= 8
    with mpmath.workdps(25):                     # odefun's error: about 1e-25, the enclosures' widths 1e-17
        for start, box in zip(starts, enclosure.boxes):
            solution = mpmath.odefun(rhs, 0, [mpmath.mpf(v) for v in start])(mpmath.mpf(tau))
            for value, b in zip(solution, box):
                lo, hi = lower_upper(b)
                assert lo <= value <= hi
                assert width(b) < 1e-14          # a certificate, not a vacuous bound
    # a box of starts: the enclosure holds the solutions from its corners too
    box_start = [interval((0.9, 1.0)), interval((0.0, 0.05))]
    (wide,) = enclose_flow(field, [box_start], tau).boxes
    with mpmath.workdps(25):
        for corner in ([0.9, 0.0], [1.0, 0.05], [0.9, 0.05]):
            solution = mpmath.odefun(rhs, 0, [mpmath.mpf(v) for v in corner])(mpmath.mpf(tau))
            assert all(lower_upper(b)[0] <= v <= lower_upper(b)[1] for v, b in zip(solution, wide))
    assert all(math.isfinite(v) for b in wide for v in outward(b))


@pytest.mark.slow
def test_tight_enclosures_hold_mpmaths_solution_at_60_digits():
    """The retry's enclosures (remainders under 1e-40) are 1e-38 wide, and hold odefun's solution at 60
    digits."""
    field = series.TracedField(trace(_pendulum, 2, [0.7]), 2)
    (box,) = enclose_flow(field, [[1.0, 0.0]], 0.6, remainder_width=1e-40, tightenings=10).boxes
    with mpmath.workdps(60):
        solution = mpmath.odefun(rhs, 0, [mpmath.mpf(1), mpmath.mpf(0)])(mpmath.mpf(0.6))
    for value, b in zip(solution, box):
        lo, hi = lower_upper(b)
        assert lo <= value <= hi and width(b) < 1e-36


def test_a_solution_where_f_is_undefined_is_undecided():
    """x' = -1 / x from x reaches 0 at t = x^2 / 2: no enclosure over tau = 0.05 from x <= 0.3 (the cells of
    0.2 and 0.4 have such corners), so those pairs are undecided, not failed."""
    system = sc.ControlSystem(lambda x, u: (-1.0 / x[0] + 0 * u[0],), 1, 1)
    model = sc.SymbolicModel.from_boxes(sc.Grid(sc.Box([0.2], [0.6]), 0.2), np.array([[0.0]]),
                                        np.zeros((3, 1, 1)), np.full((3, 1, 1), 2), tau=0.05)
    report = certify(model, system)
    assert report.pairs == 3 and report.failures == []
    assert [u["state"] for u in report.undecided] == [0, 1]          # cells [0.1, 0.3] and [0.3, 0.5]
    assert "a-priori enclosure" in report.undecided[0]["reason"]


# -- the certificate shares no code with the builder's integrators ----------------------------------------------

def test_the_certificate_imports_none_of_the_builders_integration():
    forbidden = ("symcontrol.kernels", "symcontrol.dynamics.integrators", "symcontrol.dynamics.jacobian",
                 "symcontrol.dynamics.growth", "symcontrol.lang.interval")
    package = Path(certify_module.__file__).parent
    found = []
    for path in package.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""] + [f"{node.module}.{alias.name}" for alias in node.names]
            found += [f"{path.name}: {n}" for n in names if n.startswith(forbidden)]
    assert found == []
