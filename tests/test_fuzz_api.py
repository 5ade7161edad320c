"""Fuzzing the public API with malformed arguments (issue 7).

Each case starts from a valid call, replaces one argument by a malformed value drawn by hypothesis,
and calls. The call may succeed (a malformed-looking value can be valid: ``0`` as a lower bound); if
it fails, the failure must be a ``symcontrol`` exception whose message names the offending argument
-- never a raw numpy, scipy, numba or Python error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import symcontrol as sc

FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow],
                derandomize=True, database=None,
                phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink])


class Opaque:
    """An object of no expected type."""

    def __repr__(self) -> str:
        return "Opaque()"


SCALARS = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0, -0.0, 1e308, 5e-324, True, 10**400, 1 + 2j]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**6), max_value=10**6),
)
JUNK = st.sampled_from(["abc", "", None, b"x", {"a": 1}, Opaque(), (), [], [[1.0, 2.0], [3.0]],
                        np.array([[[1.0]]]), np.array(["a", "b"]), [math.nan, 1.0], [1.0, 2.0, 3.0, 4.0, 5.0],
                        np.zeros((0, 2)), [None, None]])
MALFORMED = st.one_of(SCALARS, JUNK, st.lists(SCALARS, min_size=0, max_size=4))


def raises_raw(value):
    raise RuntimeError("user code failed")


FUNCTIONS = st.sampled_from([
    raises_raw,
    lambda *a: None,
    lambda *a: "text",
    lambda *a: (math.nan,),
    lambda *a: np.full((7, 7), math.inf),
    lambda *a: [[1.0, 2.0], [3.0]],
    lambda *a: np.zeros((0,)),
    lambda *a: 1 / 0,
    Opaque(),
    None,
    42,
])

LINE = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, input_set=sc.Box([-1], [1]),
                        flow=lambda x, u, t: x + u * t)
SAME = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
INPUTS = np.array([[-1.0], [0.0], [1.0]])
DOMAIN = sc.Box([0.0], [6.0])


def small_model():
    return sc.SymbolicModel.growth_bound(LINE, SAME, DOMAIN, eta=1.0, inputs=INPUTS, tau=1.5)


MODEL = small_model()


def check(call, *names: str) -> None:
    """``call()`` succeeds, or raises a symcontrol error whose message mentions one of ``names``."""
    try:
        call()
    except sc.SymcontrolError as error:
        message = str(error).lower()
        assert any(name.lower() in message for name in names), (
            f"{type(error).__name__} does not name {names}: {error}")
    except Exception as error:  # noqa: BLE001 -- the point of the test
        pytest.fail(f"raw {type(error).__module__}.{type(error).__name__}: {error}")


# -- sets, grids, quantizations ---------------------------------------------------------------------

@FUZZ
@given(MALFORMED)
def test_box_bounds(bad):
    check(lambda: sc.Box(bad, [1.0, 1.0]), "lower", "box")
    check(lambda: sc.Box([0.0, 0.0], bad), "upper", "box")
    check(lambda: sc.Box([0.0], [1.0], dims=bad), "dims")


@FUZZ
@given(st.one_of(MALFORMED, st.lists(MALFORMED, max_size=3)))
def test_box_union(bad):
    check(lambda: sc.BoxUnion(bad), "BoxUnion", "box")


@FUZZ
@given(MALFORMED)
def test_grid(bad):
    check(lambda: sc.Grid(DOMAIN, bad), "eta")
    check(lambda: sc.Grid(bad, 0.5), "domain", "box", "set")


@FUZZ
@given(MALFORMED, st.sampled_from(["tau", "eta", "mu", "theta", "epsilon"]))
def test_quantization(bad, name):
    values = {"tau": 0.5, "eta": 0.1, "mu": 0.5}
    values[name] = bad
    check(lambda: sc.Quantization(**values), name)


@FUZZ
@given(MALFORMED)
def test_lattice_points(bad):
    check(lambda: sc.lattice_points(sc.Box([-1], [1]), bad), "spacing", "eta")
    check(lambda: sc.lattice_points(bad, 0.5), "set", "box")


# -- systems, integrators, bounds -------------------------------------------------------------------

@FUZZ
@given(MALFORMED)
def test_control_system_dimensions(bad):
    check(lambda: sc.ControlSystem(lambda x, u: (u[0],), bad, 1), "state_dim")
    check(lambda: sc.ControlSystem(lambda x, u: (u[0],), 1, bad), "input_dim")
    check(lambda: sc.ControlSystem(lambda x, u: (u[0],), 1, 1, input_set=bad), "input_set", "box", "set")
    check(lambda: sc.ControlSystem(lambda x, u: (u[0],), 1, 1, translation_invariant=bad), "translation_invariant")


@FUZZ
@given(FUNCTIONS)
def test_control_system_functions(bad):
    check(lambda: sc.ControlSystem(bad, 1, 1), "rhs", "f", "function")
    check(lambda: sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=bad), "flow")


@FUZZ
@given(MALFORMED)
def test_integrators(bad):
    check(lambda: sc.RK4(bad), "substeps")
    check(lambda: sc.SolveIVP(rtol=bad), "rtol")
    check(lambda: sc.SolveIVP(atol=bad), "atol")
    check(lambda: LINE.sampled(bad), "tau")


@FUZZ
@given(MALFORMED)
def test_bounds(bad):
    check(lambda: sc.DeltaFCBound.lipschitz(bad), "lipschitz")
    check(lambda: sc.DeltaFCBound.lipschitz(1.0, bad), "lipschitz", "L_input")
    check(lambda: sc.DeltaFCBound.linear(bad, [[1.0]]), "A")
    check(lambda: sc.DeltaFCBound.linear([[-1.0]], bad), "B")
    check(lambda: sc.GrowthBound.metzler(bad, [0.0]), "L", "metzler")
    check(lambda: sc.GrowthBound.metzler(lambda u: np.eye(1), bad), "w", "disturbance")
    check(lambda: sc.GrowthBound.metzler(lambda u: np.eye(1), [0.0], substeps=bad), "substeps")


# -- models -----------------------------------------------------------------------------------------

@FUZZ
@given(MALFORMED, st.sampled_from(["domain", "eta", "inputs", "tau", "measurement_error"]))
def test_growth_bound_model(bad, name):
    args = {"domain": DOMAIN, "eta": 1.0, "inputs": INPUTS, "tau": 1.5}
    keywords = {}
    if name == "measurement_error":
        keywords[name] = bad
    else:
        args[name] = bad
    check(lambda: sc.SymbolicModel.growth_bound(LINE, SAME, args["domain"], eta=args["eta"], inputs=args["inputs"],
                                                tau=args["tau"], **keywords),
          name, "box", "set" if name == "domain" else name, "input" if name == "inputs" else name)


@FUZZ
@given(FUNCTIONS)
def test_growth_bound_functions(bad):
    check(lambda: sc.SymbolicModel.growth_bound(LINE, sc.GrowthBound(bad), DOMAIN, eta=1.0, inputs=INPUTS, tau=1.5),
          "growth bound", "radius", "radii", "func")
    check(lambda: sc.SymbolicModel.growth_bound(LINE, bad, DOMAIN, eta=1.0, inputs=INPUTS, tau=1.5), "growth bound", "growth_bound")
    check(lambda: sc.SymbolicModel.growth_bound(sc.ControlSystem(bad, 1, 1), SAME, DOMAIN, eta=1.0, inputs=INPUTS, tau=1.5),
          "f", "rhs")


@FUZZ
@given(MALFORMED)
def test_paper_model(bad):
    q = sc.Quantization(tau=0.5, eta=0.5, mu=0.5)
    bound = sc.DeltaFCBound.lipschitz(0.0)
    check(lambda: sc.SymbolicModel.paper(LINE, bound, q, bad), "domain", "box", "set")
    check(lambda: sc.SymbolicModel.paper(LINE, bound, bad, DOMAIN), "quantization")
    check(lambda: sc.SymbolicModel.paper(LINE, bad, q, DOMAIN), "bound")
    check(lambda: sc.SymbolicModel.paper(LINE, bound, q, DOMAIN, input_set=bad), "input_set", "input set", "box", "set")


# -- specifications and synthesis ---------------------------------------------------------------------

@FUZZ
@given(MALFORMED, st.sampled_from([sc.ReachAvoid, sc.ReachAndStay, sc.Reach]))
def test_specifications(bad, kind):
    check(lambda: kind(bad), "target")
    check(lambda: sc.Safety(safe=bad), "safe")
    check(lambda: sc.ReachAvoid(sc.Box([4], [5]), obstacles=bad), "obstacles")


@FUZZ
@given(MALFORMED, st.sampled_from(["semantics", "solver", "x0", "spec", "model"]))
def test_synthesize(bad, name):
    args = {"model": MODEL, "spec": sc.ReachAndStay(sc.Box([3.5], [5.5]))}
    keywords = {}
    if name in args:
        args[name] = bad
    else:
        keywords[name] = bad
    check(lambda: sc.synthesize(args["model"], args["spec"], **keywords), name,
          "specification" if name == "spec" else name, "SymbolicModel" if name == "model" else name)


@FUZZ
@given(MALFORMED, st.sampled_from(["x0", "max_steps", "dense_points", "steps_after_arrival", "target"]))
def test_simulate(bad, name):
    # reach: a run stops at the target, so a large (valid) max_steps costs nothing
    result = sc.synthesize(MODEL, sc.Reach(sc.Box([3.5], [5.5])))
    args = {"x0": [1.0]}
    keywords = {"max_steps": 5}
    if name == "x0":
        args["x0"] = bad
    else:
        keywords[name] = bad
    check(lambda: sc.simulate(LINE, result, args["x0"], **keywords), name)
