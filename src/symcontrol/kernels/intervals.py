"""Compiled interval arithmetic: the scalar kernels behind :mod:`symcontrol.lang.interval`.

Outward-rounded operations on ``(lower, upper)`` pairs of floats, the tape
interpreter with interval forward-mode gradients, and array loops over them.
The rounding rules and their justification are in :mod:`symcontrol.lang.interval`;
:mod:`symcontrol.kernels.enclosures` builds the growth-bound kernels on these.
"""

from __future__ import annotations

from symcontrol.kernels import startup  # noqa: F401  (numba's registries, loaded lean, before any kernel)

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, nogil=True, error_model="numpy")


def _without_refcounts(options: dict) -> dict:
    """``options`` plus numba's private ``_nrt=False`` where this numba knows the option."""
    from numba.core.cpu import CPUTargetOptions  # lazy: numba's private options, read once at import

    return dict(options, _nrt=False) if hasattr(CPUTargetOptions, "_nrt") else options


#: For kernels that take arrays but allocate none: without numba's reference counting, a call no
#: longer costs an atomic update per array argument, which made up most of the run time of a tape.
NO_REFCOUNT = _without_refcounts(_JIT)
#: For the one-line rounding helpers: numba calls a compiled function through its own calling
#: convention and LLVM does not inline it, which cost more than the arithmetic. (Inlining the
#: larger helpers too doubled the first compilation, to 40 s, for no measurable speed.)
INLINE = dict(_JIT, inline="always")

#: Operation codes of compiled tapes (literal, so a change in :mod:`symcontrol.lang.tracing` cannot
#: silently renumber a compiled kernel).
OPCODES: dict[str, int] = {
    "x": 0, "const": 1, "powi": 2,
    "neg": 3, "abs": 4, "sin": 5, "cos": 6, "tan": 7, "exp": 8, "log": 9, "sqrt": 10, "atan": 11,
    "asin": 12, "acos": 13, "sinh": 14, "cosh": 15, "tanh": 16,
    "add": 17, "sub": 18, "mul": 19, "div": 20, "pow": 21, "atan2": 22,
}
X, CONST, POWI = 0, 1, 2
NEG, ABS, SIN, COS, TAN, EXP, LOG, SQRT, ATAN, ASIN, ACOS, SINH, COSH, TANH = range(3, 17)
ADD, SUB, MUL, DIV, POW, ATAN2 = range(17, 23)

ULP = 2.0**-52
#: Below this magnitude a push is 2^-1020, more than the ulp of any such number.
PUSH_FLOOR = 2.0**-968
#: Stand-in, of the right sign, for a nonzero product or quotient that underflowed to 0.
SMALLEST_NORMAL = 2.0**-1022
NAN = math.nan
INF = math.inf
PI = math.pi
HALF_PI = math.pi / 2
TWO_PI = 2 * math.pi
PI_UP = math.nextafter(math.pi, math.inf)  # the double above pi (math.pi is below it)
#: Beyond this magnitude the period of sin, cos and tan is not resolved: the full range is returned.
PERIODIC_LIMIT = 1e6
#: Slack, in periods, of the test "may [lo, hi] hold an extremum or a pole"; it exceeds the
#: rounding error of ``(x - phase) / period`` for every ``|x| <= PERIODIC_LIMIT``.
LATTICE_SLACK = 1e-9
#: Integer exponents up to this size are evaluated as integer powers (``pow`` included).
MAX_INTEGER_POWER = 64


# -- rounding ----------------------------------------------------------------------------------

@njit(**INLINE)
def round_down(x):
    """``x`` lowered by at least one ulp (for correctly rounded operations)."""
    return x - max(abs(x), PUSH_FLOOR) * ULP


@njit(**INLINE)
def round_up(x):
    """``x`` raised by at least one ulp."""
    return x + max(abs(x), PUSH_FLOOR) * ULP


@njit(**INLINE)
def widen_down(x):
    """``x`` lowered by at least four ulps (for libm functions)."""
    return x - max(abs(x), PUSH_FLOOR) * (4 * ULP)


@njit(**INLINE)
def widen_up(x):
    """``x`` raised by at least four ulps."""
    return x + max(abs(x), PUSH_FLOOR) * (4 * ULP)


@njit(**INLINE)
def down(x):
    """``round_down`` for a result that is 0 only when exactly 0 (see the module docstring)."""
    return x if x == 0.0 else round_down(x)


@njit(**INLINE)
def up(x):
    """``round_up`` for a result that is 0 only when exactly 0."""
    return x if x == 0.0 else round_up(x)


@njit(**INLINE)
def _widen_down_nonzero(x):
    return x if x == 0.0 else widen_down(x)


@njit(**INLINE)
def _widen_up_nonzero(x):
    return x if x == 0.0 else widen_up(x)


@njit(**INLINE)
def times(a, b):
    """``a * b``, exactly 0 only for a zero factor (bounds stand for reals, so ``0 * inf = 0``)."""
    if a == 0.0 or b == 0.0:
        return 0.0
    p = a * b
    if p == 0.0:
        return SMALLEST_NORMAL if (a > 0.0) == (b > 0.0) else -SMALLEST_NORMAL
    return p


@njit(**INLINE)
def exact_product(a, b, p):
    """Whether ``a * b == p`` exactly: Dekker's TwoProduct error is 0 (with Veltkamp's split into
    26-bit halves, exact for magnitudes kept away from overflow and underflow; outside them, and
    for a product that underflowed, ``False``). A zero factor: whether ``p`` is 0."""
    if a == 0.0 or b == 0.0:
        return p == 0.0
    if not (2.0**-900 < abs(a) < 2.0**500 and 2.0**-900 < abs(b) < 2.0**500 and abs(p) > 2.0**-900):
        return False
    c = 134217729.0 * a  # 2^27 + 1
    a1 = c - (c - a)
    a2 = a - a1
    c = 134217729.0 * b
    b1 = c - (c - b)
    b2 = b - b1
    return a2 * b2 - (((p - a1 * b1) - a2 * b1) - a1 * b2) == 0.0


@njit(**INLINE)
def _quotient(a, b):
    if a == 0.0:
        return 0.0
    q = a / b
    if q == 0.0:
        return SMALLEST_NORMAL if (a > 0.0) == (b > 0.0) else -SMALLEST_NORMAL
    return q


@njit(**_JIT)
def _may_hold_lattice_point(lo, hi, phase, period):
    """Whether some ``phase + k period`` (k integer) may lie in ``[lo, hi]``; errs towards yes."""
    first = (lo - phase) / period
    last = (hi - phase) / period
    return math.floor(last + LATTICE_SLACK) >= math.ceil(first - LATTICE_SLACK)


# -- unary operations ----------------------------------------------------------------------------

@njit(**_JIT)
def _monotone(value_lo, value_hi):
    """Enclosure of a libm result between two endpoint values (not ``exp``'s: it underflows)."""
    return _widen_down_nonzero(value_lo), _widen_up_nonzero(value_hi)


@njit(**_JIT)
def i_sin(lo, hi):
    if abs(lo) > PERIODIC_LIMIT or abs(hi) > PERIODIC_LIMIT or hi - lo >= TWO_PI:
        return -1.0, 1.0
    a = math.sin(lo)
    b = math.sin(hi)
    out_lo, out_hi = _monotone(min(a, b), max(a, b))
    if _may_hold_lattice_point(lo, hi, HALF_PI, TWO_PI):
        out_hi = 1.0
    if _may_hold_lattice_point(lo, hi, -HALF_PI, TWO_PI):
        out_lo = -1.0
    return max(out_lo, -1.0), min(out_hi, 1.0)


@njit(**_JIT)
def i_cos(lo, hi):
    if abs(lo) > PERIODIC_LIMIT or abs(hi) > PERIODIC_LIMIT or hi - lo >= TWO_PI:
        return -1.0, 1.0
    a = math.cos(lo)
    b = math.cos(hi)
    out_lo, out_hi = _monotone(min(a, b), max(a, b))
    if _may_hold_lattice_point(lo, hi, 0.0, TWO_PI):
        out_hi = 1.0
    if _may_hold_lattice_point(lo, hi, PI, TWO_PI):
        out_lo = -1.0
    return max(out_lo, -1.0), min(out_hi, 1.0)


@njit(**_JIT)
def i_tan(lo, hi):
    if (abs(lo) > PERIODIC_LIMIT or abs(hi) > PERIODIC_LIMIT or hi - lo >= PI
            or _may_hold_lattice_point(lo, hi, HALF_PI, PI)):
        return -INF, INF
    return _monotone(math.tan(lo), math.tan(hi))


@njit(**_JIT)
def i_sqrt(lo, hi):
    if lo < 0.0:
        return NAN, NAN
    return max(0.0, down(math.sqrt(lo))), up(math.sqrt(hi))


@njit(**_JIT)
def i_exp(lo, hi):
    high = math.exp(hi)
    return max(0.0, widen_down(math.exp(lo))), widen_up(high) if high > 0.0 else SMALLEST_NORMAL


@njit(**_JIT)
def i_log(lo, hi):
    if lo < 0.0:
        return NAN, NAN
    low = -INF if lo == 0.0 else _widen_down_nonzero(math.log(lo))
    return low, _widen_up_nonzero(math.log(hi))


@njit(**_JIT)
def i_cosh(lo, hi):
    a = math.cosh(lo)
    b = math.cosh(hi)
    if lo <= 0.0 <= hi:
        return 1.0, widen_up(max(a, b))
    out_lo, out_hi = _monotone(min(a, b), max(a, b))
    return max(1.0, out_lo), out_hi


@njit(**_JIT)
def unary(code, lo, hi):
    """``op([lo, hi])`` for the unary operation ``code``."""
    if not lo <= hi:
        return NAN, NAN
    if code == NEG:
        return -hi, -lo
    if code == ABS:
        if lo >= 0.0:
            return lo, hi
        if hi <= 0.0:
            return -hi, -lo
        return 0.0, max(-lo, hi)
    if code == SIN:
        return i_sin(lo, hi)
    if code == COS:
        return i_cos(lo, hi)
    if code == TAN:
        return i_tan(lo, hi)
    if code == EXP:
        return i_exp(lo, hi)
    if code == LOG:
        return i_log(lo, hi)
    if code == SQRT:
        return i_sqrt(lo, hi)
    if code == ATAN:
        return _monotone(math.atan(lo), math.atan(hi))
    if code == ASIN:
        if lo < -1.0 or hi > 1.0:
            return NAN, NAN
        return _monotone(math.asin(lo), math.asin(hi))
    if code == ACOS:
        if lo < -1.0 or hi > 1.0:
            return NAN, NAN
        out_lo, out_hi = _monotone(math.acos(hi), math.acos(lo))
        return max(0.0, out_lo), out_hi
    if code == SINH:
        return _monotone(math.sinh(lo), math.sinh(hi))
    if code == COSH:
        return i_cosh(lo, hi)
    if code == TANH:
        out_lo, out_hi = _monotone(math.tanh(lo), math.tanh(hi))
        return max(-1.0, out_lo), min(1.0, out_hi)
    return NAN, NAN


@njit(**_JIT)
def _pow_down(a, k):
    """A lower bound of ``a ** k`` for ``a >= 0`` and ``k >= 1`` (binary powering, products
    of nonnegative numbers rounded down: each stays below the exact one)."""
    result = 1.0
    base = a
    while True:
        if k & 1:
            result = max(0.0, down(times(result, base)))
        k >>= 1
        if k == 0:
            return result
        base = max(0.0, down(times(base, base)))


@njit(**_JIT)
def _pow_up(a, k):
    """An upper bound of ``a ** k`` for ``a >= 0`` and ``k >= 1``."""
    result = 1.0
    base = a
    while True:
        if k & 1:
            result = up(times(result, base))
        k >>= 1
        if k == 0:
            return result
        base = up(times(base, base))


@njit(**_JIT)
def i_powi(lo, hi, k):
    """``[lo, hi] ** k`` for an integer ``k`` (even powers of intervals holding 0 start at 0)."""
    if not lo <= hi:
        return NAN, NAN
    if k == 0:
        return 1.0, 1.0
    if k == 1:
        return lo, hi
    if k < 0:
        p_lo, p_hi = i_powi(lo, hi, -k)
        return i_div(1.0, 1.0, p_lo, p_hi)
    if k % 2 == 1:  # increasing
        low = _pow_down(lo, k) if lo >= 0.0 else -_pow_up(-lo, k)
        high = _pow_up(hi, k) if hi >= 0.0 else -_pow_down(-hi, k)
        return low, high
    if lo >= 0.0:
        return _pow_down(lo, k), _pow_up(hi, k)
    if hi <= 0.0:
        return _pow_down(-hi, k), _pow_up(-lo, k)
    return 0.0, _pow_up(max(-lo, hi), k)


# -- binary operations ---------------------------------------------------------------------------

@njit(**_JIT)
def i_add(alo, ahi, blo, bhi):
    if not (alo <= ahi and blo <= bhi):
        return NAN, NAN
    return down(alo + blo), up(ahi + bhi)


@njit(**_JIT)
def i_sub(alo, ahi, blo, bhi):
    if not (alo <= ahi and blo <= bhi):
        return NAN, NAN
    return down(alo - bhi), up(ahi - blo)


@njit(**_JIT)
def i_mul(alo, ahi, blo, bhi):
    if not (alo <= ahi and blo <= bhi):
        return NAN, NAN
    if (alo == 0.0 and ahi == 0.0) or (blo == 0.0 and bhi == 0.0):
        return 0.0, 0.0
    p1 = times(alo, blo)
    p2 = times(alo, bhi)
    p3 = times(ahi, blo)
    p4 = times(ahi, bhi)
    return down(min(min(p1, p2), min(p3, p4))), up(max(max(p1, p2), max(p3, p4)))


@njit(**_JIT)
def i_div(alo, ahi, blo, bhi):
    if not (alo <= ahi and blo <= bhi):
        return NAN, NAN
    if blo <= 0.0 <= bhi or abs(alo) == INF or abs(ahi) == INF or abs(blo) == INF or abs(bhi) == INF:
        return -INF, INF
    q1 = _quotient(alo, blo)
    q2 = _quotient(alo, bhi)
    q3 = _quotient(ahi, blo)
    q4 = _quotient(ahi, bhi)
    return down(min(min(q1, q2), min(q3, q4))), up(max(max(q1, q2), max(q3, q4)))


@njit(**_JIT)
def integer_exponent(blo, bhi):
    """The exponent as an integer when ``[blo, bhi]`` is one small integer, else a sentinel."""
    if blo == bhi and blo == math.floor(blo) and abs(blo) <= MAX_INTEGER_POWER:
        return int(blo)
    return MAX_INTEGER_POWER + 1


@njit(**_JIT)
def i_pow(alo, ahi, blo, bhi):
    if not (alo <= ahi and blo <= bhi):
        return NAN, NAN
    k = integer_exponent(blo, bhi)
    if k <= MAX_INTEGER_POWER:
        return i_powi(alo, ahi, k)
    if alo < 0.0:
        return NAN, NAN
    log_lo, log_hi = i_log(alo, ahi)
    p_lo, p_hi = i_mul(blo, bhi, log_lo, log_hi)
    return i_exp(p_lo, p_hi)


@njit(**_JIT)
def atan2_discontinuous(ylo, yhi, xlo, xhi):
    """Whether the box meets the origin or the cut ``y = 0, x < 0`` of atan2 (signed zeros
    put both -pi and pi on the cut)."""
    return ylo <= 0.0 <= yhi and xlo <= 0.0


@njit(**_JIT)
def i_atan2(ylo, yhi, xlo, xhi):
    if not (ylo <= yhi and xlo <= xhi):
        return NAN, NAN
    if atan2_discontinuous(ylo, yhi, xlo, xhi):
        return -PI_UP, PI_UP
    # Off the cut and the origin, the angle is continuous on the (convex) box, and its extremes
    # over a convex set that misses the origin lie at extreme points: the corners.
    a = math.atan2(ylo, xlo)
    b = math.atan2(ylo, xhi)
    c = math.atan2(yhi, xlo)
    d = math.atan2(yhi, xhi)
    out_lo, out_hi = _monotone(min(min(a, b), min(c, d)), max(max(a, b), max(c, d)))
    return max(-PI_UP, out_lo), min(PI_UP, out_hi)


@njit(**_JIT)
def binary(code, alo, ahi, blo, bhi):
    """``op([alo, ahi], [blo, bhi])`` for the binary operation ``code``."""
    if code == ADD:
        return i_add(alo, ahi, blo, bhi)
    if code == SUB:
        return i_sub(alo, ahi, blo, bhi)
    if code == MUL:
        return i_mul(alo, ahi, blo, bhi)
    if code == DIV:
        return i_div(alo, ahi, blo, bhi)
    if code == POW:
        return i_pow(alo, ahi, blo, bhi)
    if code == ATAN2:
        return i_atan2(alo, ahi, blo, bhi)
    return NAN, NAN


# -- derivatives ---------------------------------------------------------------------------------

@njit(**_JIT)
def unary_derivative(code, lo, hi, value_lo, value_hi):
    """Enclosure of ``op'`` over ``[lo, hi]``, given ``op([lo, hi]) = [value_lo, value_hi]``."""
    if code == NEG:
        return -1.0, -1.0
    if code == ABS:
        if lo >= 0.0:
            return 1.0, 1.0
        if hi <= 0.0:
            return -1.0, -1.0
        return -1.0, 1.0
    if code == SIN:
        return unary(COS, lo, hi)
    if code == COS:
        s_lo, s_hi = unary(SIN, lo, hi)
        return -s_hi, -s_lo
    if code == TAN:  # 1 + tan^2
        t_lo, t_hi = i_powi(value_lo, value_hi, 2)
        return i_add(1.0, 1.0, t_lo, t_hi)
    if code == EXP:
        return value_lo, value_hi
    if code == LOG:
        return i_div(1.0, 1.0, lo, hi)
    if code == SQRT:
        return i_div(0.5, 0.5, value_lo, value_hi)
    if code == ATAN:
        s_lo, s_hi = i_powi(lo, hi, 2)
        d_lo, d_hi = i_add(1.0, 1.0, s_lo, s_hi)
        return i_div(1.0, 1.0, d_lo, d_hi)
    if code == ASIN or code == ACOS:  # +-1 / sqrt(1 - x^2)
        s_lo, s_hi = i_powi(lo, hi, 2)
        d_lo, d_hi = i_sub(1.0, 1.0, s_lo, s_hi)
        r_lo, r_hi = i_sqrt(d_lo, d_hi)
        q_lo, q_hi = i_div(1.0, 1.0, r_lo, r_hi)
        if code == ACOS:
            return -q_hi, -q_lo
        return q_lo, q_hi
    if code == SINH:
        return i_cosh(lo, hi)
    if code == COSH:
        return unary(SINH, lo, hi)
    if code == TANH:  # 1 - tanh^2
        t_lo, t_hi = i_powi(value_lo, value_hi, 2)
        return i_sub(1.0, 1.0, t_lo, t_hi)
    return NAN, NAN


# -- tapes ---------------------------------------------------------------------------------------

@njit(**NO_REFCOUNT)
def _scale_gradient(grad_lo, grad_hi, target, source, d_lo, d_hi):
    """Row ``target`` = ``[d_lo, d_hi]`` times row ``source`` (exactly, for a factor of +-1)."""
    for k in range(grad_lo.shape[1]):
        if d_lo == d_hi == 1.0:
            grad_lo[target, k], grad_hi[target, k] = grad_lo[source, k], grad_hi[source, k]
        elif d_lo == d_hi == -1.0:
            grad_lo[target, k], grad_hi[target, k] = -grad_hi[source, k], -grad_lo[source, k]
        else:
            grad_lo[target, k], grad_hi[target, k] = i_mul(d_lo, d_hi, grad_lo[source, k], grad_hi[source, k])


@njit(**NO_REFCOUNT)
def _binary_gradient(code, i, a, b, has_a, has_b, value_lo, value_hi, grad_lo, grad_hi):
    """Gradient of node ``i = op(a, b)``; ``has_a``/``has_b``: whether the operand varies with x
    (a constant operand has gradient 0, which the common cases skip)."""
    alo, ahi, blo, bhi = value_lo[a], value_hi[a], value_lo[b], value_hi[b]
    zlo, zhi = value_lo[i], value_hi[i]
    atan2_jumps = code == ATAN2 and atan2_discontinuous(alo, ahi, blo, bhi)
    for k in range(grad_lo.shape[1]):
        da_lo, da_hi = (grad_lo[a, k], grad_hi[a, k]) if has_a else (0.0, 0.0)
        db_lo, db_hi = (grad_lo[b, k], grad_hi[b, k]) if has_b else (0.0, 0.0)
        if code == ADD:
            if not has_b:
                g = (da_lo, da_hi)
            elif not has_a:
                g = (db_lo, db_hi)
            else:
                g = i_add(da_lo, da_hi, db_lo, db_hi)
        elif code == SUB:
            if not has_b:
                g = (da_lo, da_hi)
            elif not has_a:
                g = (-db_hi, -db_lo)
            else:
                g = i_sub(da_lo, da_hi, db_lo, db_hi)
        elif code == MUL:
            if not has_b:
                g = i_mul(da_lo, da_hi, blo, bhi)
            elif not has_a:
                g = i_mul(alo, ahi, db_lo, db_hi)
            else:
                t1 = i_mul(da_lo, da_hi, blo, bhi)
                t2 = i_mul(alo, ahi, db_lo, db_hi)
                g = i_add(t1[0], t1[1], t2[0], t2[1])
        elif code == DIV:
            if not has_b:
                g = i_div(da_lo, da_hi, blo, bhi)
            else:  # (da - z db) / b
                t = i_mul(zlo, zhi, db_lo, db_hi)
                num = i_sub(da_lo, da_hi, t[0], t[1])
                g = i_div(num[0], num[1], blo, bhi)
        elif code == POW:
            kk = integer_exponent(blo, bhi)
            if kk <= MAX_INTEGER_POWER and not has_b:  # k a^(k-1) da
                p = i_powi(alo, ahi, kk - 1) if kk != 0 else (0.0, 0.0)
                t = i_mul(float(kk), float(kk), p[0], p[1])
                g = i_mul(t[0], t[1], da_lo, da_hi)
            else:  # z (db log a + b da / a)
                lg = i_log(alo, ahi)
                t1 = i_mul(db_lo, db_hi, lg[0], lg[1])
                q = i_div(da_lo, da_hi, alo, ahi)
                t2 = i_mul(blo, bhi, q[0], q[1])
                s = i_add(t1[0], t1[1], t2[0], t2[1])
                g = i_mul(zlo, zhi, s[0], s[1])
        elif atan2_jumps:  # atan2 is discontinuous on this box: no derivative bound
            g = (-INF, INF)
        else:  # atan2(y=a, x=b): (x dy - y dx) / (x^2 + y^2)
            t1 = i_mul(blo, bhi, da_lo, da_hi)
            t2 = i_mul(alo, ahi, db_lo, db_hi)
            num = i_sub(t1[0], t1[1], t2[0], t2[1])
            sx = i_powi(blo, bhi, 2)
            sy = i_powi(alo, ahi, 2)
            den = i_add(sx[0], sx[1], sy[0], sy[1])
            g = i_div(num[0], num[1], den[0], den[1])
        grad_lo[i, k] = g[0]
        grad_hi[i, k] = g[1]


@njit(**NO_REFCOUNT)
def run_tape(codes, first, second, integer, constants, box_lo, box_hi,
             value_lo, value_hi, with_gradient, grad_lo, grad_hi):
    """Run a tape on one box: node ``i``'s value into ``value_lo[i], value_hi[i]`` and, with
    ``with_gradient``, its gradient over the read coordinates into ``grad_lo[i], grad_hi[i]``.

    Arrays of :class:`IntervalTape`; the gradient of a constant node is never written nor read.
    """
    for i in range(codes.shape[0]):
        code = codes[i]
        if code == CONST:
            value_lo[i] = value_hi[i] = constants[integer[i]]
            continue
        if code == X:
            value_lo[i] = box_lo[integer[i]]
            value_hi[i] = box_hi[integer[i]]
            if with_gradient:
                for k in range(grad_lo.shape[1]):
                    grad_lo[i, k] = grad_hi[i, k] = 0.0
                grad_lo[i, second[i]] = grad_hi[i, second[i]] = 1.0
            continue
        a = first[i]
        if code == POWI:
            value_lo[i], value_hi[i] = i_powi(value_lo[a], value_hi[a], integer[i])
            if with_gradient:
                k = integer[i]
                if k == 0:
                    for c in range(grad_lo.shape[1]):
                        grad_lo[i, c] = grad_hi[i, c] = 0.0
                else:
                    p_lo, p_hi = i_powi(value_lo[a], value_hi[a], k - 1)
                    d_lo, d_hi = i_mul(float(k), float(k), p_lo, p_hi)
                    _scale_gradient(grad_lo, grad_hi, i, a, d_lo, d_hi)
        elif code < ADD:
            value_lo[i], value_hi[i] = unary(code, value_lo[a], value_hi[a])
            if with_gradient:
                d_lo, d_hi = unary_derivative(code, value_lo[a], value_hi[a], value_lo[i], value_hi[i])
                _scale_gradient(grad_lo, grad_hi, i, a, d_lo, d_hi)
        else:
            b = second[i]
            value_lo[i], value_hi[i] = binary(code, value_lo[a], value_hi[a], value_lo[b], value_hi[b])
            if with_gradient:
                _binary_gradient(code, i, a, b, codes[a] != CONST, codes[b] != CONST,
                                 value_lo, value_hi, grad_lo, grad_hi)


@njit(**_JIT)
def _unary_array(code, lo, hi, out_lo, out_hi):
    for i in range(lo.shape[0]):
        out_lo[i], out_hi[i] = unary(code, lo[i], hi[i])


@njit(**_JIT)
def _binary_array(code, alo, ahi, blo, bhi, out_lo, out_hi):
    for i in range(alo.shape[0]):
        out_lo[i], out_hi[i] = binary(code, alo[i], ahi[i], blo[i], bhi[i])


@njit(**_JIT)
def _powi_array(lo, hi, k, out_lo, out_hi):
    for i in range(lo.shape[0]):
        out_lo[i], out_hi[i] = i_powi(lo[i], hi[i], k)



@njit(**NO_REFCOUNT)
def _run_boxes_loop(codes, first, second, integer, outputs, constants, lower, upper, with_gradient,
                    out_lo, out_hi, jac_lo, jac_hi, box_lo, box_hi, value_lo, value_hi, grad_lo, grad_hi):
    for s in range(lower.shape[0]):
        for d in range(lower.shape[1]):
            box_lo[d] = lower[s, d]
            box_hi[d] = upper[s, d]
        run_tape(codes, first, second, integer, constants, box_lo, box_hi,
                 value_lo, value_hi, with_gradient, grad_lo, grad_hi)
        for d in range(outputs.shape[0]):
            node = outputs[d]
            out_lo[s, d] = value_lo[node]
            out_hi[s, d] = value_hi[node]
            if with_gradient and codes[node] != CONST:
                for k in range(jac_lo.shape[2]):
                    jac_lo[s, d, k] = grad_lo[node, k]
                    jac_hi[s, d, k] = grad_hi[node, k]


@njit(**_JIT)
def _run_boxes(codes, first, second, integer, outputs, constants, lower, upper, with_gradient,
               out_lo, out_hi, jac_lo, jac_hi):
    size = codes.shape[0]
    n_cols = max(jac_lo.shape[2], 1)
    _run_boxes_loop(codes, first, second, integer, outputs, constants, lower, upper, with_gradient,
                    out_lo, out_hi, jac_lo, jac_hi, np.empty(lower.shape[1]), np.empty(lower.shape[1]),
                    np.empty(size), np.empty(size), np.zeros((size, n_cols)), np.zeros((size, n_cols)))
