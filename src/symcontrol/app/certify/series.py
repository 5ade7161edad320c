"""Taylor series over mpmath intervals: the certificate's own arithmetic for ``f``.

A :class:`Series` is a truncated Taylor series ``a(t) = a_0 + a_1 t + a_2 t^2 + ...`` whose
coefficients are intervals (:mod:`symcontrol.app.certify.intervals`), computed one order at a time
(the lazy evaluation of FADBAD++'s TADIFF): ``+ - * / **`` and the functions of this module
(``sin``, ``cos``, ``tan``, ``exp``, ``log``, ``sqrt``, ``atan``, ``asin``, ``acos``, ``sinh``,
``cosh``, ``tanh``, ``atan2``, ``fabs``, ``power``) build a :class:`SeriesGraph` once, and
:meth:`SeriesGraph.advance` appends the next coefficient to every node, in the order the nodes were
made. Coefficient ``k`` of a node needs only the coefficients ``0 .. k`` of its arguments, so the
coefficient ``k`` of ``f(x(t))`` gives the coefficient ``k + 1`` of the solution of ``x' = f(x)``
(:meth:`TracedField.solution`).

The recurrences are the classical ones (R. E. Moore, *Interval Analysis*, 1966, ch. 11;
N. S. Nedialkov, K. R. Jackson and G. F. Corliss, *Validated solutions of initial value problems for
ordinary differential equations*, Appl. Math. Comput. 105, 1999, Sec. 4). For ``y = g(a)`` they come
from comparing the coefficients ``k - 1`` of ``y' = g'(a) a'`` (or of ``w y' = a'``), with
``(a')_k = (k + 1) a_{k+1}``; each function's docstring gives its recurrence.

A coefficient that does not exist on an interval -- a division by an interval holding 0, ``log``
of one that is not positive, ``abs`` or ``sqrt`` at 0 beyond the value, ``atan2`` at its cut --
raises :class:`~symcontrol.app.certify.intervals.Undefined`, never a wide interval passed on silently.

Examples
--------
>>> g = SeriesGraph()
>>> t = g.variable()                   # t itself, around t = 0.5: coefficients 0.5, 1, 0, 0, ...
>>> y = exp(2 * t) * sin(t)
>>> t.c.extend([interval(0.5), interval(1)] + [interval(0)] * 3)
>>> for _ in range(5):
...     g.advance()
>>> [round(float(v.mid), 12) for v in y.c[:3]]          # (e^{2t} sin t)^(k)(0.5) / k!
[1.303213729687, 4.991944190333, 6.725854056449]
"""

from __future__ import annotations

from typing import Callable

from mpmath import libmp

from symcontrol.app.certify.intervals import (IV, ONE, VALUES, ZERO, Undefined, add, checked, convolution, divide,
                                              holds_zero, interval, mul, positive, scale, sub)
from symcontrol.lang.tracing import Trace

__all__ = ["Series", "SeriesGraph", "TracedField", "sin", "cos", "tan", "exp", "log", "sqrt", "atan", "asin",
           "acos", "sinh", "cosh", "tanh", "atan2", "fabs", "power"]


class SeriesGraph:
    """The nodes of a computation on series, in the order they were made (each after its arguments).

    ``variable()`` makes a node whose coefficients the caller appends; :meth:`advance` appends the
    next coefficient to every other node; :meth:`reset` empties them all, for the next start.
    """

    def __init__(self) -> None:
        self.nodes: list[Series] = []
        self.variables: list[Series] = []
        self.shared: dict = {}            # (pair, argument) -> nodes: sin and cos of one argument

    def variable(self) -> "Series":
        node = Series(self, None)
        self.variables.append(node)
        return node

    def advance(self) -> None:
        for node in self.nodes:
            node.c.append(node.rule(len(node.c)))

    def reset(self) -> None:
        for node in self.nodes:
            node.c.clear()
            node.d.clear()
        for node in self.variables:
            node.c.clear()
            node.d.clear()


class Series:
    """A Taylor series with interval coefficients ``c`` (``c[k]`` multiplies ``t^k``), one node of a
    :class:`SeriesGraph`; numbers (ints, floats, intervals) combine with it as constant series."""

    __slots__ = ("graph", "c", "d", "rule")

    def __init__(self, graph: SeriesGraph, rule: Callable[[int], object] | None) -> None:
        self.graph = graph
        self.c: list = []
        self.d: list = []                 # j c_j, the coefficients of t a'(t), as far as asked
        self.rule = rule
        if rule is not None:
            graph.nodes.append(self)

    def scaled(self, last: int) -> list:
        """``j c_j`` for ``j = 0 .. last`` (at least): the weights of the recurrences, each made once."""
        d, c = self.d, self.c
        for j in range(len(d), last + 1):
            d.append(scale(c[j], j))
        return d

    def _new(self, rule) -> "Series":
        return Series(self.graph, rule)

    def __add__(self, other):
        a = self.c
        if isinstance(other, Series):
            b = other.c
            return self._new(lambda k: add(a[k], b[k]))
        s = interval(other)
        return self._new(lambda k: add(a[k], s) if k == 0 else a[k])

    __radd__ = __add__

    def __sub__(self, other):
        a = self.c
        if isinstance(other, Series):
            b = other.c
            return self._new(lambda k: sub(a[k], b[k]))
        s = interval(other)
        return self._new(lambda k: sub(a[k], s) if k == 0 else a[k])

    def __rsub__(self, other):
        a, s = self.c, interval(other)
        return self._new(lambda k: sub(s, a[k]) if k == 0 else -a[k])

    def __neg__(self):
        a = self.c
        return self._new(lambda k: -a[k])

    def __pos__(self):
        return self

    def __mul__(self, other):
        """``(a b)_k = sum_{j=0}^k a_j b_{k-j}``."""
        a = self.c
        if not isinstance(other, Series):
            s = interval(other)
            return self._new(lambda k: mul(a[k], s))
        b = other.c
        return self._new(lambda k: convolution(a, b, k, 0, k))

    __rmul__ = __mul__

    def __truediv__(self, other):
        a = self.c
        if not isinstance(other, Series):
            s = interval(other)
            if holds_zero(s):
                raise Undefined("division by an interval holding 0")
            return self._new(lambda k: a[k] / s)
        return _quotient(a, other, None)

    def __rtruediv__(self, other):
        return _quotient(None, self, interval(other))

    def __pow__(self, exponent):
        return power(self, exponent)

    def __rpow__(self, base):
        return power(base, self)


def _quotient(a: list | None, b: Series, numerator) -> Series:
    """``q = a / b`` (``a`` a series' coefficients, or the constant ``numerator``): from ``q b = a``,
    ``q_k = (a_k - sum_{j=1}^{k} b_j q_{k-j}) / b_0``."""
    bc = b.c

    def rule(k):
        if holds_zero(bc[0]):
            raise Undefined("division by an interval holding 0")
        top = a[k] if a is not None else (numerator if k == 0 else ZERO)
        return convolution(bc, node.c, k, 1, k, start=top, subtract=True) / bc[0]

    node = b._new(rule)
    return node


def _unary(name: str, a, build: Callable[[Series], Series]):
    if not isinstance(a, Series):
        return VALUES[name](interval(a))
    return build(a)


def _pair(a: Series, names: tuple[str, str], sign: int) -> tuple[Series, Series]:
    """``s = sin a, c = cos a`` (``sign = -1``) or ``sinh a, cosh a`` (``sign = 1``), made once per argument:
    ``s_k = (1/k) sum_{j=1}^k j a_j c_{k-j}``, ``c_k = sign (1/k) sum_{j=1}^k j a_j s_{k-j}``."""
    key = (names, id(a))
    if key not in a.graph.shared:
        ac = a.c
        first = a._new(lambda k: VALUES[names[0]](ac[0]) if k == 0
                       else convolution(a.scaled(k), second.c, k, 1, k, divide=k))

        def rule(k):
            if k == 0:
                return VALUES[names[1]](ac[0])
            total = convolution(a.scaled(k), first.c, k, 1, k, divide=k)
            return total if sign > 0 else -total

        second = a._new(rule)
        a.graph.shared[key] = (first, second, a)      # a kept alive: its id stays its own
    return a.graph.shared[key][:2]


def sin(a):
    return _unary("sin", a, lambda s: _pair(s, ("sin", "cos"), -1)[0])


def cos(a):
    return _unary("cos", a, lambda s: _pair(s, ("sin", "cos"), -1)[1])


def sinh(a):
    return _unary("sinh", a, lambda s: _pair(s, ("sinh", "cosh"), 1)[0])


def cosh(a):
    return _unary("cosh", a, lambda s: _pair(s, ("sinh", "cosh"), 1)[1])


def _tangent(a: Series, name: str, sign: int) -> Series:
    """``y = tan a`` (``y' = (1 + y^2) a'``) or ``tanh a`` (``sign = -1``: ``y' = (1 - y^2) a'``):
    ``y_k = (1/k) sum_{j=1}^k j a_j v_{k-j}`` with ``v = 1 + sign y^2``."""
    ac = a.c
    node = a._new(lambda k: VALUES[name](ac[0]) if k == 0
                  else convolution(a.scaled(k), v.c, k, 1, k, divide=k))
    square = node * node
    v = 1 + square if sign > 0 else 1 - square
    return node


def tan(a):
    return _unary("tan", a, lambda s: _tangent(s, "tan", 1))


def tanh(a):
    return _unary("tanh", a, lambda s: _tangent(s, "tanh", -1))


def exp(a):
    """``y = e^a``: ``y_k = (1/k) sum_{j=1}^k j a_j y_{k-j}``."""
    def build(s):
        ac = s.c
        node = s._new(lambda k: IV.exp(ac[0]) if k == 0
                      else convolution(s.scaled(k), node.c, k, 1, k, divide=k))
        return node
    return _unary("exp", a, build)


def log(a):
    """``y = log a``: ``y_k = (a_k - (1/k) sum_{j=1}^{k-1} j y_j a_{k-j}) / a_0``."""
    def build(s):
        ac = s.c
        node = s._new(lambda k: VALUES["log"](ac[0]) if k == 0
                      else (ac[k] - convolution(node.scaled(k - 1), ac, k, 1, k - 1, divide=k)) / ac[0])
        return node
    return _unary("log", a, build)


def sqrt(a):
    """``y = sqrt a``: ``y_k = (a_k - sum_{j=1}^{k-1} y_j y_{k-j}) / (2 y_0)``, for ``a_0 > 0``."""
    def build(s):
        ac = s.c

        def rule(k):
            if k == 0:
                return VALUES["sqrt"](ac[0])
            y = node.c
            if not positive(y[0]):
                raise Undefined("sqrt at 0 has no derivative")
            return convolution(y, y, k, 1, k - 1, start=ac[k], subtract=True) / (2 * y[0])

        node = s._new(rule)
        return node
    return _unary("sqrt", a, build)


def _inverse(a: Series, name: str, weight: Series, sign: int) -> Series:
    """``y`` with ``w y' = sign a'`` (atan: ``w = 1 + a^2``; asin: ``w = sqrt(1 - a^2)``; acos: that ``w``
    and ``sign = -1``): ``y_k = (sign a_k - (1/k) sum_{j=1}^{k-1} j y_j w_{k-j}) / w_0``."""
    ac, wc = a.c, weight.c

    def rule(k):
        if k == 0:
            return VALUES[name](ac[0])
        if holds_zero(wc[0]):
            raise Undefined(f"{name} at an end of its domain has no derivative")
        top = ac[k] if sign > 0 else -ac[k]
        return (top - convolution(node.scaled(k - 1), wc, k, 1, k - 1, divide=k)) / wc[0]

    node = a._new(rule)
    return node


def atan(a):
    return _unary("atan", a, lambda s: _inverse(s, "atan", 1 + s * s, 1))


def asin(a):
    return _unary("asin", a, lambda s: _inverse(s, "asin", sqrt(1 - s * s), 1))


def acos(a):
    return _unary("acos", a, lambda s: _inverse(s, "acos", sqrt(1 - s * s), -1))


def atan2(a, b):
    """``y = atan2(a, b)``: ``w y' = b a' - a b'`` with ``w = a^2 + b^2``, so
    ``k w_0 y_k = sum_{j=1}^k j (a_j b_{k-j} - b_j a_{k-j}) - sum_{j=1}^{k-1} j y_j w_{k-j}``."""
    if not isinstance(a, Series) and not isinstance(b, Series):
        return VALUES["atan2"](interval(a), interval(b))
    graph = (a if isinstance(a, Series) else b).graph
    a, b = (v if isinstance(v, Series) else _constant(graph, interval(v)) for v in (a, b))
    ac, bc = a.c, b.c
    wc = (a * a + b * b).c

    def rule(k):
        if k == 0:
            return VALUES["atan2"](ac[0], bc[0])
        total = convolution(a.scaled(k), bc, k, 1, k)
        total = convolution(b.scaled(k), ac, k, 1, k, start=total, subtract=True)
        total = convolution(node.scaled(k - 1), wc, k, 1, k - 1, start=total, subtract=True)
        return total / (k * wc[0])

    node = Series(graph, rule)
    return node


def _constant(graph: SeriesGraph, value) -> Series:
    return Series(graph, lambda k: value if k == 0 else ZERO)


def fabs(a):
    """``|a|``: ``sign(a_0) a`` beyond the value, where ``a_0`` does not hold 0 (``abs`` is not smooth there)."""
    def build(s):
        ac = s.c

        def rule(k):
            if k == 0:
                return abs(ac[0])
            if holds_zero(ac[0]):
                raise Undefined("abs at 0 has no derivative")
            return ac[k] if positive(ac[0]) else -ac[k]

        return s._new(rule)
    return _unary("abs", a, build)


def _integer_power(a: Series, n: int):
    """``a^n`` by squarings and products (no division by ``a_0``, which may hold 0)."""
    if n < 0:
        return 1 / _integer_power(a, -n)
    if n == 0:
        return ONE
    result, square = None, a
    while True:
        if n & 1:
            result = square if result is None else result * square
        n >>= 1
        if not n:
            return result
        square = square * square


def _integral(value) -> int | None:
    """``value`` as an int when it is one (a thin interval too) of magnitude at most 2^16, else ``None``."""
    lo, hi = interval(value)._mpi_
    if lo != hi or lo in (libmp.finf, libmp.fninf, libmp.fnan):
        return None
    number = libmp.to_float(lo)
    if not number.is_integer() or abs(number) > 1 << 16 or libmp.from_int(int(number)) != lo:
        return None
    return int(number)


def power(base, exponent):
    """``base ** exponent``: an integral exponent by products (as Python, for any sign of the base); a
    constant real one ``c`` by ``y_k = ((c + 1) sum_{j=1}^k j a_j y_{k-j} - k sum_{j=1}^k a_j y_{k-j}) / (k a_0)``
    (from ``a y' = c a' y``) for ``a_0 > 0``; a variable exponent as ``exp(exponent log base)``."""
    if isinstance(exponent, Series):
        return exp(exponent * log(base))
    n = _integral(exponent)
    if n is not None:
        return interval(base) ** n if not isinstance(base, Series) else _integer_power(base, n)
    c = interval(exponent)
    if not isinstance(base, Series):
        return exp(c * log(interval(base)))
    ac = base.c

    def rule(k):
        if k == 0:
            if not positive(ac[0]):
                raise Undefined("a real power of an interval that is not positive")
            return IV.exp(c * IV.ln(ac[0]))
        y = node.c
        weighted = convolution(base.scaled(k), y, k, 1, k)
        plain = convolution(ac, y, k, 1, k)
        return ((c + 1) * weighted - k * plain) / (k * ac[0])

    node = base._new(rule)
    return node


def _arithmetic(a, b, forward: str, reflected: str):
    """``a op b`` with the series deciding (an mpmath interval does not know a :class:`Series`); two
    numbers as intervals, so that a division by an interval holding 0 is refused."""
    if isinstance(b, Series) and not isinstance(a, Series):
        return getattr(b, reflected)(a)
    if not isinstance(a, Series) and forward == "__truediv__" and holds_zero(interval(b)):
        raise Undefined("division by an interval holding 0")
    return getattr(a if isinstance(a, Series) else interval(a), forward)(b if isinstance(b, Series) else interval(b))


#: The functions of a trace's unary and binary operations.
UNARY: dict[str, Callable] = {"neg": lambda a: -a, "abs": fabs, "sin": sin, "cos": cos, "tan": tan, "exp": exp,
                              "log": log, "sqrt": sqrt, "atan": atan, "asin": asin, "acos": acos, "sinh": sinh,
                              "cosh": cosh, "tanh": tanh}
BINARY: dict[str, Callable] = {"add": lambda a, b: _arithmetic(a, b, "__add__", "__radd__"),
                               "sub": lambda a, b: _arithmetic(a, b, "__sub__", "__rsub__"),
                               "mul": lambda a, b: _arithmetic(a, b, "__mul__", "__rmul__"),
                               "div": lambda a, b: _arithmetic(a, b, "__truediv__", "__rtruediv__"),
                               "pow": power, "atan2": atan2}


class TracedField:
    """The vector field ``f(., u)`` of one input as a series graph: the trace of ``f``
    (:func:`symcontrol.lang.tracing.trace`) interpreted on :class:`Series`. The trace is the model's
    ``f`` itself (the tape the builder compiles); how it is evaluated is this module's own."""

    def __init__(self, tape: Trace, state_dim: int) -> None:
        self.graph = SeriesGraph()
        self.state = [self.graph.variable() for _ in range(state_dim)]
        constants = [interval(float(v)) for v in tape.constants]
        values: list = []
        for node in tape.nodes:
            if node.op == "x":
                values.append(self.state[node.arg])
            elif node.op == "const":
                values.append(constants[node.arg])
            elif node.op == "powi":
                values.append(power(values[node.args[0]], int(node.arg)))
            elif node.op in UNARY:
                values.append(UNARY[node.op](values[node.args[0]]))
            elif node.op in BINARY:
                values.append(BINARY[node.op](values[node.args[0]], values[node.args[1]]))
            else:
                raise Undefined(f"the certificate has no Taylor arithmetic for the operation {node.op!r}")
        self.outputs = [values[i] for i in tape.outputs]

    def _output(self, d: int, k: int):
        out = self.outputs[d]
        if isinstance(out, Series):
            return out.c[k]
        return out if k == 0 else ZERO

    def evaluate(self, x: list) -> list:
        """``f(X)`` over the box ``X`` (one interval per state)."""
        self.graph.reset()
        for variable, value in zip(self.state, x):
            variable.c.append(value)
        self.graph.advance()
        return [checked(self._output(d, 0), "f") for d in range(len(self.state))]

    def solution(self, x: list, order: int) -> list[list]:
        """Taylor coefficients ``0 .. order`` of the solutions of ``x' = f(x)`` from the box ``x``, per
        state (``x_{k+1} = f(x(t))_k / (k + 1)``): each holds that of every solution starting in ``x``."""
        self.graph.reset()
        for variable, value in zip(self.state, x):
            variable.c.append(value)
        for k in range(order):
            self.graph.advance()
            for d, variable in enumerate(self.state):
                variable.c.append(divide(checked(self._output(d, k), "a Taylor coefficient of f"), k + 1))
        return [variable.c for variable in self.state]
