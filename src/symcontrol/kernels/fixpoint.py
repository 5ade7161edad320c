"""Kernels of the fixed-point solvers: local summed-area tables, frontier dilation, box tests.

A fixed-point iteration only needs to re-test the states whose post boxes can
reach cells that changed in the previous iteration (the *frontier*). Post boxes
of state ``s`` lie in ``s + [reach_lo, reach_hi]`` (the extreme offsets over all
pairs), so the states to re-test are the frontier dilated by
``[-reach_hi, -reach_lo]``. Everything is computed on the *region*: the
bounding box of the frontier, grown by the reach, clipped to the grid.

Kernels taking ``(begin, end, ...)`` first are ``nogil`` and are split over
threads by :func:`symcontrol.kernels.threads.run_split`.

"All successors of (s, u) are allowed" is tested in constant time with a
summed-area table of the cells that are *not* allowed, built over the region
(grown once more by the reach, so every box of every candidate fits).

Periodic dimensions (``period[d]`` cells per turn, 0 elsewhere): a region spans the
whole turn there, dilation wraps around, and the summed-area table covers two turns
(indices ``0 .. 2 period - 2``, the second a copy of the first), so that a box that
wraps -- brought to start in the first turn -- is one box of the table.
"""

from __future__ import annotations

from symcontrol.kernels import startup  # numba's registries, loaded lean, before any kernel

import numpy as np
from numba import njit

from symcontrol.kernels.posts import _box_count

startup.invalidate_stale_cache(__file__, "posts.py", "rules.py")


@njit(cache=True)
def local_strides(ext):
    n = ext.shape[0]
    strides = np.ones(n, dtype=np.int64)
    for d in range(n - 2, -1, -1):
        strides[d] = strides[d + 1] * ext[d + 1]
    return strides


@njit(cache=True)
def _prod(values, start, stop):
    total = np.int64(1)
    for d in range(start, stop):
        total *= values[d]
    return total


@njit(cache=True)
def _row_offsets(row, ext, origin, grid_strides, sat_strides, period):
    """For region row ``row`` (all dimensions but the last), the flat index in the grid of its
    cell at last-axis index 0 (periodic axes read modulo their period) and its first cell's
    index in the padded table (whose interior starts at 1 in every dimension)."""
    n = ext.shape[0]
    rem = np.int64(row)
    g = np.int64(0)
    idx = np.int64(1)
    for d in range(n - 2, -1, -1):
        i_d = rem % ext[d]
        rem //= ext[d]
        cell = origin[d] + i_d
        if period[d] > 0:
            cell %= period[d]
        g += cell * grid_strides[d]
        idx += (i_d + 1) * sat_strides[d]
    return g, idx


@njit(cache=True, nogil=True)
def sat_fill(begin, end, bad_full, grid_strides, origin, ext, sat_strides, period, sat):
    """Copy rows ``begin .. end - 1`` of the region (all axes but the last) of ``bad_full``
    into the interior of the padded table ``sat`` (zeros elsewhere)."""
    n = ext.shape[0]
    length = ext[n - 1]
    last_period = period[n - 1]
    for row in range(begin, end):
        g, idx = _row_offsets(row, ext, origin, grid_strides, sat_strides, period)
        if last_period > 0:
            for k in range(length):
                sat[idx + k] = bad_full[g + (origin[n - 1] + k) % last_period]
        else:
            g += origin[n - 1]
            for k in range(length):
                sat[idx + k] = bad_full[g + k]


@njit(cache=True, nogil=True)
def sweep_sum(begin, end, table, outer, length, inner, chunk):
    """In-place cumulative sum along the middle axis of ``table`` seen as ``(outer, length, inner)``,
    for tasks ``begin .. end - 1``; task ``t`` is outer index ``t // n_chunks`` and columns
    ``chunk * (t % n_chunks) ..`` of ``inner``."""
    n_chunks = (inner + chunk - 1) // chunk
    for task in range(begin, end):
        a = task // n_chunks
        b0 = (task % n_chunks) * chunk
        b1 = b0 + chunk
        if b1 > inner:
            b1 = inner
        base = a * length * inner
        for k in range(1, length):
            row = base + k * inner
            for b in range(b0, b1):
                table[row + b] += table[row - inner + b]


@njit(cache=True)
def mark_frontier(frontier, grid_strides, origin, ext):
    """uint8 array over the region with the frontier cells set."""
    n = ext.shape[0]
    strides = local_strides(ext)
    mark = np.zeros(_prod(ext, 0, n), dtype=np.uint8)
    for q in range(frontier.shape[0]):
        rem = frontier[q]
        idx = 0
        inside = True
        for d in range(n):
            i_d = rem // grid_strides[d]
            rem -= i_d * grid_strides[d]
            local = i_d - origin[d]
            if local < 0 or local >= ext[d]:
                inside = False
            idx += local * strides[d]
        if inside:
            mark[idx] = 1
    return mark


@njit(cache=True, nogil=True)
def dilate_axis(begin, end, mark, outer, length, inner, chunk, lo_off, hi_off, cyclic):
    """``mark[k] = any(mark[k + lo_off .. k + hi_off])`` along the middle axis of ``mark`` seen as
    ``(outer, length, inner)``, for tasks ``begin .. end - 1`` (as in :func:`sweep_sum`); indices
    read modulo ``length`` when ``cyclic`` (a periodic axis, which the region spans whole)."""
    n_chunks = (inner + chunk - 1) // chunk
    prefix = np.zeros((length + 1, chunk), dtype=np.int32)
    for task in range(begin, end):
        a = task // n_chunks
        b0 = (task % n_chunks) * chunk
        width = chunk
        if b0 + width > inner:
            width = inner - b0
        base = a * length * inner + b0
        for k in range(length):
            row = base + k * inner
            for b in range(width):
                prefix[k + 1, b] = prefix[k, b] + mark[row + b]
        for k in range(length):
            lo = k + lo_off
            hi = k + hi_off
            row = base + k * inner
            if cyclic:
                if hi - lo + 1 >= length:
                    lo = 0
                    hi = length - 1
                else:
                    lo %= length
                    hi = lo + (hi_off - lo_off)
                if hi >= length:  # the window wraps: [lo, length) and [0, hi - length]
                    for b in range(width):
                        count = prefix[length, b] - prefix[lo, b] + prefix[hi - length + 1, b]
                        mark[row + b] = 1 if count > 0 else 0
                    continue
            if lo < 0:
                lo = 0
            if hi > length - 1:
                hi = length - 1
            for b in range(width):
                mark[row + b] = 1 if lo <= hi and prefix[hi + 1, b] > prefix[lo, b] else 0


@njit(cache=True)
def collect_marked(mark, grid_strides, origin, ext, flag_full):
    """Global flat indices of the marked region cells whose ``flag_full`` is set (the region lies
    in the grid)."""
    n = ext.shape[0]
    out = np.empty(mark.shape[0], dtype=np.int64)
    count = 0
    rows = _prod(ext, 0, n - 1)
    length = ext[n - 1]
    dummy = np.ones(n, dtype=np.int64)
    no_period = np.zeros(n, dtype=np.int64)
    for row in range(rows):
        g, _ = _row_offsets(row, ext, origin, grid_strides, dummy, no_period)
        g += origin[n - 1]
        local = row * length
        for k in range(length):
            if mark[local + k] != 0 and flag_full[g + k] != 0:
                out[count] = g + k
                count += 1
    return out[:count]


@njit(cache=True)
def _unravel(flat, strides, out):
    rem = flat
    for d in range(strides.shape[0]):
        out[d] = rem // strides[d]
        rem -= out[d] * strides[d]


@njit(cache=True)
def next_index(index, lo, hi, axes=-1):
    """Odometer over the box ``[lo, hi]`` (last axis fastest): step ``index``; False after the last.
    ``axes >= 0``: over the first ``axes`` axes only (the rows of a box, without its last axis)."""
    d = (index.shape[0] if axes < 0 else axes) - 1
    while d >= 0:
        index[d] += 1
        if index[d] <= hi[d]:
            return True
        index[d] = lo[d]
        d -= 1
    return False


@njit(cache=True)
def wrapped_flat(index, period, strides):
    """Flat index of the multi-index ``index``, periodic axes (``period[d] > 0``) read modulo ``period[d]``."""
    flat = np.int64(0)
    for d in range(index.shape[0]):
        k = index[d]
        if period[d] > 0:
            k = k % period[d]
        flat += k * strides[d]
    return flat


@njit(cache=True)
def _unravel_by_inverse(flat, strides, inverse, out):
    """:func:`_unravel` with a multiplication by ``inverse = 1 / strides`` and an exact correction
    instead of integer divisions, which dominate the box tests of wide-box models."""
    rem = flat
    n = strides.shape[0]
    for d in range(n - 1):
        q = np.int64(rem * inverse[d])
        r = rem - q * strides[d]
        while r < 0:
            q -= 1
            r += strides[d]
        while r >= strides[d]:
            q += 1
            r -= strides[d]
        out[d] = q
        rem = r
    out[n - 1] = rem  # C order: the last stride is 1


@njit(cache=True, nogil=True)
def check_states(begin, end, cands, post, post_base, grid_strides, period, sat, sat_strides, sat_origin, bad_full,
                 prefer, out):
    """For candidates ``begin .. end - 1``, an input whose post box holds no bad cell, else -1.

    ``post`` holds the boxes of the states ``post_base .. post_base + len(post) - 1``
    (a chunk of the model's, or all of it with ``post_base = 0``); the candidates lie
    there. ``prefer[q]`` (an input index or -1) is tried first for ``cands[q]``; the search stops at
    the first input that works.
    """
    n = grid_strides.shape[0]
    multi = np.empty(n, dtype=np.int64)
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    inverse = 1.0 / grid_strides
    for q in range(begin, end):
        out[q] = _first_good_input(cands[q], post, post_base, grid_strides, inverse, period, sat, sat_strides,
                                   sat_origin, bad_full, prefer[q], multi, lo, hi)


@njit(cache=True)
def _first_good_input(s, post, post_base, grid_strides, inverse, period, sat, sat_strides, sat_origin, bad_full,
                      first_try, multi, lo, hi):
    n = grid_strides.shape[0]
    M = post.shape[1]
    _unravel_by_inverse(s, grid_strides, inverse, multi)
    r = s - post_base
    for t in range(M + 1):
        if t == 0:
            j = first_try
            if j < 0:
                continue
        else:
            j = t - 1
            if j == first_try:
                continue
        if post[r, j, 0, 0] > post[r, j, 1, 0]:
            continue
        g_lo = 0
        g_hi = 0
        for d in range(n):
            a = multi[d] + post[r, j, 0, d]
            c = multi[d] + post[r, j, 1, d]
            lo[d] = a - sat_origin[d]
            hi[d] = c - sat_origin[d]
            if period[d] > 0:
                wrap_box(lo, hi, d, period[d])   # the table's origin is 0 on a periodic axis
                a = lo[d]
                c = hi[d] if hi[d] < period[d] else hi[d] - period[d]
            g_lo += a * grid_strides[d]
            g_hi += c * grid_strides[d]
        if bad_full[g_lo] != 0 or bad_full[g_hi] != 0:
            continue
        if _box_count(sat, sat_strides, lo, hi, n) == 0:
            return j
    return -1


@njit(cache=True)
def wrap_box(lo, hi, d, turn):
    """Shift the box's axis ``d`` (at most one turn of ``turn`` cells wide) by whole turns so
    that it starts in the first turn: ``0 <= lo[d] < turn``, ``hi[d] <= lo[d] + turn - 1``."""
    shift = (lo[d] // turn) * turn
    lo[d] -= shift
    hi[d] -= shift


@njit(cache=True)
def region_bounds(cells, grid_strides, grid_shape, grow_lo, grow_hi, period, two_turns):
    """Bounding box of flat ``cells`` grown by ``[grow_lo, grow_hi]`` and clipped to the grid:
    ``(origin, extent)``. On a periodic axis the region is the whole turn, or (``two_turns``,
    for a summed-area table) two turns, indices ``0 .. 2 period - 2``."""
    n = grid_strides.shape[0]
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    multi = np.empty(n, dtype=np.int64)
    inverse = 1.0 / grid_strides
    for d in range(n):
        lo[d] = grid_shape[d]
        hi[d] = -1
    for q in range(cells.shape[0]):
        _unravel_by_inverse(cells[q], grid_strides, inverse, multi)
        for d in range(n):
            if multi[d] < lo[d]:
                lo[d] = multi[d]
            if multi[d] > hi[d]:
                hi[d] = multi[d]
    for d in range(n):
        if period[d] > 0:
            lo[d] = 0
            hi[d] = 2 * period[d] - 2 if two_turns else period[d] - 1
            continue
        lo[d] += grow_lo[d]
        if lo[d] < 0:
            lo[d] = 0
        hi[d] += grow_hi[d]
        if hi[d] > grid_shape[d] - 1:
            hi[d] = grid_shape[d] - 1
    return lo, hi - lo + 1


@njit(cache=True)
def candidates_serial(frontier, grid_strides, origin, ext, reach_lo, reach_hi, period, flag_full, chunk):
    """Mark, dilate and collect on one thread (small regions): see :func:`dilate_axis`."""
    n = ext.shape[0]
    mark = mark_frontier(frontier, grid_strides, origin, ext)
    for axis in range(n):
        outer = _prod(ext, 0, axis)
        inner = _prod(ext, axis + 1, n)
        tasks = outer * ((inner + chunk - 1) // chunk)
        dilate_axis(0, tasks, mark, outer, ext[axis], inner, chunk, reach_lo[axis], reach_hi[axis],
                    period[axis] > 0)
    return collect_marked(mark, grid_strides, origin, ext, flag_full)


@njit(cache=True)
def sat_serial(bad_full, grid_strides, origin, ext, period, chunk):
    """Padded summed-area table of ``bad_full`` over a region, on one thread (small regions)."""
    n = ext.shape[0]
    padded = ext + 1
    sat_strides = local_strides(padded)
    sat = np.zeros(_prod(padded, 0, n), dtype=np.int32)
    sat_fill(0, _prod(ext, 0, n - 1), bad_full, grid_strides, origin, ext, sat_strides, period, sat)
    for axis in range(n):
        outer = _prod(padded, 0, axis)
        inner = _prod(padded, axis + 1, n)
        sweep_sum(0, outer * ((inner + chunk - 1) // chunk), sat, outer, padded[axis], inner, chunk)
    return sat, sat_strides
