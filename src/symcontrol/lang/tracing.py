"""Traces of a pointwise right-hand side: f(x, u) as a straight-line program over x.

A user writes ``f(x, u)`` for one state and one input, as plain Python with
``math`` or ``numpy`` functions (see :class:`~symcontrol.dynamics.system.ControlSystem`).
:func:`trace` runs it once per concrete input value with a symbolic state: every
operation that involves the state is recorded, in the order Python performs
it, and everything that depends on the input alone is computed on the spot
(once per input, never per cell). Branches on the input are thus resolved, and
a branch on the state is refused (:class:`TraceError`); such an ``f`` is
compiled as it is instead.

A :class:`Trace` is a tape of nodes in topological order. Numbers that enter
the tape -- literals and input-derived values alike -- become *slots*, so two
inputs whose tapes differ only in numbers share one :attr:`Trace.structure`
and one compiled function, fed with each input's :attr:`Trace.constants`.
Nodes are shared when an operation repeats on the same operands (common
subexpressions), but never merged because two numbers happen to be equal:
the recorded arithmetic is exactly the user's, so compiled code gives the same
bits as the Python function would.

Examples
--------
>>> import math
>>> def f(x, u):
...     a = math.atan(0.5 * math.tan(u[1]))            # input only: computed while tracing
...     return (u[0] * math.cos(a + x[2]), u[0] * math.sin(a + x[2]), u[0])
>>> t = trace(f, 3, [1.0, 0.0])
>>> [node.op for node in t.nodes]
['x', 'const', 'add', 'cos', 'const', 'mul', 'sin', 'const', 'mul', 'const']
>>> t.constants.tolist()                              # a, then u[0] three times
[0.0, 1.0, 1.0, 1.0]
"""

from __future__ import annotations

import math
import operator
import types
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from symcontrol.core.errors import SymcontrolError

__all__ = ["TraceError", "trace_fix", "TraceNode", "Trace", "TracedInputs", "trace", "group_traces", "UNARY", "BINARY"]


class TraceError(SymcontrolError, TypeError):
    """``f`` cannot be recorded as a straight-line program (it branches on the state, or
    uses an operation the tracer does not know).

    ``mistake`` is true where the trace failed on what is most likely a slip in ``f`` (a vector
    where a number belongs: ``u`` for ``u[0]``), which no other growth bound would cure."""

    mistake = False


def _slip(message: str) -> TraceError:
    error = TraceError(message)
    error.mistake = True
    return error


def trace_fix(error: TraceError) -> tuple[str, str]:
    """The advice for a bound that needs a trace of ``f``, in Python and problem-file terms."""
    if error.mistake:
        return ("fix f: it gets the state x and the input u as vectors, so write x[0], u[0], ... for their "
                "components, and return one number per state", "fix [dynamics] f")
    return ("write a GrowthBound for this system instead (for example GrowthBound.metzler with a matrix L(u) "
            "bounding the Jacobian of f)", "use [growth_bound] kind = \"metzler\" with L(u) bounding the Jacobian")


#: Unary operations: name -> (math function, numba source).
UNARY: dict[str, Callable[[float], float]] = {
    "neg": operator.neg,
    "abs": abs,
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "exp": math.exp,
    "log": math.log,
    "sqrt": math.sqrt,
    "atan": math.atan,
    "asin": math.asin,
    "acos": math.acos,
    "sinh": math.sinh,
    "cosh": math.cosh,
    "tanh": math.tanh,
}
#: Binary operations and their Python operator.
BINARY: dict[str, Callable[[float, float], float]] = {
    "add": operator.add,
    "sub": operator.sub,
    "mul": operator.mul,
    "div": operator.truediv,
    "pow": operator.pow,
    "atan2": math.atan2,
}


@dataclass(frozen=True)
class TraceNode:
    """One operation of a tape: ``op`` applied to earlier nodes ``args``.

    ``op == "x"``: ``arg`` is the state coordinate; ``op == "const"``: ``arg`` is the
    slot; ``op == "powi"``: ``args[0] ** arg`` with the integer exponent ``arg``.
    """

    op: str
    args: tuple[int, ...] = ()
    arg: int = 0


@dataclass(frozen=True)
class Trace:
    """A straight-line program computing ``f(x, u)`` for one input ``u``.

    Attributes
    ----------
    nodes
        The tape, in evaluation order.
    outputs
        Node index of each component of ``f``.
    constants
        Value of each slot for this input.
    """

    nodes: tuple[TraceNode, ...]
    outputs: tuple[int, ...]
    constants: np.ndarray

    @property
    def structure(self) -> tuple:
        """The tape without its numbers: equal structures compile to one function."""
        return (self.nodes, self.outputs)

    def evaluate(self, x: Sequence[float]) -> tuple[float, ...]:
        """Run the tape on one state with Python floats (a reference for tests)."""
        values: list[float] = []
        for node in self.nodes:
            values.append(_evaluate_node(node, values, x, self.constants))
        return tuple(values[i] for i in self.outputs)


def _evaluate_node(node: TraceNode, values: list, x: Sequence[float], constants: np.ndarray) -> float:
    if node.op == "x":
        return float(x[node.arg])
    if node.op == "const":
        return float(constants[node.arg])
    if node.op == "powi":
        return values[node.args[0]] ** float(node.arg)
    if node.op in UNARY:
        return UNARY[node.op](values[node.args[0]])
    return BINARY[node.op](values[node.args[0]], values[node.args[1]])


class _Tape:
    def __init__(self) -> None:
        self.nodes: list[TraceNode] = []
        self.index: dict[TraceNode, int] = {}
        self.constants: list[float] = []
        # The same number object used twice is one slot (so `a + x` twice is one node); equal numbers
        # held by different objects stay apart, so the structure never depends on values.
        self.lifted: dict[int, tuple[object, "Symbol"]] = {}

    def add(self, node: TraceNode) -> "Symbol":
        if node.op != "const" and node in self.index:
            return Symbol(self, self.index[node])
        self.nodes.append(node)
        position = len(self.nodes) - 1
        if node.op != "const":
            self.index[node] = position
        return Symbol(self, position)

    def constant(self, value: float) -> "Symbol":
        self.constants.append(float(value))
        return self.add(TraceNode("const", (), len(self.constants) - 1))

    def lift(self, value) -> "Symbol":
        if isinstance(value, Symbol):
            return value
        if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype != object:
            value = value[()]   # a 0-d array is a number (np.array(2.0))
        if isinstance(value, (bool, np.bool_)):
            raise TraceError(f"f mixes a boolean ({value!r}) into arithmetic on the state")
        if isinstance(value, (int, float, np.integer, np.floating)):
            seen = self.lifted.get(id(value))
            if seen is None:
                seen = (value, self.constant(float(value)))
                self.lifted[id(value)] = seen
            return seen[1]
        if isinstance(value, np.ndarray):
            raise _slip(f"f combines the state with an array of shape {value.shape} ({value!r}) where a number "
                        "belongs: is u or x written where u[0] or x[0] was meant?")
        raise TraceError(f"f combines the state with a {type(value).__name__} ({value!r}); only numbers are supported")


def _numeric(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


class Symbol:
    """A value of the traced program that depends on the state."""

    __slots__ = ("tape", "index")
    __array_priority__ = 1000

    def __init__(self, tape: _Tape, index: int) -> None:
        self.tape = tape
        self.index = index

    def _binary(self, op: str, other, reverse: bool = False) -> "Symbol":
        if not isinstance(other, Symbol) and not _numeric(other):
            return NotImplemented
        a, b = self, self.tape.lift(other)
        if reverse:
            a, b = b, a
        return self.tape.add(TraceNode(op, (a.index, b.index)))

    def __add__(self, other):
        return self._binary("add", other)

    def __radd__(self, other):
        return self._binary("add", other, True)

    def __sub__(self, other):
        return self._binary("sub", other)

    def __rsub__(self, other):
        return self._binary("sub", other, True)

    def __mul__(self, other):
        return self._binary("mul", other)

    def __rmul__(self, other):
        return self._binary("mul", other, True)

    def __truediv__(self, other):
        return self._binary("div", other)

    def __rtruediv__(self, other):
        return self._binary("div", other, True)

    def __pow__(self, other):
        if isinstance(other, (int, np.integer)) and not isinstance(other, bool) and abs(int(other)) <= 64:
            return self.tape.add(TraceNode("powi", (self.index,), int(other)))
        return self._binary("pow", other)

    def __rpow__(self, other):
        return self._binary("pow", other, True)

    def __neg__(self):
        return self.tape.add(TraceNode("neg", (self.index,)))

    def __pos__(self):
        return self

    def __abs__(self):
        return self.tape.add(TraceNode("abs", (self.index,)))

    # numpy's ufuncs on object arrays call these methods element by element.
    def sin(self):
        return _apply("sin", self)

    def cos(self):
        return _apply("cos", self)

    def tan(self):
        return _apply("tan", self)

    def exp(self):
        return _apply("exp", self)

    def log(self):
        return _apply("log", self)

    def sqrt(self):
        return _apply("sqrt", self)

    def arctan(self):
        return _apply("atan", self)

    def arcsin(self):
        return _apply("asin", self)

    def arccos(self):
        return _apply("acos", self)

    def sinh(self):
        return _apply("sinh", self)

    def cosh(self):
        return _apply("cosh", self)

    def tanh(self):
        return _apply("tanh", self)

    def _refuse(self, *_args):
        raise TraceError(
            "f compares or branches on the state; such an f is compiled as written "
            "(its input-only terms are then not hoisted)"
        )

    __lt__ = __le__ = __gt__ = __ge__ = __bool__ = __float__ = __int__ = __index__ = _refuse
    __floordiv__ = __rfloordiv__ = __mod__ = __rmod__ = _refuse

    def __eq__(self, other):  # noqa: D105 - comparisons on the state are branches
        self._refuse()

    __ne__ = __eq__
    __hash__ = object.__hash__

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        name = _UFUNCS.get(ufunc.__name__)
        if method != "__call__" or name is None or kwargs:
            raise TraceError(f"numpy.{ufunc.__name__} is not supported on the state")
        return _apply(name, *inputs)


_UFUNCS = {
    "add": "add", "subtract": "sub", "multiply": "mul", "true_divide": "div", "divide": "div",
    "power": "pow", "negative": "neg", "absolute": "abs", "fabs": "abs", "sin": "sin", "cos": "cos",
    "tan": "tan", "exp": "exp", "log": "log", "sqrt": "sqrt", "arctan": "atan", "arcsin": "asin",
    "arccos": "acos", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "arctan2": "atan2",
    "square": "square",
}


def _apply(name: str, *args):
    if name in UNARY and len(args) != 1:
        if name == "log" and len(args) == 2:   # math.log(x, base) is log(x) / log(base) in CPython too
            return _apply("div", _apply("log", args[0]), _apply("log", args[1]))
        raise TraceError(f"{name} takes one argument here, got {len(args)}")
    symbols = [a for a in args if isinstance(a, Symbol)]
    if not symbols:
        if name == "square":
            return args[0] * args[0]
        return (UNARY.get(name) or BINARY[name])(*(float(a) for a in args))
    tape = symbols[0].tape
    if name == "square":
        return tape.add(TraceNode("powi", (symbols[0].index,), 2))
    if name in UNARY:
        return tape.add(TraceNode(name, (args[0].index,)))
    a, b = (tape.lift(v) for v in args)
    return tape.add(TraceNode(name, (a.index, b.index)))


def _shim_function(name: str, fallback: Callable) -> Callable:
    def function(*args):
        if any(isinstance(a, Symbol) for a in args):
            return _apply(name, *args)
        return fallback(*args)

    function.__name__ = name
    return function


def _math_shim() -> types.SimpleNamespace:
    names = {"sin": "sin", "cos": "cos", "tan": "tan", "exp": "exp", "log": "log", "sqrt": "sqrt",
             "atan": "atan", "asin": "asin", "acos": "acos", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh",
             "fabs": "abs", "atan2": "atan2"}
    shim = types.SimpleNamespace(**{k: getattr(math, k) for k in dir(math) if not k.startswith("_")})
    for py_name, op in names.items():
        setattr(shim, py_name, _shim_function(op, getattr(math, py_name)))
    return shim


_MATH = _math_shim()
_BUILTIN_MAP = {getattr(math, k): getattr(_MATH, k) for k in
                ("sin", "cos", "tan", "exp", "log", "sqrt", "atan", "asin", "acos", "sinh", "cosh", "tanh",
                 "fabs", "atan2")}


def _rebind(f: Callable) -> Callable:
    """``f`` with the ``math`` module (and functions imported from it) replaced by tracing versions;
    numpy functions need no change, they dispatch to :meth:`Symbol.__array_ufunc__`."""
    if not isinstance(f, types.FunctionType):
        raise TraceError(f"f must be a plain Python function, got {type(f).__name__}")
    scope = dict(f.__globals__)
    for key, value in f.__globals__.items():
        if value is math:
            scope[key] = _MATH
        elif callable(value) and _hashable(value) and value in _BUILTIN_MAP:
            scope[key] = _BUILTIN_MAP[value]
    return types.FunctionType(f.__code__, scope, f.__name__, f.__defaults__, f.__closure__)


def _hashable(value) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True


def trace(f: Callable, state_dim: int, u: Sequence[float]) -> Trace:
    """Record ``f(x, u)`` for a symbolic state of dimension ``state_dim`` and a concrete ``u``.

    Raises
    ------
    TraceError
        When ``f`` branches on the state, returns the wrong number of components,
        or uses an operation the tracer does not support.
    """
    tape = _Tape()
    # An object array, as f gets an ndarray everywhere else: slices add elementwise, `@` works.
    x = np.empty(state_dim, dtype=object)
    x[:] = [tape.add(TraceNode("x", (), d)) for d in range(state_dim)]
    traced = _rebind(f)
    u_arr = np.array(u, dtype=float)
    try:
        result = traced(x, u_arr)
    except TraceError:
        raise
    except Exception as exc:  # the tracer cannot tell a user bug from an unsupported construct
        if isinstance(exc, IndexError):
            raise _slip(f"f reads past the state or the input ({exc}): the state has {state_dim} components "
                        f"and the input {len(u_arr)}") from exc
        raise TraceError(f"tracing f failed: {type(exc).__name__}: {exc}") from exc
    try:
        components = list(np.asarray(result, dtype=object).reshape(-1))
    except Exception as exc:
        raise _slip(f"f must return {state_dim} numbers, got {result!r}") from exc
    if len(components) != state_dim:
        raise _slip(f"f must return {state_dim} components (the state dimension), got {len(components)}")
    outputs = tuple(tape.lift(c).index for c in components)
    # Keep only the nodes the outputs need (the state reads stay, in order, for readability).
    needed = _needed(tape.nodes, outputs)
    return _compact(tape, needed, outputs)


@dataclass(frozen=True)
class TracedInputs:
    """Inputs whose traces share one structure: the first trace (a representative), the indices of
    the inputs, and their constants (one row per input, padded with 0 to ``width`` slots)."""

    representative: Trace
    members: np.ndarray
    constants: np.ndarray


def group_traces(f: Callable, state_dim: int, inputs: np.ndarray, *, extra: Sequence[float] = ()
                 ) -> list[TracedInputs]:
    """Trace ``f`` at every input and group the inputs by tape structure (in order of first
    appearance). ``extra``: constants appended to every row (slots a rewritten tape adds).

    Raises :class:`TraceError` naming the input where ``f`` cannot be traced (``.u`` holds it, and
    ``.reason`` why)."""
    by_structure: dict[tuple, list] = {}
    for j, u in enumerate(np.atleast_2d(np.asarray(inputs, dtype=float))):
        try:
            t = trace(f, state_dim, u)
        except TraceError as exc:
            error = TraceError(f"at the input u={u.tolist()}: {exc}")
            error.u, error.reason, error.mistake = u, str(exc), exc.mistake
            raise error from exc
        entry = by_structure.setdefault(t.structure, [t, [], []])
        entry[1].append(j)
        entry[2].append(np.concatenate([np.asarray(t.constants, dtype=float), np.asarray(extra, dtype=float)]))
    groups = []
    for first, members, rows in by_structure.values():
        table = np.zeros((len(members), max(1, max(len(r) for r in rows))))
        for k, r in enumerate(rows):
            table[k, : len(r)] = r
        groups.append(TracedInputs(first, np.asarray(members, dtype=np.int64), table))
    return groups


def _needed(nodes: list[TraceNode], outputs: tuple[int, ...]) -> set[int]:
    needed = set(outputs)
    for i in range(len(nodes) - 1, -1, -1):
        if i in needed:
            needed.update(nodes[i].args)
    return needed


def _compact(tape: _Tape, needed: set[int], outputs: tuple[int, ...]) -> Trace:
    renumber: dict[int, int] = {}
    slots: list[float] = []
    nodes: list[TraceNode] = []
    for i, node in enumerate(tape.nodes):
        if i not in needed:
            continue
        if node.op == "const":
            slots.append(tape.constants[node.arg])
            node = TraceNode("const", (), len(slots) - 1)
        else:
            node = TraceNode(node.op, tuple(renumber[a] for a in node.args), node.arg)
        renumber[i] = len(nodes)
        nodes.append(node)
    return Trace(tuple(nodes), tuple(renumber[o] for o in outputs), np.asarray(slots, dtype=float))
