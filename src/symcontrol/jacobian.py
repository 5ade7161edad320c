"""Growth bounds derived from f alone: interval Jacobians over a-priori enclosures.

For a cell ``X0 = [x_c - r0, x_c + r0]`` and a constant input ``u``, the growth
bound of SCOTS (Reissig, Weber and Rungger, "Feedback refinement relations for
the synthesis of symbolic controllers", IEEE TAC 62(4), 2017, Section VIII) is
``r = e^{L tau} r0`` with a Metzler matrix ``L(u)`` bounding the Jacobian on a set
``B`` that holds every trajectory from ``X0`` over ``[0, tau]``:
``L_ii >= sup_B df_i/dx_i`` and ``L_ij >= sup_B |df_i/dx_j|`` for ``i != j``.
Everything here is computed from the user's pointwise ``f``, traced per input
(:mod:`symcontrol.tracing`) and run in outward-rounded interval arithmetic
(:mod:`symcontrol.interval`):

1. *A-priori enclosure* (Lohner, "Enclosing the solutions of ordinary initial
   and boundary value problems", 1987; Nedialkov, Jackson and Corliss,
   "Validated solutions of initial value problems for ODEs", Appl. Math. Comput.
   105, 1999, Section 3.1). If a box ``B`` satisfies ``X0 + [0, h] F(B) subset B``,
   ``F`` an interval extension of ``f``, the Picard operator maps the continuous
   curves in ``B`` into themselves, so (Picard-Lindelof) every solution from
   ``X0`` exists on ``[0, h]`` and stays in ``B``; and then also in
   ``X0 + [0, h] F(B)``, which is used to tighten ``B``. The candidate is found
   by iterating ``B_{k+1} = X0 + [0, h] F(inflate(B_k))`` (epsilon-inflation)
   a fixed number of times, first with ``h = tau``; such a ``B`` needs roughly
   ``tau |df/dx| < 1``, so on failure ``[0, tau]`` is split into 2, 4, ... 16
   substeps, each starting from ``X_{k+1} = X_k + h F(B_k)``, and ``B`` is the
   hull of the ``B_k``. Where no candidate passes, or a bound is not finite,
   there is no bound (an infinite radius).
2. *Jacobian bound*: interval forward mode over ``B`` gives ``J(B)``; ``L`` reads
   the upper bound of the diagonal and the largest magnitude off it. For two
   trajectories in the convex ``B``, ``e' = M(t) e`` with ``M(t)`` in ``J(B)`` (mean
   value theorem), so ``D+|e_i| <= sum_j L_ij |e_j|`` and the comparison principle
   for cooperative systems (Kamke-Muller) gives ``|e(tau)| <= e^{L tau} r0``.
3. *The exponential*, bounded from above: ``L = N - s I`` with ``N >= 0``, so
   ``e^{L h} = e^{-s h} e^{N h}`` (``e^{M t}`` grows with the entries of a Metzler
   ``M``, so ``N``'s entries may be rounded up). With ``h = tau / 2^k`` and
   ``||N h||_inf <= 1/2``, ``e^{N h}`` is a Taylor sum of nonnegative terms plus a
   bounded remainder; for ``k = 0`` it is applied to ``r0`` directly in
   round-to-nearest with one rigorous factor for the rounding of nonnegative sums
   and products, else formed as a matrix rounded upward and squared ``k`` times
   (nonnegative, so upper bounds multiply into upper bounds).

Only the coordinates ``f`` reads matter: the enclosure is computed for those
(``f`` restricted to them is a closed subsystem) and the Jacobian's other
columns are zero. A local bound therefore depends on a cell only through its
read coordinates, and cells that agree there share one computation (for the
vehicle: one per heading).

Two flavours, from :func:`automatic_growth_bound`:

* global -- one ``L(u)`` per input over the enclosure of the domain's bounding
  box grown by ``r0`` (so it covers every cell), as a
  :class:`~symcontrol.growth.GrowthBound`;
* local -- one ``L`` per (cell, input) over the enclosure of the cell, as a
  :class:`LocalGrowthBound` returning radii of shape ``(S, M, n)``; never larger
  than the global bound on the cells of the domain.

The compiled kernels share the scalar interval arithmetic of :mod:`symcontrol.interval`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit

from .errors import BoundError
from .growth import GrowthBound, Radii
from .interval import (CONST, INF, INLINE, NAN, NO_REFCOUNT, ULP, IntervalTape, down, round_down, round_up,
                       run_tape, times, up, widen_up)
from .kernels.threads import run_split
from .sets import SetLike, as_union
from .tracing import TraceError, trace
from .kernels import startup

startup.invalidate_stale_cache(__file__, "interval.py")

__all__ = ["JacobianBound", "LocalGrowthBound", "automatic_growth_bound", "metzler_exponential"]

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
def _enclose_step(codes, first, second, integer, outputs, columns, constants, x_lo, x_hi, h, max_tries,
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
            if not _enclose_step(codes, first, second, integer, outputs, columns, constants, start_lo, start_hi,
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


# -- Python side ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class _TapeGroup:
    """Inputs whose traces share one structure: one tape, one row of constants per input."""

    tape: IntervalTape
    constants: np.ndarray  # (len(members), n_slots)
    members: np.ndarray  # indices into the inputs


def _check_time(tau: float) -> float:
    tau = float(tau)
    if not (math.isfinite(tau) and tau > 0):
        raise BoundError(f"the sampling time tau must be positive and finite, got {tau}")
    return tau


def _check_radius(r0: np.ndarray, n: int) -> np.ndarray:
    r0 = np.asarray(r0, dtype=float).reshape(-1)
    if r0.shape != (n,) or not np.all(np.isfinite(r0)) or np.any(r0 < 0):
        raise BoundError(f"r0 must be {n} finite numbers >= 0, got {r0.tolist()}")
    return r0


class JacobianBound:
    """Interval enclosures, Jacobian bounds and growth radii of a pointwise ``f(x, u)``.

    Parameters
    ----------
    f
        The user's right-hand side for one state and one input (plain Python,
        traceable by :func:`symcontrol.tracing.trace`).
    state_dim
        ``n``.

    Boxes are given by their corners ``lower, upper`` of shape ``(S, n)``;
    inputs have shape ``(M, m)``. Results are per (box, input) pair.

    Examples
    --------
    >>> import numpy as np
    >>> bound = JacobianBound(lambda x, u: (x[1], -x[0] ** 3 + u[0]), 2)
    >>> b_lo, b_hi, L, ok = bound.enclosure_and_metzler([[0.9, -0.1]], [[1.1, 0.1]], [[0.0]], 0.1)
    >>> bool(ok[0, 0]), L[0, 0].round(2).tolist()     # |d(-x1^3)/dx1| = 3 x1^2 over the enclosure
    (True, [[0.0, 1.0], [3.7, 0.0]])
    """

    def __init__(self, f: Callable, state_dim: int, *, max_tries: int = MAX_TRIES) -> None:
        if isinstance(state_dim, bool) or not isinstance(state_dim, (int, np.integer)) or state_dim < 1:
            raise BoundError(f"state_dim must be an integer >= 1, got {state_dim!r}")
        self.f = f
        self.state_dim = int(state_dim)
        self.max_tries = int(max_tries)
        self._cache: dict[bytes, list[_TapeGroup]] = {}

    def _groups(self, inputs: np.ndarray) -> list[_TapeGroup]:
        """Trace ``f`` at every input and group the inputs by tape structure.

        Raises :class:`~symcontrol.errors.BoundError` naming the input where ``f`` cannot be traced.
        """
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        key = inputs.shape[1].to_bytes(4, "little") + inputs.tobytes()
        cached = self._cache.get(key)
        if cached is not None:
            return cached
        by_structure: dict[tuple, list] = {}
        for j, u in enumerate(inputs):
            try:
                t = trace(self.f, self.state_dim, u)
            except TraceError as exc:
                raise BoundError(
                    f"no automatic growth bound: f cannot be traced at the input u={u.tolist()} ({exc}). "
                    "Write a GrowthBound for this system instead (for example GrowthBound.metzler)."
                ) from exc
            entry = by_structure.setdefault(t.structure, [t, [], []])
            entry[1].append(t.constants)
            entry[2].append(j)
        groups = []
        for first_trace, constants, members in by_structure.values():
            table = np.zeros((len(members), max(len(first_trace.constants), 1)))
            table[:, : len(first_trace.constants)] = np.array(constants).reshape(len(members), -1)
            groups.append(_TapeGroup(IntervalTape.from_trace(first_trace), table, np.asarray(members, dtype=np.int64)))
        if len(self._cache) >= 8:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = groups
        return groups

    def read_coordinates(self, inputs: np.ndarray) -> np.ndarray:
        """The state coordinates ``f`` reads at some input (the others never change a bound)."""
        return np.unique(np.concatenate([g.tape.columns for g in self._groups(inputs)] + [np.zeros(0, np.int64)]))

    def _boxes(self, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.state_dim
        lower = np.ascontiguousarray(np.atleast_2d(np.asarray(lower, dtype=float)))
        upper = np.ascontiguousarray(np.atleast_2d(np.asarray(upper, dtype=float)))
        if lower.shape != upper.shape or lower.shape[1] != n:
            raise BoundError(f"boxes must have corners of shape (S, {n}), got {lower.shape} and {upper.shape}")
        if not np.all(lower <= upper):
            raise BoundError("every box needs lower <= upper")
        return lower, upper

    def _run(self, kernel: Callable, lower: np.ndarray, upper: np.ndarray, inputs: np.ndarray, *args) -> None:
        for group in self._groups(inputs):
            t = group.tape
            run_split(kernel, lower.shape[0] * len(group.members), t.codes, t.first, t.second, t.integer,
                      t.outputs, t.columns, group.constants, group.members, lower, upper, *args, min_items=256)

    def enclosure_and_metzler(
        self, lower: np.ndarray, upper: np.ndarray, inputs: np.ndarray, tau: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A-priori enclosures ``B`` and Metzler bounds ``L`` per (box, input).

        Returns ``(b_lower, b_upper, L, ok)`` of shapes ``(S, M, n)``, ``(S, M, n)``,
        ``(S, M, n, n)`` and ``(S, M)``; where ``ok`` is false there is no enclosure
        (``L`` is ``inf``).
        """
        lower, upper = self._boxes(lower, upper)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        S, M, n = lower.shape[0], inputs.shape[0], self.state_dim
        b_lo, b_hi = np.empty((S, M, n)), np.empty((S, M, n))
        L = np.empty((S, M, n, n))
        ok = np.zeros((S, M), dtype=np.bool_)
        self._run(_metzler_kernel, lower, upper, inputs, _check_time(tau), self.max_tries, b_lo, b_hi, L, ok)
        return b_lo, b_hi, L, ok

    def radii(self, lower: np.ndarray, upper: np.ndarray, r0: np.ndarray, inputs: np.ndarray,
              tau: float) -> np.ndarray:
        """``e^{L tau} r0`` (rounded up) per (box, input), shape ``(S, M, n)``; ``inf`` where no bound."""
        lower, upper = self._boxes(lower, upper)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        r0 = _check_radius(r0, self.state_dim)
        out = np.empty((lower.shape[0], inputs.shape[0], self.state_dim))
        self._run(_radii_kernel, lower, upper, inputs, r0, _check_time(tau), self.max_tries, out)
        return out


def metzler_exponential(L: np.ndarray, r0: np.ndarray, tau: float) -> np.ndarray:
    """An upper bound of ``e^{L tau} r0`` for Metzler matrices ``L`` (shape ``(P, n, n)``).

    Rigorous in floating point (every operation rounded up, Taylor remainder added);
    ``inf`` where it overflows. Returns shape ``(P, n)``.

    Examples
    --------
    >>> import numpy as np
    >>> r = metzler_exponential(np.array([[[0.0, 1.0], [0.0, 0.0]]]), np.array([0.1, 0.1]), 1.0)
    >>> bool(np.all(r >= [0.2, 0.1])) and bool(np.all(r <= np.array([0.2, 0.1]) * (1 + 1e-13)))
    True
    """
    L = np.ascontiguousarray(np.asarray(L, dtype=float))
    if L.ndim != 3 or L.shape[1] != L.shape[2]:
        raise BoundError(f"L must have shape (P, n, n), got {L.shape}")
    off = L.copy()
    off[:, np.arange(L.shape[1]), np.arange(L.shape[1])] = 0.0
    if np.any(off < 0) or np.any(np.isnan(L)):
        raise BoundError("every L must be Metzler (off-diagonal entries >= 0)")
    r0 = _check_radius(r0, L.shape[1])
    out = np.empty(L.shape[:2])
    run_split(_exponential_kernel, L.shape[0], L, r0, _check_time(tau), out)
    return out


def _cells(centres: np.ndarray, r0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Corners of the cells ``[c - r0, c + r0]``, rounded outward."""
    return np.nextafter(centres - r0, -np.inf), np.nextafter(centres + r0, np.inf)


class LocalGrowthBound:
    """A growth bound per (cell, input): ``e^{L tau} r0`` with ``L`` over each cell's enclosure.

    Call it as ``bound(centres (S, n), r0 (n,), inputs (M, m), tau)``; it returns
    radii of shape ``(S, M, n)``, ``inf`` for the pairs that get no bound (no
    a-priori enclosure was found, or ``f`` is not finite over it): the abstraction
    must give such a pair no transitions.

    With a ``domain``, cells inside its bounding box also get the global bound of
    the domain (:func:`automatic_growth_bound`) where that is smaller: both hold for
    such a cell, so their componentwise minimum does, and the local bound is never
    worse than the global one.

    Examples
    --------
    >>> import numpy as np
    >>> bound = LocalGrowthBound(lambda x, u: (-x[0] + u[0],), 1)
    >>> r = bound(np.array([[0.0], [1.0]]), np.array([0.1]), np.array([[0.0]]), 1.0)
    >>> r.shape, bool(np.all(r >= 0.1 * np.exp(-1.0))), bool(np.all(r <= 0.1 * np.exp(-1.0) * (1 + 1e-12)))
    ((2, 1, 1), True, True)
    """

    def __init__(self, f: Callable, state_dim: int, *, domain: SetLike | None = None, description: str = "",
                 max_tries: int = MAX_TRIES) -> None:
        self.jacobian = JacobianBound(f, state_dim, max_tries=max_tries)
        self.state_dim = self.jacobian.state_dim
        self.domain_box = None if domain is None else _bounding_box(domain, self.state_dim)
        self.description = description or "automatic local growth bound (interval Jacobian over each cell's enclosure)"

    def __call__(self, centres: np.ndarray, r0: np.ndarray, inputs: np.ndarray, tau: float) -> np.ndarray:
        n = self.state_dim
        centres = np.atleast_2d(np.asarray(centres, dtype=float))
        if centres.ndim != 2 or centres.shape[1] != n:
            raise BoundError(f"centres must have shape (S, {n}), got {centres.shape}")
        r0 = _check_radius(r0, n)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        read = self.jacobian.read_coordinates(inputs)
        if len(read) < n and len(centres) > 1:
            # The bound depends on a cell only through the coordinates f reads.
            _, first, inverse = np.unique(centres[:, read], axis=0, return_index=True, return_inverse=True)
            radii = self._radii(centres[first], r0, inputs, tau)[inverse.reshape(-1)]
        else:
            radii = self._radii(centres, r0, inputs, tau)
        return radii

    def _radii(self, centres: np.ndarray, r0: np.ndarray, inputs: np.ndarray, tau: float) -> np.ndarray:
        lower, upper = _cells(centres, r0)
        radii = self.jacobian.radii(lower, upper, r0, inputs, tau)
        if self.domain_box is not None:
            box_lo, box_hi = _grown(self.domain_box, r0)
            inside = np.all((lower >= box_lo) & (upper <= box_hi), axis=1)
            if np.any(inside):
                whole = self.jacobian.radii(box_lo[None], box_hi[None], r0, inputs, tau)[0]
                radii[inside] = np.minimum(radii[inside], whole[None])
        return radii

    def radii(self, r0: np.ndarray, inputs: np.ndarray, tau: float) -> Radii:
        """How the abstraction builder calls it: chunk by chunk, on the cell centres."""
        r0 = np.asarray(r0, dtype=float)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        return Radii(per_chunk=lambda centres: self(centres, r0, inputs, tau))

    def __repr__(self) -> str:
        return f"LocalGrowthBound({self.description})"


def _bounding_box(domain: SetLike, n: int) -> tuple[np.ndarray, np.ndarray]:
    box_lo, box_hi = as_union(domain).bounding_box(n)
    if not (np.all(np.isfinite(box_lo)) and np.all(np.isfinite(box_hi))):
        raise BoundError(f"an automatic growth bound over a domain needs a bounded domain, got {domain!r}")
    return box_lo, box_hi


def _grown(box: tuple[np.ndarray, np.ndarray], r0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box grown by ``r0``, rounded outward: it holds every cell of radius r0 centred in the box."""
    return np.nextafter(box[0] - r0, -np.inf), np.nextafter(box[1] + r0, np.inf)


def automatic_growth_bound(f: Callable, state_dim: int, domain: SetLike, *,
                           local: bool = False) -> GrowthBound | LocalGrowthBound:
    """A sound growth bound computed from ``f`` alone (see the module docstring).

    Parameters
    ----------
    f
        Pointwise right-hand side ``f(x, u)`` (one state, one input as a 1-D array),
        traceable: it must not branch on the state.
    state_dim
        ``n``.
    domain
        The state domain (a box or anything :func:`symcontrol.sets.as_union` takes);
        the global bound covers every cell of radius ``r0`` centred in its bounding box.
    local
        ``False``: one bound per input (a :class:`~symcontrol.growth.GrowthBound`), which
        raises :class:`~symcontrol.errors.BoundError` naming the inputs whose enclosure
        fails. ``True``: a :class:`LocalGrowthBound`, per (cell, input).

    Raises
    ------
    BoundError
        When ``f`` cannot be traced at some input (it branches on the state): such a
        system needs a hand-written growth bound.

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box
    >>> gb = automatic_growth_bound(lambda x, u: (x[1], u[0]), 2, Box([-1, -1], [1, 1]))
    >>> gb(np.array([0.1, 0.1]), np.array([[0.5]]), 1.0).round(12).tolist()    # e^{[[0,1],[0,0]]} r0
    [[0.2, 0.1]]
    """
    if local:
        return LocalGrowthBound(f, state_dim, domain=domain)
    bound = JacobianBound(f, state_dim)
    n = bound.state_dim
    domain_box = _bounding_box(domain, n)

    def radius(r0: np.ndarray, inputs: np.ndarray, tau: float) -> np.ndarray:
        r0 = _check_radius(r0, n)
        lower, upper = _grown(domain_box, r0)
        radii = bound.radii(lower[None], upper[None], r0, inputs, tau)[0]
        failed = np.flatnonzero(~np.all(np.isfinite(radii), axis=1))
        if len(failed):
            shown = ", ".join(str(inputs[j].tolist()) for j in failed[:3])
            raise BoundError(
                f"no a-priori enclosure of the domain's bounding box over tau={tau} for {len(failed)} input(s), "
                f"e.g. u={shown}: use automatic_growth_bound(..., local=True), a shorter tau or a smaller domain"
            )
        return radii

    return GrowthBound(
        radius, description="automatic global growth bound (interval Jacobian over the domain's enclosure)"
    )
