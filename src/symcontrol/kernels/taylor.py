"""Compiled validated integration: Taylor series of ODE solutions in midpoint-radius arithmetic.

The argument is in :mod:`symcontrol.dynamics.taylor`; this module is the arithmetic. A tape
(:class:`~symcontrol.lang.interval.IntervalTape`, rewritten by
:func:`symcontrol.dynamics.taylor.taylor_tape` so that integer powers are products) is run in
*Taylor mode*: every node carries the Taylor coefficients of its value along the solution,
computed order by order from the recurrences of automatic differentiation (Moore, *Interval
Analysis*, 1966; Nedialkov, Jackson and Corliss, "Validated solutions of initial value problems
for ODEs", Appl. Math. Comput. 105, 1999, Section 4; Griewank and Walther, *Evaluating
Derivatives*, SIAM 2008, Table 13.2). The solution's own coefficients follow from
``x_[k+1] = f(x)_[k] / (k + 1)``.

Coefficients are balls ``<m, r> = [m - r, m + r]`` (Rump, "Fast and parallel interval
arithmetic", BIT 39, 1999): in round-to-nearest, ``fl(a op b)`` is within ``u |fl(a op b)|`` of
``a op b`` (``u = 2^-53``; plus ``2^-1074`` under gradual underflow), so

* ``<a, r> + <b, s> = <fl(a + b), (r + s + u |fl(a + b)|) F + TINY>``,
* ``<a, r> <b, s> = <fl(a b), (|a| s + r |b| + r s + u |fl(a b)|) F + TINY>``,

where the radius is a sum of nonnegative terms computed in floating point (at most five
roundings, each a factor ``1 + u`` at most), ``F = 1 + 2^-50 = 1 + 8u >= (1 + u)^5`` covers them and
``TINY = 2^-1000`` any underflow. Sums and products of two points are checked for exactness
(Knuth's TwoSum, Dekker's TwoProduct): an exact result keeps radius 0, so exact motions stay
points. Libm functions, and quotients by a ball, go through the outward-rounded intervals of
:mod:`symcontrol.kernels.intervals` and back.
"""

from __future__ import annotations

from symcontrol.kernels import startup  # numba's registries, loaded lean, before any kernel

import math

import numpy as np
from numba import njit

from symcontrol.kernels.enclosures import MAX_TRIES, enclose_step
from symcontrol.kernels.intervals import (
    ABS,
    ACOS,
    ADD,
    ASIN,
    ATAN,
    ATAN2,
    CONST,
    COS,
    COSH,
    DIV,
    EXP,
    INF,
    LOG,
    MUL,
    NAN,
    NEG,
    NO_REFCOUNT,
    POW,
    SIN,
    SINH,
    SQRT,
    SUB,
    TAN,
    TANH,
    X,
    atan2_discontinuous,
    exact_product,
    i_atan2,
    i_div,
    round_down,
    round_up,
    unary,
)

startup.invalidate_stale_cache(__file__, "intervals.py", "enclosures.py")

_JIT = dict(cache=True, nogil=True, error_model="numpy")
#: The recurrences are inlined into the loop over the tape: a call passing a dozen arrays cost
#: more than the arithmetic of most nodes.
INLINE_NO_REFCOUNT = dict(NO_REFCOUNT, inline="always")

U = 2.0**-53
FACTOR = 1.0 + 2.0**-50
TINY = 2.0**-1000
#: A pair's own step without an a-priori enclosure is halved this many times at most.
MAX_HALVINGS = 6


# -- balls -------------------------------------------------------------------------------------

@njit(**NO_REFCOUNT)
def b_add(am, ar, bm, br):
    if am == 0.0 and ar == 0.0:
        return bm, br
    if bm == 0.0 and br == 0.0:
        return am, ar
    if ar == 0.0 and br == 0.0:
        s = am + bm
        bb = s - am
        e = (am - (s - bb)) + (bm - bb)  # TwoSum: am + bm = s + e exactly
        return s, abs(e)
    s = am + bm
    return s, ((ar + br) + U * abs(s)) * FACTOR + TINY


@njit(**NO_REFCOUNT)
def b_sub(am, ar, bm, br):
    return b_add(am, ar, -bm, br)


@njit(**NO_REFCOUNT)
def b_mul(am, ar, bm, br):
    # A factor that is exactly 0 makes the product 0 (a stationary coordinate stays put), unless the
    # other factor is undefined (NaN: f is not defined there, and that must show).
    if ((am == 0.0 and ar == 0.0 and not (math.isnan(bm) or math.isnan(br)))
            or (bm == 0.0 and br == 0.0 and not (math.isnan(am) or math.isnan(ar)))):
        return 0.0, 0.0
    p = am * bm
    if ar == 0.0 and br == 0.0:
        if exact_product(am, bm, p):
            return p, 0.0
        return p, U * abs(p) * FACTOR + TINY
    return p, (((abs(am) * br + ar * abs(bm)) + ar * br) + U * abs(p)) * FACTOR + TINY


@njit(**NO_REFCOUNT)
def to_interval(m, r):
    if r == 0.0:
        return m, m
    return round_down(m - r), round_up(m + r)


@njit(**NO_REFCOUNT)
def to_ball(lo, hi):
    if not lo <= hi:
        return NAN, NAN
    if lo == hi:
        return lo, 0.0
    m = 0.5 * lo + 0.5 * hi
    return m, round_up(max(hi - m, m - lo))


@njit(**NO_REFCOUNT)
def b_div(am, ar, bm, br):
    if ar == 0.0 and br == 0.0 and bm != 0.0:
        q = am / bm
        if q == 0.0 and am == 0.0:
            return 0.0, 0.0
        if exact_product(q, bm, am):
            return q, 0.0
    a_lo, a_hi = to_interval(am, ar)
    b_lo, b_hi = to_interval(bm, br)
    lo, hi = i_div(a_lo, a_hi, b_lo, b_hi)
    return to_ball(lo, hi)


@njit(**NO_REFCOUNT)
def b_unary(code, m, r):
    lo, hi = to_interval(m, r)
    lo, hi = unary(code, lo, hi)
    return to_ball(lo, hi)


@njit(**NO_REFCOUNT)
def _sum(am, ar, ia, bm, br, ib, j0, j1, k, weighted):
    """``sum_{j=j0..j1} w_j A[ia, j] B[ib, k - j]`` with ``w_j = j`` (``weighted``) or 1, as a ball.

    One pass: the midpoint is the floating-point sum ``m`` of ``fl(w a_j b_{k-j})``; the radius
    bounds the balls' spread, ``R = sum w (|a| s + r |b| + r s)``, plus the rounding of the sum
    and its products, at most ``gamma_{L+2} sum w |a| |b|`` for ``L`` terms (Higham, *Accuracy
    and Stability of Numerical Algorithms*, 2002, Section 3.1; ``gamma_m = m u / (1 - m u)``).
    A sum whose products are all 0 keeps the radius ``R`` (0 for points)."""
    sm = 0.0
    spread = 0.0
    size = 0.0
    zero = True  # every term has a factor that is exactly the point 0
    for j in range(j0, j1 + 1):
        a = am[ia, j]
        ra = ar[ia, j]
        b = bm[ib, k - j]
        rb = br[ib, k - j]
        w = float(j) if weighted else 1.0
        sm += w * (a * b)
        spread += w * ((abs(a) * rb + ra * abs(b)) + ra * rb)
        size += w * (abs(a) * abs(b))
        zero = zero and ((a == 0.0 and ra == 0.0) or (b == 0.0 and rb == 0.0))
    # spread and size are sums of L nonnegative terms of a few roundings each, computed low by a
    # factor (1 + u)^(L + 4) at most: (1 + 2 gamma) with gamma = gamma_{L+6} covers them.
    terms = float(j1 - j0 + 7)
    gamma = terms * U / (1.0 - terms * U)
    if zero:
        return sm, spread * (1.0 + 2.0 * gamma)  # exact zeros: no rounding, no underflow
    return sm, (spread + gamma * size) * (1.0 + 2.0 * gamma) + TINY * terms


@njit(**NO_REFCOUNT)
def b_divk(am, ar, k):
    """``<am, ar> / k`` for a float ``k > 0``."""
    m = am / k
    if ar == 0.0 and (am == 0.0 or exact_product(m, k, am)):  # (a quotient that underflowed is not exact)
        return m, 0.0
    return m, (ar / k + U * abs(m)) * FACTOR + TINY


# -- Taylor mode ---------------------------------------------------------------------------------

@njit(**INLINE_NO_REFCOUNT)
def _node(i, k, codes, first, second, integer, constants, row, s_m, s_r, c_m, c_r, a_m, a_r):
    """Coefficient ``k`` of node ``i`` (and of its auxiliary series ``a``) from the lower ones."""
    code = codes[i]
    if code == CONST:
        c_m[i, k] = constants[row, integer[i]] if k == 0 else 0.0
        c_r[i, k] = 0.0
        return
    if code == X:
        c_m[i, k] = s_m[integer[i], k]
        c_r[i, k] = s_r[integer[i], k]
        return
    a = first[i]
    kf = float(k)
    if code == NEG:
        c_m[i, k] = -c_m[a, k]
        c_r[i, k] = c_r[a, k]
        return
    if code == ADD or code == SUB or code == MUL or code == DIV or code == ATAN2 or code == POW:
        b = second[i]
        if code == ADD:
            c_m[i, k], c_r[i, k] = b_add(c_m[a, k], c_r[a, k], c_m[b, k], c_r[b, k])
        elif code == SUB:
            c_m[i, k], c_r[i, k] = b_sub(c_m[a, k], c_r[a, k], c_m[b, k], c_r[b, k])
        elif code == MUL:
            if codes[a] == CONST:
                c_m[i, k], c_r[i, k] = b_mul(c_m[a, 0], 0.0, c_m[b, k], c_r[b, k])
            elif codes[b] == CONST:
                c_m[i, k], c_r[i, k] = b_mul(c_m[a, k], c_r[a, k], c_m[b, 0], 0.0)
            else:
                c_m[i, k], c_r[i, k] = _sum(c_m, c_r, a, c_m, c_r, b, 0, k, k, False)
        elif code == DIV:  # c b = a: c_k = (a_k - sum_{j=1..k} b_j c_{k-j}) / b_0
            if k == 0 or codes[b] == CONST:
                c_m[i, k], c_r[i, k] = b_div(c_m[a, k], c_r[a, k], c_m[b, 0], c_r[b, 0])
            else:
                tm, tr = _sum(c_m, c_r, b, c_m, c_r, i, 1, k, k, False)
                tm, tr = b_sub(c_m[a, k], c_r[a, k], tm, tr)
                c_m[i, k], c_r[i, k] = b_div(tm, tr, c_m[b, 0], c_r[b, 0])
        elif code == POW:  # a ** e, e constant (taylor_tape rewrites the others); needs a_0 > 0
            e = c_m[b, 0]
            if k == 0:
                lo, hi = to_interval(c_m[a, 0], c_r[a, 0])
                if not lo > 0.0:
                    c_m[i, 0] = c_r[i, 0] = NAN
                    return
                pm, pr = b_unary(LOG, c_m[a, 0], c_r[a, 0])
                pm, pr = b_mul(e, 0.0, pm, pr)
                c_m[i, 0], c_r[i, 0] = b_unary(EXP, pm, pr)
            else:  # k a_0 c_k = sum_{j=0..k-1} (e (k - j) - j) a_{k-j} c_j
                sm = 0.0
                sr = 0.0
                for j in range(k):
                    wm, wr = b_mul(e, 0.0, float(k - j), 0.0)
                    wm, wr = b_sub(wm, wr, float(j), 0.0)
                    pm, pr = b_mul(c_m[a, k - j], c_r[a, k - j], c_m[i, j], c_r[i, j])
                    pm, pr = b_mul(wm, wr, pm, pr)
                    sm, sr = b_add(sm, sr, pm, pr)
                dm, dr = b_mul(kf, 0.0, c_m[a, 0], c_r[a, 0])
                c_m[i, k], c_r[i, k] = b_div(sm, sr, dm, dr)
        else:  # atan2(y = a, x = b): c' (x^2 + y^2) = x y' - y x'; auxiliary d = x^2 + y^2
            d1m, d1r = _sum(c_m, c_r, a, c_m, c_r, a, 0, k, k, False)
            d2m, d2r = _sum(c_m, c_r, b, c_m, c_r, b, 0, k, k, False)
            a_m[i, k], a_r[i, k] = b_add(d1m, d1r, d2m, d2r)
            if k == 0:
                y_lo, y_hi = to_interval(c_m[a, 0], c_r[a, 0])
                x_lo, x_hi = to_interval(c_m[b, 0], c_r[b, 0])
                if atan2_discontinuous(y_lo, y_hi, x_lo, x_hi):
                    c_m[i, 0] = c_r[i, 0] = NAN  # on the branch cut f is not smooth
                else:
                    lo, hi = i_atan2(y_lo, y_hi, x_lo, x_hi)
                    c_m[i, 0], c_r[i, 0] = to_ball(lo, hi)
                return
            qm = 0.0  # q_{k-1} = sum_{j=0..k-1} (k - j) (x_j y_{k-j} - y_j x_{k-j})
            qr = 0.0
            for j in range(k):
                p1m, p1r = b_mul(c_m[b, j], c_r[b, j], c_m[a, k - j], c_r[a, k - j])
                p2m, p2r = b_mul(c_m[a, j], c_r[a, j], c_m[b, k - j], c_r[b, k - j])
                pm, pr = b_sub(p1m, p1r, p2m, p2r)
                pm, pr = b_mul(float(k - j), 0.0, pm, pr)
                qm, qr = b_add(qm, qr, pm, pr)
            tm, tr = _sum(c_m, c_r, i, a_m, a_r, i, 1, k - 1, k, True)
            tm, tr = b_sub(qm, qr, tm, tr)
            dm, dr = b_mul(kf, 0.0, a_m[i, 0], a_r[i, 0])
            c_m[i, k], c_r[i, k] = b_div(tm, tr, dm, dr)
        return
    # unary functions of a
    if k == 0:
        am, ar = c_m[a, 0], c_r[a, 0]
        c_m[i, 0], c_r[i, 0] = b_unary(code, am, ar)
        if code == SIN:
            a_m[i, 0], a_r[i, 0] = b_unary(COS, am, ar)
        elif code == COS:
            a_m[i, 0], a_r[i, 0] = b_unary(SIN, am, ar)
        elif code == SINH:
            a_m[i, 0], a_r[i, 0] = b_unary(COSH, am, ar)
        elif code == COSH:
            a_m[i, 0], a_r[i, 0] = b_unary(SINH, am, ar)
        elif code == TAN or code == TANH:  # w = 1 +- c^2
            wm, wr = b_mul(c_m[i, 0], c_r[i, 0], c_m[i, 0], c_r[i, 0])
            if code == TAN:
                a_m[i, 0], a_r[i, 0] = b_add(1.0, 0.0, wm, wr)
            else:
                a_m[i, 0], a_r[i, 0] = b_sub(1.0, 0.0, wm, wr)
        elif code == ATAN:  # d = 1 + a^2
            wm, wr = b_mul(am, ar, am, ar)
            a_m[i, 0], a_r[i, 0] = b_add(1.0, 0.0, wm, wr)
        elif code == ASIN or code == ACOS:  # d = sqrt(1 - a^2)
            wm, wr = b_mul(am, ar, am, ar)
            wm, wr = b_sub(1.0, 0.0, wm, wr)
            a_m[i, 0], a_r[i, 0] = b_unary(SQRT, wm, wr)
        elif code == ABS:
            lo, hi = to_interval(am, ar)
            a_r[i, 0] = 0.0
            a_m[i, 0] = 0.0 if lo <= 0.0 <= hi else (1.0 if lo > 0.0 else -1.0)  # 0: the kink
        return
    if code == ABS:
        sign = a_m[i, 0]
        if sign == 0.0:
            c_m[i, k] = c_r[i, k] = NAN  # no derivative at the kink
        else:
            c_m[i, k] = sign * c_m[a, k]
            c_r[i, k] = c_r[a, k]
        return
    if code == SIN or code == COS or code == SINH or code == COSH:
        # (sin a)' = a' cos a, (cos a)' = -a' sin a; the same without the sign for sinh, cosh
        sm, sr = _sum(c_m, c_r, a, a_m, a_r, i, 1, k, k, True)
        tm, tr = _sum(c_m, c_r, a, c_m, c_r, i, 1, k, k, True)
        sm, sr = b_divk(sm, sr, kf)
        tm, tr = b_divk(tm, tr, kf)
        sign = -1.0 if code == SIN or code == COS else 1.0
        if code == SIN or code == SINH:
            c_m[i, k], c_r[i, k] = sm, sr
            a_m[i, k], a_r[i, k] = sign * tm, tr
        else:
            a_m[i, k], a_r[i, k] = tm, tr
            c_m[i, k], c_r[i, k] = sign * sm, sr
        return
    if code == EXP:  # c' = a' c
        tm, tr = _sum(c_m, c_r, a, c_m, c_r, i, 1, k, k, True)
        c_m[i, k], c_r[i, k] = b_divk(tm, tr, kf)
        return
    if code == TAN or code == TANH:  # c' = a' w, w = 1 +- c^2
        tm, tr = _sum(c_m, c_r, a, a_m, a_r, i, 1, k, k, True)
        c_m[i, k], c_r[i, k] = b_divk(tm, tr, kf)
        wm, wr = _sum(c_m, c_r, i, c_m, c_r, i, 0, k, k, False)
        a_m[i, k] = wm if code == TAN else -wm
        a_r[i, k] = wr
        return
    if code == LOG:  # a c' = a': c_k = (a_k - (1/k) sum_{j=1..k-1} j c_j a_{k-j}) / a_0
        tm, tr = _sum(c_m, c_r, i, c_m, c_r, a, 1, k - 1, k, True)
        tm, tr = b_divk(tm, tr, kf)
        tm, tr = b_sub(c_m[a, k], c_r[a, k], tm, tr)
        c_m[i, k], c_r[i, k] = b_div(tm, tr, c_m[a, 0], c_r[a, 0])
        return
    if code == SQRT:  # c^2 = a: c_k = (a_k - sum_{j=1..k-1} c_j c_{k-j}) / (2 c_0)
        tm, tr = _sum(c_m, c_r, i, c_m, c_r, i, 1, k - 1, k, False)
        tm, tr = b_sub(c_m[a, k], c_r[a, k], tm, tr)
        dm, dr = b_mul(2.0, 0.0, c_m[i, 0], c_r[i, 0])
        c_m[i, k], c_r[i, k] = b_div(tm, tr, dm, dr)
        return
    if code == ATAN or code == ASIN or code == ACOS:
        # c' d = a' (acos: -a'), d = 1 + a^2 (atan) or sqrt(1 - a^2) (asin, acos)
        if code == ATAN:
            a_m[i, k], a_r[i, k] = _sum(c_m, c_r, a, c_m, c_r, a, 0, k, k, False)
        else:  # d^2 = 1 - a^2: d_k = -(sum_{j=0..k} a_j a_{k-j} + sum_{j=1..k-1} d_j d_{k-j}) / (2 d_0)
            gm, gr = _sum(c_m, c_r, a, c_m, c_r, a, 0, k, k, False)
            tm, tr = _sum(a_m, a_r, i, a_m, a_r, i, 1, k - 1, k, False)
            tm, tr = b_add(gm, gr, tm, tr)
            dm, dr = b_mul(2.0, 0.0, a_m[i, 0], a_r[i, 0])
            tm, tr = b_div(tm, tr, dm, dr)
            a_m[i, k], a_r[i, k] = -tm, tr
        tm, tr = _sum(c_m, c_r, i, a_m, a_r, i, 1, k - 1, k, True)
        tm, tr = b_divk(tm, tr, kf)
        if code == ACOS:
            tm, tr = b_add(c_m[a, k], c_r[a, k], tm, tr)
            tm = -tm
        else:
            tm, tr = b_sub(c_m[a, k], c_r[a, k], tm, tr)
        c_m[i, k], c_r[i, k] = b_div(tm, tr, a_m[i, 0], a_r[i, 0])
        return
    c_m[i, k] = c_r[i, k] = NAN  # no recurrence (taylor_tape refuses such tapes)


@njit(**NO_REFCOUNT)
def series(codes, first, second, integer, outputs, constants, row, order, s_m, s_r, c_m, c_r, a_m, a_r):
    """Taylor coefficients ``1 .. order`` of the solutions of ``x' = f(x)`` from the ball
    ``<s_m[:, 0], s_r[:, 0]>`` into ``s_m, s_r`` (n x (order + 1)): coefficient ``k`` encloses
    ``x^(k)(0) / k!`` for every start in the ball. ``c, a``: node and auxiliary scratch."""
    n = outputs.shape[0]
    for k in range(order):
        for i in range(codes.shape[0]):
            _node(i, k, codes, first, second, integer, constants, row, s_m, s_r, c_m, c_r, a_m, a_r)
        for d in range(n):
            o = outputs[d]
            if k == 0:  # x_[1] = f(x): no division
                s_m[d, 1], s_r[d, 1] = c_m[o, 0], c_r[o, 0]
            else:
                s_m[d, k + 1], s_r[d, k + 1] = b_divk(c_m[o, k], c_r[o, k], float(k + 1))


# -- the steps ----------------------------------------------------------------------------------

@njit(**NO_REFCOUNT)
def _remainder(codes, first, second, integer, outputs, columns, constants, row, x_lo, x_hi, h, order, scale,
               rem_m, rem_r, b_lo, b_hi, t_lo, t_hi, value_lo, value_hi, grad_lo, grad_hi, s_m, s_r, c_m, c_r,
               a_m, a_r):
    """The ball ``<rem_m, rem_r>`` holding the ``order``-th Taylor coefficient (times ``scale``) of the
    solutions through every point of an a-priori enclosure ``B`` (into ``b``) of the solutions from
    ``[x_lo, x_hi]`` over ``[0, h]``; ``False`` when there is none or it is not finite."""
    n = outputs.shape[0]
    if not enclose_step(codes, first, second, integer, outputs, columns, constants[row], x_lo, x_hi, h,
                        MAX_TRIES, b_lo, b_hi, t_lo, t_hi, value_lo, value_hi, grad_lo, grad_hi):
        return False
    for d in range(n):
        read = False
        for c in columns:
            read = read or c == d
        if not read:  # never reaches a node; enclose_step wrote the read coordinates only
            b_lo[d] = x_lo[d]
            b_hi[d] = x_hi[d]
        s_m[d, 0], s_r[d, 0] = to_ball(b_lo[d], b_hi[d])
    series(codes, first, second, integer, outputs, constants, row, order, s_m, s_r, c_m, c_r, a_m, a_r)
    for d in range(n):
        if not (-INF < s_m[d, order] < INF and s_r[d, order] < INF):
            return False
        rem_m[d] = scale * s_m[d, order]
        rem_r[d] = scale * s_r[d, order]
    return True


@njit(**NO_REFCOUNT)
def _advance(p, h, codes, first, second, integer, outputs, constants, row, order, rem_m, rem_r, cur_m, cur_r,
             tube_lo, tube_hi, s_m, s_r, c_m, c_r, a_m, a_r, want_tube):
    """One Taylor step of length ``h`` of pair ``p`` (the ball ``cur[p]``) with the remainder
    coefficient ``<rem_m, rem_r>``; the arc over the step joins the tube. ``False`` if not finite."""
    n = outputs.shape[0]
    half = 0.5 * h
    for d in range(n):
        s_m[d, 0] = cur_m[p, d]
        s_r[d, 0] = cur_r[p, d]
    series(codes, first, second, integer, outputs, constants, row, order - 1, s_m, s_r, c_m, c_r, a_m, a_r)
    good = True
    for d in range(n):
        # x(t + s) = sum_{k<p} x_[k](x(t)) s^k + x_[p](x(t*)) s^p, x(t*) in B, s in [0, h]
        end_m, end_r = rem_m[d], rem_r[d]
        for k in range(order - 1, -1, -1):
            end_m, end_r = b_mul(end_m, end_r, h, 0.0)
            end_m, end_r = b_add(end_m, end_r, s_m[d, k], s_r[d, k])
        if want_tube:
            arc_m, arc_r = rem_m[d], rem_r[d]
            for k in range(order - 1, -1, -1):
                arc_m, arc_r = b_mul(arc_m, arc_r, half, half)
                arc_m, arc_r = b_add(arc_m, arc_r, s_m[d, k], s_r[d, k])
            lo, hi = to_interval(arc_m, arc_r)
            if not lo >= tube_lo[p, d]:  # (a NaN end must spread, which min and max would not do)
                tube_lo[p, d] = lo
            if not hi <= tube_hi[p, d]:
                tube_hi[p, d] = hi
        good = good and -INF < end_m < INF and end_r < INF
        cur_m[p, d] = end_m
        cur_r[p, d] = end_r
    return good


@njit(**NO_REFCOUNT)
def _blocks_loop(begin, end, codes, first, second, integer, outputs, columns, constants, rows, starts, x_lo, x_hi,
                 tau, order, substeps, tolerance, scale, want_tube, out_lo, out_hi, tube_lo, tube_hi, cur_m, cur_r, alive,
                 box_lo, box_hi, b_lo, b_hi, t_lo, t_hi, rem_m, rem_r, value_lo, value_hi, grad_lo, grad_hi,
                 s_m, s_r, c_m, c_r, a_m, a_r):
    n = outputs.shape[0]
    for blk in range(begin, end):
        p0 = starts[blk]
        p1 = starts[blk + 1]
        row = rows[p0]
        for p in range(p0, p1):
            alive[p] = True
            for d in range(n):
                cur_m[p, d], cur_r[p, d] = to_ball(x_lo[p, d], x_hi[p, d])
                tube_lo[p, d] = x_lo[p, d]
                tube_hi[p, d] = x_hi[p, d]
        # Progress is counted in integers (units of the shortest step, tau / (substeps 2^MAX_HALVINGS)):
        # a float sum of steps of a tau that is not dyadic would not land on tau exactly.
        total = substeps << MAX_HALVINGS
        done = 0
        h = tau / substeps  # substeps is a power of 2: exact
        depth = 0
        while done < total:
            # One a-priori enclosure for the block: from the hull of its pairs' current boxes.
            any_alive = False
            for d in range(n):
                box_lo[d] = INF
                box_hi[d] = -INF
            for p in range(p0, p1):
                if alive[p]:
                    any_alive = True
                    for d in range(n):
                        lo, hi = to_interval(cur_m[p, d], cur_r[p, d])
                        if not lo >= box_lo[d]:  # (NaN spreads)
                            box_lo[d] = lo
                        if not hi <= box_hi[d]:
                            box_hi[d] = hi
            if not any_alive:
                break
            shared = _remainder(codes, first, second, integer, outputs, columns, constants, row, box_lo, box_hi, h,
                                order, scale, rem_m, rem_r, b_lo, b_hi, t_lo, t_hi, value_lo, value_hi, grad_lo,
                                grad_hi, s_m, s_r, c_m, c_r, a_m, a_r)
            if shared:
                # Step control: the remainder term may be at most tolerance * (1 + |B|).
                power = h**order
                for d in range(n):
                    if (abs(rem_m[d]) + rem_r[d]) * power > tolerance * (1.0 + max(abs(b_lo[d]), abs(b_hi[d]))):
                        shared = False
            if not shared and depth < MAX_HALVINGS:
                depth += 1
                h = 0.5 * h
                continue
            for p in range(p0, p1):
                if not alive[p]:
                    continue
                if shared:
                    alive[p] = _advance(p, h, codes, first, second, integer, outputs, constants, row, order,
                                        rem_m, rem_r, cur_m, cur_r, tube_lo, tube_hi, s_m, s_r, c_m, c_r, a_m, a_r, want_tube)
                    continue
                # No enclosure for the block even at the shortest step: this pair's own, over halved
                # steps where needed (the remainder then as it comes: sound, only wider).
                sub = 0  # in units of h / 2^MAX_HALVINGS
                step = h
                halvings = 0
                while alive[p] and sub < (1 << MAX_HALVINGS):
                    for d in range(n):
                        box_lo[d], box_hi[d] = to_interval(cur_m[p, d], cur_r[p, d])
                    if not _remainder(codes, first, second, integer, outputs, columns, constants, row, box_lo,
                                      box_hi, step, order, scale, rem_m, rem_r, b_lo, b_hi, t_lo, t_hi, value_lo,
                                      value_hi, grad_lo, grad_hi, s_m, s_r, c_m, c_r, a_m, a_r):
                        halvings += 1
                        step = 0.5 * step
                        alive[p] = halvings <= MAX_HALVINGS
                        continue
                    alive[p] = _advance(p, step, codes, first, second, integer, outputs, constants, row, order,
                                        rem_m, rem_r, cur_m, cur_r, tube_lo, tube_hi, s_m, s_r, c_m, c_r, a_m, a_r, want_tube)
                    sub += 1 << (MAX_HALVINGS - halvings)
            done += 1 << (MAX_HALVINGS - depth)
        for p in range(p0, p1):
            for d in range(n):
                if alive[p]:
                    out_lo[p, d], out_hi[p, d] = to_interval(cur_m[p, d], cur_r[p, d])
                else:
                    out_lo[p, d] = out_hi[p, d] = tube_lo[p, d] = tube_hi[p, d] = NAN


@njit(**_JIT)
def flows(begin, end, codes, first, second, integer, outputs, columns, constants, rows, starts, x_lo, x_hi, tau,
          order, substeps, tolerance, scale, want_tube, out_lo, out_hi, tube_lo, tube_hi):
    """Enclosures ``[out_lo, out_hi]`` of ``xi(tau)`` from the boxes ``[x_lo[p], x_hi[p]]``, and hulls
    ``[tube_lo, tube_hi]`` of the solutions over ``[0, tau]``, by ``substeps`` Taylor steps of order
    ``order`` (NaN where there is none), for the blocks ``begin .. end - 1``: block ``b`` is the
    pairs ``starts[b] .. starts[b + 1] - 1``, one input (``constants[rows[p]]``). Each step bounds
    the remainder over one a-priori enclosure of the block's pairs; steps start at
    ``tau / substeps`` and are halved (for the rest of the block's way) while the block has no
    enclosure or its remainder term exceeds ``tolerance (1 + |B|)``, :data:`MAX_HALVINGS` times at
    most; past that each pair takes its own enclosures. ``scale`` multiplies the remainder (1 but
    in a test); ``want_tube=False`` leaves the tubes at the start boxes (not computed)."""
    n = outputs.shape[0]
    size = codes.shape[0]
    cols = max(columns.shape[0], 1)
    width = order + 1
    P = x_lo.shape[0]
    _blocks_loop(begin, end, codes, first, second, integer, outputs, columns, constants, rows, starts, x_lo, x_hi,
                 tau, order, substeps, tolerance, scale, want_tube, out_lo, out_hi, tube_lo, tube_hi,
                 np.empty((P, n)), np.empty((P, n)), np.zeros(P, dtype=np.bool_),
                 np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n),
                 np.empty(n), np.empty(size), np.empty(size), np.zeros((size, cols)), np.zeros((size, cols)),
                 np.zeros((n, width)), np.zeros((n, width)), np.zeros((size, width)), np.zeros((size, width)),
                 np.zeros((size, width)), np.zeros((size, width)))
