"""Bad dynamics handed to symcontrol: a clear error where they are given or used, never a silent model.

Issue 7: successors that are not finite, a transposed vectorized ``f``, a flow of the wrong shape, a
flow that does not solve ``f``, and ``f`` written for one state (``math`` functions).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import symcontrol as sc
from symcontrol.abstraction.constructions import Cover, GrowthBoundConstruction
from symcontrol.core.errors import DynamicsError
from symcontrol.control.simulation import simulate
from symcontrol.specs.spec import Reach
from symcontrol.synthesis.solve import synthesize
from symcontrol.systems import vehicle

#: The growth bound of ``x' = u``: a cell keeps its size.
SAME = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
LINE = sc.Box([0.0], [1.0])
ETA = 0.1
TAU = 0.1
#: Inputs that move left: from a state where f is finite the path stays where it is finite.
LEFT = np.array([[-0.5], [-1.0]])
#: f is undefined from here on (grid points 0.5 .. 1.0 of LINE).
EDGE = 0.45


def part_direct(x, u):                # a branch on the state: compiled as written
    return (u[0] if x[0] < EDGE else math.nan,)


def part_traced(x, u):                # straight-line: traced; log of a negative number is NaN
    return (u[0] + 0.0 * math.log(EDGE - x[0]),)


def part_numpy(x, u):
    return np.where(x < EDGE, u, np.nan)


def flow_part(x, u, t):
    return np.where(x < EDGE, x + u * t, np.nan)


def post_part(x, u, tau):             # a CompiledFlow: compiled into the kernel
    return (x[0] + u[0] * tau if x[0] < EDGE else math.nan,)


BUILD_PATH = {"compiled-direct": "compiled (direct)", "compiled-traced": "compiled (traced)",
              "compiled-flow": "compiled (flow)", "numpy": "numpy", "closed-form": "numpy", "validated": "numpy"}
PATHS = list(BUILD_PATH)


def system_with_a_hole(path):
    """``x' = u`` on [0, EDGE), undefined beyond, on each path that computes successors: the
    system and the integrator (``None`` for the default)."""
    return {
        "compiled-direct": (sc.ControlSystem(part_direct, 1, 1), None),
        "compiled-traced": (sc.ControlSystem(part_traced, 1, 1), sc.RK4(10)),
        "validated": (sc.ControlSystem(part_traced, 1, 1), None),    # the default for an f that traces: Taylor
        "compiled-flow": (sc.ControlSystem(part_direct, 1, 1), sc.CompiledFlow(post_part)),
        "numpy": (sc.ControlSystem(sc.Vectorized(part_numpy), 1, 1), None),
        "closed-form": (sc.ControlSystem(part_direct, 1, 1, flow=flow_part), None),
    }[path]


def rk4_scalar(f, x, u, tau, substeps):
    """Classical RK4 on Python floats (NaN propagates), independent of symcontrol's integrators."""
    h = tau / substeps
    for _ in range(substeps):
        k0 = f([x], [u])[0]
        k1 = f([x + h / 2 * k0], [u])[0]
        k2 = f([x + h / 2 * k1], [u])[0]
        k3 = f([x + h * k2], [u])[0]
        x = x + (h / 6) * (k0 + 2 * k1 + 2 * k2 + k3)
    return x


def nonfinite_pairs_by_hand(grid) -> np.ndarray:
    """Pairs of the grid whose RK4 successor of ``part_direct`` is NaN, by plain Python."""
    points = grid.points_of_multi(grid.multi_index(np.arange(grid.n_cells)))[:, 0]
    return np.array([[math.isnan(rk4_scalar(part_direct, float(x), float(u[0]), TAU, 10)) for u in LEFT]
                     for x in points])


# -- successors that are not finite -------------------------------------------------------------


@pytest.mark.parametrize("path", PATHS)
def test_a_successor_that_is_not_finite_in_part_of_the_domain_is_an_error(path):
    system, integrator = system_with_a_hole(path)
    # The first grid point where f is undefined is 0.5, the first input -0.5.
    with pytest.raises(DynamicsError, match=r"not finite at the state x = \[0\.5\] with the input u = \[-0\.5\]: "
                                            r".* gives \[nan\].*nonfinite='unsafe'"):
        sc.SymbolicModel.growth_bound(system, SAME, LINE, eta=ETA, inputs=LEFT, tau=TAU, integrator=integrator)


def test_f_that_is_nan_everywhere_is_an_error_in_the_paper_construction():
    system = sc.ControlSystem(lambda x, u: (u[0] * math.nan,), 1, 1, input_set=sc.Box([-1], [1]), name="void")
    q = sc.Quantization(tau=0.5, eta=0.25, mu=0.5)
    with pytest.raises(DynamicsError, match=r"successor xi_\{x,u\}\(tau\) of 'void' is not finite at the state "
                                            r"x = \[0\.0\] with the input u = \[-1\.0\].*while f\(x, u\) = \[nan\] "
                                            r"\(45 of the 45 pairs"):
        sc.SymbolicModel.paper(system, sc.DeltaFCBound.lipschitz(0.0), q, sc.Box([0], [2]))


def test_a_hole_in_a_translation_invariant_system_is_an_error():
    # Integrated once per value of x1 and replayed along x0: the hole is in x1 >= EDGE.
    system = sc.ControlSystem(sc.Vectorized(lambda x, u: np.where(x[:, 1:2] < EDGE, np.hstack([u, u]), np.nan)),
                              2, 1, translation_invariant=(0,))
    with pytest.raises(DynamicsError, match=r"not finite at the state x = \[0\.0, 0\.5\] with the input u = "
                                            r"\[-0\.5\]: .* gives \[nan, nan\]"):
        sc.SymbolicModel.growth_bound(system, SAME, sc.Box([0, 0], [1, 1]), eta=ETA, inputs=LEFT, tau=TAU)


def build(system, nonfinite, integrator=None):
    grid = sc.Grid(LINE, ETA)
    construction = GrowthBoundConstruction(SAME, Cover.EXACT, None, None)
    return sc.SymbolicModel.build(system.sampled(TAU, integrator=integrator), grid, LEFT, construction,
                                  nonfinite=nonfinite)


@pytest.mark.parametrize("path", PATHS)
def test_unsafe_disables_exactly_the_pairs_that_are_not_finite_and_counts_them(path):
    system, integrator = system_with_a_hole(path)
    model = build(system, "unsafe", integrator)
    whole = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=(lambda x, u, t: x + u * t)
                             if path == "closed-form" else None)
    exact = sc.CompiledFlow(lambda x, u, tau: (x[0] + u[0] * tau,)) if path == "compiled-flow" else None
    reference = build(whole, "error", exact)      # the same model where f is defined everywhere
    assert model.provenance["build_path"] == BUILD_PATH[path]
    bad = nonfinite_pairs_by_hand(model.grid)
    assert bad.sum() == 12                        # grid points 0.5 .. 1.0, both inputs
    assert model.parameters["nonfinite"] == "unsafe"
    assert model.parameters["n_nonfinite_pairs"] == 12
    assert reference.parameters["n_nonfinite_pairs"] == 0
    assert np.array_equal(model.enabled_mask(), reference.enabled_mask() & ~bad)
    keep = model.enabled_mask()
    assert keep.any()
    assert np.array_equal(model.post[keep], reference.post[keep])


def test_an_infinite_growth_bound_radius_disables_its_pairs_silently():
    # x' = x^2 from x0 escapes at t = 1/x0. The local automatic bound finds no enclosure over
    # [0, tau] for the cells at 8 and 9 (an infinite radius, on purpose), while RK4's nominal
    # successors there (about 40 and 90) are finite and inside D: not an error, no pair counted.
    def square(x, u):
        return (x[0] ** 2 + u[0],)

    system = sc.ControlSystem(square, 1, 1)
    domain = sc.Box([0.0], [100.0])
    bound = sc.GrowthBound.automatic(system, domain, local=True)
    model = sc.SymbolicModel.growth_bound(system, bound, domain, eta=1.0, inputs=np.array([[0.0]]), tau=0.1,
                                          integrator=sc.RK4(10), avoid=sc.Box([9.5], [100.0]))
    xi = [rk4_scalar(lambda x, u: [x[0] ** 2 + u[0]], x0, 0.0, 0.1, 10) for x0 in (8.0, 9.0)]
    assert all(math.isfinite(v) and v < 100.0 for v in xi)
    assert model.enabled_mask()[1:4, 0].all() and not model.enabled_mask()[8:10, 0].any()
    assert model.parameters["n_nonfinite_pairs"] == 0


def test_the_nonfinite_option_is_checked():
    with pytest.raises(sc.ArgumentTypeError, match=r"nonfinite must be 'error' .* or 'unsafe' .*, got 'ignore'"):
        build(sc.ControlSystem(lambda x, u: (u[0],), 1, 1), "ignore")


# -- shapes ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("n, m", [(1, 1), (2, 1), (3, 1), (3, 2), (4, 3)])
def test_a_transposed_vectorized_rhs_is_refused_whatever_the_dimensions(n, m):
    # (n, P) instead of (P, n): the probe used P = 3 pairs, so n = 3 passed.
    with pytest.raises(sc.InvalidSetError, match=rf"must map x of shape \(P, {n}\) and u of shape \(P, {m}\) to "
                                                 rf"shape \(P, {n}\); for P=(\d+) it returned shape \({n}, \1\), "
                                                 r"the transpose"):
        sc.ControlSystem(sc.Vectorized(lambda x, u: -x.T), n, m)


@pytest.mark.parametrize("flow, returned", [
    (lambda x, u, t: x[:, 0] + t, r"\(\d+,\)"),
    (lambda x, u, t: 1.0, r"\(\)"),
    (lambda x, u, t: np.hstack([x, x]), r"\(\d+, 4\)"),
    (lambda x, u, t: (x + t).T, r"\(2, \d+\)"),
])
def test_a_flow_of_the_wrong_shape_is_refused_at_construction(flow, returned):
    with pytest.raises(sc.InvalidSetError, match=r"the flow of 'planar' must map x of shape \(P, 2\), u of shape "
                                                 r"\(P, 1\) and a time t \(a float\) to shape \(P, 2\); for P=\d+ it "
                                                 rf"returned shape {returned}$"):
        sc.ControlSystem(lambda x, u: (u[0], -u[0]), 2, 1, flow=flow, name="planar")


def test_a_flow_of_the_wrong_shape_for_one_state_is_refused_where_it_is_used():
    # Right for many states, but np.squeeze drops the row of a single state.
    system = sc.ControlSystem(lambda x, u: (u[0], u[0]), 2, 1, flow=lambda x, u, t: np.squeeze(x + u * t))
    with pytest.raises(sc.InvalidSetError, match=r"for x of shape \(1, 2\) it returned shape \(2,\)"):
        system.sampled(0.5).post(np.array([[1.0, 2.0]]), np.array([[1.0]]))


def test_a_flow_written_for_one_state_gets_a_hint():
    with pytest.raises(sc.ArgumentTypeError, match=r"flow= needs numpy code over arrays; for a post\(x, u, tau\) "
                                                   r"written for one state use integrator=CompiledFlow\(post\)"):
        sc.ControlSystem(lambda x, u: (math.cos(x[1]), 0.0), 2, 1,
                         flow=lambda x, u, t: (x[0] + t * math.cos(x[1]), x[1]))


def test_a_flow_must_be_a_function():
    with pytest.raises(sc.ArgumentTypeError, match="flow must be a function phi\\(x, u, t\\), got ndarray"):
        sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=np.zeros(3))


# -- a flow against its f -------------------------------------------------------------------------


MESSAGE = re.compile(r"at the state x = \[(.+?)\] with the input u = \[(.+?)\] and t = ([^,]+), flow\(x, u, t\) = "
                     r"\[(.+?)\] but integrating f gives \[(.+?)\]")


@pytest.mark.parametrize("wrong_flow", [
    lambda x, u, t: x + u * t,                       # the flow of x' = u
    lambda x, u, t: x + t * (u - x),                 # one Euler step: right to first order only
])
def test_a_flow_that_does_not_solve_f_is_refused(wrong_flow):
    with pytest.raises(DynamicsError, match="the flow of 'decay' does not solve x' = f\\(x, u\\)") as info:
        sc.ControlSystem(lambda x, u: (u[0] - x[0],), 1, 1, input_set=sc.Box([-1], [1]), flow=wrong_flow,
                         name="decay")
    x, u, t, claimed, integrated = map(float, MESSAGE.search(str(info.value)).groups())
    assert claimed == wrong_flow(np.array([[x]]), np.array([[u]]), t)[0, 0]
    assert integrated == pytest.approx(u + (x - u) * math.exp(-t), abs=1e-9)     # the true flow of x' = u - x


def test_a_flow_that_is_wrong_for_some_inputs_only_is_refused():
    # Right for u > 0, and it forgets the input's sign otherwise.
    flow = lambda x, u, t: x + np.abs(u) * t       # noqa: E731
    with pytest.raises(DynamicsError, match=r"with the input u = \[-"):
        sc.ControlSystem(lambda x, u: (u[0],), 1, 1, input_set=sc.Box([-1], [1]), flow=flow)


def test_right_flows_pass_the_check():
    vehicle.system()                                   # the shipped closed form
    sc.ControlSystem(sc.Vectorized(vehicle.rhs), 3, 2, input_set=vehicle.INPUT_SET, flow=vehicle.flow)
    sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET, flow=vehicle.flow)
    sc.ControlSystem(lambda x, u: (x[0] + u[0],), 1, 1, input_set=sc.Box([-1], [1]),
                     flow=lambda x, u, t: (x + u) * np.exp(t) - u)
    # x' = -x^2 escapes to -inf from x < 0 by t = -1/x; past that the formula is no solution, and the
    # integration of f cannot follow it either: the check must not blame the flow.
    escaping = sc.ControlSystem(sc.Vectorized(lambda x, u: -x * x), 1, 1, flow=lambda x, u, t: x / (1.0 + x * t))
    assert escaping.sampled(1.0).post(np.array([[-2.0]]), np.array([[0.0]]))[0, 0] == 2.0   # the probe goes past
    # Defined on x > 0 only (NaN elsewhere): x' = u / (2 x) keeps x^2 + u t.
    sc.ControlSystem(sc.Vectorized(lambda x, u: u / (2 * x)), 1, 1, input_set=sc.Box([0], [1]),
                     flow=lambda x, u, t: np.sqrt(np.where(x > 0, x * x + u * t, np.nan)))


# -- f written for one state ----------------------------------------------------------------------


def pendulum_like(x, u):
    return (u[0] + 0.2 * math.sin(x[0]),)


def test_a_pointwise_f_with_math_functions_runs_from_abstraction_to_simulation():
    system = sc.ControlSystem(pendulum_like, 1, 1, name="sine")
    # |d/dx 0.2 sin x| <= 0.2: cells grow by at most e^(0.2 tau).
    grow = sc.GrowthBound(lambda r0, u, t: np.tile(r0 * math.exp(0.2 * t), (len(u), 1)))
    target = sc.Box([3.0], [4.0])
    model = sc.SymbolicModel.growth_bound(system, grow, sc.Box([0], [4]), eta=0.2, inputs=np.array([[-1.0], [0.0], [1.0]]),
                                          tau=0.5, integrator=sc.RK4(10))
    assert model.provenance["build_path"].startswith("compiled")
    result = synthesize(model, Reach(target))
    run = simulate(system, result, [0.5], target=target)
    assert run.arrival_index is not None and target.contains(run.states[run.arrival_index : run.arrival_index + 1])
    # Every period of the run agrees with an accurate integration of f written here with math.sin.
    for k in range(run.n_steps):
        u = float(run.inputs[k, 0])
        sol = solve_ivp(lambda t, y: [u + 0.2 * math.sin(y[0])], (0.0, 0.5), run.states[k], rtol=1e-11, atol=1e-12)
        assert sol.y[0, -1] == pytest.approx(run.states[k + 1, 0], abs=1e-7)


@pytest.mark.parametrize("n", [1, 2])
def test_math_code_wrapped_in_vectorized_gets_the_pointwise_hint(n):
    with pytest.raises(sc.ArgumentTypeError, match="Vectorized needs numpy code over arrays; pass f directly for a "
                                                   "pointwise function"):
        sc.ControlSystem(sc.Vectorized(lambda x, u: tuple(math.sin(x[d]) for d in range(n))), n, 1)


@pytest.mark.parametrize("w", [20.0, 38.0, 45.0])
def test_exact_flows_of_fast_oscillators_pass_the_check(w):
    """x'' = -w^2 x + u has the exact flow below; the check's reference (RK4) must converge before it
    can refuse anything (with 16/32 substeps it refused w = 20)."""
    f = sc.Vectorized(lambda x, u: np.stack([x[:, 1], -w * w * x[:, 0] + u[:, 0]], axis=1))

    def flow(x, u, t):
        c, s = np.cos(w * t), np.sin(w * t)
        e = x[:, 0] - u[:, 0] / w**2
        return np.stack([u[:, 0] / w**2 + c * e + s * x[:, 1] / w, -w * s * e + c * x[:, 1]], axis=1)

    sc.ControlSystem(f, 2, 1, flow=flow)
    with pytest.raises(sc.DynamicsError, match="does not solve"):
        sc.ControlSystem(f, 2, 1, flow=lambda x, u, t: flow(x, -u, t))      # the input's sign flipped


def test_a_flow_valid_on_part_of_the_space_can_skip_the_check():
    f = lambda x, u: (1.0 / x[0],)                                          # noqa: E731
    flow = lambda x, u, t: np.sqrt(x ** 2 + 2 * t)                          # noqa: E731 -- exact for x > 0
    with pytest.raises(sc.DynamicsError, match="check_flow=False"):
        sc.ControlSystem(f, 1, 1, flow=flow)
    system = sc.ControlSystem(f, 1, 1, flow=flow, check_flow=False)
    assert system.closed_form is flow


def test_solve_ivp_gives_nan_successors_where_f_is_not_finite_instead_of_hanging():
    """scipy's solve_ivp never returns when f is NaN at the start; symcontrol's SolveIVP marks the pair."""
    system = sc.ControlSystem(sc.Vectorized(lambda x, u: u * np.sqrt(3.0 - x)), 1, 1, input_set=sc.Box([-1], [1]))
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0 * np.exp(t), (len(u), 1)))
    args = dict(system=system, growth_bound=same, domain=sc.Box([0], [5]), eta=0.5, inputs=np.array([[-1.0], [1.0]]),
                tau=0.5)
    with pytest.raises(sc.DynamicsError, match=r"not finite at the state x = \[3.5\]"):
        sc.SymbolicModel.growth_bound(**args, integrator=sc.SolveIVP())
    model = sc.SymbolicModel.growth_bound(**args, integrator=sc.SolveIVP(), nonfinite="unsafe")
    assert model.parameters["n_nonfinite_pairs"] == 8          # the 4 cells above x = 3, both inputs
    with pytest.raises(sc.ArgumentTypeError, match="one of solve_ivp's methods"):
        sc.SolveIVP(method="Foo")
