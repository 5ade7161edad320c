"""The functions symcontrol takes, made from expressions: ``f(x, u)``, ``g(x)`` and ``L(u)``."""

from __future__ import annotations

import hashlib
import math
from typing import Callable, Mapping, Sequence

import numpy as np

from symcontrol.core.errors import SpecificationError
from symcontrol.kernels.interpreter import LOAD_U, LOAD_X
from symcontrol.lang.expressions.compile import compile_trees
from symcontrol.lang.expressions.parse import parse_expression
from symcontrol.lang.expressions.run import INTERPRETER

__all__ = ["dynamics_function", "scalar_function", "matrix_function", "distinct_name"]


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
    program = compile_trees([e._tree for e in parsed], binding)
    ops, consts = program.ops, program.consts

    def f(x, u):
        return INTERPRETER(ops, consts, x, u)

    f.__doc__ = f"f(x, u) of {what}: " + "; ".join(f"{s}' = {e}" for s, e in zip(states, expressions))
    return distinct_name(f, "f", ops.tobytes(), consts.tobytes())


def distinct_name(function: Callable, kind: str, *identity) -> Callable:
    """``function`` renamed after what it computes (a hash of ``identity``).

    numba names compiled functions by module, qualified name and a counter that restarts in every
    process, and its disk cache keeps those names: two functions made here (same qualified name),
    compiled and cached by two processes, share a name, and a process loading both links the
    second to the first one's code. A name derived from the program keeps them apart.
    """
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
    program = compile_trees([expression._tree], {**{name: (LOAD_X, i) for i, name in enumerate(states)}, **constants})
    ops, consts = program.ops, program.consts

    def g(x):
        return INTERPRETER(ops, consts, x, ())[0]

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
    program = compile_trees([e._tree for e in entries], binding)
    ops, consts = program.ops, program.consts

    def L(u):
        return np.array(INTERPRETER(ops, consts, (), u), dtype=float).reshape(size, size)

    L.__doc__ = f"L(u) of {what}"
    return L


# -- the arguments, checked -------------------------------------------------------------------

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
