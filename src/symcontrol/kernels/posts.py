"""Post boxes: from nominal successors and radii to boxes of grid indices.

One kernel serves the three covering rules of symcontrol:

``RULE_LATTICE`` (the paper's S_qD, Section 4)
    the grid points ``x'`` with ``|xi - x'| <= R``: indices
    ``ceil((xi - R)/eta)`` .. ``floor((xi + R)/eta)``, inclusive up to
    ``LATTICE_TOL`` so that rounding can only add points.
``RULE_EXACT_COVER`` (cells, exact faces)
    the fewest closed cells covering ``[xi - r, xi + r]``: lower index
    ``floor(v)`` with ``v = (xi - r - x_c)/eta + 1/2`` and upper ``ceil(w)`` with
    ``w = (xi + r - x_c)/eta - 1/2``, computed relative to the source cell's centre
    ``x_c``. Both ends are rounded outward, always, by ``GUARD`` spacings plus
    ``ROUNDING`` times ``(|xi| + |x_c| + r) / eta`` (the rounding of the computed
    successor, the centre and the arithmetic here), so floating-point error can
    only add cells -- also when a computed face lands exactly on a cell face,
    where the true face may lie just beyond it. The growth bound starts from the
    cell radius plus a bound on the rounding of the stored grid point
    (:meth:`~symcontrol.abstraction.constructions.GrowthBoundConstruction.covering`), so that
    difference travels through the dynamics. The one exception is a *stationary*
    dimension: the successor equals the grid point bit for bit and the radius is
    the source radius ``z[d]`` unchanged by the growth bound (the kernel's ``z``
    carries it for this rule); that coordinate does not move, and the pair keeps
    the source cell there (a stationary input keeps its cell to itself).
``RULE_SCOTS`` (SCOTS v0.2, ``Abstraction::compute_gb``)
    ``left = xi - r - z``, ``right = xi + r + z``; out of domain when
    ``left <= lower_left - eta/2`` or ``right >= upper_right + eta/2``; indices
    ``floor((left - lower_left + eta/2)/eta)`` and the same for ``right``.

Translation-invariant coordinates are reconstructed from increments:
``xi_d = x_d + inc_0 + inc_1 + ...`` in the integrator's own order.
"""

from __future__ import annotations

from symcontrol.kernels import startup  # numba's registries, loaded lean, before any kernel

import math

import numpy as np
from numba import njit

from symcontrol.kernels.intervals import exact_product
from symcontrol.kernels.rules import GUARD, LATTICE_TOL, ROUNDING, RULE_EXACT_COVER, RULE_LATTICE, RULE_SCOTS  # noqa: F401 (re-exported)

startup.invalidate_stale_cache(__file__, "rules.py", "intervals.py")


@njit(cache=True)
def _box_count(sat, sat_strides, lo, hi, n):
    """Number of marked cells in the inclusive box [lo, hi] from a padded summed-area table."""
    total = 0
    for corner in range(1 << n):
        idx = 0
        sign = 1
        for d in range(n):
            if (corner >> d) & 1:
                idx += (hi[d] + 1) * sat_strides[d]
            else:
                idx += lo[d] * sat_strides[d]
                sign = -sign
        total += sign * sat[idx]
    return total


@njit(cache=True, nogil=True)
def compute_post_boxes(
    begin,
    end,
    states_multi,
    rep_row,
    active,
    final,
    inc,
    inv_pos,
    radius,
    margin,
    margin_rows,
    first,
    eta,
    shape,
    period,
    rule,
    z,
    domain_sat,
    domain_sat_strides,
    out,
    state_stats,
    exact_dims,
):
    """Post box of every (state, input) pair of the chunk's states ``begin .. end - 1``.

    Parameters
    ----------
    begin, end : int
        Range of rows of ``states_multi`` to compute (for :func:`~.threads.run_split`).
    states_multi : int64 (S, n)
        Multi-indices of the chunk's states.
    rep_row : int64 (S,)
        Row of ``final``/``inc``/``margin`` holding each state's flow.
    active : uint8 (S,)
        0 for states without outgoing transitions (avoided, or outside D).
    final : float64 (R, M, n)
        Nominal successors (coordinates listed in ``inv_pos`` are ignored).
    inc : float64 (R, M, K, n_inv)
        Increments of the translation-invariant coordinates.
    inv_pos : int64 (n,)
        Position of each coordinate among the invariant ones, -1 if not invariant.
    radius : float64 (M, n)
        Half-width of the post box around the nominal successor, per input.
    margin : float64 (R', M, n)
        Extra half-width per pair (integration margin); ``margin_rows`` is 0 when a
        single row is broadcast, else 1.
    first, eta, shape, period
        Grid geometry (``period``: cells per turn of a periodic dimension, else 0).
    rule : int
        RULE_LATTICE, RULE_EXACT_COVER or RULE_SCOTS.
    z : float64 (n,)
        SCOTS's measurement-error padding (RULE_SCOTS only).
    domain_sat : int32 (flat), domain_sat_strides : int64 (n,)
        Padded summed-area table of grid points outside D; empty when D fills the grid.
    out : int32 (S, M, 2, n)
        Output offsets.
    state_stats : int64 (S, 2 + 2 n)
        Output per state: enabled inputs, successors summed over them, then the
        least lower and the largest upper offset per dimension (0 when none is enabled).
    exact_dims : uint8 (n,)
        ``RULE_EXACT_COVER`` with a proven successor (a validated enclosure): the dimensions
        whose grid points are exact lattice points. A pair whose margin there is 0 (its
        enclosure a point) and whose cover arithmetic is exact gets no guard (:func:`exact_faces`).
        All 0 otherwise.
    """
    n = states_multi.shape[1]
    check_domain = domain_sat.shape[0] > 0
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    for p in range(begin, end):
        _state_posts(p, states_multi, rep_row, active, final, inc, inv_pos, radius, margin, margin_rows,
                     first, eta, shape, period, rule, z, domain_sat, domain_sat_strides, out, state_stats,
                     check_domain, lo, hi, exact_dims)


@njit(cache=True)
def _state_posts(p, states_multi, rep_row, active, final, inc, inv_pos, radius, margin, margin_rows,
                 first, eta, shape, period, rule, z, domain_sat, domain_sat_strides, out, state_stats,
                 check_domain, lo, hi, exact_dims):
    """Post boxes of all inputs at one state (see :func:`compute_post_boxes`)."""
    M = radius.shape[0]
    n = states_multi.shape[1]
    K = inc.shape[2]
    row = rep_row[p]
    mrow = row * margin_rows
    xi = np.empty(n)
    r = np.empty(n)
    exact = np.zeros(n, dtype=np.uint8)
    scratch_lo = np.empty(n, dtype=np.int64)
    scratch_hi = np.empty(n, dtype=np.int64)
    begin_state(p, state_stats, n)
    for j in range(M):
        enabled = active[p] != 0
        if enabled:
            for d in range(n):
                pos = inv_pos[d]
                exact[d] = exact_dims[d] if margin[mrow, j, d] == 0.0 else 0
                if pos >= 0:
                    value = first[d] + states_multi[p, d] * eta[d]
                    for k in range(K):
                        step = value + inc[row, j, k, pos]
                        if not _sum_exact(value, inc[row, j, k, pos], step):
                            exact[d] = 0
                        value = step
                    xi[d] = value
                else:
                    xi[d] = final[row, j, d]
                r[d] = radius[j, d] + margin[mrow, j, d]
            enabled = True
            for d in range(n):
                # a proven point successor on an exact grid: the real faces (kernels.posts.exact_faces)
                if not (exact[d] and rule == RULE_EXACT_COVER
                        and exact_faces(d, states_multi[p], xi, r, first, eta, shape, lo, hi)):
                    enabled = cover_dim(rule, d, states_multi[p], xi, r, first, eta, shape, period, z, lo, hi)
                if not enabled:
                    break
        if enabled and check_domain:
            enabled = in_domain(domain_sat, domain_sat_strides, lo, hi, period, scratch_lo, scratch_hi)
        record_pair(p, j, enabled, states_multi[p], lo, hi, out, state_stats)


@njit(cache=True)
def _sum_exact(a, b, s):
    """Whether ``a + b == s`` exactly (Knuth's TwoSum error is 0)."""
    bb = s - a
    return math.isfinite(s) and (a - (s - bb)) + (b - bb) == 0.0


@njit(cache=True)
def exact_faces(d, i_multi, xi, r, first, eta, shape, lo, hi):
    """Dimension ``d`` of the exact cover without its outward guard, into ``lo[d], hi[d]``: for a
    successor ``xi`` proven to be a point there, on a grid whose points are their lattice points.
    When every operation of the face computation is exact in floating point (checked: TwoSum,
    TwoProduct), the faces ``(xi -/+ r - x_c) / eta +/- 1/2`` are the real ones, so the fewest
    closed cells covering the box are ``floor`` and ``ceil`` of them, no cell more. ``True`` when
    that holds and the box is in the grid; ``False`` (the guarded rule decides) otherwise. ``r``
    is the growth bound's radius, proven, whatever its bits; periodic dimensions are never exact."""
    i_d = i_multi[d]
    step = i_d * eta[d]
    x_c = first[d] + step
    disp = xi[d] - x_c
    a = disp - r[d]
    b = disp + r[d]
    qa = a / eta[d]
    qb = b / eta[d]
    v = qa + 0.5
    w = qb - 0.5
    if not (exact_product(float(i_d), eta[d], step) and _sum_exact(first[d], step, x_c)
            and _sum_exact(xi[d], -x_c, disp) and _sum_exact(disp, -r[d], a) and _sum_exact(disp, r[d], b)
            and exact_product(qa, eta[d], a) and exact_product(qb, eta[d], b)
            and _sum_exact(qa, 0.5, v) and _sum_exact(qb, -0.5, w) and abs(v) < 2.0**52 and abs(w) < 2.0**52):
        return False
    low = i_d + np.int64(math.floor(v))
    high = i_d + np.int64(math.ceil(w))
    if low < 0 or high > shape[d] - 1 or low > high:
        return False
    lo[d] = low
    hi[d] = high
    return True


@njit(cache=True)
def begin_state(p, state_stats, n):
    """Reset the per-state figures of ``state_stats[p]`` before its inputs are recorded."""
    for k in range(2 + 2 * n):
        state_stats[p, k] = 0


@njit(cache=True)
def cover_dim(rule, d, i_multi, xi, r, first, eta, shape, period, z, lo, hi):
    """Dimension ``d`` of :func:`cover_pair` into ``lo[d], hi[d]``; ``False`` as there."""
    i_d = i_multi[d]
    x_c = first[d] + i_d * eta[d]
    if not (math.isfinite(xi[d]) and math.isfinite(r[d])):
        return False
    if rule == RULE_LATTICE or rule == RULE_EXACT_COVER:
        disp = xi[d] - x_c
        if rule == RULE_LATTICE:
            lower_steps = math.ceil((disp - r[d]) / eta[d] - LATTICE_TOL)
            upper_steps = math.floor((disp + r[d]) / eta[d] + LATTICE_TOL)
        else:
            v = (disp - r[d]) / eta[d] + 0.5
            w = (disp + r[d]) / eta[d] - 0.5
            if rule == RULE_EXACT_COVER and disp == 0.0 and r[d] == z[d]:
                # A stationary dimension: the successor equals the grid point bit for bit and the
                # growth bound left the source radius z[d] unchanged (no motion, no coupling): the
                # coordinate does not move, so the cell holding the state still holds it.
                lower_steps = 0.0
                upper_steps = 0.0
            else:
                # Round both box ends outward, always: by GUARD cells, plus ROUNDING relative to
                # the magnitudes involved (the rounding of xi, of the centre and of the divisions).
                slack = GUARD + ROUNDING * (abs(xi[d]) + abs(x_c) + r[d]) / eta[d]
                lower_steps = math.floor(v - slack)
                upper_steps = math.ceil(w + slack)
        if period[d] > 0:
            # A turn: indices wrap modulo period[d]. A box a turn wide or more is the whole turn;
            # otherwise its offsets are kept as computed (small, so the reach stays local),
            # brought within a turn of the source when the motion wound around.
            turn = float(period[d])
            if upper_steps - lower_steps + 1.0 >= turn:
                lower_steps = 0.0
                upper_steps = turn - 1.0
            elif not abs(lower_steps) < 2.0**52:
                return False
            elif lower_steps < -turn or lower_steps > turn:
                shift = math.floor(lower_steps / turn) * turn
                lower_steps -= shift
                upper_steps -= shift
        # Leave the grid in floating point, before an integer conversion could overflow.
        elif i_d + lower_steps < 0.0 or i_d + upper_steps > shape[d] - 1.0:
            return False
        lo[d] = i_d + np.int64(lower_steps)
        hi[d] = i_d + np.int64(upper_steps)
    else:
        half = eta[d] / 2.0
        left = xi[d] - r[d] - z[d]
        right = xi[d] + r[d] + z[d]
        upper = first[d] + (shape[d] - 1) * eta[d]
        if left <= first[d] - half or right >= upper + half:
            return False
        lo[d] = np.int64(math.floor((left - first[d] + half) / eta[d]))
        hi[d] = np.int64(math.floor((right - first[d] + half) / eta[d]))
    if lo[d] > hi[d] or (period[d] == 0 and (lo[d] < 0 or hi[d] > shape[d] - 1)):
        return False
    return True


@njit(cache=True)
def cover_pair(rule, i_multi, xi, r, first, eta, shape, period, z, lo, hi):
    """Grid-index box ``[lo, hi]`` covering the successors of the cell ``i_multi`` whose nominal
    successor is ``xi`` with half-width ``r`` (per dimension); ``False`` when the box leaves the
    grid or a value is not finite (the pair is then disabled). Along a periodic dimension
    (``period[d]`` cells per turn, else 0) the box never leaves the grid: its indices are read
    modulo the period, and it spans at most one turn."""
    n = i_multi.shape[0]
    for d in range(n):
        if not cover_dim(rule, d, i_multi, xi, r, first, eta, shape, period, z, lo, hi):
            return False
    return True


@njit(cache=True)
def in_domain(domain_sat, domain_sat_strides, lo, hi, period, scratch_lo, scratch_hi):
    """Whether the box ``[lo, hi]`` holds no grid point outside D (``domain_sat`` counts them). D is
    the same along a periodic dimension (every box of D spans the turn), so there the box is read
    at index 0."""
    n = lo.shape[0]
    for d in range(n):
        if period[d] > 0:
            scratch_lo[d] = 0
            scratch_hi[d] = 0
        else:
            scratch_lo[d] = lo[d]
            scratch_hi[d] = hi[d]
    return _box_count(domain_sat, domain_sat_strides, scratch_lo, scratch_hi, n) == 0


@njit(cache=True)
def record_pair(p, j, enabled, i_multi, lo, hi, out, state_stats):
    """Write the box of pair (p, j) as offsets (or the disabled marker) and update the figures of p:
    enabled inputs, successors, least lower and largest upper offset per dimension."""
    n = i_multi.shape[0]
    if not enabled:
        out[p, j, 0, 0] = 1
        out[p, j, 1, 0] = 0
        for d in range(1, n):
            out[p, j, 0, d] = 0
            out[p, j, 1, d] = 0
        return
    first_enabled = state_stats[p, 0] == 0
    count = 1
    for d in range(n):
        a = lo[d] - i_multi[d]
        b = hi[d] - i_multi[d]
        out[p, j, 0, d] = a
        out[p, j, 1, d] = b
        count *= b - a + 1
        if first_enabled or a < state_stats[p, 2 + d]:
            state_stats[p, 2 + d] = a
        if first_enabled or b > state_stats[p, 2 + n + d]:
            state_stats[p, 2 + n + d] = b
    state_stats[p, 0] += 1
    state_stats[p, 1] += count


@njit(cache=True)
def post_statistics(post):
    """Enabled pairs, transitions and extreme offsets of a post array ``(S, M, 2, n)``.

    Returns ``(n_enabled, n_transitions, lower, upper)`` where ``lower``/``upper``
    are the componentwise least lower offset and largest upper offset over the
    enabled pairs (zeros when none is enabled).
    """
    S = post.shape[0]
    M = post.shape[1]
    n = post.shape[3]
    n_enabled = 0
    n_transitions = 0
    lower = np.zeros(n, dtype=np.int64)
    upper = np.zeros(n, dtype=np.int64)
    for s in range(S):
        for j in range(M):
            if post[s, j, 0, 0] > post[s, j, 1, 0]:
                continue
            count = 1
            for d in range(n):
                lo = np.int64(post[s, j, 0, d])
                hi = np.int64(post[s, j, 1, d])
                count *= hi - lo + 1
                if n_enabled == 0 or lo < lower[d]:
                    lower[d] = lo
                if n_enabled == 0 or hi > upper[d]:
                    upper[d] = hi
            n_enabled += 1
            n_transitions += count
    return n_enabled, n_transitions, lower, upper
