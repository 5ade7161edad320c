"""Compiled a-priori enclosures, Metzler bounds and matrix exponentials for :mod:`symcontrol.dynamics.jacobian`.

The soundness argument (Picard-Lindelof / Lohner enclosures, the mean value
theorem, Kamke-Muller comparison, rounded-up exponentials) is in
:mod:`symcontrol.dynamics.jacobian`; the interval arithmetic is :mod:`symcontrol.kernels.intervals`.
"""

from __future__ import annotations

from symcontrol.kernels import startup  # numba's registries, loaded lean, before any kernel

import math

import numpy as np
from numba import njit

from symcontrol.kernels.intervals import (
    CONST,
    INF,
    INLINE,
    NAN,
    NO_REFCOUNT,
    ULP,
    down,
    round_down,
    round_up,
    run_tape,
    times,
    up,
    widen_up,
)

startup.invalidate_stale_cache(__file__, "intervals.py")


_JIT = dict(cache=True, nogil=True, error_model="numpy")

#: Epsilon-inflation of an enclosure candidate, relative to its growth over the initial box.
INFLATION = 0.3
#: Absolute part of the inflation, relative to the magnitude of the bounds.
ABSOLUTE_INFLATION = 1e-9
#: Enclosure candidates tried per substep.
MAX_TRIES = 8
#: Substeps of [0, tau] tried at most (1, 2, 4, ...) before a box is given no bound.
MAX_SUBSTEPS = 16
#: Passes of ``B <- B cap (X0 + [0, tau] F(B))`` after an enclosure is found (each one sound).
CONTRACTIONS = 1
#: Taylor terms of the exponential at most (the remainder is bounded and added either way).
MAX_TERMS = 40
#: A Taylor sum stops once its remainder is below this fraction of the sum.
NEGLIGIBLE = 2.0**-60
#: Bounds the absolute rounding error of one operation under gradual underflow (2^-1075), generously.
UNDERFLOW_STEP = 2.0**-1000
#: Squarings at most; beyond ``||N tau|| > 2^MAX_SQUARINGS`` there is no bound.
MAX_SQUARINGS = 64


# -- compiled kernels ----------------------------------------------------------------------------

@njit(**INLINE)
def _drift(x_lo, x_hi, f_lo, f_hi, tau):
    """``[x_lo, x_hi] + [0, tau] [f_lo, f_hi]``, outward (NaN unless ``f`` is finite)."""
    if not (-INF < f_lo <= f_hi < INF):
        return NAN, NAN
    step_lo = round_down(tau * f_lo) if f_lo < 0.0 else 0.0
    step_hi = round_up(tau * f_hi) if f_hi > 0.0 else 0.0
    lo = x_lo if step_lo == 0.0 else round_down(x_lo + step_lo)
    hi = x_hi if step_hi == 0.0 else round_up(x_hi + step_hi)
    return lo, hi


@njit(**NO_REFCOUNT)
def enclose_step(codes, first, second, integer, outputs, columns, constants, x_lo, x_hi, h, max_tries,
                  b_lo, b_hi, t_lo, t_hi, value_lo, value_hi, grad_lo, grad_hi):
    """One a-priori enclosure (read coordinates) of the trajectories from ``[x_lo, x_hi]`` over
    ``[0, h]`` into ``b_lo, b_hi``; ``False`` when no candidate passed. ``t_lo, t_hi``: scratch."""
    run_tape(codes, first, second, integer, constants, x_lo, x_hi, value_lo, value_hi, False, grad_lo, grad_hi)
    for c in columns:
        b_lo[c], b_hi[c] = _drift(x_lo[c], x_hi[c], value_lo[outputs[c]], value_hi[outputs[c]], h)
        if not b_lo[c] <= b_hi[c]:
            return False
    for _ in range(max_tries):
        for c in columns:
            growth = max(0.0, (b_hi[c] - b_lo[c]) - (x_hi[c] - x_lo[c]))
            margin = INFLATION * growth + ABSOLUTE_INFLATION * (1.0 + max(abs(b_lo[c]), abs(b_hi[c])))
            t_lo[c] = b_lo[c] - margin
            t_hi[c] = b_hi[c] + margin
        run_tape(codes, first, second, integer, constants, t_lo, t_hi, value_lo, value_hi, False, grad_lo, grad_hi)
        found = True
        for c in columns:
            y_lo, y_hi = _drift(x_lo[c], x_hi[c], value_lo[outputs[c]], value_hi[outputs[c]], h)
            if not (y_lo <= y_hi):
                return False
            if not (t_lo[c] <= y_lo and y_hi <= t_hi[c]):
                found = False
            # On success the trajectories stay in t, hence in x + [0, h] F(t) = y.
            b_lo[c] = y_lo
            b_hi[c] = y_hi
        if found:
            return True
    return False


@njit(**NO_REFCOUNT)
def enclose(codes, first, second, integer, outputs, columns, constants, x_lo, x_hi, tau, max_tries,
            b_lo, b_hi, work, value_lo, value_hi, grad_lo, grad_hi):
    """A-priori enclosure ``B`` (into ``b_lo, b_hi``) of the trajectories from ``[x_lo, x_hi]``
    over ``[0, tau]``; ``False`` when none was found. ``work`` (6 x n) is scratch.

    ``[0, tau]`` is split into 1, 2, 4, ... substeps of length ``h`` (exact: powers of 2) until
    each has an enclosure ``B_k`` from a box ``X_k`` holding the states at ``k h``
    (``X_{k+1} = X_k + h F(B_k)``); ``B`` is the hull of the ``B_k``.
    """
    t_lo, t_hi, start_lo, start_hi, step_lo, step_hi = work[0], work[1], work[2], work[3], work[4], work[5]
    substeps = 1
    found = False
    while substeps <= MAX_SUBSTEPS and not found:
        h = tau / substeps
        for c in columns:
            start_lo[c] = b_lo[c] = x_lo[c]
            start_hi[c] = b_hi[c] = x_hi[c]
        found = True
        for k in range(substeps):
            if not enclose_step(codes, first, second, integer, outputs, columns, constants, start_lo, start_hi,
                                 h, max_tries, step_lo, step_hi, t_lo, t_hi, value_lo, value_hi, grad_lo, grad_hi):
                found = False
                break
            for c in columns:
                b_lo[c] = min(b_lo[c], step_lo[c])
                b_hi[c] = max(b_hi[c], step_hi[c])
            if k + 1 < substeps:
                run_tape(codes, first, second, integer, constants, step_lo, step_hi, value_lo, value_hi, False,
                         grad_lo, grad_hi)
                for c in columns:
                    f_lo = value_lo[outputs[c]]
                    f_hi = value_hi[outputs[c]]
                    start_lo[c] = down(start_lo[c] + down(times(h, f_lo)))
                    start_hi[c] = up(start_hi[c] + up(times(h, f_hi)))
        substeps *= 2
    if not found:
        return False
    # Trajectories stay in b, hence in x + [0, tau] F(b): intersect (contracting b), and fill the
    # unread coordinates on the last pass.
    n = outputs.shape[0]
    for _ in range(CONTRACTIONS):
        run_tape(codes, first, second, integer, constants, b_lo, b_hi, value_lo, value_hi, False, grad_lo, grad_hi)
        for i in range(n):
            y_lo, y_hi = _drift(x_lo[i], x_hi[i], value_lo[outputs[i]], value_hi[outputs[i]], tau)
            if not y_lo <= y_hi:
                return False
            read = False
            for c in columns:
                read = read or c == i
            if read:
                b_lo[i] = max(b_lo[i], y_lo)
                b_hi[i] = min(b_hi[i], y_hi)
            else:
                b_lo[i] = y_lo
                b_hi[i] = y_hi
    return True


@njit(**NO_REFCOUNT)
def metzler(codes, first, second, integer, outputs, columns, constants, b_lo, b_hi,
            value_lo, value_hi, grad_lo, grad_hi, L):
    """The Metzler bound ``L`` of the Jacobian over ``[b_lo, b_hi]``; ``False`` if not finite."""
    run_tape(codes, first, second, integer, constants, b_lo, b_hi, value_lo, value_hi, True, grad_lo, grad_hi)
    n = L.shape[0]
    for i in range(n):
        for j in range(n):
            L[i, j] = 0.0
    for i in range(n):
        node = outputs[i]
        if codes[node] == CONST:
            continue
        for k in range(columns.shape[0]):
            lo = grad_lo[node, k]
            hi = grad_hi[node, k]
            if not (-INF < lo <= hi < INF):
                return False
            j = columns[k]
            L[i, j] = hi + 0.0 if i == j else max(-lo, hi)  # + 0.0: no -0.0 on the diagonal
    return True


@njit(**NO_REFCOUNT)
def _row_sum_max(A):
    norm = 0.0
    for i in range(A.shape[0]):
        row = 0.0
        for j in range(A.shape[1]):
            row = up(row + A[i, j])
        norm = max(norm, row)
    return norm


@njit(**NO_REFCOUNT)
def exp_radius(L, r0, tau, A, T, W, P, w, total, out):
    """``out >= e^{L tau} r0`` componentwise for a Metzler ``L`` and ``r0 >= 0`` (``inf`` where it
    overflows). ``A, T, W, P`` (n x n) and ``w, total`` (n) are scratch."""
    n = L.shape[0]
    shift = 0.0
    for i in range(n):
        shift = max(shift, -L[i, i])
    # N = L + shift I >= 0, its diagonal rounded up (e^{M t} grows with the entries of a Metzler M).
    for i in range(n):
        for j in range(n):
            A[i, j] = L[i, j]
        if shift > 0.0:
            A[i, i] = max(0.0, up(L[i, i] + shift))
    rho = round_up(_row_sum_max(A) * tau)
    if not rho < INF:
        for i in range(n):
            out[i] = INF
        return
    h = tau
    squarings = 0
    while rho > 0.5:
        rho *= 0.5
        h *= 0.5
        squarings += 1
        if squarings > MAX_SQUARINGS:
            for i in range(n):
                out[i] = INF
            return
    for i in range(n):
        for j in range(n):
            A[i, j] = up(times(A[i, j], h))
    rho = _row_sum_max(A)
    x = shift * h
    # exp(-x_true) <= exp(-x) (1 + 2 x ulp) for the rounded x, and libm's exp is widened.
    decay = round_up(widen_up(math.exp(-x)) * (1.0 + 2.0 * x * ULP))
    if squarings == 0:
        # e^{A} r0 = sum_k w_k, w_k = A w_{k-1} / k >= 0, in round-to-nearest: with nonnegative data
        # each computed w_k is at least (1 - gamma_{n+1})^k times the exact one (Higham, Accuracy and
        # Stability of Numerical Algorithms, 2002, Lemma 3.1 and Section 3.1), so one factor
        # (1 + 2 (K (n + 2) + 2) u) and an absolute term for underflow bound the whole sum.
        for i in range(n):
            w[i] = r0[i]
            total[i] = r0[i]
        terms = 0
        size = 0.0
        for k in range(1, MAX_TERMS + 1):
            terms = k
            for i in range(n):
                s = 0.0
                for j in range(n):
                    s += A[i, j] * w[j]
                P[0, i] = s / k
            size = 0.0
            biggest = 0.0
            for i in range(n):
                w[i] = P[0, i]
                total[i] += w[i]
                size = max(size, w[i])
                biggest = max(biggest, total[i])
            q = rho / (k + 1)
            if size * q <= NEGLIGIBLE * biggest:
                break
        q = rho / (terms + 1)
        # The remainder is bounded by ||w_K|| q / (1 - q) (q <= 1/4); 2x covers its own rounding.
        tail = round_up(size * q * 2.0 / (1.0 - q))
        factor = round_up(1.0 + 2.0 * (terms * (n + 2) + 2) * ULP)
        underflow = (terms + 2) * (n + 1) * UNDERFLOW_STEP
        for i in range(n):
            out[i] = round_up(decay * round_up(round_up(total[i] * factor) + (tail + underflow)))
    else:
        for i in range(n):
            for j in range(n):
                T[i, j] = 1.0 if i == j else 0.0
                W[i, j] = T[i, j]
        terms = 0
        for k in range(1, MAX_TERMS + 1):
            terms = k
            for i in range(n):
                for j in range(n):
                    s = 0.0
                    for m in range(n):
                        s = up(s + up(times(A[i, m], W[m, j])))
                    P[i, j] = 0.0 if s == 0.0 else round_up(s / k)
            for i in range(n):
                for j in range(n):
                    W[i, j] = P[i, j]
                    T[i, j] = up(T[i, j] + W[i, j])
            q = rho / (k + 1)
            if q < 0.5 and _row_sum_max(W) * q / (1.0 - q) <= NEGLIGIBLE:
                break
        # Remainder R = W_K B (I - B)^{-1} entrywise, B = A / (K + 1) >= 0 with ||B|| <= q < 1 (K!/(K+j)! <=
        # (K+1)^-j); as (B^k)_ij <= ||B||^k, R <= W_K B + c (W_K B 1) 1^T with c = q / (1 - q): rows of
        # W_K that are 0 get no remainder, which keeps strongly decaying components tight.
        q = round_up(rho / (terms + 1))
        c = round_up(q / round_down(1.0 - q))
        for i in range(n):
            row = 0.0
            for j in range(n):
                s = 0.0
                for m in range(n):
                    s = up(s + up(times(W[i, m], A[m, j])))
                P[i, j] = 0.0 if s == 0.0 else round_up(s / (terms + 1))
                row = up(row + P[i, j])
            for j in range(n):
                T[i, j] = round_up(decay * up(T[i, j] + up(P[i, j] + up(times(c, row)))))
        for _ in range(squarings):
            for i in range(n):
                for j in range(n):
                    s = 0.0
                    for m in range(n):
                        s = up(s + up(times(T[i, m], T[m, j])))
                    P[i, j] = s
            for i in range(n):
                for j in range(n):
                    T[i, j] = P[i, j]
        for i in range(n):
            s = 0.0
            for j in range(n):
                s = up(s + up(times(T[i, j], r0[j])))
            out[i] = s
    for i in range(n):
        if not out[i] < INF:  # overflow, or inf * 0
            out[i] = INF
        # A zero row of L: r_i' = 0, so r_i(tau) = r0_i exactly (no rounding to add). This keeps a
        # stationary coordinate's radius the cell radius bit for bit (kernels.posts' stationary rule).
        zero = True
        for j in range(n):
            zero = zero and L[i, j] == 0.0
        if zero:
            out[i] = r0[i]


@njit(**NO_REFCOUNT)
def _pair_metzler(p, groups, codes, first, second, integer, outputs, columns, constants, box_lo, box_hi, tau,
                  max_tries, x_lo, x_hi, b_lo, b_hi, work, w, value_lo, value_hi, grad_lo, grad_hi, L):
    """Enclosure ``B`` and Metzler bound ``L`` of pair ``p`` (box ``p // groups``, group input ``p % groups``);
    ``False`` when there is no enclosure or no finite bound."""
    n = outputs.shape[0]
    s = p // groups
    g = p % groups
    for d in range(n):
        x_lo[d] = box_lo[s, d]
        x_hi[d] = box_hi[s, d]
    for k in range(constants.shape[1]):
        w[k] = constants[g, k]
    ok = enclose(codes, first, second, integer, outputs, columns, w, x_lo, x_hi, tau,
                 max_tries, b_lo, b_hi, work, value_lo, value_hi, grad_lo, grad_hi)
    if ok:
        ok = metzler(codes, first, second, integer, outputs, columns, w, b_lo, b_hi,
                     value_lo, value_hi, grad_lo, grad_hi, L)
    return ok


@njit(**NO_REFCOUNT)
def _radii_loop(begin, end, codes, first, second, integer, outputs, columns, constants, members,
                box_lo, box_hi, r0, tau, max_tries, out,
                x_lo, x_hi, b_lo, b_hi, work, w, vector, total, radius, value_lo, value_hi, grad_lo, grad_hi,
                L, A, T, W, P):
    """Radii of the pairs ``p = s * len(members) + g`` (box ``s``, input ``members[g]``) into ``out[s, j]``."""
    n = outputs.shape[0]
    groups = members.shape[0]
    for p in range(begin, end):
        s = p // groups
        j = members[p % groups]
        ok = _pair_metzler(p, groups, codes, first, second, integer, outputs, columns, constants, box_lo, box_hi,
                           tau, max_tries, x_lo, x_hi, b_lo, b_hi, work, w, value_lo, value_hi, grad_lo, grad_hi, L)
        if ok:
            exp_radius(L, r0, tau, A, T, W, P, vector, total, radius)
            for d in range(n):
                out[s, j, d] = radius[d]
        else:
            for d in range(n):
                out[s, j, d] = INF


@njit(**_JIT)
def _radii_kernel(begin, end, codes, first, second, integer, outputs, columns, constants, members,
                  box_lo, box_hi, r0, tau, max_tries, out):
    n = outputs.shape[0]
    size = codes.shape[0]
    cols = max(columns.shape[0], 1)
    _radii_loop(begin, end, codes, first, second, integer, outputs, columns, constants, members,
                box_lo, box_hi, r0, tau, max_tries, out,
                np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty((6, n)),
                np.empty(constants.shape[1]), np.empty(n), np.empty(n), np.empty(n),
                np.empty(size), np.empty(size), np.zeros((size, cols)), np.zeros((size, cols)),
                np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((n, n)))


@njit(**NO_REFCOUNT)
def _metzler_loop(begin, end, codes, first, second, integer, outputs, columns, constants, members,
                  box_lo, box_hi, tau, max_tries, out_b_lo, out_b_hi, out_L, out_ok,
                  x_lo, x_hi, b_lo, b_hi, work, w, value_lo, value_hi, grad_lo, grad_hi, L):
    n = outputs.shape[0]
    groups = members.shape[0]
    for p in range(begin, end):
        s = p // groups
        j = members[p % groups]
        ok = _pair_metzler(p, groups, codes, first, second, integer, outputs, columns, constants, box_lo, box_hi,
                           tau, max_tries, x_lo, x_hi, b_lo, b_hi, work, w, value_lo, value_hi, grad_lo, grad_hi, L)
        out_ok[s, j] = ok
        for d in range(n):
            out_b_lo[s, j, d] = b_lo[d]
            out_b_hi[s, j, d] = b_hi[d]
            for e in range(n):
                out_L[s, j, d, e] = L[d, e] if ok else INF


@njit(**_JIT)
def _metzler_kernel(begin, end, codes, first, second, integer, outputs, columns, constants, members,
                    box_lo, box_hi, tau, max_tries, out_b_lo, out_b_hi, out_L, out_ok):
    n = outputs.shape[0]
    size = codes.shape[0]
    cols = max(columns.shape[0], 1)
    _metzler_loop(begin, end, codes, first, second, integer, outputs, columns, constants, members,
                  box_lo, box_hi, tau, max_tries, out_b_lo, out_b_hi, out_L, out_ok,
                  np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty((6, n)),
                  np.empty(constants.shape[1]),
                  np.empty(size), np.empty(size), np.zeros((size, cols)), np.zeros((size, cols)), np.empty((n, n)))


@njit(**NO_REFCOUNT)
def _exponential_loop(begin, end, L, r0, tau, out, M, A, T, W, P, w, total, radius):
    n = L.shape[1]
    for p in range(begin, end):
        for i in range(n):
            for j in range(n):
                M[i, j] = L[p, i, j]
        exp_radius(M, r0, tau, A, T, W, P, w, total, radius)
        for i in range(n):
            out[p, i] = radius[i]


@njit(**_JIT)
def _exponential_kernel(begin, end, L, r0, tau, out):
    n = L.shape[1]
    _exponential_loop(begin, end, L, r0, tau, out, np.empty((n, n)), np.empty((n, n)), np.empty((n, n)),
                      np.empty((n, n)), np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n))
