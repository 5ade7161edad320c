"""Expressions of problem files: whitelisted arithmetic read by :mod:`ast`, run without ``eval``.

A problem file gives the dynamics ``f``, growth-bound matrices ``L(u)`` and
inequality regions ``g(x) <= 0`` as strings such as ``"v * cos(theta)"``.
:func:`parse_expression` reads one with ``ast.parse(mode="eval")`` and accepts a
small arithmetic language only; anything else is a
:class:`~symcontrol.core.errors.SpecificationError` that names the place in the file
(``what``), the construct and its column. Nothing the user wrote is handed to
Python's ``eval``, ``exec`` or compiler: the checked tree becomes a short stack
program, and an interpreter runs it.

The language
------------
* numbers: integer and decimal literals (no complex numbers, no ``True``/``False``);
  arithmetic is in floats, except that an integer literal exponent is an integer
  power as in Python (``x ** 2``, ``x ** -1``);
* names: the declared states, inputs and parameters (a parameter is a constant,
  substituted by value), and the constants ``pi`` and ``e``;
* ``+ - * / **`` and unary ``+ -``; a constant exponent (no names in it) must have
  ``|value| <=`` :data:`MAX_EXPONENT`, checked before anything is evaluated;
* the functions of :data:`FUNCTIONS`, called by their bare name with positional
  arguments;
* ``a if condition else b``, where a condition is a comparison (``<, <=, >, >=, ==, !=``,
  chains such as ``0 < x < 1`` allowed) or ``and`` / ``or`` / ``not`` of conditions.
  Only the chosen branch is evaluated, and ``and`` / ``or`` stop early, as in Python;
* at most :data:`MAX_LENGTH` characters and :data:`MAX_DEPTH` levels of nesting.

How a program runs
------------------
The interpreter has one instruction set and two implementations. The Python one
works on floats and on the symbolic states of :mod:`symcontrol.lang.tracing`, so an
``f`` from text is traced like the same ``f`` written in Python (same operations,
same order, so the compiled model has the same bits). Comparisons, ``min``,
``max``, ``floor``, ``ceil`` and ``log10`` of the state cannot be recorded;
tracing then fails and symcontrol compiles ``f`` as written, with numba: inside
compiled code the interpreter is a numba function over the same program (see
:class:`_Interpreter`). ``hypot(a, b)`` means ``sqrt(a*a + b*b)`` everywhere, so
that it can be traced.

Examples
--------
>>> f = dynamics_function(["v * cos(theta)", "v * sin(theta)", "omega"], ["x", "y", "theta"],
...                       ["v", "omega"], {}, "problem.toml: [dynamics] f")
>>> f([0.0, 0.0, 0.0], [2.0, 0.5])
(2.0, 0.0, 0.5)
>>> parse_expression("x.__class__", names=["x"], what="problem.toml: [dynamics] f[0]")
Traceback (most recent call last):
...
symcontrol.core.errors.SpecificationError: problem.toml: [dynamics] f[0]: attribute access (.__class__) is not allowed, at column 3 of 'x.__class__'
"""

from __future__ import annotations

import ast
import keyword
import math
import operator
import threading
import unicodedata
import warnings
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from types import MappingProxyType
from typing import Callable, Mapping, Sequence

import numpy as np
# the compiled interpreter names these directly: hashing it (for numba's disk cache) then never walks numpy
from numpy import ceil as _np_ceil, empty as _np_empty, floor as _np_floor

from symcontrol.core.errors import SpecificationError
from symcontrol.lang.tracing import Symbol, TraceError

__all__ = [
    "Expression",
    "parse_expression",
    "dynamics_function",
    "scalar_function",
    "matrix_function",
    "FUNCTIONS",
    "CONSTANTS",
    "MAX_LENGTH",
    "MAX_DEPTH",
    "MAX_EXPONENT",
]

#: Longest expression text accepted, in characters.
MAX_LENGTH = 10_000
#: Deepest nesting of the syntax tree accepted (``x+x+...+x`` with 100 terms is 100 levels).
MAX_DEPTH = 100
#: Largest ``|value|`` of a constant exponent: ``x ** 64`` is accepted, ``2 ** 1000`` is not.
MAX_EXPONENT = 64

#: The constants a text may name.
CONSTANTS: Mapping[str, float] = MappingProxyType({"pi": math.pi, "e": math.e})

# Instruction set: (opcode, operand) rows after two header rows (stack size, outputs; registers).
LOAD_X, LOAD_U, CONST, DUP, STORE, LOAD, OUT, JUMP, JUMP_UNLESS, AND_JUMP, OR_JUMP, NOT, POW_INT = range(13)
(NEG, ABS, SIN, COS, TAN, ASIN, ACOS, ATAN, SINH, COSH, TANH, EXP, LOG, LOG10, SQRT, FLOOR,
 CEIL) = range(32, 49)
ADD, SUB, MUL, DIV, POW, ATAN2, HYPOT, MIN, MAX, LT, LE, GT, GE, EQ, NE = range(64, 79)
_FIRST_UNARY, _FIRST_BINARY = NEG, ADD

#: The functions a text may call: name -> (opcode, fewest arguments, most arguments or None).
_CALLS: Mapping[str, tuple[int, int, int | None]] = MappingProxyType({
    "sin": (SIN, 1, 1), "cos": (COS, 1, 1), "tan": (TAN, 1, 1), "asin": (ASIN, 1, 1), "acos": (ACOS, 1, 1),
    "atan": (ATAN, 1, 1), "atan2": (ATAN2, 2, 2), "sinh": (SINH, 1, 1), "cosh": (COSH, 1, 1),
    "tanh": (TANH, 1, 1), "exp": (EXP, 1, 1), "log": (LOG, 1, 1), "log10": (LOG10, 1, 1),
    "sqrt": (SQRT, 1, 1), "abs": (ABS, 1, 1), "min": (MIN, 2, None), "max": (MAX, 2, None),
    "hypot": (HYPOT, 2, 2), "floor": (FLOOR, 1, 1), "ceil": (CEIL, 1, 1),
})
#: The functions a text may call, with their arguments (``log`` is the natural logarithm).
FUNCTIONS: tuple[str, ...] = tuple(
    f"{name}({', '.join('ab'[:low])}{', ...' if high is None else ''})" for name, (_, low, high) in _CALLS.items()
)

_BINARY_OPERATORS = {ast.Add: ADD, ast.Sub: SUB, ast.Mult: MUL, ast.Div: DIV, ast.Pow: POW}
_COMPARISONS = {ast.Lt: LT, ast.LtE: LE, ast.Gt: GT, ast.GtE: GE, ast.Eq: EQ, ast.NotEq: NE}
_REFUSED_OPERATORS = {
    ast.FloorDiv: "floor division (//) is not supported: write floor(a / b)",
    ast.Mod: "the remainder operator (%) is not supported",
    ast.MatMult: "matrix multiplication (@) is not supported",
    ast.LShift: "bit shifts (<<) are not supported", ast.RShift: "bit shifts (>>) are not supported",
    ast.BitOr: "bitwise or (|) is not supported: conditions use `or`",
    ast.BitAnd: "bitwise and (&) is not supported: conditions use `and`",
    ast.BitXor: "bitwise xor (^) is not supported: powers are written a ** b",
    ast.Invert: "bitwise not (~) is not supported: conditions use `not`",
    ast.In: "membership tests (in) are not allowed", ast.NotIn: "membership tests (not in) are not allowed",
    ast.Is: "identity tests (is) are not allowed", ast.IsNot: "identity tests (is not) are not allowed",
}
_REFUSED_NODES = {
    ast.Subscript: "indexing (a[...]) is not allowed: refer to a state or input by its name",
    ast.Lambda: "lambda expressions are not allowed", ast.ListComp: "list comprehensions are not allowed",
    ast.SetComp: "set comprehensions are not allowed", ast.DictComp: "dict comprehensions are not allowed",
    ast.GeneratorExp: "generator expressions are not allowed", ast.List: "lists are not allowed",
    ast.Tuple: "tuples are not allowed", ast.Set: "sets are not allowed", ast.Dict: "dicts are not allowed",
    ast.NamedExpr: "assignment expressions (:=) are not allowed",
    ast.Starred: "starred expressions (*a) are not allowed", ast.JoinedStr: "f-strings are not allowed",
    ast.FormattedValue: "f-strings are not allowed", ast.Await: "await is not allowed",
    ast.Yield: "yield is not allowed", ast.YieldFrom: "yield is not allowed", ast.Slice: "slices are not allowed",
}


@dataclass(frozen=True)
class _Program:
    """A stack program: ``ops`` rows ``(opcode, operand)`` after the header, ``consts`` its numbers."""

    ops: np.ndarray
    consts: np.ndarray


class _Source:
    """The text of one expression, for positions (1-based, in characters) and error messages."""

    def __init__(self, text: str, what: str) -> None:
        self.text = text
        self.what = what
        self.parsed = text.lstrip()   # ast.parse refuses leading blanks (an "unexpected indent")
        prefix = text[: len(text) - len(self.parsed)]
        self.line_shift = prefix.count("\n")
        self.column_shift = len(prefix) - (prefix.rfind("\n") + 1)
        self.lines = self.parsed.split("\n")

    def position(self, line: int, byte_offset: int) -> tuple[int, int]:
        """The (line, column) of the original text at ``ast``'s line and UTF-8 byte offset."""
        line = min(max(line, 1), len(self.lines))
        column = len(self.lines[line - 1].encode("utf-8")[:byte_offset].decode("utf-8", "replace")) + 1
        return line + self.line_shift, column + (self.column_shift if line == 1 else 0)

    def error(self, message: str, where: tuple[int, int] | ast.AST | None) -> SpecificationError:
        if isinstance(where, ast.AST):
            where = self.position(getattr(where, "lineno", 1), getattr(where, "col_offset", 0))
        if where is None:
            return SpecificationError(f"{self.what}: {message}")
        line, column = where
        all_lines = self.text.split("\n")
        shown = all_lines[min(line, len(all_lines)) - 1]
        place = f"column {column}" if len(all_lines) == 1 else f"line {line}, column {column}"
        if len(shown) > 80:   # an excerpt around the column
            begin = max(0, column - 40)
            shown = ("..." if begin else "") + shown[begin: begin + 80] + ("..." if begin + 80 < len(shown) else "")
        return SpecificationError(f"{self.what}: {message}, at {place} of {shown!r}")


@dataclass(frozen=True, eq=False)
class Expression:
    """A checked expression of a problem file.

    Made by :func:`parse_expression`; :func:`dynamics_function`, :func:`scalar_function`
    and :func:`matrix_function` turn expressions into the functions symcontrol takes.

    Attributes
    ----------
    text
        The text as written.
    what
        Where it comes from, for messages (``"problem.toml: [dynamics] f[2]"``).
    names
        The declared names and their kinds (``"state"``, ``"input"``, ...).
    variables
        The declared names the text uses, in order of first use.

    Examples
    --------
    >>> expression = parse_expression("a * x if x > 0 else 0", names={"x": "state", "a": "parameter"},
    ...                               what="g")
    >>> expression.variables          # the condition is evaluated first
    ('x', 'a')
    >>> expression.evaluate({"x": 2.0, "a": 1.5}), expression.evaluate({"x": -2.0, "a": 1.5})
    (3.0, 0.0)
    """

    text: str
    what: str
    names: Mapping[str, str]
    variables: tuple[str, ...]
    _tree: ast.expr = field(repr=False)
    _source: _Source = field(repr=False)
    _first_use: Mapping[str, tuple[int, int]] = field(repr=False)

    def evaluate(self, values: Mapping[str, float]) -> float:
        """The value for the given values of its :attr:`variables` (floats, or the tracer's symbols).

        Raises
        ------
        SpecificationError
            When a variable has no value.
        """
        missing = [name for name in self.variables if name not in values]
        if missing:
            raise SpecificationError(f"{self.what}: no value for {', '.join(missing)}")
        program = self._program
        return _INTERPRETER(program.ops, program.consts, [values[name] for name in self.variables], ())[0]

    @cached_property
    def _program(self) -> _Program:
        return _compile([self._tree], {name: (LOAD_X, i) for i, name in enumerate(self.variables)})

    def refuse_kinds(self, kinds: Sequence[str], why: str) -> None:
        """Raise :class:`SpecificationError` at the first use of a name of one of ``kinds``."""
        for name in self.variables:
            if self.names[name] in kinds:
                raise self._source.error(f"{self.names[name]} {name!r} cannot appear here: {why}",
                                         self._first_use[name])


def parse_expression(text: str, *, names: Mapping[str, str] | Sequence[str], what: str) -> Expression:
    """Read one expression of the language of this module (see the module docstring).

    Parameters
    ----------
    text
        The expression, e.g. ``"v * cos(theta)"``.
    names
        The names it may use: a mapping from each name to its kind (``"state"``,
        ``"input"``, ``"parameter"``; kinds appear in messages), or a sequence of names.
        Each must be a Python identifier in NFKC normal form, not a keyword, not
        starting with ``__`` and not the name of a function or constant of the language.
    what
        Where the text comes from, e.g. ``"problem.toml: [dynamics] f[2]"``; every
        message starts with it.

    Returns
    -------
    Expression

    Raises
    ------
    SpecificationError
        For a malformed declaration, a syntax error, or any construct outside the
        language; the message names ``what``, the construct and its line and column.

    Examples
    --------
    >>> parse_expression("x ** 2 - 1", names=["x"], what="g").evaluate({"x": 3.0})
    8.0
    >>> parse_expression("x[0] + 1", names=["x"], what="g")
    Traceback (most recent call last):
    ...
    symcontrol.core.errors.SpecificationError: g: indexing (a[...]) is not allowed: refer to a state or input by its name, at column 1 of 'x[0] + 1'
    """
    what = str(what)
    declared = _declared(names, what)
    if not isinstance(text, str):
        raise SpecificationError(f"{what}: an expression must be a string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise SpecificationError(f"{what}: the expression is {len(text)} characters long; at most {MAX_LENGTH} "
                                 "are accepted")
    source = _Source(text, what)
    if not source.parsed:
        raise source.error("the expression is empty", None)
    try:
        with warnings.catch_warnings():   # `1(2)` and the like: refused below, no warning on the way
            warnings.simplefilter("ignore")
            tree = ast.parse(source.parsed, mode="eval").body
    except SyntaxError as error:
        line = error.lineno or 1
        column = max(error.offset or 1, 1) + (source.column_shift if line == 1 else 0)
        message = "invalid syntax" if error.msg == "invalid syntax" else f"invalid syntax ({error.msg})"
        raise source.error(message, (line + source.line_shift, column)) from None
    except (MemoryError, RecursionError):
        # the parser's own limits (no position comes with them); far beyond MAX_DEPTH in any case
        raise source.error(f"the expression is nested too deeply to be parsed (at most {MAX_DEPTH} levels are "
                           "accepted)", None) from None
    except (ValueError, OverflowError) as error:   # e.g. characters that are not valid UTF-8
        raise source.error(f"the text cannot be parsed ({error})", None) from None
    _check_depth(tree, source)
    checker = _Checker(source, declared)
    checker.number(tree)
    return Expression(text, what, MappingProxyType(dict(declared)), tuple(checker.first_use), tree, source,
                      MappingProxyType(dict(checker.first_use)))


def dynamics_function(
    expressions: Sequence[str],
    state_names: Sequence[str],
    input_names: Sequence[str],
    parameters: Mapping[str, float],
    what: str,
) -> Callable:
    """``f(x, u)`` for :class:`~symcontrol.dynamics.system.ControlSystem` from one expression per state.

    Parameters
    ----------
    expressions
        ``f_i`` for each state, in the order of ``state_names``.
    state_names, input_names
        The names of ``x[0], x[1], ...`` and ``u[0], u[1], ...``.
    parameters
        Constants by name, substituted by value.
    what
        Where ``f`` comes from; component ``i`` is reported as ``f"{what}[{i}]"``.

    Returns
    -------
    callable
        ``f(x, u)`` for one state and one input (indexable sequences), returning a
        tuple of ``n`` numbers; a plain function, which symcontrol traces and compiles
        like one written in Python.

    Raises
    ------
    SpecificationError
        For an expression outside the language, undefined or repeated names, or a
        number of expressions other than the number of states.

    Examples
    --------
    >>> import symcontrol as sc
    >>> f = dynamics_function(["x2", "-k * x1 + u"], ["x1", "x2"], ["u"], {"k": 2.0}, "oscillator")
    >>> f([1.0, 0.5], [0.25])
    (0.5, -1.75)
    >>> system = sc.ControlSystem(f, 2, 1)
    """
    what = str(what)
    expressions = _strings(expressions, f"{what}: the expressions of f")
    states, inputs = _names(state_names, f"{what}: the state names"), _names(input_names, f"{what}: the input names")
    constants = _parameters(parameters, what)
    if len(expressions) != len(states):
        raise SpecificationError(f"{what}: f needs one expression per state ({len(states)}: {', '.join(states)}), "
                                 f"got {len(expressions)}")
    kinds = _kinds(what, state=states, input=inputs, parameter=list(constants))
    parsed = [parse_expression(text, names=kinds, what=f"{what}[{i}]") for i, text in enumerate(expressions)]
    binding = {**{name: (LOAD_X, i) for i, name in enumerate(states)},
               **{name: (LOAD_U, j) for j, name in enumerate(inputs)}, **constants}
    program = _compile([e._tree for e in parsed], binding)
    ops, consts = program.ops, program.consts

    def f(x, u):
        return _INTERPRETER(ops, consts, x, u)

    f.__doc__ = f"f(x, u) of {what}: " + "; ".join(f"{s}' = {e}" for s, e in zip(states, expressions))
    return distinct_name(f, "f", ops.tobytes(), consts.tobytes())


def distinct_name(function: Callable, kind: str, *identity) -> Callable:
    """``function`` renamed after what it computes (a hash of ``identity``).

    numba names compiled functions by module, qualified name and a counter that restarts in every
    process, and its disk cache keeps those names: two functions made here (same qualified name),
    compiled and cached by two processes, share a name, and a process loading both links the
    second to the first one's code. A name derived from the program keeps them apart.
    """
    import hashlib

    digest = hashlib.sha256(repr((kind, *identity)).encode()).hexdigest()[:20]
    function.__name__ = function.__qualname__ = f"{kind}_{digest}"
    return function


def scalar_function(
    text: str,
    state_names: Sequence[str],
    parameters: Mapping[str, float],
    what: str,
    *,
    input_names: Sequence[str] = (),
) -> Callable:
    """``g(x)`` for :class:`~symcontrol.space.regions.Inequality` (the set ``g(x) <= 0``).

    ``input_names``, when given, are refused with a message saying why (a region
    is a set of states); otherwise an input name is an undefined name.

    Examples
    --------
    >>> from symcontrol.space.regions import Inequality
    >>> g = scalar_function("hypot(x - 1, y) - r", ["x", "y"], {"r": 0.5}, "[target] region")
    >>> g([1.0, 0.25])
    -0.25
    >>> Inequality(g, 2).contains([[1.0, 0.0], [2.0, 0.0]]).tolist()
    [True, False]
    """
    what = str(what)
    states = _names(state_names, f"{what}: the state names")
    inputs = _names(input_names, f"{what}: the input names")
    constants = _parameters(parameters, what)
    expression = parse_expression(text, names=_kinds(what, state=states, input=inputs, parameter=list(constants)),
                                  what=what)
    expression.refuse_kinds(["input"], "a region is a set of states")
    program = _compile([expression._tree], {**{name: (LOAD_X, i) for i, name in enumerate(states)}, **constants})
    ops, consts = program.ops, program.consts

    def g(x):
        return _INTERPRETER(ops, consts, x, ())[0]

    g.__doc__ = f"g(x) of {what}: {text}"
    return g


def matrix_function(
    rows: Sequence[Sequence[str | float]],
    input_names: Sequence[str],
    parameters: Mapping[str, float],
    what: str,
    *,
    state_names: Sequence[str] = (),
) -> Callable:
    """``L(u)``, the Metzler matrix of :meth:`~symcontrol.dynamics.growth.GrowthBound.metzler`, from expressions.

    Parameters
    ----------
    rows
        The ``n x n`` entries, row by row: expressions in the inputs and parameters,
        or numbers.
    input_names
        The names of ``u[0], u[1], ...``.
    parameters
        Constants by name, substituted by value.
    what
        Where the matrix comes from; entry ``(i, j)`` is reported as ``f"{what}[{i}][{j}]"``.
    state_names
        When given, the matrix must be ``n x n`` for these ``n`` states, and a state
        used in an entry is refused with a message saying why (the bound holds for
        the whole domain, so ``L`` may depend on the input only).

    Returns
    -------
    callable
        ``L(u)`` returning an ``(n, n)`` float array (whether it is Metzler is
        checked by the growth bound, where it is used).

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol.dynamics.growth import GrowthBound
    >>> L = matrix_function([["0", "abs(v)"], [0, "-k"]], ["v"], {"k": 1.0}, "[growth_bound] L")
    >>> L(np.array([-2.0])).tolist()
    [[0.0, 2.0], [0.0, -1.0]]
    >>> bound = GrowthBound.metzler(L)
    """
    what = str(what)
    inputs = _names(input_names, f"{what}: the input names")
    states = _names(state_names, f"{what}: the state names")
    constants = _parameters(parameters, what)
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence) or not rows:
        raise SpecificationError(f"{what}: L must be a non-empty list of rows, got {rows!r:.80}")
    size = len(rows)
    if states and size != len(states):
        raise SpecificationError(f"{what}: L must be {len(states)} x {len(states)} (one row and column per state), "
                                 f"got {size} rows")
    kinds = _kinds(what, state=states, input=inputs, parameter=list(constants))
    entries = []
    for i, row in enumerate(rows):
        if isinstance(row, (str, bytes)) or not isinstance(row, Sequence) or len(row) != size:
            raise SpecificationError(f"{what}: L must be square, {size} x {size}; row {i} is {row!r:.80}")
        for j, entry in enumerate(row):
            if isinstance(entry, (int, float)) and not isinstance(entry, bool):
                entry = repr(float(entry))
            expression = parse_expression(entry, names=kinds, what=f"{what}[{i}][{j}]")
            expression.refuse_kinds(["state"], "the growth-bound matrix L(u) may depend on inputs and parameters "
                                               "only (it bounds the Jacobian over the whole domain)")
            entries.append(expression)
    binding = {**{name: (LOAD_U, j) for j, name in enumerate(inputs)}, **constants}
    program = _compile([e._tree for e in entries], binding)
    ops, consts = program.ops, program.consts

    def L(u):
        return np.array(_INTERPRETER(ops, consts, (), u), dtype=float).reshape(size, size)

    L.__doc__ = f"L(u) of {what}"
    return L


# ----------------------------------------------------------------------------------------- declarations


def _declared(names, what: str) -> dict[str, str]:
    if isinstance(names, Mapping):
        pairs = list(names.items())
    elif isinstance(names, (str, bytes)) or not isinstance(names, Sequence):
        raise SpecificationError(f"{what}: names must be a mapping from name to kind or a list of names, "
                                 f"got {names!r:.80}")
    else:
        pairs = [(name, "variable") for name in names]
    declared: dict[str, str] = {}
    for name, kind in pairs:
        _check_name(name, kind, what)
        if name in declared:
            raise SpecificationError(f"{what}: the name {name!r} is declared twice ({declared[name]} and {kind})")
        declared[name] = str(kind)
    return declared


def _check_name(name, kind, what: str) -> None:
    if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
        raise SpecificationError(f"{what}: {kind} name {name!r} is not a name (a Python identifier that is not a "
                                 "keyword, like x1 or theta)")
    if unicodedata.normalize("NFKC", name) != name:
        raise SpecificationError(f"{what}: {kind} name {name!r} is not in Unicode normal form NFKC; write it as "
                                 f"{unicodedata.normalize('NFKC', name)!r}")
    if name.startswith("__"):
        raise SpecificationError(f"{what}: {kind} name {name!r} starts with '__', which is not allowed")
    if name in _CALLS or name in CONSTANTS:
        role = "function" if name in _CALLS else "constant"
        raise SpecificationError(f"{what}: {kind} name {name!r} is the name of the {role} {name} of the "
                                 "expression language; choose another name")


def _kinds(what: str, **groups: Sequence[str]) -> dict[str, str]:
    """Names by kind, as one mapping; a name in two groups is refused naming both."""
    kinds: dict[str, str] = {}
    for kind, names in groups.items():
        for name in names:
            if name in kinds:
                raise SpecificationError(f"{what}: the name {name!r} is declared twice ({kinds[name]} and {kind})")
            kinds[name] = kind
    return kinds


def _strings(values, label: str) -> list[str]:
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise SpecificationError(f"{label} must be a list of strings, got {values!r:.80}")
    return list(values)


def _names(values, label: str) -> list[str]:
    names = _strings(values, label)
    for name in names:
        if not isinstance(name, str):
            raise SpecificationError(f"{label} must be strings, got {name!r:.80}")
    return names


def _parameters(parameters, what: str) -> dict[str, float]:
    if not isinstance(parameters, Mapping):
        raise SpecificationError(f"{what}: parameters must be a mapping from name to number, got {parameters!r:.80}")
    constants = {}
    for name, value in parameters.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise SpecificationError(f"{what}: parameter {name!r} must be a number, got {value!r:.80}")
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            raise SpecificationError(f"{what}: parameter {name!r} must be finite, got {value!r:.80}")
        constants[name] = number
    return constants


# ----------------------------------------------------------------------------------------- checking


def _check_depth(tree: ast.AST, source: _Source) -> None:
    """Refuse nesting past MAX_DEPTH before any recursive walk (never a RecursionError)."""
    pending = [(tree, 1)]
    while pending:
        node, depth = pending.pop()
        if depth > MAX_DEPTH:
            raise source.error(f"the expression is nested more than {MAX_DEPTH} levels deep", node)
        pending.extend((child, depth + 1) for child in ast.iter_child_nodes(node))


def _integer_exponent(node: ast.expr) -> int | None:
    """The value of an integer literal, optionally signed (``2``, ``-1``); else ``None``."""
    sign = 1
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
        sign = -sign if isinstance(node.op, ast.USub) else sign
        node = node.operand
    if isinstance(node, ast.Constant) and type(node.value) is int:
        return sign * node.value
    return None


class _Checker:
    """Walks the tree once, refusing what is outside the language; records the names used."""

    def __init__(self, source: _Source, declared: Mapping[str, str]) -> None:
        self.source = source
        self.declared = declared
        self.first_use: dict[str, tuple[int, int]] = {}

    def error(self, message: str, node: ast.AST) -> SpecificationError:
        return self.source.error(message, node)

    def refuse(self, node: ast.AST) -> SpecificationError:
        if isinstance(node, ast.Attribute):
            end = self.source.position(node.end_lineno, node.end_col_offset - len(node.attr.encode("utf-8")))
            return self.source.error(f"attribute access (.{node.attr}) is not allowed", end)
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or node.value is None or node.value is Ellipsis:
                return self.error(f"{node.value!r} is not a number (conditions are comparisons such as x > 0)", node)
            if isinstance(node.value, (str, bytes)):
                return self.error("strings are not allowed", node)
            return self.error(f"{type(node.value).__name__} numbers are not allowed", node)
        return self.error(_REFUSED_NODES.get(type(node), f"{type(node).__name__} expressions are not allowed"),
                          node)

    def number(self, node: ast.expr) -> None:
        """``node`` must be a number-valued expression."""
        if isinstance(node, ast.Constant):
            self.literal(node)
        elif isinstance(node, ast.Name):
            self.name(node)
        elif isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.Not):
                raise self.error("`not` makes a condition; use it as the condition of `a if condition else b`",
                                 node)
            if not isinstance(node.op, (ast.UAdd, ast.USub)):
                raise self.error(_REFUSED_OPERATORS[type(node.op)], node)
            self.number(node.operand)
        elif isinstance(node, ast.BinOp):
            self.binary(node)
        elif isinstance(node, ast.Call):
            self.call(node)
        elif isinstance(node, ast.IfExp):
            self.condition(node.test)
            self.number(node.body)
            self.number(node.orelse)
        elif isinstance(node, (ast.Compare, ast.BoolOp)):
            raise self.error("a comparison (or and / or) makes a condition; use it as the condition of "
                             "`a if condition else b`", node)
        else:
            raise self.refuse(node)

    def condition(self, node: ast.expr) -> None:
        """``node`` must be a condition: a comparison, or and / or / not of conditions."""
        if isinstance(node, ast.Compare):
            for op, right in zip(node.ops, node.comparators):
                if type(op) not in _COMPARISONS:
                    raise self.error(_REFUSED_OPERATORS[type(op)], right)
            self.number(node.left)
            for right in node.comparators:
                self.number(right)
        elif isinstance(node, ast.BoolOp):
            for value in node.values:
                self.condition(value)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            self.condition(node.operand)
        else:
            raise self.error("a condition must be a comparison such as x > 0 (or and / or / not of comparisons)",
                             node)

    def literal(self, node: ast.Constant) -> None:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.refuse(node)
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            raise self.error("the number is too large (beyond the largest float)", node)

    def name(self, node: ast.Name) -> None:
        name = node.id
        if name.startswith("__"):
            raise self.error(f"names starting with '__' ({name}) are not allowed", node)
        if name in _CALLS:
            raise self.error(f"{name} is a function: call it, as {name}(...)", node)
        if name in CONSTANTS:
            return
        if name not in self.declared:
            raise self.error(f"undefined name {name!r} ({self.declared_names()})", node)
        self.first_use.setdefault(name, self.source.position(node.lineno, node.col_offset))

    def declared_names(self) -> str:
        groups: dict[str, list[str]] = {}
        for name, kind in self.declared.items():
            groups.setdefault(kind, []).append(name)
        listed = "; ".join(f"{kind} {', '.join(names)}" for kind, names in groups.items())
        return f"declared: {listed}; constants pi, e" if listed else "nothing is declared; constants pi, e"

    def binary(self, node: ast.BinOp) -> None:
        if type(node.op) not in _BINARY_OPERATORS:
            raise self.error(_REFUSED_OPERATORS[type(node.op)], self.operator_position(node))
        self.number(node.left)
        self.number(node.right)
        if isinstance(node.op, ast.Pow) and not self.uses_names(node.right):
            self.constant_exponent(node.right)

    def operator_position(self, node: ast.BinOp) -> tuple[int, int]:
        """Where the operator of ``node`` is: the first character after the left operand that is not
        a blank or a closing parenthesis."""
        line, offset = node.left.end_lineno, node.left.end_col_offset
        text = self.source.lines[line - 1].encode("utf-8")
        while offset < len(text) and text[offset: offset + 1] in (b" ", b")", b"\t"):
            offset += 1
        return self.source.position(line, offset)

    def uses_names(self, node: ast.expr) -> bool:
        return any(isinstance(n, ast.Name) and n.id not in CONSTANTS for n in ast.walk(node))

    def constant_exponent(self, node: ast.expr) -> None:
        """A constant exponent must be at most MAX_EXPONENT in size (its own exponents are already checked,
        so evaluating it is cheap)."""
        exponent = _integer_exponent(node)
        shown = ast.unparse(node)
        if exponent is None:
            try:
                program = _compile([node], {})
                exponent = _INTERPRETER(program.ops, program.consts, (), ())[0]
            except (ArithmeticError, ValueError) as error:
                raise self.error(f"the exponent cannot be evaluated ({type(error).__name__}: {error})", node) from None
        if not abs(exponent) <= MAX_EXPONENT:
            if shown != repr(exponent):
                shown += f" = {exponent:.6g}"
            raise self.error(f"the exponent {shown} is too large (a constant exponent "
                             f"must be at most {MAX_EXPONENT} in absolute value)", node)

    def call(self, node: ast.Call) -> None:
        func = node.func
        if not isinstance(func, ast.Name):
            if isinstance(func, ast.Attribute) or type(func) in _REFUSED_NODES:
                raise self.refuse(func)
            raise self.error("only the functions of the language can be called, by their name", node)
        name = func.id
        if name not in _CALLS:
            if name.startswith("__"):
                self.name(func)   # refused there
            if name in self.declared:
                raise self.error(f"{name} is a {self.declared[name]}, not a function", node)
            if name in CONSTANTS:
                raise self.error(f"{name} is a constant, not a function", node)
            raise self.error(f"{name} is not a function of the language (the functions are "
                             f"{', '.join(FUNCTIONS)})", node)
        for argument in node.args:
            if isinstance(argument, ast.Starred):
                raise self.error(f"starred arguments (*args) are not allowed in {name}(...)", argument)
        if node.keywords:
            keyword_node = node.keywords[0]
            shown = f"{keyword_node.arg}=..." if keyword_node.arg else "**kwargs"
            raise self.error(f"keyword arguments ({shown}) are not allowed in {name}(...)", keyword_node)
        _, low, high = _CALLS[name]
        count = len(node.args)
        if count < low or (high is not None and count > high):
            wanted = f"at least {low}" if high is None else str(low)
            raise self.error(f"{name} takes {wanted} argument{'s' if low > 1 else ''}, got {count}", node)
        for argument in node.args:
            self.number(argument)


# ----------------------------------------------------------------------------------------- programs


class _Emitter:
    """Turns checked trees into one stack program (postfix, in Python's evaluation order)."""

    def __init__(self, binding: Mapping[str, tuple[int, int] | float]) -> None:
        self.binding = binding
        self.ops: list[list[int]] = [[0, 0], [0, 0]]   # header: stack size, outputs; registers
        self.consts: list[float] = []
        self.const_index: dict[str, int] = {}
        self.depth = 0
        self.registers = 0

    def emit(self, code: int, arg: int = 0, push: int = 0) -> int:
        self.ops.append([code, arg])
        self.depth += push
        self.ops[0][0] = max(self.ops[0][0], self.depth)
        return len(self.ops) - 1

    def constant(self, value: float) -> None:
        key = float(value).hex()   # -0.0 and 0.0 are two numbers
        if key not in self.const_index:
            self.const_index[key] = len(self.consts)
            self.consts.append(float(value))
        self.emit(CONST, self.const_index[key], 1)

    def patch(self, at: int) -> None:
        self.ops[at][1] = len(self.ops)

    def output(self, node: ast.expr, index: int) -> None:
        self.number(node)
        self.emit(OUT, index, -1)
        self.ops[0][1] = max(self.ops[0][1], index + 1)

    def number(self, node: ast.expr) -> None:
        if isinstance(node, ast.Constant):
            self.constant(node.value)
        elif isinstance(node, ast.Name):
            bound = CONSTANTS[node.id] if node.id in CONSTANTS else self.binding[node.id]
            if isinstance(bound, tuple):
                self.emit(bound[0], bound[1], 1)
            else:
                self.constant(bound)
        elif isinstance(node, ast.UnaryOp):
            self.number(node.operand)
            if isinstance(node.op, ast.USub):
                self.emit(NEG)
        elif isinstance(node, ast.BinOp):
            self.number(node.left)
            exponent = _integer_exponent(node.right) if isinstance(node.op, ast.Pow) else None
            if exponent is not None:
                self.emit(POW_INT, exponent)
            else:
                self.number(node.right)
                self.emit(_BINARY_OPERATORS[type(node.op)], 0, -1)
        elif isinstance(node, ast.Call):
            code = _CALLS[node.func.id][0]
            self.number(node.args[0])
            for argument in node.args[1:]:   # min and max of many: from the left, as Python's builtins
                self.number(argument)
                self.emit(code, 0, -1)
            if len(node.args) == 1:
                self.emit(code)
        else:   # ast.IfExp
            self.condition(node.test)
            to_else = self.emit(JUMP_UNLESS, 0, -1)
            self.number(node.body)
            to_end = self.emit(JUMP, 0, -1)   # the other branch pushes the same slot again
            self.patch(to_else)
            self.number(node.orelse)
            self.patch(to_end)

    def condition(self, node: ast.expr) -> None:
        if isinstance(node, ast.Compare):
            self.number(node.left)
            exits = []
            for k, (op, right) in enumerate(zip(node.ops, node.comparators)):
                self.number(right)
                last = k == len(node.ops) - 1
                if not last:   # a < b < c: b is compared twice but evaluated once, and c only when a < b
                    register = self.registers
                    self.registers += 1
                    self.ops[1][0] = self.registers
                    self.emit(DUP, 0, 1)
                    self.emit(STORE, register, -1)
                self.emit(_COMPARISONS[type(op)], 0, -1)
                if not last:
                    exits.append(self.emit(AND_JUMP, 0, -1))
                    self.emit(LOAD, register, 1)
            for at in exits:
                self.patch(at)
        elif isinstance(node, ast.BoolOp):
            jump = AND_JUMP if isinstance(node.op, ast.And) else OR_JUMP
            exits = []
            for k, value in enumerate(node.values):
                self.condition(value)
                if k < len(node.values) - 1:
                    exits.append(self.emit(jump, 0, -1))
            for at in exits:
                self.patch(at)
        else:   # not
            self.condition(node.operand)
            self.emit(NOT)


def _compile(trees: Sequence[ast.expr], binding: Mapping[str, tuple[int, int] | float]) -> _Program:
    """One program computing every checked tree, output ``k`` the value of ``trees[k]``; ``binding`` maps
    each name to ``(LOAD_X, i)``, ``(LOAD_U, j)`` or a number."""
    emitter = _Emitter(binding)
    for index, tree in enumerate(trees):
        emitter.output(tree, index)
    consts = emitter.consts or [0.0]   # numba needs an array with a dtype it can index
    return _Program(np.array(emitter.ops, dtype=np.int64), np.array(consts, dtype=float))


# ----------------------------------------------------------------------------------------- interpreters


def _traceable(ufunc: Callable, function: Callable) -> Callable:
    """``function`` on numbers (math's, as in a hand-written ``f``), numpy's ``ufunc`` on the tracer's
    symbols (which record it)."""
    def apply(*arguments):
        if any(isinstance(a, Symbol) for a in arguments):
            return ufunc(*arguments)
        return function(*arguments)
    return apply


def _untraceable(name: str, function: Callable) -> Callable:
    def apply(a):
        if isinstance(a, Symbol):
            raise TraceError(f"{name} of the state cannot be recorded; f is compiled as written")
        return function(a)
    return apply


def _power(a, b):
    result = a ** b
    if isinstance(result, complex):   # Python's float power of a negative base; math.pow's error instead
        raise ValueError("math domain error (a negative number to a fractional power)")
    return result


def _rounding(function: Callable) -> Callable:
    return lambda a: float(function(a)) if math.isfinite(a) else float(a)


_sqrt = _traceable(np.sqrt, math.sqrt)
_UNARY_PYTHON: tuple[Callable, ...] = (
    operator.neg, abs, _traceable(np.sin, math.sin), _traceable(np.cos, math.cos), _traceable(np.tan, math.tan),
    _traceable(np.arcsin, math.asin), _traceable(np.arccos, math.acos), _traceable(np.arctan, math.atan),
    _traceable(np.sinh, math.sinh), _traceable(np.cosh, math.cosh), _traceable(np.tanh, math.tanh),
    _traceable(np.exp, math.exp), _traceable(np.log, math.log), _untraceable("log10", math.log10), _sqrt,
    _untraceable("floor", _rounding(math.floor)), _untraceable("ceil", _rounding(math.ceil)),
)
_BINARY_PYTHON: tuple[Callable, ...] = (
    operator.add, operator.sub, operator.mul, operator.truediv, _power, _traceable(np.arctan2, math.atan2),
    lambda a, b: _sqrt(a * a + b * b), min, max,
    operator.lt, operator.le, operator.gt, operator.ge, operator.eq, operator.ne,
)


def _run_python(ops, consts, x, u) -> tuple:
    """The interpreter in Python: numbers or the tracer's symbols on a list as the stack."""
    program = ops.tolist() if isinstance(ops, np.ndarray) else ops
    numbers = consts.tolist() if isinstance(consts, np.ndarray) else consts
    stack: list = []
    registers: list = [None] * program[1][0]
    out: list = [None] * program[0][1]
    pc, end = 2, len(program)
    while pc < end:
        code, arg = program[pc]
        pc += 1
        if code >= _FIRST_BINARY:
            right = stack.pop()
            stack[-1] = _BINARY_PYTHON[code - _FIRST_BINARY](stack[-1], right)
        elif code >= _FIRST_UNARY:
            stack[-1] = _UNARY_PYTHON[code - _FIRST_UNARY](stack[-1])
        elif code == LOAD_X:
            stack.append(x[arg])
        elif code == LOAD_U:
            stack.append(u[arg])
        elif code == CONST:
            stack.append(numbers[arg])
        elif code == POW_INT:
            stack[-1] = stack[-1] ** arg
        elif code == OUT:
            out[arg] = stack.pop()
        elif code == JUMP_UNLESS:
            if not stack.pop():
                pc = arg
        elif code == JUMP:
            pc = arg
        elif code == AND_JUMP:   # keep a false left operand as the result, else drop it
            if not stack[-1]:
                pc = arg
            else:
                stack.pop()
        elif code == OR_JUMP:
            if stack[-1]:
                pc = arg
            else:
                stack.pop()
        elif code == NOT:
            stack[-1] = not stack[-1]
        elif code == DUP:
            stack.append(stack[-1])
        elif code == STORE:
            registers[arg] = stack.pop()
        else:   # LOAD
            stack.append(registers[arg])
    return tuple(out)


def _run_compiled(ops, consts, x, u):
    """The interpreter as numba compiles it: floats only, conditions as 1.0 / 0.0, results in an array.

    The operations are those numba compiles for a hand-written ``f`` (its ``math`` functions, its
    integer powers), so a compiled text ``f`` computes what that ``f`` computes. The opcode tests
    are one per line, a table.
    """
    stack = _np_empty(max(ops[0, 0], 1))
    out = _np_empty(ops[0, 1])
    registers = _np_empty(max(ops[1, 0], 1))
    sp = 0
    pc = 2
    end = ops.shape[0]
    while pc < end:
        code = ops[pc, 0]
        arg = ops[pc, 1]
        pc += 1
        if code >= ADD:
            sp -= 1
            a = stack[sp - 1]
            b = stack[sp]
            if code == ADD: r = a + b
            elif code == SUB: r = a - b
            elif code == MUL: r = a * b
            elif code == DIV: r = a / b
            elif code == POW: r = a ** b
            elif code == ATAN2: r = math.atan2(a, b)
            elif code == HYPOT: r = math.sqrt(a * a + b * b)
            elif code == MIN: r = min(a, b)
            elif code == MAX: r = max(a, b)
            elif code == LT: r = 1.0 if a < b else 0.0
            elif code == LE: r = 1.0 if a <= b else 0.0
            elif code == GT: r = 1.0 if a > b else 0.0
            elif code == GE: r = 1.0 if a >= b else 0.0
            elif code == EQ: r = 1.0 if a == b else 0.0
            else: r = 1.0 if a != b else 0.0
            stack[sp - 1] = r
        elif code >= NEG:
            a = stack[sp - 1]
            if code == NEG: r = -a
            elif code == ABS: r = abs(a)
            elif code == SIN: r = math.sin(a)
            elif code == COS: r = math.cos(a)
            elif code == TAN: r = math.tan(a)
            elif code == ASIN: r = math.asin(a)
            elif code == ACOS: r = math.acos(a)
            elif code == ATAN: r = math.atan(a)
            elif code == SINH: r = math.sinh(a)
            elif code == COSH: r = math.cosh(a)
            elif code == TANH: r = math.tanh(a)
            elif code == EXP: r = math.exp(a)
            elif code == LOG: r = math.log(a)
            elif code == LOG10: r = math.log10(a)
            elif code == SQRT: r = math.sqrt(a)
            elif code == FLOOR: r = _np_floor(a)
            else: r = _np_ceil(a)
            stack[sp - 1] = r
        elif code == LOAD_X:
            stack[sp] = x[arg]
            sp += 1
        elif code == LOAD_U:
            stack[sp] = u[arg]
            sp += 1
        elif code == CONST:
            stack[sp] = consts[arg]
            sp += 1
        elif code == POW_INT:
            # numba's power by an integer (squaring and multiplying), as for `x ** 3` in a hand-written f
            stack[sp - 1] = stack[sp - 1] ** arg
        elif code == OUT:
            sp -= 1
            out[arg] = stack[sp]
        elif code == JUMP_UNLESS:
            sp -= 1
            if stack[sp] == 0.0:
                pc = arg
        elif code == JUMP:
            pc = arg
        elif code == AND_JUMP:
            if stack[sp - 1] == 0.0:
                pc = arg
            else:
                sp -= 1
        elif code == OR_JUMP:
            if stack[sp - 1] != 0.0:
                pc = arg
            else:
                sp -= 1
        elif code == NOT:
            stack[sp - 1] = 1.0 if stack[sp - 1] == 0.0 else 0.0
        elif code == DUP:
            stack[sp] = stack[sp - 1]
            sp += 1
        elif code == STORE:
            sp -= 1
            registers[arg] = stack[sp]
        else:
            stack[sp] = registers[arg]
            sp += 1
    return out


class _Interpreter:
    """Runs a program: :func:`_run_python` when called from Python, :func:`_run_compiled` in numba code.

    The functions this module returns call the one instance, :data:`_INTERPRETER`, with their
    program as closure constants, so numba compiles them like any ``f`` (the program's arrays
    become constants of the compiled code). numba asks an object it meets in compiled code for
    its ``_numba_type_``; answering registers the compiled implementation, so numba is imported
    only when something is compiled.
    """

    _lock = threading.Lock()
    _registered = False

    def __call__(self, ops, consts, x, u):
        return _run_python(ops, consts, x, u)

    def __repr__(self) -> str:
        # part of the disk-cache key of kernels that call it (symcontrol.kernels.generated.fingerprint)
        return f"<symcontrol.lang.expressions interpreter {_implementation_digest()}>"

    @property
    def _numba_type_(self):
        with self._lock:
            if not _Interpreter._registered:
                from numba.core.registry import cpu_target
                from numba.extending import overload

                def typing(ops, consts, x, u):
                    return _run_compiled

                overload(self)(typing)
                # numba is typing a function that calls us: install the registration now, then numba's
                # lookup of registered globals (which follows this attribute) finds it
                cpu_target.typing_context.refresh()
                _Interpreter._registered = True
        return None


@lru_cache(maxsize=1)
def _implementation_digest() -> str:
    from symcontrol.kernels.generated import fingerprint

    return fingerprint(_run_compiled)


_INTERPRETER = _Interpreter()


def _the_interpreter() -> _Interpreter:
    return _INTERPRETER


# Pickled (with a function made here, by cloudpickle for a worker) as the module's one instance.
_Interpreter.__reduce__ = lambda self: (_the_interpreter, ())
