"""Validated integration by interval Taylor series (:mod:`symcontrol.dynamics.taylor`).

Ground truth is an independent solver at 40 digits: Gragg-Bulirsch-Stoer extrapolation of the
modified midpoint rule (Hairer, Norsett and Wanner, *Solving ODEs I*, Section II.9) in mpmath,
its steps halved until two solutions agree to 1e-30, itself checked against a closed form and
against :func:`mpmath.odefun` (mpmath's Taylor-series solver). The user's ``f`` is written once,
with ``math``, and run in mpmath by rebinding its module global ``math`` to mpmath's functions
(as the tracer rebinds it to symbolic ones): the system the oracle solves is the very ``f``,
with the same binary constants. Every assertion compares the float bounds as exact ``mpf``
values against the 40-digit solution.
"""

from __future__ import annotations

import math
import types
import zlib

import mpmath
import numpy as np
import pytest

import symcontrol as sc
import symcontrol.dynamics.taylor as taylor_module
from symcontrol.core.errors import ArgumentTypeError, InvalidSetError
from symcontrol.dynamics.taylor import NotVerifiable, Taylor

DPS = 40
#: The oracle's own error is below this (its convergence test asks for 1e-30); containment is
#: asserted with this much slack, far below any box width it could hide.
ORACLE_SLACK = mpmath.mpf(10) ** -28
TAUS = (0.1, 0.5, 1.0)


# -- the oracle --------------------------------------------------------------------------------------------

def _either(name: str):
    """mpmath's function where an argument is an mpf (the state), Python's where none is (the
    input-only terms, computed in floats while tracing too)."""
    exact, floating = getattr(mpmath, name), getattr(math, name)

    def function(*args):
        if any(isinstance(a, mpmath.mpf) for a in args):
            if name == "log" and len(args) == 2:
                return mpmath.log(args[0]) / mpmath.log(args[1])
            return exact(*args)
        return floating(*args)

    return function


MP_MATH = types.SimpleNamespace(**{name: _either(name) for name in (
    "sin", "cos", "tan", "exp", "log", "sqrt", "atan", "asin", "acos", "sinh", "cosh", "tanh", "atan2")})
MP_MATH.fabs = _either("fabs")
MP_MATH.pi = math.pi


def in_mpmath(f):
    """``f`` with its global ``math`` replaced by :data:`MP_MATH`."""
    scope = dict(f.__globals__, math=MP_MATH)
    return types.FunctionType(f.__code__, scope, f.__name__, f.__defaults__, f.__closure__)


CONVERGED = mpmath.mpf(10) ** -36
COLUMNS = 10  # extrapolation columns at most: order 20 per step


def _gbs_step(g, u, y, h):
    """One step of length ``h``: the modified midpoint rule with 2, 4, ..., 2 COLUMNS substeps,
    extrapolated to 0 (Aitken-Neville in h^2), stopped once two columns agree to 1e-36."""
    table = []
    for j in range(COLUMNS):
        n = 2 * (j + 1)
        s = h / n
        z0, z1 = y, [a + s * b for a, b in zip(y, g(y, u))]
        for _ in range(n - 1):
            z0, z1 = z1, [a + 2 * s * b for a, b in zip(z0, g(z1, u))]
        row = [[(a + b + s * c) / 2 for a, b, c in zip(z0, z1, g(z1, u))]]
        for k in range(1, j + 1):
            ratio = (mpmath.mpf(n) / (n - 2 * k)) ** 2 - 1
            row.append([a + (a - b) / ratio for a, b in zip(row[k - 1], table[j - 1][k - 1])])
        table.append(row)
        if j >= 2 and all(abs(a - b) <= CONVERGED * (1 + abs(a)) for a, b in zip(row[-1], row[-2])):
            break
    return table[-1][-1]


def _path(g, u, y, times, level):
    out, t = [], mpmath.mpf(0)
    for target in times:
        span = target - t
        steps = max(1, int(mpmath.ceil(span * 8))) << level
        for _ in range(steps if span > 0 else 0):
            y = _gbs_step(g, u, y, span / steps)
        out.append(y)
        t = target
    return out


def solve(f, x, u, times):
    """``xi_{x,u}(t)`` (mpf vectors, 40 digits) of ``x' = f(x, u)`` at the increasing float ``times``."""
    g = in_mpmath(f)
    u = [float(v) for v in np.atleast_1d(u)]
    with mpmath.workdps(DPS):
        times = [mpmath.mpf(float(t)) for t in times]  # the float tau the enclosure was asked for, exactly
        y0 = [mpmath.mpf(float(v)) for v in x]
        coarse = _path(g, u, y0, times, 0)
        for level in range(1, 6):
            fine = _path(g, u, y0, times, level)
            if all(abs(a - b) <= mpmath.mpf(10) ** -30 * (1 + abs(b))
                   for ys, zs in zip(coarse, fine) for a, b in zip(ys, zs)):
                return fine
            coarse = fine
    raise AssertionError(f"the oracle did not converge for x={list(x)}, u={u}")


def assert_contains(lo, hi, truth, label=""):
    """Every coordinate of the mpf vector ``truth`` lies in the float box ``[lo, hi]`` (compared as
    exact mpf values, with the oracle's slack; a NaN bound fails)."""
    with mpmath.workdps(DPS):
        for d, value in enumerate(truth):
            assert not (math.isnan(lo[d]) or math.isnan(hi[d])), f"{label}: coordinate {d} has no enclosure"
            low, high = mpmath.mpf(float(lo[d])), mpmath.mpf(float(hi[d]))
            assert low - ORACLE_SLACK <= value <= high + ORACLE_SLACK, (
                f"{label}: coordinate {d}: the true {mpmath.nstr(value, 25)} is outside "
                f"[{float(lo[d])!r}, {float(hi[d])!r}]")


def seeded(name: str) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(name.encode()))


# -- the oracle checked ------------------------------------------------------------------------------------

def oscillator(x, u):
    return (x[1], -x[0] + u[0])


def pendulum(x, u):
    return (x[1], -9.81 * math.sin(x[0]) - 0.1 * x[1] + u[0])


def duffing(x, u):
    return (x[1], -x[0] - 0.5 * x[0] ** 3 - 0.2 * x[1] + math.sin(x[0] * x[1]) + u[0])


def test_the_oracle_matches_a_closed_form_and_mpmaths_odefun():
    """x'' = -x + u has the flow u + (x0 - u) cos t + v0 sin t; the issue's pendulum over a quarter
    second is also solved by mpmath.odefun (a Taylor-series solver at the working precision; 0.25
    rather than 0.5 s only to keep it quick)."""
    x, u, t = (0.7, -0.3), 0.25, 1.0
    (y,) = solve(oscillator, x, [u], [t])
    with mpmath.workdps(DPS):
        expected = [u + (x[0] - u) * mpmath.cos(t) + x[1] * mpmath.sin(t),
                    -(x[0] - u) * mpmath.sin(t) + x[1] * mpmath.cos(t)]
        assert max(abs(a - b) for a, b in zip(y, expected)) < mpmath.mpf(10) ** -32
        start = (1.9505484122111127, -3.388499907950374)
        (mine,) = solve(pendulum, start, [-2.0], [0.25])
        g = in_mpmath(pendulum)
        theirs = mpmath.odefun(lambda t, y: list(g(y, [-2.0])), 0, [mpmath.mpf(v) for v in start])(mpmath.mpf(0.25))
        assert max(abs(a - b) for a, b in zip(mine, theirs)) < mpmath.mpf(10) ** -30


# -- 1. every operation, against the oracle --------------------------------------------------------------

# x0' = x1, x1' = -0.5 x0 + 0.3 op(...) + 0.2 u0, each op's argument kept inside its domain.
SYSTEMS = {
    "add": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * (x[0] + x[1]) * x[1] + 0.2 * u[0]),
    "sub": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * (x[1] - x[0] * x[0]) + 0.2 * u[0]),
    "mul": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * x[0] * x[1] * x[1] + 0.2 * u[0]),
    "neg": lambda x, u: (-x[1] * x[0], -0.5 * x[0] + 0.3 * (-x[1]) + 0.2 * u[0]),
    "div": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * x[1] / (1.5 + math.cos(x[0])) + 0.2 * u[0]),
    "div of a constant": lambda x, u: (x[1], -0.5 * x[0] + 0.3 / (1.5 + math.cos(x[0] * x[1])) + 0.2 * u[0]),
    "abs": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * abs(2 + x[0] * x[0]) + 0.2 * u[0]),
    "abs of a negative": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.fabs(-3.0 - x[0] * x[1]) + 0.2 * u[0]),
    "sin": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.sin(x[0] + x[1]) + 0.2 * u[0]),
    "cos": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.cos(2.0 * x[0]) + 0.2 * u[0]),
    "tan": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.tan(0.3 * math.sin(x[0]) + 0.5) + 0.2 * u[0]),
    "exp": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.exp(-x[0] * x[0]) + 0.2 * u[0]),
    "log": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.log(2 + x[0] * x[0]) + 0.2 * u[0]),
    "log with a base": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.log(2 + x[1] * x[1], 3.0) + 0.2 * u[0]),
    "sqrt": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.sqrt(2 + x[0] * x[0]) + 0.2 * u[0]),
    "atan": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.atan(x[0] + 2.0 * x[1]) + 0.2 * u[0]),
    "asin": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.asin(0.5 * math.tanh(x[0])) + 0.2 * u[0]),
    "acos": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.acos(0.5 * math.tanh(x[1])) + 0.2 * u[0]),
    "sinh": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.sinh(0.5 * x[0]) + 0.2 * u[0]),
    "cosh": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.cosh(0.5 * x[0] - x[1]) + 0.2 * u[0]),
    "tanh": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.tanh(x[0] - x[1]) + 0.2 * u[0]),
    "atan2": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.atan2(x[1], 2 + x[0] * x[0]) + 0.2 * u[0]),
    "atan2 in the upper half plane": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * math.atan2(2 + x[0] * x[0], x[1])
                                                   + 0.2 * u[0]),
    "pow": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * (2 + x[0] * x[0]) ** 1.5 + 0.2 * u[0]),
    "pow, negative exponent": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * (3 + x[0] * x[1]) ** -0.5 + 0.2 * u[0]),
    "pow, variable exponent": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * (2 + x[0] * x[0]) ** x[1] + 0.2 * u[0]),
    "pow, variable exponent of a constant": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * 1.5 ** x[0] + 0.2 * u[0]),
    "powi": lambda x, u: (x[1], -0.5 * x[0] - 0.3 * x[0] ** 3 + 0.2 * u[0]),
    "powi, negative": lambda x, u: (x[1], -0.5 * x[0] + 0.3 * (2 + x[0] * x[0]) ** -2 + 0.2 * u[0]),
    "powi, zero and five": lambda x, u: (x[1] * x[0] ** 0, -0.5 * x[0] - 0.3 * x[1] ** 5 + 0.2 * u[0]),
}
STATES_PER_OPERATION = 2


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_enclosures_hold_the_true_solution_and_are_tight(name):
    f = SYSTEMS[name]
    system = sc.ControlSystem(f, 2, 1, name=name)
    rng = seeded(name)
    x = rng.uniform(-1.0, 1.0, size=(STATES_PER_OPERATION, 2))
    u = rng.uniform(-1.0, 1.0, size=(STATES_PER_OPERATION, 1))
    taylor = Taylor()
    boxes = {tau: taylor.enclose(system, x, u, tau) for tau in TAUS}
    for p in range(STATES_PER_OPERATION):
        truths = solve(f, x[p], u[p], TAUS)
        for tau, truth in zip(TAUS, truths):
            lo, hi = boxes[tau]
            label = f"{name}: x={x[p].tolist()}, u={u[p].tolist()}, tau={tau}"
            assert not np.isnan(lo[p]).any() and not np.isnan(hi[p]).any(), label
            assert_contains(lo[p], hi[p], truth, label)
            size = np.array([1 + abs(float(v)) for v in truth])
            assert np.all(hi[p] - lo[p] < 1e-4 * size), (label, hi[p] - lo[p])


# -- 2. the issue's pendulum -------------------------------------------------------------------------------

def test_the_issues_pendulum_successor_is_held_tightly():
    """The pendulum state where RK4(10) with step doubling misses its true error (twice the
    distance to RK4(20), the default margin, is below RK4(10)'s actual error in the velocity, so an
    RK4 model with that margin is unsound there): the Taylor enclosure holds the 40-digit
    solution, and is narrower than 1e-4 (the default tolerance is 1e-6 per step)."""
    system = sc.ControlSystem(pendulum, 2, 1)
    x = np.array([[1.9505484122111127, -3.388499907950374]])
    u = np.array([[-2.0]])
    lo, hi = Taylor().enclose(system, x, u, 0.5)
    (truth,) = solve(pendulum, x[0], u[0], [0.5])
    assert_contains(lo[0], hi[0], truth, "pendulum")
    rk10, rk20 = (sc.RK4(n).flow(system, x, u, 0.5)[0] for n in (10, 20))
    with mpmath.workdps(DPS):
        assert 2 * abs(rk10[1] - rk20[1]) < abs(mpmath.mpf(float(rk10[1])) - truth[1])   # the issue
    assert np.all(hi - lo < 1e-4)
    middle = Taylor().flow(system, x, u, 0.5)
    assert np.all((lo <= middle) & (middle <= hi))


# -- 3. exactness ------------------------------------------------------------------------------------------

def test_exact_motion_with_dyadic_numbers_is_a_point():
    drift = sc.ControlSystem(lambda x, u: (u[0],), 1, 1)
    lo, hi = Taylor().enclose(drift, np.array([[1.0]]), np.array([[0.5]]), 1.0)
    assert lo[0, 0] == hi[0, 0] == 1.5
    lo, hi = Taylor(substeps=4).enclose(drift, np.array([[-0.25]]), np.array([[3.0]]), 0.75)
    assert lo[0, 0] == hi[0, 0] == 2.0


def test_a_coordinate_that_does_not_move_keeps_its_value_bit_for_bit():
    f = lambda x, u: (math.sin(x[1]) * x[0] + u[0], 0.0)
    system = sc.ControlSystem(f, 2, 1)
    rng = seeded("still")
    x = rng.uniform(-1.0, 1.0, size=(3, 2))
    u = rng.uniform(-1.0, 1.0, size=(3, 1))
    lo, hi = Taylor().enclose(system, x, u, 0.5)
    assert np.array_equal(lo[:, 1], x[:, 1]) and np.array_equal(hi[:, 1], x[:, 1])
    for p in range(3):
        (truth,) = solve(f, x[p], u[p], [0.5])
        assert_contains(lo[p], hi[p], truth, f"x={x[p].tolist()}")
        assert hi[p, 0] - lo[p, 0] < 1e-4


# -- 4. tubes ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("substeps", [1, 4])
def test_the_tube_holds_the_solution_over_the_whole_step(substeps):
    system = sc.ControlSystem(pendulum, 2, 1)
    x = np.array([[0.8, -1.5], [-2.5, 2.0]])
    u = np.array([[0.5], [-1.0]])
    tau = 1.0
    lo, hi, tube_lo, tube_hi = Taylor(substeps=substeps).enclose(system, x, u, tau, tube=True)
    times = np.linspace(0.0, tau, 50)
    for p in range(2):
        path = solve(pendulum, x[p], u[p], times)
        for t, truth in zip(times, path):
            assert_contains(tube_lo[p], tube_hi[p], truth, f"tube, x={x[p].tolist()}, t={t}")
        assert_contains(lo[p], hi[p], path[-1], "end")
        assert np.all(tube_lo[p] <= lo[p]) and np.all(hi[p] <= tube_hi[p])
        assert np.all(tube_lo[p] <= x[p]) and np.all(x[p] <= tube_hi[p])
        # Not a vacuous hull: within a fixed margin of the sampled path's own hull.
        hull_lo = np.array([float(min(y[d] for y in path)) for d in range(2)])
        hull_hi = np.array([float(max(y[d] for y in path)) for d in range(2)])
        assert np.all(tube_lo[p] > hull_lo - 0.5) and np.all(tube_hi[p] < hull_hi + 0.5), (tube_lo[p], tube_hi[p])


# -- 5. box starts -----------------------------------------------------------------------------------------

def test_box_starts_hold_the_solutions_from_every_point_of_the_box():
    f = SYSTEMS["atan2"]
    system = sc.ControlSystem(f, 2, 1)
    lower = np.array([[0.4, -0.7], [-1.0, 0.2]])
    upper = lower + np.array([[1e-3, 2e-3], [5e-4, 1e-3]])
    u = np.array([[0.3], [-0.6]])
    tau = 0.5
    lo, hi = Taylor().enclose(system, lower, u, tau, upper=upper)
    rng = seeded("boxes")
    for p in range(2):
        corners = [np.where([i & 1, i & 2], upper[p], lower[p]) for i in range(4)]
        interior = list(rng.uniform(lower[p], upper[p], size=(3, 2)))
        for start in corners + interior:
            (truth,) = solve(f, start, u[p], [tau])
            assert_contains(lo[p], hi[p], truth, f"from {start.tolist()}")
        assert np.all(hi[p] - lo[p] < 0.01)


def test_many_starts_sharing_blocks_are_sound():
    """200 starts with one input are enclosed in blocks that share one a-priori enclosure per step."""
    system = sc.ControlSystem(pendulum, 2, 1)
    rng = seeded("blocks")
    x = rng.uniform([-3.0, -4.0], [3.0, 4.0], size=(200, 2))
    lo, hi = Taylor().enclose(system, x, np.array([[1.0]]), 0.5)
    assert not np.isnan(lo).any() and not np.isnan(hi).any()
    assert np.all(hi - lo < 1e-4 * (1 + np.abs(lo)))
    for p in rng.choice(200, size=4, replace=False):
        (truth,) = solve(pendulum, x[p], [1.0], [0.5])
        assert_contains(lo[p], hi[p], truth, f"x={x[p].tolist()}")


def switched(x, u):
    if u[0] > 0:  # a branch on the input: two tape structures, enclosed as two groups
        return (x[1], -math.sin(x[0]) + u[0])
    return (x[1], -x[0] ** 3 - 0.5 * x[1])


def test_inputs_with_different_tapes_are_each_enclosed_soundly():
    system = sc.ControlSystem(switched, 2, 1)
    rng = seeded("switched")
    x = rng.uniform(-1.0, 1.0, size=(5, 2))
    u = np.array([[1.0], [-1.0], [0.5], [-0.5], [1.0]])
    lo, hi = Taylor().enclose(system, x, u, 0.5)
    for p in range(5):
        (truth,) = solve(switched, x[p], u[p], [0.5])
        assert_contains(lo[p], hi[p], truth, f"x={x[p].tolist()}, u={u[p].tolist()}")
        assert np.all(hi[p] - lo[p] < 1e-4)


@pytest.mark.parametrize("taylor", [Taylor(order=1, tolerance=1.0), Taylor(order=2), Taylor(order=40),
                                    Taylor(order=6, substeps=8, tolerance=1e-12)], ids=repr)
def test_every_setting_is_sound(taylor):
    """Low orders give wide boxes, high orders and substeps narrow ones; all hold the solution."""
    system = sc.ControlSystem(duffing, 2, 1)
    rng = seeded("settings")
    x = rng.uniform(-1.5, 1.5, size=(3, 2))
    u = rng.uniform(-1.0, 1.0, size=(3, 1))
    lo, hi = taylor.enclose(system, x, u, 1.0)
    for p in range(3):
        (truth,) = solve(duffing, x[p], u[p], [1.0])
        assert_contains(lo[p], hi[p], truth, f"{taylor!r}, x={x[p].tolist()}")
        assert np.all(hi[p] - lo[p] < 20.0)


# -- 6. what cannot be proven ------------------------------------------------------------------------------

def _sound_or_nan(lo, hi, truth):
    if np.isnan(lo).any() or np.isnan(hi).any():
        assert np.isnan(lo).all() and np.isnan(hi).all()  # the whole row: no enclosure, never half a box
    else:
        assert_contains(lo, hi, truth, "non-smooth")


def test_abs_at_its_kink_gives_no_box_or_a_sound_one():
    """x0' = |x0| + 1 from 0 is e^t - 1; x0' = -1, x1' = |x0| from (1/4, 0) crosses the kink at
    t = 1/4 and ends at (-1/4, 1/16) at t = 1/2."""
    from_kink = sc.ControlSystem(lambda x, u: (abs(x[0]) + 1.0,), 1, 1)
    lo, hi = Taylor().enclose(from_kink, np.array([[0.0]]), np.array([[0.0]]), 0.5)
    with mpmath.workdps(DPS):
        _sound_or_nan(lo[0], hi[0], [mpmath.exp(mpmath.mpf(0.5)) - 1])
    crossing = sc.ControlSystem(lambda x, u: (-1.0, abs(x[0])), 2, 1)
    lo, hi = Taylor().enclose(crossing, np.array([[0.25, 0.0]]), np.array([[0.0]]), 0.5)
    _sound_or_nan(lo[0], hi[0], [mpmath.mpf(-0.25), mpmath.mpf(1) / 16])


def test_a_branch_on_the_state_is_refused_naming_rk4():
    system = sc.ControlSystem(lambda x, u: (x[1] if x[0] > 0 else -x[1], -x[0]), 2, 1)
    with pytest.raises(NotVerifiable, match="RK4"):
        Taylor().enclose(system, np.array([[0.5, 0.5]]), np.array([[0.0]]), 0.1)


def test_a_vectorized_system_is_refused():
    system = sc.ControlSystem(sc.Vectorized(lambda x, u: -x), 2, 1)
    with pytest.raises(NotVerifiable, match="RK4"):
        Taylor().enclose(system, np.array([[0.5, 0.5]]), np.array([[0.0]]), 0.1)
    with pytest.raises(NotVerifiable):
        Taylor().check(system, np.array([[0.0]]))


# -- 7. the constructor ------------------------------------------------------------------------------------

def test_the_constructor_checks_its_arguments():
    with pytest.raises(InvalidSetError, match="power of 2"):
        Taylor(substeps=3)
    with pytest.raises(ArgumentTypeError, match="order"):
        Taylor(order=0)
    with pytest.raises(InvalidSetError, match="at most 40"):
        Taylor(order=41)
    with pytest.raises(ArgumentTypeError, match="tolerance"):
        Taylor(tolerance=0.0)
    assert Taylor(substeps=8).substeps == 8
    with pytest.raises(InvalidSetError, match="integration time"):
        Taylor().enclose(sc.ControlSystem(oscillator, 2, 1), np.zeros((1, 2)), np.zeros((1, 1)), -0.1)


# -- 8. the remainder matters ------------------------------------------------------------------------------

def test_coarse_enclosures_are_sound_and_dropping_the_remainder_breaks_them(monkeypatch):
    """A coarse Taylor (order 3, tolerance 1: one step of 0.5) is wide but sound; with the
    Lagrange remainder multiplied by 0 its boxes miss the true solution, so the containment
    checks above can fail."""
    system = sc.ControlSystem(duffing, 2, 1)
    rng = seeded("remainder")
    x = rng.uniform(-1.5, 1.5, size=(4, 2))
    u = rng.uniform(-1.0, 1.0, size=(4, 1))
    tau = 0.5
    truths = [solve(duffing, x[p], u[p], [tau])[0] for p in range(4)]
    coarse = Taylor(order=3, substeps=1, tolerance=1.0)
    lo, hi = coarse.enclose(system, x, u, tau)
    for p in range(4):
        assert_contains(lo[p], hi[p], truths[p], f"coarse, x={x[p].tolist()}")
    monkeypatch.setattr(taylor_module, "_REMAINDER_SCALE", 0.0)
    lo, hi = Taylor(order=3, substeps=1, tolerance=1.0).enclose(system, x, u, tau)
    missed = 0
    for p in range(4):
        try:
            assert_contains(lo[p], hi[p], truths[p])
        except AssertionError:
            missed += 1
    assert missed >= 1
