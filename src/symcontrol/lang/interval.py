"""Interval arithmetic with outward rounding, and interval forward-mode differentiation of traces.

An interval ``[lower, upper]`` stands for every real number between its bounds;
:class:`Interval` holds numpy arrays of them, so one call treats many boxes at
once. Every operation returns an interval that contains the exact range of the
operation over its operands (the *inclusion property* of interval arithmetic,
Moore, Kearfott and Cloud, *Introduction to Interval Analysis*, SIAM 2009,
Theorem 5.1), in floating point:

* ``+ - * / sqrt`` are correctly rounded (IEEE 754), so the lower bound is pushed
  down and the upper bound up by one unit in the last place (ulp);
* libm's transcendental functions are not correctly rounded; their results are
  widened by four ulps (glibc documents errors of at most a few ulps);
* a push is ``x -/+ max(|x|, 2^-968) 2^-52``, which moves ``x`` by at least one ulp
  for every finite ``x``, zero and subnormals included, and never computes with a
  subnormal number (common CPUs take a slow path on those);
* a zero result is not pushed where an operation returns 0 only when the exact
  result is 0: sums and differences (exact near 0 under gradual underflow),
  products and quotients with a zero operand (an underflowing product or quotient
  is replaced by ``+-2^-1022`` first), ``sqrt``, and libm functions at their zeros
  (``exp``, which can underflow to 0, gets a positive upper bound). Zeros are
  common in gradients, and keeping them exact keeps the arithmetic fast and tight;
* periodic functions take their extrema into account (``sin`` over an interval
  holding ``pi/2 + 2 k pi`` reaches 1), tested with a slack that errs towards
  "holds one"; ``tan`` over an interval that may hold a pole is ``(-inf, inf)``,
  and so is a quotient by an interval holding 0.

Infinite bounds stand for unbounded sets of reals, so ``0 * [-inf, inf] = 0``.
A *domain error* -- ``log`` or ``sqrt`` of an interval reaching below 0, ``asin``
or ``acos`` outside ``[-1, 1]``, a non-integer power of a base reaching below 0 --
gives NaN bounds, and NaN spreads to everything computed from it: the caller
treats any NaN or infinite bound as "no bound". An interval is *valid* when
``lower <= upper`` (false for NaN).

Forward mode: :func:`jacobian` runs a :class:`~symcontrol.lang.tracing.Trace` on boxes
with interval values and interval gradients ``d/dx_k`` (chain rule on every node),
giving boxes that contain ``f`` and its Jacobian over each box. ``abs`` has the
derivative ``[-1, 1]`` on intervals holding 0 (Clarke's generalized gradient);
``atan2`` over a box that meets its branch cut gets an unbounded derivative.

The scalar kernels (:mod:`symcontrol.kernels.intervals`) are compiled by numba and
shared with the fused growth-bound kernels of :mod:`symcontrol.kernels.enclosures`,
so both run the same arithmetic.

Examples
--------
>>> import numpy as np
>>> x = Interval(np.array([-1.0, 0.5]), np.array([2.0, 1.0]))
>>> y = x * x + 1.0
>>> bool(np.all(y.lower <= [0.0, 1.25])) and bool(np.all(y.upper >= [5.0, 2.0]))
True
>>> apply("sin", Interval(0.0, 4.0)).upper.item()     # reaches the maximum at pi/2
1.0
>>> bool(np.isnan(apply("log", Interval(-1.0, 1.0)).lower))   # domain error
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symcontrol.core.errors import BoundError
from symcontrol.kernels.intervals import (
    ADD,
    NEG,
    OPCODES,
    _binary_array,
    _powi_array,
    _run_boxes,
    _unary_array,
)
from symcontrol.lang.tracing import BINARY, UNARY, Trace

__all__ = ["Interval", "IntervalTape", "apply", "powi", "evaluate", "jacobian", "OPCODES"]

@dataclass(frozen=True)
class IntervalTape:
    """A :class:`~symcontrol.lang.tracing.Trace` as arrays for the compiled kernels.

    Node ``i`` applies ``codes[i]`` (:data:`OPCODES`) to nodes ``first[i]`` and
    ``second[i]``; ``integer[i]`` is the coordinate of an ``x`` node, the slot of a
    ``const`` node or the exponent of ``powi``. For an ``x`` node ``second[i]`` is
    the position of its coordinate in ``columns``, the sorted coordinates ``f``
    reads: the Jacobian's other columns are zero.
    """

    codes: np.ndarray
    first: np.ndarray
    second: np.ndarray
    integer: np.ndarray
    outputs: np.ndarray
    columns: np.ndarray
    constants: np.ndarray

    @classmethod
    def from_trace(cls, trace: Trace) -> "IntervalTape":
        unknown = sorted({node.op for node in trace.nodes} - set(OPCODES))
        if unknown:
            raise BoundError(f"no interval extension for the operation(s) {unknown} of this f")
        needed = set(trace.outputs)
        for i in range(len(trace.nodes) - 1, -1, -1):
            if i in needed:
                needed.update(trace.nodes[i].args)
        columns = sorted({node.arg for i, node in enumerate(trace.nodes) if node.op == "x" and i in needed})
        position = {c: k for k, c in enumerate(columns)}
        size = len(trace.nodes)
        codes, first, second, integer = (np.zeros(size, dtype=np.int64) for _ in range(4))
        for i, node in enumerate(trace.nodes):
            codes[i] = OPCODES[node.op]
            integer[i] = node.arg
            if node.args:
                first[i] = node.args[0]
            if len(node.args) > 1:
                second[i] = node.args[1]
            if node.op == "x":
                second[i] = position.get(node.arg, 0)
        return cls(codes, first, second, integer, np.asarray(trace.outputs, dtype=np.int64),
                   np.asarray(columns, dtype=np.int64), np.asarray(trace.constants, dtype=float))


assert set(UNARY) | set(BINARY) | {"x", "const", "powi"} <= set(OPCODES), "an operation has no opcode"


# -- numpy-facing API ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Interval:
    """Arrays of intervals ``[lower, upper]`` (same shape; scalars are 0-d arrays).

    Arithmetic operators apply :func:`apply` elementwise (numbers count as point intervals).
    """

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lower, upper = np.broadcast_arrays(np.asarray(self.lower, dtype=float), np.asarray(self.upper, dtype=float))
        object.__setattr__(self, "lower", lower.copy())
        object.__setattr__(self, "upper", upper.copy())

    @classmethod
    def point(cls, value) -> "Interval":
        return cls(value, value)

    @property
    def shape(self) -> tuple[int, ...]:
        return self.lower.shape

    @property
    def valid(self) -> np.ndarray:
        """``lower <= upper`` (false where a bound is NaN)."""
        return self.lower <= self.upper

    @property
    def width(self) -> np.ndarray:
        return self.upper - self.lower

    def contains(self, values) -> np.ndarray:
        """Whether each value lies in its interval."""
        values = np.asarray(values, dtype=float)
        return (self.lower <= values) & (values <= self.upper)

    def __getitem__(self, index) -> "Interval":
        return Interval(self.lower[index], self.upper[index])

    def __neg__(self) -> "Interval":
        return apply("neg", self)

    def __add__(self, other) -> "Interval":
        return apply("add", self, other)

    def __radd__(self, other) -> "Interval":
        return apply("add", other, self)

    def __sub__(self, other) -> "Interval":
        return apply("sub", self, other)

    def __rsub__(self, other) -> "Interval":
        return apply("sub", other, self)

    def __mul__(self, other) -> "Interval":
        return apply("mul", self, other)

    def __rmul__(self, other) -> "Interval":
        return apply("mul", other, self)

    def __truediv__(self, other) -> "Interval":
        return apply("div", self, other)

    def __rtruediv__(self, other) -> "Interval":
        return apply("div", other, self)

    def __pow__(self, other) -> "Interval":
        if isinstance(other, (int, np.integer)) and not isinstance(other, bool):
            return powi(self, int(other))
        return apply("pow", self, other)

    def __repr__(self) -> str:
        return f"Interval(lower={self.lower!r}, upper={self.upper!r})"


def _as_interval(value) -> Interval:
    return value if isinstance(value, Interval) else Interval.point(value)


def apply(op: str, *operands) -> Interval:
    """The operation ``op`` (a name of :data:`symcontrol.lang.tracing.UNARY` or ``BINARY``) on intervals.

    Operands broadcast like numpy arrays; numbers count as point intervals.
    """
    code = OPCODES.get(op)
    if code is None or code < NEG:
        raise BoundError(f"unknown interval operation {op!r}; expected one of {sorted(set(UNARY) | set(BINARY))}")
    args = [_as_interval(v) for v in operands]
    expected = 1 if code < ADD else 2
    if len(args) != expected:
        raise BoundError(f"{op} takes {expected} operand(s), got {len(args)}")
    bounds = np.broadcast_arrays(*[b for a in args for b in (a.lower, a.upper)])
    shape = bounds[0].shape
    flat = [np.ascontiguousarray(b).reshape(-1) for b in bounds]
    out_lo = np.empty(flat[0].shape[0])
    out_hi = np.empty_like(out_lo)
    if expected == 1:
        _unary_array(code, flat[0], flat[1], out_lo, out_hi)
    else:
        _binary_array(code, flat[0], flat[1], flat[2], flat[3], out_lo, out_hi)
    return Interval(out_lo.reshape(shape), out_hi.reshape(shape))


def powi(base, exponent: int) -> Interval:
    """``base ** exponent`` for an integer exponent (the tracer's ``powi``)."""
    x = _as_interval(base)
    lo = np.ascontiguousarray(x.lower).reshape(-1)
    hi = np.ascontiguousarray(x.upper).reshape(-1)
    out_lo = np.empty_like(lo)
    out_hi = np.empty_like(hi)
    _powi_array(lo, hi, int(exponent), out_lo, out_hi)
    return Interval(out_lo.reshape(x.shape), out_hi.reshape(x.shape))


def _run(trace: Trace, lower, upper, with_gradient: bool):
    tape = IntervalTape.from_trace(trace)
    lower = np.atleast_2d(np.asarray(lower, dtype=float))
    upper = np.atleast_2d(np.asarray(upper, dtype=float))
    lower, upper = (np.ascontiguousarray(a) for a in np.broadcast_arrays(lower, upper))
    S, n_out, n_cols = lower.shape[0], len(tape.outputs), len(tape.columns)
    out_lo, out_hi = np.empty((S, n_out)), np.empty((S, n_out))
    jac_lo = np.zeros((S, n_out, n_cols if with_gradient else 0))
    jac_hi = np.zeros_like(jac_lo)
    _run_boxes(tape.codes, tape.first, tape.second, tape.integer, tape.outputs, tape.constants,
               lower, upper, with_gradient, out_lo, out_hi, jac_lo, jac_hi)
    return tape, Interval(out_lo, out_hi), jac_lo, jac_hi


def evaluate(trace: Trace, lower, upper) -> Interval:
    """Enclosure of ``f`` (the traced function) over each box ``[lower[s], upper[s]]``.

    Returns intervals of shape ``(S, n_out)``.
    """
    return _run(trace, lower, upper, False)[1]


def jacobian(trace: Trace, lower, upper) -> tuple[Interval, Interval]:
    """Enclosures of ``f`` and of its Jacobian over each box (interval forward mode).

    Returns ``(values, jacobian)`` with shapes ``(S, n_out)`` and ``(S, n_out, n)``;
    ``jacobian[s, i, k]`` contains ``d f_i / d x_k`` at every point of box ``s``.

    Examples
    --------
    >>> import math
    >>> from symcontrol.lang.tracing import trace
    >>> t = trace(lambda x, u: (x[0] * x[1], math.sin(x[0])), 2, [0.0])
    >>> values, jac = jacobian(t, [[1.0, 2.0]], [[1.0, 2.0]])
    >>> bool(jac[0, 0, 0].contains(2.0)) and bool(jac[0, 1, 0].contains(math.cos(1.0)))
    True
    """
    tape, values, jac_lo, jac_hi = _run(trace, lower, upper, True)
    S, n_out = values.shape
    n = np.asarray(lower).shape[-1]
    full_lo = np.zeros((S, n_out, n))
    full_hi = np.zeros((S, n_out, n))
    full_lo[:, :, tape.columns] = jac_lo
    full_hi[:, :, tape.columns] = jac_hi
    return values, Interval(full_lo, full_hi)
