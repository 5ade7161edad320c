"""Interval arithmetic against mpmath's rigorous interval arithmetic, and forward-mode Jacobians
against mpmath's high-precision derivatives of the same tape."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from mpmath import iv, mp

from symcontrol.lang import interval
from symcontrol.lang.interval import Interval, apply, evaluate, jacobian, powi
from symcontrol.lang.tracing import BINARY, UNARY, trace

PRECISION = 160  # bits: far below double rounding, so mpmath's bounds are the exact range to us


@pytest.fixture(autouse=True)
def _precision():
    old_iv, old_mp = iv.prec, mp.prec
    iv.prec = mp.prec = PRECISION
    yield
    iv.prec, mp.prec = old_iv, old_mp


def _point(x: float):
    return iv.mpf([x, x])


def _hull(values) -> tuple:
    lows = [mp.mpf(v.a) for v in values]
    highs = [mp.mpf(v.b) for v in values]
    return min(lows), max(highs)


def _monotone_oracle(formula, critical=()):
    """Exact range of a function monotone between its critical points: the hull of rigorous
    point evaluations at the endpoints and the critical points inside."""

    def oracle(lo: float, hi: float):
        points = [lo, hi] + [c for c in critical if lo <= c <= hi]
        return _hull([formula(_point(p)) for p in points])

    return oracle


def _iv_oracle(function):
    def oracle(lo: float, hi: float):
        value = function(iv.mpf([lo, hi]))
        return mp.mpf(value.a), mp.mpf(value.b)

    return oracle


def _tan_oracle(lo: float, hi: float):
    """Exact range of tan: unbounded over a pole (located with 160-bit pi), else increasing.
    (mpmath's ``iv.tan`` divides sin by cos and overestimates.)"""
    first_pole = mpmath.ceil((mp.mpf(lo) - mp.pi / 2) / mp.pi)
    if mp.pi / 2 + first_pole * mp.pi <= mp.mpf(hi):
        return mp.mpf("-inf"), mp.mpf("inf")
    return _hull([iv.tan(_point(lo)), iv.tan(_point(hi))])


def _sqrt_one_minus_square(x):
    return iv.sqrt(1 - x * x)


UNARY_ORACLES = {
    "neg": _iv_oracle(lambda x: -x),
    "abs": _iv_oracle(iv.fabs),
    "sin": _iv_oracle(iv.sin),
    "cos": _iv_oracle(iv.cos),
    "tan": _tan_oracle,
    "exp": _iv_oracle(iv.exp),
    "log": _iv_oracle(iv.log),
    "sqrt": _iv_oracle(iv.sqrt),
    "atan": _monotone_oracle(lambda x: iv.atan2(x, iv.mpf(1))),
    "asin": _monotone_oracle(lambda x: iv.atan2(x, _sqrt_one_minus_square(x))),
    "acos": _monotone_oracle(lambda x: iv.atan2(_sqrt_one_minus_square(x), x)),
    "sinh": _monotone_oracle(lambda x: (iv.exp(x) - iv.exp(-x)) / 2),
    "cosh": _monotone_oracle(lambda x: (iv.exp(x) + iv.exp(-x)) / 2, critical=(0.0,)),
    "tanh": _monotone_oracle(lambda x: (iv.exp(2 * x) - 1) / (iv.exp(2 * x) + 1)),
}

#: Where each operation is defined (boxes are drawn inside).
DOMAINS = {
    "log": (1e-6, 50.0), "sqrt": (0.0, 50.0), "asin": (-1.0, 1.0), "acos": (-1.0, 1.0),
    "exp": (-40.0, 40.0), "sinh": (-40.0, 40.0), "cosh": (-40.0, 40.0),
}


def _boxes(rng, count: int, lo: float, hi: float, *, narrow: bool):
    """Boxes inside [lo, hi]: narrow ones (log-uniform widths down to 0) or arbitrary ones."""
    a = rng.uniform(lo, hi, count)
    if narrow:
        width = np.where(rng.random(count) < 0.1, 0.0, 10.0 ** rng.uniform(-12, -3, count)) * (hi - lo)
        b = np.minimum(a + width, hi)
    else:
        b = rng.uniform(lo, hi, count)
    return np.minimum(a, b), np.maximum(a, b)


def _assert_encloses(op, lower, upper, oracle_bounds, *, narrow: bool, where: str):
    for k, (lo_true, hi_true) in enumerate(oracle_bounds):
        assert lower[k] <= lo_true and upper[k] >= hi_true, (
            f"{op}: [{lower[k]!r}, {upper[k]!r}] misses the exact range [{lo_true}, {hi_true}] at {where[k]}"
        )
        if narrow and mpmath.isfinite(lo_true) and mpmath.isfinite(hi_true):
            exact = float(hi_true - lo_true)
            scale = max(abs(float(lo_true)), abs(float(hi_true)), 1e-300)
            # 256 ulps: pow is exp(b log a), whose rounding exp amplifies by |b log a|.
            assert upper[k] - lower[k] <= 1.0001 * exact + 256 * np.spacing(scale), (
                f"{op}: [{lower[k]!r}, {upper[k]!r}] is far wider than [{lo_true}, {hi_true}] at {where[k]}"
            )


def test_every_traced_operation_has_an_interval_extension():
    assert set(UNARY) | set(BINARY) <= set(interval.OPCODES)
    assert set(UNARY) == set(UNARY_ORACLES)


@pytest.mark.parametrize("op", sorted(UNARY_ORACLES))
@pytest.mark.parametrize("narrow", [True, False], ids=["narrow", "wide"])
def test_unary_contains_the_exact_range(op, narrow):
    rng = np.random.default_rng(sum(map(ord, op)))
    lo, hi = DOMAINS.get(op, (-20.0, 20.0))
    a, b = _boxes(rng, 300, lo, hi, narrow=narrow)
    result = apply(op, Interval(a, b))
    oracle = UNARY_ORACLES[op]
    where = [f"[{x!r}, {y!r}]" for x, y in zip(a, b)]
    _assert_encloses(op, result.lower, result.upper, [oracle(x, y) for x, y in zip(a, b)], narrow=narrow, where=where)


@pytest.mark.parametrize("op", ["sin", "cos", "tan"])
def test_periodic_functions_at_their_extrema_and_poles(op):
    # Boxes straddling or touching each extremum / pole of a few periods, and boxes wider than a period.
    centres = np.concatenate([np.arange(-8, 9) * math.pi / 2, [1e5 * math.pi, -3.5, 3.5]])
    a = np.concatenate([centres - 1e-9, centres, centres - 7.0])
    b = np.concatenate([centres + 1e-9, centres, centres + 0.5])
    result = apply(op, Interval(a, b))
    where = [f"[{x!r}, {y!r}]" for x, y in zip(a, b)]
    _assert_encloses(op, result.lower, result.upper, [UNARY_ORACLES[op](x, y) for x, y in zip(a, b)],
                     narrow=False, where=where)
    wide = apply(op, Interval(0.0, 7.0))
    assert (wide.lower, wide.upper) == ((-np.inf, np.inf) if op == "tan" else (-1.0, 1.0))


BINARY_ORACLES = {
    "add": lambda x, y: x + y,
    "sub": lambda x, y: x - y,
    "mul": lambda x, y: x * y,
    "div": lambda x, y: x / y,
    "pow": lambda x, y: iv.power(x, y),
    "atan2": iv.atan2,
}


@pytest.mark.parametrize("op", sorted(BINARY_ORACLES))
@pytest.mark.parametrize("narrow", [True, False], ids=["narrow", "wide"])
def test_binary_contains_the_exact_range(op, narrow):
    rng = np.random.default_rng(sum(map(ord, op)) + narrow)
    first = (1e-3, 20.0) if op == "pow" else (-20.0, 20.0)
    second = (-3.0, 3.0) if op == "pow" else (-20.0, 20.0)
    a, b = _boxes(rng, 200, *first, narrow=narrow)
    c, d = _boxes(rng, 200, *second, narrow=narrow)
    result = apply(op, Interval(a, b), Interval(c, d))
    exact = []
    for x0, x1, y0, y1 in zip(a, b, c, d):
        value = BINARY_ORACLES[op](iv.mpf([x0, x1]), iv.mpf([y0, y1]))
        exact.append((mp.mpf(value.a), mp.mpf(value.b)))
    where = [f"[{x0!r}, {x1!r}], [{y0!r}, {y1!r}]" for x0, x1, y0, y1 in zip(a, b, c, d)]
    # atan2 gives [-pi, pi] wherever the box meets its cut; division, wherever the divisor holds 0.
    _assert_encloses(op, result.lower, result.upper, exact, narrow=narrow and op not in ("atan2", "div"), where=where)


@pytest.mark.parametrize("k", [-3, -2, -1, 0, 1, 2, 3, 4, 5, 8])
def test_integer_powers_contain_the_exact_range(k):
    rng = np.random.default_rng(100 + k)
    a, b = _boxes(rng, 200, -5.0, 5.0, narrow=False)
    result = powi(Interval(a, b), k)
    exact = []
    for x0, x1 in zip(a, b):
        value = iv.mpf([x0, x1]) ** k
        exact.append((mp.mpf(value.a), mp.mpf(value.b)))
    _assert_encloses("powi", result.lower, result.upper, exact, narrow=False,
                     where=[f"[{x!r}, {y!r}]" for x, y in zip(a, b)])
    if k > 0 and k % 2 == 0:
        holds_zero = (a <= 0) & (b >= 0)
        assert np.all(result.lower[holds_zero] == 0.0)
    # An integer exponent given as a float (x ** 2.0, np.power(x, 2)) is an integer power too.
    assert np.array_equal(apply("pow", Interval(a, b), float(k)).lower, result.lower)


def test_domain_errors_give_nan_and_poles_give_unbounded_intervals():
    for op, box in [("log", (-1.0, 1.0)), ("sqrt", (-1e-300, 4.0)), ("asin", (0.5, 1.5)), ("acos", (-2.0, 0.0))]:
        result = apply(op, Interval(*box))
        assert np.isnan(result.lower) and np.isnan(result.upper), op
    assert np.isnan(apply("pow", Interval(-1.0, 2.0), 0.5).lower)
    # NaN spreads: nothing computed from a domain error looks usable.
    poisoned = apply("sqrt", Interval(-1.0, 1.0)) * 0.0 + 1.0
    assert not poisoned.valid
    quotient = apply("div", Interval(1.0, 2.0), Interval(-1.0, 1.0))
    assert (quotient.lower, quotient.upper) == (-np.inf, np.inf)
    assert apply("tan", Interval(1.5, 1.6)).upper == np.inf
    assert apply("log", Interval(0.0, 1.0)).lower == -np.inf


def test_rounding_pushes_bounds_outward():
    third = apply("div", 1.0, 3.0)
    assert third.lower < 1.0 / 3.0 < third.upper
    tiny = apply("mul", 1e-200, 1e-200)  # underflows to 0, but the product is positive
    assert tiny.lower <= 0.0 < tiny.upper
    exact_zero = apply("mul", Interval(0.0, 0.0), Interval(-np.inf, np.inf))
    assert (exact_zero.lower, exact_zero.upper) == (0.0, 0.0)
    underflow = apply("exp", -800.0)
    assert underflow.lower == 0.0 < underflow.upper


# -- tapes ---------------------------------------------------------------------------------------

def _f_polynomial(x, u):
    return (-x[1] - 1.5 * x[0] ** 2 - 0.5 * x[0] ** 3 + u[0], x[0] * x[1] / (2.0 + x[1] ** 2) - u[1])


def _f_transcendental(x, u):
    a = math.atan(math.tan(u[1]) / 2)
    return (math.exp(-x[0] ** 2) * math.sin(x[1] + a), math.log(1.5 + math.cos(x[0])) + math.sqrt(1.0 + x[1] ** 2),
            math.atan(x[0] * x[2]) + math.tanh(x[1]) - math.sinh(x[2] / 4) + math.cosh(x[0] / 3))


def _f_rest(x, u):
    return (math.asin(x[0] / 4) * math.acos(x[1] / 4), math.atan2(x[1] + 3.0, x[0] + 5.0) + abs(x[0] - x[1]),
            (x[0] ** 2 + 1.0) ** 0.75 + np.power(x[1], 2) - x[2] ** -1)


TAPE_CASES = [
    (_f_polynomial, 2, (-2.0, 2.0)),
    (_f_transcendental, 3, (-2.0, 2.0)),
    (_f_rest, 3, (0.5, 2.5)),
]

_MP_UNARY = {
    "neg": lambda v: -v, "abs": mp.fabs, "sin": mp.sin, "cos": mp.cos, "tan": mp.tan, "exp": mp.exp,
    "log": mp.log, "sqrt": mp.sqrt, "atan": mp.atan, "asin": mp.asin, "acos": mp.acos, "sinh": mp.sinh,
    "cosh": mp.cosh, "tanh": mp.tanh,
}
_MP_BINARY = {
    "add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b, "div": lambda a, b: a / b,
    "pow": mp.power, "atan2": mp.atan2,
}


def _mp_evaluate(tape, point):
    """The tape in mpmath arithmetic (an independent evaluator for exact values and derivatives)."""
    values = []
    for node in tape.nodes:
        if node.op == "x":
            values.append(point[node.arg])
        elif node.op == "const":
            values.append(mp.mpf(float(tape.constants[node.arg])))
        elif node.op == "powi":
            values.append(values[node.args[0]] ** node.arg)
        elif node.op in _MP_UNARY:
            values.append(_MP_UNARY[node.op](values[node.args[0]]))
        else:
            values.append(_MP_BINARY[node.op](values[node.args[0]], values[node.args[1]]))
    return [values[i] for i in tape.outputs]


@pytest.mark.parametrize("case", range(len(TAPE_CASES)))
def test_tape_enclosures_contain_point_values(case):
    f, n, (lo, hi) = TAPE_CASES[case]
    tape = trace(f, n, np.array([0.3, 0.4]))
    rng = np.random.default_rng(case)
    lower = rng.uniform(lo, hi, (40, n))
    upper = np.minimum(lower + 10.0 ** rng.uniform(-6, 0, (40, 1)), hi)
    values = evaluate(tape, lower, upper)
    assert values.shape == (40, n)
    for s in range(40):
        corners = np.where(rng.random((8, n)) < 0.5, lower[s], upper[s])
        for point in np.concatenate([corners, rng.uniform(lower[s], upper[s], (8, n))]):
            assert np.all(values[s].contains(tape.evaluate(point))), (s, point)
            exact = _mp_evaluate(tape, [mp.mpf(float(p)) for p in point])
            assert all(values.lower[s, i] <= exact[i] <= values.upper[s, i] for i in range(n)), (s, point)


@pytest.mark.parametrize("case", range(len(TAPE_CASES)))
def test_forward_mode_jacobian_contains_exact_derivatives(case):
    f, n, (lo, hi) = TAPE_CASES[case]
    tape = trace(f, n, np.array([0.3, 0.4]))
    rng = np.random.default_rng(10 + case)
    lower = rng.uniform(lo, hi, (15, n))
    upper = np.minimum(lower + 10.0 ** rng.uniform(-4, -0.5, (15, 1)), hi)
    _, jac = jacobian(tape, lower, upper)
    assert jac.shape == (15, n, n)
    old_dps = mp.dps
    mp.dps = 30
    try:
        for s in range(15):
            for point in rng.uniform(lower[s], upper[s], (3, n)):
                base = [mp.mpf(float(p)) for p in point]
                for k in range(n):
                    def along(t, k=k):
                        moved = list(base)
                        moved[k] = base[k] + t
                        return _mp_evaluate(tape, moved)
                    for i in range(n):
                        derivative = mp.diff(lambda t: along(t)[i], 0)
                        assert jac.lower[s, i, k] <= derivative <= jac.upper[s, i, k], (s, i, k, point)
    finally:
        mp.dps = old_dps


def test_jacobian_of_abs_at_zero_is_the_generalized_gradient():
    tape = trace(lambda x, u: (abs(x[0]),), 1, np.zeros(1))
    _, jac = jacobian(tape, [[-1.0], [0.0]], [[1.0], [2.0]])
    lower, upper = jac.lower[:, 0, 0], jac.upper[:, 0, 0]
    assert np.all(lower <= [-1.0, 1.0]) and np.all(upper >= [1.0, 1.0])
    assert np.allclose(lower, [-1.0, 1.0], rtol=1e-15) and np.allclose(upper, [1.0, 1.0], rtol=1e-15)


def test_atan2_across_its_cut_has_no_derivative_bound():
    tape = trace(lambda x, u: (math.atan2(x[1], x[0]), x[0]), 2, np.zeros(1))
    values, jac = jacobian(tape, [[-2.0, -0.5]], [[-1.0, 0.5]])
    assert values.lower[0, 0] <= -math.pi and values.upper[0, 0] >= math.pi
    assert np.all(np.isinf(jac.lower[0, 0])) and np.all(np.isinf(jac.upper[0, 0]))
    _, off_cut = jacobian(tape, [[1.0, -0.5]], [[2.0, 0.5]])
    assert np.all(np.isfinite(off_cut.lower)) and np.all(np.isfinite(off_cut.upper))
