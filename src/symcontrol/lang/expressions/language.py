"""The expression language's vocabulary: constants, functions, operators and limits.

Shared by the checker (what is allowed), the compiler (which opcode each construct becomes)
and the messages. The instruction set itself is the interpreter's
(:mod:`symcontrol.kernels.interpreter`).
"""

from __future__ import annotations

import ast
import math
from types import MappingProxyType
from typing import Mapping

from symcontrol.kernels.interpreter import (
    ABS, ACOS, ADD, ASIN, ATAN, ATAN2, CEIL, COS, COSH, DIV, EQ, EXP, FLOOR, GE, GT, HYPOT, LE, LOG, LOG10, LT, MAX,
    MIN, MUL, NE, POW, SIN, SINH, SQRT, SUB, TAN, TANH,
)

__all__ = ["CONSTANTS", "FUNCTIONS", "MAX_LENGTH", "MAX_DEPTH", "MAX_EXPONENT"]

#: Longest expression text accepted, in characters.
MAX_LENGTH = 10_000
#: Deepest nesting of the syntax tree accepted (``x+x+...+x`` with 100 terms is 100 levels).
MAX_DEPTH = 100
#: Largest ``|value|`` of a constant exponent: ``x ** 64`` is accepted, ``2 ** 1000`` is not.
MAX_EXPONENT = 64

#: The constants a text may name.
CONSTANTS: Mapping[str, float] = MappingProxyType({"pi": math.pi, "e": math.e})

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


def integer_exponent(node: ast.expr) -> int | None:
    """The value of an integer literal, optionally signed (``2``, ``-1``); else ``None``."""
    sign = 1
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
        sign = -sign if isinstance(node.op, ast.USub) else sign
        node = node.operand
    if isinstance(node, ast.Constant) and type(node.value) is int:
        return sign * node.value
    return None
