"""Expressions of problem files: the whitelist, its messages, and functions equal to hand-written ones.

Ground truth is independent of the interpreter: hand-written Python functions (and numba's
compilation of them), the vehicle of :mod:`symcontrol.systems.vehicle`, and CPython's own
evaluation of texts this file generates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import symcontrol as sc
from symcontrol.core.errors import SpecificationError
from symcontrol.lang.expressions import (
    MAX_DEPTH,
    MAX_LENGTH,
    dynamics_function,
    matrix_function,
    parse_expression,
    scalar_function,
)
from symcontrol.dynamics.growth import GrowthBound
from symcontrol.space.regions import Inequality
from symcontrol.systems import vehicle

VEHICLE_TEXT = [
    "v*cos(atan(a*tan(delta)/b)+theta)/cos(atan(a*tan(delta)/b))",
    "v*sin(atan(a*tan(delta)/b)+theta)/cos(atan(a*tan(delta)/b))",
    "v*tan(delta)/b",
]
VEHICLE_NAMES = (["x", "y", "theta"], ["v", "delta"], {"a": 0.5, "b": 1})


def vehicle_f():
    return dynamics_function(VEHICLE_TEXT, *VEHICLE_NAMES, "problem.toml: [dynamics] f")


# ------------------------------------------------------------------------------ equal to hand-written functions

P = 0.7
#: One component per construct of the language, each beside the same formula written in Python.
TEXTS = [
    "x * y - 3 * u",
    "-x ** 2 + (1 + y * y) ** -2 + x ** 3",
    "2 ** 3 ** 2 * x / (1 + y * y)",
    "sin(x) * cos(y) + tan(u) - atan(x) + atan2(y, x)",
    "exp(-x * x) + log(1 + y * y) + sqrt(abs(x))",
    "sinh(u) + cosh(u) * tanh(x)",
    "asin(u) + acos(u)",
    "x if x > 0 else -y",
    "(x if 0 < x < 1 else y) if not (u > 0.5 or u < -0.5) else p",
    "min(x, y, u) + max(x, 0)",
    "floor(x) + ceil(y) * pi - e",
    "log10(1 + x * x) * p ** 2",
    "sqrt(x) if x >= 0 and sqrt(x) > 0.5 else -1",
    "x ** (1 / 3) if x > 0 else 0",
    "+x - -y",
    "1 if u == 0 or x != y else 2",
    "x * 1e-3 + 0x10 - 1_000.5",
    "1 if y <= x < u >= -1 else 0",
]


def hand(x, u):
    """``TEXTS`` written by hand (floats only, so that numba's tuple of them is uniform)."""
    X, Y, U = x[0], x[1], u[0]
    return (
        X * Y - 3 * U,
        -X ** 2 + (1 + Y * Y) ** -2 + X ** 3,
        2 ** 3 ** 2 * X / (1 + Y * Y),
        math.sin(X) * math.cos(Y) + math.tan(U) - math.atan(X) + math.atan2(Y, X),
        math.exp(-X * X) + math.log(1 + Y * Y) + math.sqrt(abs(X)),
        math.sinh(U) + math.cosh(U) * math.tanh(X),
        math.asin(U) + math.acos(U),
        X if X > 0 else -Y,
        (X if 0 < X < 1 else Y) if not (U > 0.5 or U < -0.5) else P,
        min(X, Y, U) + max(X, 0.0),
        math.floor(X) + math.ceil(Y) * math.pi - math.e,
        math.log10(1 + X * X) * P ** 2,
        math.sqrt(X) if X >= 0 and math.sqrt(X) > 0.5 else -1.0,
        X ** (1 / 3) if X > 0 else 0.0,
        +X - -Y,
        1.0 if U == 0 or X != Y else 2.0,
        X * 1e-3 + 16 - 1000.5,
        1.0 if Y <= X < U >= -1 else 0.0,
    )


STATES = ["x", "y"] + [f"z{i}" for i in range(len(TEXTS) - 2)]


def text_f():
    return dynamics_function(TEXTS, STATES, ["u"], {"p": P}, "f")


def sample_points(count: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    x = rng.normal(scale=1.5, size=(count, len(TEXTS)))
    x[:5, 0] = [0.0, 0.5, 1.0, -0.0, 0.25]   # boundaries of the conditions
    u = rng.uniform(-1.0, 1.0, size=(count, 1))
    u[:3, 0] = [0.0, 0.5, -0.5]
    return x, u


def test_every_construct_equals_the_hand_written_formula_bit_for_bit():
    f = text_f()
    for x, u in zip(*sample_points(300)):
        assert f(x, u) == hand(x, u)
    # plain lists work as well as arrays
    assert f([0.5, 2.0] + [0.0] * (len(TEXTS) - 2), [0.25]) == hand([0.5, 2.0], [0.25])


def test_compiled_text_f_equals_compiled_hand_written_f():
    """Neither f can be traced (they compare the state): numba compiles both as written, the text's
    through the compiled interpreter. Same numba arithmetic, same bits."""
    x, u = sample_points(400, seed=1)
    from_text = sc.ControlSystem(text_f(), len(TEXTS), 1)
    written = sc.ControlSystem(hand, len(TEXTS), 1)
    np.testing.assert_array_equal(from_text.rhs(x, u), written.rhs(x, u))


def test_vehicle_f_equals_vehicle_f_on_random_points():
    f = vehicle_f()
    rng = np.random.default_rng(2)
    for _ in range(500):
        x = rng.uniform([0, 0, -3.5], [10, 10, 3.5])
        u = rng.uniform(-1, 1, size=2)
        assert f(x, u) == vehicle.f(x, u)


def test_vehicle_model_from_text_is_the_model_of_vehicle_f():
    inputs = sc.lattice_points(vehicle.INPUT_SET, 0.5)
    models = []
    for f in (vehicle.f, vehicle_f()):
        system = sc.ControlSystem(f, 3, 2, input_set=vehicle.INPUT_SET, detect_invariance=False)
        models.append(sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.5,
                                                    inputs=inputs, tau=0.3, integrator=sc.RK4(10)))
    written, from_text = models
    assert from_text.provenance["build_path"] == "compiled (traced)" == written.provenance["build_path"]
    np.testing.assert_array_equal(from_text.post, written.post)


def test_a_text_f_that_cannot_be_traced_is_compiled_and_gives_the_hand_written_model():
    f = dynamics_function(["x2", "min(max(u, -1 - x2), 1) if x1 > 0 else -x2"], ["x1", "x2"], ["u"], {}, "f")

    def written(x, u):
        return (x[1], min(max(u[0], -1 - x[1]), 1) if x[0] > 0 else -x[1])

    bound = GrowthBound.metzler(np.array([[0.0, 1.0], [0.0, 1.0]]))
    inputs = np.array([[-1.0], [0.0], [1.0]])
    models = [sc.SymbolicModel.growth_bound(sc.ControlSystem(g, 2, 1, input_set=sc.Box([-1], [1])), bound,
                                            sc.Box([-2, -2], [2, 2]), eta=0.1, inputs=inputs, tau=0.2) for g in (written, f)]
    assert models[1].provenance["build_path"] == "compiled (direct)" == models[0].provenance["build_path"]
    np.testing.assert_array_equal(models[1].post, models[0].post)


def test_automatic_growth_bound_of_the_text_vehicle_is_that_of_vehicle_f():
    inputs = sc.lattice_points(vehicle.INPUT_SET, 1.0)
    r0 = np.array([0.1, 0.1, 0.05])
    radii = [GrowthBound.automatic(sc.ControlSystem(f, 3, 2, input_set=vehicle.INPUT_SET), vehicle.SCOTS_DOMAIN)
             (r0, inputs, 0.3) for f in (vehicle.f, vehicle_f())]
    np.testing.assert_array_equal(radii[1], radii[0])


def test_region_from_text_decides_the_cells_as_the_hand_written_region():
    g = scalar_function("hypot(x - 1, y - c) - r", ["x", "y"], {"c": 1.0, "r": 0.8}, "[target] region")
    # numpy's sqrt: Inequality traces a wrapper of g, so math functions in g itself are not traceable
    written = Inequality(lambda x: np.sqrt((x[0] - 1) * (x[0] - 1) + (x[1] - 1.0) * (x[1] - 1.0)) - 0.8, 2)
    grid = sc.Grid(sc.Box([0, 0], [2, 2]), 0.1)
    truth = Inequality(g, 2).cell_truth(grid)
    np.testing.assert_array_equal(truth, written.cell_truth(grid))
    assert set(truth.tolist()) == {0, 1, 2}
    points = np.random.default_rng(3).uniform(0, 2, size=(200, 2))
    np.testing.assert_array_equal(Inequality(g, 2).contains(points), np.hypot(points[:, 0] - 1, points[:, 1] - 1)
                                  <= 0.8)


def test_growth_matrix_from_text_is_the_hand_written_matrix():
    rows = [["0", "0", "abs(v) * sqrt(tan(delta) ** 2 / 4 + 1)"],
            ["0", 0, "abs(v) * sqrt(tan(delta) ** 2 / 4 + 1)"],
            [0.0, "0", "0"]]
    L = matrix_function(rows, ["v", "delta"], {}, "[growth_bound] L", state_names=["x", "y", "theta"])

    def written(u):
        c = abs(u[0]) * math.sqrt(math.tan(u[1]) ** 2 / 4 + 1)
        return np.array([[0.0, 0.0, c], [0.0, 0.0, c], [0.0, 0.0, 0.0]])

    inputs = sc.lattice_points(vehicle.INPUT_SET, 0.5)
    for u in inputs:
        np.testing.assert_array_equal(L(u), written(u))
    r0 = np.array([0.2, 0.2, 0.1])
    from_text = GrowthBound.metzler(L)(r0, inputs, 0.3)
    np.testing.assert_array_equal(from_text, GrowthBound.metzler(written)(r0, inputs, 0.3))
    # e^{L tau} r0 = r0 + L r0 tau here (L is nilpotent): the vehicle's own bound, up to upward rounding
    np.testing.assert_allclose(from_text, vehicle.growth_bound()(r0, inputs, 0.3), rtol=1e-12)


def test_parameters_are_substituted_by_value():
    f = dynamics_function(["k * x"], ["x"], ["u"], {"k": np.float64(2.5)}, "f")
    assert f([2.0], [0.0]) == (5.0,)


def test_expression_evaluate_and_variables():
    expression = parse_expression("  a * sin(x) + b", names={"x": "state", "a": "parameter", "b": "parameter"},
                                  what="g")
    assert expression.variables == ("a", "x", "b")
    assert expression.evaluate({"x": math.pi / 2, "a": 2.0, "b": 0.5}) == 2.5
    with pytest.raises(SpecificationError, match="no value for b"):
        expression.evaluate({"x": 1.0, "a": 2.0})


def test_conditions_short_circuit_as_in_python():
    f = dynamics_function(["sqrt(x) if x >= 0 else -1", "1 if x < 0 or sqrt(x) > 1 else 0",
                           "1 if x >= 0 and log(x) > 0 else 0", "1 if -1 < x < sqrt(x + 2) else 0"],
                          ["x", "y", "z", "w"], [], {}, "f")
    assert f([-4.0, 0, 0, 0], []) == (-1, 1, 0, 0)   # sqrt(-4) and log(-4) are never evaluated


def test_errors_of_evaluation_are_python_errors():
    f = dynamics_function(["1 / x", "sqrt(x)", "x ** 0.5"], ["x", "y", "z"], [], {}, "f")
    with pytest.raises(ZeroDivisionError):
        f([0.0, 0, 0], [])
    with pytest.raises(ValueError):
        f([-1.0, 0, 0], [])   # sqrt
    with pytest.raises(ValueError, match="fractional power"):
        dynamics_function(["x ** 0.5"], ["x"], [], {}, "f")([-1.0], [])   # not a complex number


# ------------------------------------------------------------------------------ what is refused, and where

#: (text, a fragment of the message); every message names `what` and a column.
REFUSED = [
    ("__import__('os').system('x')", "attribute access (.system)"),
    ("__import__('os')", "names starting with '__'"),
    ("x.__class__", "attribute access (.__class__)"),
    ("(lambda: 1)()", "lambda"),
    ("[a for a in b]", "list comprehensions"),
    ("{a: 1 for a in b}", "dict comprehensions"),
    ("(a for a in b)", "generator expressions"),
    ("9**9**9", "exponent 9 ** 9 = 3.8742e+08 is too large"),
    ("2**1000", "exponent 1000 is too large"),
    ("x ** 65", "exponent 65"),
    ("x ** -(65)", "exponent -65 is too large"),
    ("x ** (1e308 * 10)", "exponent"),
    ("open('f')", "open is not a function"),
    ("globals()", "globals is not a function"),
    ("x[0]", "indexing"),
    ("'abc'", "strings"),
    ("b'abc'", "strings"),
    ("f'{x}'", "f-strings"),
    ("(y := 1)", ":="),
    ("*x", "invalid syntax"),
    ("sin(*x)", "starred arguments"),
    ("sin(x, y)", "sin takes 1 argument, got 2"),
    ("atan2(x)", "atan2 takes 2 arguments, got 1"),
    ("min(x)", "min takes at least 2 arguments, got 1"),
    ("sin(x=1)", "keyword arguments (x=...)"),
    ("sin(**x)", "keyword arguments (**kwargs)"),
    ("sin", "sin is a function"),
    ("pi()", "pi is a constant"),
    ("x(1)", "x is a state, not a function"),
    ("sin(x)(y)", "only the functions of the language can be called"),
    ("x // 2", "floor division"),
    ("x % 2", "remainder"),
    ("x @ y", "matrix multiplication"),
    ("x ^ 2", "xor"),
    ("x & y", "bitwise and"),
    ("~x", "bitwise not"),
    ("1j", "complex numbers"),
    ("True", "True is not a number"),
    ("None", "None is not a number"),
    ("1e999", "too large"),
    ("(x, y)", "tuples"),
    ("[x]", "lists"),
    ("{x}", "sets"),
    ("x < y", "makes a condition"),
    ("x and y", "makes a condition"),
    ("not x", "`not` makes a condition"),
    ("x if y else 1", "a condition must be a comparison"),
    ("1 if x in y else 0", "membership tests"),
    ("1 if x is y else 0", "identity tests"),
    ("z + 1", "undefined name 'z' (declared: state x; input y; parameter a; constants pi, e)"),
    ("x +", "invalid syntax"),
    ("x\n+ q.r", "invalid syntax"),
    ("(" * 1000 + "x" + ")" * 1000, "too many nested parentheses"),
    ("-" * (MAX_DEPTH + 5) + "x", f"nested more than {MAX_DEPTH} levels"),
    ("sin(" * 150 + "x" + ")" * 150, "nested"),
    ("x" + "+x" * MAX_DEPTH, f"nested more than {MAX_DEPTH} levels"),
    ("await x", "await"),
    ("x if y > 0 else (yield)", "yield"),
]


@pytest.mark.parametrize("text, fragment", REFUSED)
def test_refused_text_names_what_the_construct_and_its_column(text, fragment):
    with pytest.raises(SpecificationError) as raised:
        parse_expression(text, names={"x": "state", "y": "input", "a": "parameter"},
                         what="problem.toml: [dynamics] f[2]")
    message = str(raised.value)
    assert message.startswith("problem.toml: [dynamics] f[2]: ")
    assert fragment in message
    assert "column " in message


@pytest.mark.parametrize("text, where", [
    ("x.__class__", "at column 3 of 'x.__class__'"),
    ("  x + open(1)", "at column 7 of '  x + open(1)'"),
    ("x +\\\n  y // 2", "at line 2, column 5 of '  y // 2'"),
    ("(x +\n  q)", "at line 2, column 3 of '  q)'"),
    ("θ + x.real", "at column 7 of 'θ + x.real'"),   # characters, not UTF-8 bytes
])
def test_positions_are_lines_and_columns_of_the_text_as_written(text, where):
    with pytest.raises(SpecificationError) as raised:
        parse_expression(text, names=["x", "y", "θ"], what="w")
    assert str(raised.value).endswith(where)


@pytest.mark.parametrize("text, fragment", [
    ("x" * (MAX_LENGTH + 1), f"at most {MAX_LENGTH}"),
    ("x" + "+x" * 4999, "nested too deeply"),
    ("x**" * 3000 + "x", "nested too deeply"),
    ("", "empty"),
    (" \n ", "empty"),
    ("x\x00", "null"),
])
def test_texts_the_parser_cannot_take_are_refused_without_crashing(text, fragment):
    with pytest.raises(SpecificationError, match="^w: ") as raised:
        parse_expression(text, names=["x"], what="w")
    assert fragment in str(raised.value)


def test_a_text_that_is_not_a_string_is_refused():
    with pytest.raises(SpecificationError, match="must be a string"):
        parse_expression(3, names=["x"], what="w")


@pytest.mark.parametrize("text", ["x ** 64", "x ** -64", "x ** 2.5", "x ** (1 / 3)", "x ** x", "x ** (70 * x)",
                                  "2 ** 64", "9 ** 9", "e ** pi", "((9 ** 64) ** 64) ** 2"])
def test_exponents_within_the_limit_or_not_constant_are_accepted(text):
    parse_expression(text, names=["x"], what="w")


@pytest.mark.parametrize("names, fragment", [
    ({"x": "state", "1x": "input"}, "'1x' is not a name"),
    ({"x": "state", "lambda": "input"}, "'lambda' is not a name"),
    ({"sin": "state"}, "the function sin"),
    ({"e": "parameter"}, "the constant e"),
    ({"__x": "state"}, "starts with '__'"),
    ({"ﬁ": "state"}, "normal form NFKC"),
    ({3: "state"}, "is not a name"),
    ("xy", "a mapping from name to kind or a list of names"),
])
def test_bad_declarations_are_refused(names, fragment):
    with pytest.raises(SpecificationError, match="^w: ") as raised:
        parse_expression("1", names=names, what="w")
    assert fragment in str(raised.value)


def test_a_name_declared_twice_is_refused_naming_both_kinds():
    with pytest.raises(SpecificationError, match=r"'v' is declared twice \(state and input\)"):
        dynamics_function(["v"], ["v"], ["v"], {}, "f")
    with pytest.raises(SpecificationError, match=r"'a' is declared twice \(input and parameter\)"):
        dynamics_function(["a"], ["x"], ["a"], {"a": 1.0}, "f")
    with pytest.raises(SpecificationError, match="declared twice"):
        parse_expression("x", names=["x", "x"], what="w")


def test_dynamics_needs_one_expression_per_state_and_names_the_component():
    with pytest.raises(SpecificationError, match=r"one expression per state \(2: x, y\), got 1"):
        dynamics_function(["x"], ["x", "y"], ["u"], {}, "f")
    with pytest.raises(SpecificationError, match=r"^problem.toml: \[dynamics\] f\[1\]: undefined name 'w'"):
        dynamics_function(["x", "w"], ["x", "y"], ["u"], {}, "problem.toml: [dynamics] f")


@pytest.mark.parametrize("value", [math.inf, math.nan, "1", True, None])
def test_parameters_must_be_finite_numbers(value):
    with pytest.raises(SpecificationError, match="parameter 'k'"):
        dynamics_function(["k"], ["x"], ["u"], {"k": value}, "f")


def test_a_state_in_the_growth_matrix_is_refused_with_its_position():
    with pytest.raises(SpecificationError) as raised:
        matrix_function([["0", "v + theta"], ["0", "0"]], ["v"], {}, "[growth_bound] L", state_names=["x", "theta"])
    message = str(raised.value)
    assert message.startswith("[growth_bound] L[0][1]: state 'theta' cannot appear here")
    assert message.endswith("at column 5 of 'v + theta'")


def test_growth_matrix_must_be_square_and_of_the_state_dimension():
    with pytest.raises(SpecificationError, match="square"):
        matrix_function([["0", "1"], ["0"]], ["v"], {}, "L")
    with pytest.raises(SpecificationError, match="must be 3 x 3"):
        matrix_function([["0", "1"], ["0", "0"]], ["v"], {}, "L", state_names=["x", "y", "z"])


def test_an_input_in_a_region_is_refused():
    with pytest.raises(SpecificationError, match="input 'u' cannot appear here: a region is a set of states"):
        scalar_function("x - u", ["x"], {}, "[target]", input_names=["u"])
    with pytest.raises(SpecificationError, match="undefined name 'u'"):
        scalar_function("x - u", ["x"], {}, "[target]")


# ------------------------------------------------------------------------------ properties

TOKENS = ["x", "y", "a", "1", "2.5", "0", "e", "pi", "sin", "min", "(", ")", "+", "-", "*", "/", "**", "<", "==",
          " if ", " else ", " and ", " not ", ",", ".", "[", "]", "'", "__", "lambda", ":", "=", "\n", " ", "j",
          "1e309", "\\", "{", "}", "@", "%", "//", "yield", "*", "f'", "#"]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(st.text(max_size=60), st.lists(st.sampled_from(TOKENS), max_size=40).map("".join)))
def test_any_text_is_an_expression_or_a_specification_error(text):
    try:
        parse_expression(text, names={"x": "state", "y": "input", "a": "parameter"}, what="w")
    except SpecificationError as error:
        assert str(error).startswith("w: ")


def _texts(depth: int):
    """Texts of the language. Numbers are written as floats, since Python's integers have no -0 (the
    language's numbers are floats); floor, ceil and hypot differ from Python's on purpose; a fractional
    power has a base >= 0 (Python's would be a complex number)."""
    leaf = st.one_of(st.sampled_from(["x", "y", "a", "pi", "e"]), st.integers(0, 9).map(lambda k: f"{k}.0"),
                     st.floats(0.01, 100).map(repr))
    if depth == 0:
        return leaf
    sub = _texts(depth - 1)
    unary = st.sampled_from(["sin", "cos", "tan", "atan", "exp", "log", "sqrt", "abs", "tanh", "log10", "-", "+"])
    comparison = st.tuples(sub, st.sampled_from(["<", "<=", ">", ">=", "==", "!="]), sub,
                           st.sampled_from(["", " < 1"])).map(lambda t: f"{t[0]} {t[1]} {t[2]}{t[3]}")
    condition = st.one_of(comparison, st.tuples(comparison, st.sampled_from(["and", "or"]), comparison).map(
        lambda t: f"({t[0]} {t[1]} {t[2]})"), comparison.map(lambda c: f"not {c}"))
    return st.one_of(
        leaf,
        st.tuples(unary, sub).map(lambda t: f"{t[0]}({t[1]})"),
        st.tuples(sub, st.sampled_from(["+", "-", "*", "/"]), sub).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        st.tuples(st.sampled_from(["x", "y", "a", "abs(x)"]), st.sampled_from(["2", "3", "-1", "-2", "0", "2.0"])).map(
            lambda t: f"{t[0]} ** {t[1]}"),
        st.tuples(sub, st.sampled_from(["0.5", "1.5", "-0.25", "(1 / 3)"])).map(lambda t: f"abs({t[0]}) ** {t[1]}"),
        st.tuples(st.sampled_from(["atan2", "min", "max"]), sub, sub).map(lambda t: f"{t[0]}({t[1]}, {t[2]})"),
        st.tuples(sub, condition, sub).map(lambda t: f"({t[0]} if {t[1]} else {t[2]})"),
    )


MATH_NAMESPACE = {name: getattr(math, name) for name in ("sin", "cos", "tan", "atan", "exp", "log", "sqrt", "tanh",
                                                          "log10", "atan2", "pi", "e")}
MATH_NAMESPACE.update(abs=abs, min=min, max=max)


def _outcome(compute):
    try:
        value = compute()
    except (ArithmeticError, ValueError) as error:
        return type(error)
    return "nan" if value != value else value


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_texts(3), st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10))
def test_texts_compute_what_python_computes(text, x, y, a):
    # CPython evaluating a text this test generated (never user text) is the reference
    reference = _outcome(lambda: eval(text, {"__builtins__": {}}, {**MATH_NAMESPACE, "x": x, "y": y, "a": a}))
    expression = parse_expression(text, names=["x", "y", "a"], what="w")
    assert _outcome(lambda: expression.evaluate({"x": x, "y": y, "a": a})) == reference
