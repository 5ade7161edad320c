"""Intervals of the certificate: mpmath intervals at 60 digits, and the elementary functions on them.

The certificate (:mod:`symcontrol.app.certify`) shares no code with the integrators that build
models (``symcontrol.kernels``, ``symcontrol.dynamics``, ``symcontrol.lang.interval``). Its numbers
are mpmath intervals at :data:`DIGITS` decimal digits, in :data:`IV`: a context of its own of the
class of ``mpmath.iv`` (setting ``iv.dps = 60`` on ``mpmath.iv`` itself would change the precision of
every other user of it in the process). Every operation rounds outward, so a result holds every
real value the operation takes on its arguments; a function where it is not defined (``log`` of an
interval reaching 0, a pole of ``tan``, ``atan2`` at its cut) raises :class:`Undefined` rather than
answer with an unbounded interval.

Sums of products, the inner loop of every Taylor recurrence, run on mpmath's raw intervals
(:func:`convolution`: the ``libmpi`` functions under ``mpmath.iv``, with its outward rounding)
to skip the conversions of each operation on interval objects.

Examples
--------
>>> x = interval((0.5, 0.75))
>>> lo, hi = outward(VALUES["atan"](x))
>>> lo <= 0.4636476090008061 and 0.6435011087932844 <= hi
True
"""

from __future__ import annotations

from typing import Callable

from mpmath import libmp
from mpmath.ctx_iv import MPIntervalContext

__all__ = ["DIGITS", "IV", "ZERO", "ONE", "Undefined", "interval", "lower", "upper", "subset", "hull", "outward",
           "width", "magnitude", "holds_zero", "positive", "checked", "convolution", "scale", "divide", "add", "sub", "mul", "horner", "VALUES"]

#: Decimal digits of the certificate's interval arithmetic.
DIGITS = 60

IV = MPIntervalContext()
IV.dps = DIGITS
ZERO = IV.mpf(0)
ONE = IV.mpf(1)


class Undefined(ArithmeticError):
    """A value or Taylor coefficient does not exist on the interval it is asked for (a division by an
    interval holding 0, ``log`` of one that is not positive, ``abs`` at 0, a pole of ``tan``, ...)."""


# -- intervals --------------------------------------------------------------------------------------

def interval(value) -> "IV.mpf":
    """``value`` as an interval: a float or int exactly, a pair ``(lo, hi)`` as its hull, an interval
    as it is."""
    if isinstance(value, IV.mpf):
        return value
    if isinstance(value, (tuple, list)):
        lo, hi = (interval(v) for v in value)
        return IV.make_mpf((lower(lo), upper(hi)))
    if hasattr(value, "_mpi_"):                  # an interval of another context (mpmath.iv)
        return IV.make_mpf(value._mpi_)
    if isinstance(value, float) or hasattr(value, "_mpf_"):
        return IV.mpf(value)                     # exact: a float is a binary fraction
    return IV.mpf(int(value)) if float(value).is_integer() else IV.mpf(float(value))


def lower(x) -> tuple:
    """The lower end of ``x`` (mpmath's raw number)."""
    return x._mpi_[0]


def upper(x) -> tuple:
    """The upper end of ``x`` (mpmath's raw number)."""
    return x._mpi_[1]


def finite(x) -> bool:
    lo, hi = x._mpi_
    return lo not in (libmp.finf, libmp.fninf, libmp.fnan) and hi not in (libmp.finf, libmp.fninf, libmp.fnan)


def checked(x, what: str):
    if not finite(x):
        raise Undefined(f"{what} is unbounded here")
    return x


def holds_zero(x) -> bool:
    lo, hi = x._mpi_
    return libmp.mpf_le(lo, libmp.fzero) and libmp.mpf_ge(hi, libmp.fzero)


def positive(x) -> bool:
    return libmp.mpf_gt(lower(x), libmp.fzero)


def subset(inner, outer) -> bool:
    """``inner`` lies in ``outer`` (closed intervals)."""
    return libmp.mpf_le(lower(outer), lower(inner)) and libmp.mpf_le(upper(inner), upper(outer))


def hull(a, b):
    """The smallest interval holding ``a`` and ``b``."""
    lo = lower(a) if libmp.mpf_le(lower(a), lower(b)) else lower(b)
    hi = upper(a) if libmp.mpf_ge(upper(a), upper(b)) else upper(b)
    return IV.make_mpf((lo, hi))


def outward(x) -> tuple[float, float]:
    """``x`` as floats rounded outward (the floats hold the interval)."""
    return libmp.to_float(lower(x), rnd=libmp.round_floor), libmp.to_float(upper(x), rnd=libmp.round_ceiling)


def width(x) -> float:
    """An upper bound of ``hi - lo``, as a float."""
    return libmp.to_float(libmp.mpf_sub(upper(x), lower(x), 53, libmp.round_ceiling), rnd=libmp.round_ceiling)


def magnitude(x) -> float:
    """An upper bound of ``max |x|``, as a float."""
    return libmp.to_float(upper(abs(x)), rnd=libmp.round_ceiling)


_PREC = IV.prec
_MUL, _ADD, _SUB, _DIV = libmp.mpi_mul, libmp.mpi_add, libmp.mpi_sub, libmp.mpi_div
#: Small integers as raw thin intervals (the weights ``j`` of the recurrences).
_INTEGERS = [(libmp.from_int(j), libmp.from_int(j)) for j in range(256)]


def _integer(j: int) -> tuple:
    return _INTEGERS[j] if 0 <= j < len(_INTEGERS) else (libmp.from_int(j), libmp.from_int(j))


def convolution(a: list, b: list, k: int, first: int, last: int, *, start=None, subtract: bool = False,
                divide: int = 1):
    """``(start ± sum_{j=first}^{last} a_j b_{k-j}) / divide`` as an interval (``start`` 0 when ``None``,
    ``-`` with ``subtract``): accumulated on raw intervals, rounding outward."""
    total = (libmp.fzero, libmp.fzero) if start is None else start._mpi_
    combine = _SUB if subtract else _ADD
    for j in range(first, last + 1):
        total = combine(total, _MUL(a[j]._mpi_, b[k - j]._mpi_, _PREC), _PREC)
    if divide != 1:
        total = _DIV(total, _integer(divide), _PREC)
    return IV.make_mpf(total)


def scale(x, j: int):
    """``j x`` for an integer ``j``."""
    return IV.make_mpf(_MUL(x._mpi_, _integer(j), _PREC))


def divide(x, j: int):
    """``x / j`` for an integer ``j != 0``."""
    return IV.make_mpf(_DIV(x._mpi_, _integer(j), _PREC))


# The operations of the inner loops on two intervals, without the conversions of mpmath's operators.
def add(x, y):
    return IV.make_mpf(_ADD(x._mpi_, y._mpi_, _PREC))


def sub(x, y):
    return IV.make_mpf(_SUB(x._mpi_, y._mpi_, _PREC))


def mul(x, y):
    return IV.make_mpf(_MUL(x._mpi_, y._mpi_, _PREC))


def horner(coefficients: list, h):
    """``sum_k c_k h^k`` by Horner's rule."""
    total = coefficients[-1]._mpi_
    step = h._mpi_
    for c in reversed(coefficients[:-1]):
        total = _ADD(_MUL(total, step, _PREC), c._mpi_, _PREC)
    return IV.make_mpf(total)


# -- elementary functions of intervals ----------------------------------------------------------------

def _at(x, end: int):
    """The thin interval at one end of ``x`` (0: lower, 1: upper)."""
    v = x._mpi_[end]
    return IV.make_mpf((v, v))


def _monotone(function: Callable, x, increasing: bool = True):
    """``function`` over ``x`` for a monotone ``function``, from its enclosures at the two ends (tighter
    than an interval evaluation of a formula in which ``x`` occurs twice)."""
    a, b = function(_at(x, 0)), function(_at(x, 1))
    if not increasing:
        a, b = b, a
    return IV.make_mpf((lower(a), upper(b)))


def _root_of_one_minus_square(v):
    """``sqrt(1 - v^2)`` for a thin ``v`` in [-1, 1] (a rounding below 0 is the 0 it stands for)."""
    r = ONE - v * v
    return IV.make_mpf((libmp.fzero, upper(IV.sqrt(IV.make_mpf((libmp.fzero, upper(r))))))) \
        if libmp.mpf_lt(lower(r), libmp.fzero) else IV.sqrt(r)


def _unit(x, name: str) -> None:
    if libmp.mpf_lt(lower(x), libmp.fnone) or libmp.mpf_gt(upper(x), libmp.fone):
        raise Undefined(f"{name} of an interval reaching outside [-1, 1]")


def _sinh_thin(v):
    e = IV.exp(v)
    return (e - 1 / e) / 2


def _cosh_thin(v):
    e = IV.exp(v)
    return (e + 1 / e) / 2


def _tanh_thin(v):
    e = IV.exp(2 * v) if libmp.mpf_le(lower(v), libmp.fzero) else IV.exp(-2 * v)
    t = (1 - e) / (1 + e)                   # tanh(|v|) from e^{-2|v|}, which cannot overflow
    return t if libmp.mpf_gt(lower(v), libmp.fzero) else -t


def _v_log(x):
    if not positive(x):
        raise Undefined("log of an interval that is not positive")
    return IV.ln(x)


def _v_sqrt(x):
    if libmp.mpf_lt(lower(x), libmp.fzero):
        raise Undefined("sqrt of an interval reaching below 0")
    return IV.sqrt(x)


def _atan2(y, x):
    """``IV.atan2``, widened by 2^-(prec - 16) relative (and as much absolute): mpmath's interval
    atan2 is not rounded outward (found against mpmath.atan2 at 90 digits, off in the last digit)."""
    value = IV.atan2(y, x)
    eps = IV.mpf(2) ** (16 - IV.prec)
    band = IV.make_mpf((libmp.mpf_neg(upper(eps)), upper(eps)))
    return value + (abs(value) + 1) * band


def _v_asin(x):
    _unit(x, "asin")
    return _monotone(lambda v: _atan2(v, _root_of_one_minus_square(v)), x)


def _v_acos(x):
    _unit(x, "acos")
    return _monotone(lambda v: _atan2(_root_of_one_minus_square(v), v), x, increasing=False)


def _v_cosh(x):
    if holds_zero(x):
        top = hull(_cosh_thin(_at(x, 0)), _cosh_thin(_at(x, 1)))
        return IV.make_mpf((libmp.fone, upper(top)))
    return _monotone(_cosh_thin, x, increasing=positive(x))


def _v_atan2(y, x):
    if holds_zero(y) and not positive(x):
        raise Undefined("atan2 on an interval touching its cut (y = 0, x <= 0) or the origin")
    return _atan2(y, x)


#: Value of each function on an interval.
VALUES: dict[str, Callable] = {
    "sin": IV.sin, "cos": IV.cos, "tan": lambda x: checked(IV.tan(x), "tan (a pole)"), "exp": IV.exp,
    "log": _v_log, "sqrt": _v_sqrt, "atan": lambda x: IV.make_mpf(libmp.mpi_atan(x._mpi_, IV.prec)),
    "asin": _v_asin, "acos": _v_acos, "sinh": lambda x: _monotone(_sinh_thin, x), "cosh": _v_cosh,
    "tanh": lambda x: _monotone(_tanh_thin, x), "abs": abs, "atan2": _v_atan2,
}


