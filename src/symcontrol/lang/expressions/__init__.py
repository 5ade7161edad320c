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
:class:`~symcontrol.lang.expressions.run._Interpreter`). ``hypot(a, b)`` means ``sqrt(a*a + b*b)`` everywhere, so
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
symcontrol.SpecificationError: problem.toml: [dynamics] f[0]: attribute access (.__class__) is not allowed (functions are called by their bare names, e.g. sqrt(x)), at column 3 of 'x.__class__'
"""


from __future__ import annotations

from symcontrol.lang.expressions.functions import dynamics_function, matrix_function, scalar_function
from symcontrol.lang.expressions.language import CONSTANTS, FUNCTIONS, MAX_DEPTH, MAX_EXPONENT, MAX_LENGTH
from symcontrol.lang.expressions.parse import Expression, parse_expression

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
