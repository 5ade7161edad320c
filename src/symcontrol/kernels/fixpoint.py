"""Kernels of the fixed-point solvers: local summed-area tables, frontier dilation, box tests.

A fixed-point iteration only needs to re-test the states whose post boxes can
reach cells that changed in the previous iteration (the *frontier*). Post boxes
of state ``s`` lie in ``s + [reach_lo, reach_hi]`` (the extreme offsets over all
pairs), so the states to re-test are the frontier dilated by
``[-reach_hi, -reach_lo]``. Everything is computed on the *region*: the
bounding box of the frontier, grown by the reach, clipped to the grid.

"All successors of (s, u) are allowed" is tested in constant time with a
summed-area table of the cells that are *not* allowed, built over the region
(grown once more by the reach, so every box of every candidate fits).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .posts import _box_count


@njit(cache=True)
def local_strides(ext):
    n = ext.shape[0]
    strides = np.ones(n, dtype=np.int64)
    for d in range(n - 2, -1, -1):
        strides[d] = strides[d + 1] * ext[d + 1]
    return strides


@njit(cache=True)
def _line_base(line, ext, strides, axis):
    """Flat offset of the first cell of line number ``line`` along ``axis``."""
    n = ext.shape[0]
    rem = np.int64(line)
    base = np.int64(0)
    for d in range(n - 1, -1, -1):
        if d == axis:
            continue
        i_d = rem % ext[d]
        rem //= ext[d]
        base += i_d * strides[d]
    return base


@njit(cache=True)
def _sat_and_global(flat, n, src_strides, sat_strides, origin, grid_strides):
    rem = np.int64(flat)
    idx = np.int64(0)
    g = np.int64(0)
    for d in range(n):
        i_d = rem // src_strides[d]
        rem -= i_d * src_strides[d]
        idx += (i_d + 1) * sat_strides[d]
        g += (origin[d] + i_d) * grid_strides[d]
    return idx, g


@njit(cache=True, parallel=True)
def region_sat(bad_full, grid_strides, origin, ext):
    """Padded summed-area table of ``bad_full`` (uint8 over the grid) on the region
    ``[origin, origin + ext)``. Returns ``(sat, sat_strides)``."""
    n = ext.shape[0]
    pext = ext + 1
    sat_strides = local_strides(pext)
    total = sat_strides[0] * pext[0]
    sat = np.zeros(total, dtype=np.int32)
    src_strides = local_strides(ext)
    count = src_strides[0] * ext[0]
    for flat in prange(count):
        idx, g = _sat_and_global(flat, n, src_strides, sat_strides, origin, grid_strides)
        sat[idx] = bad_full[g]
    for axis in range(n):
        lines = total // pext[axis]
        step = sat_strides[axis]
        for line in prange(lines):
            base = _line_base(line, pext, sat_strides, axis)
            acc = 0
            for k in range(pext[axis]):
                acc += sat[base + k * step]
                sat[base + k * step] = acc
    return sat, sat_strides


@njit(cache=True, parallel=True)
def dilate_frontier(frontier, grid_strides, origin, ext, reach_lo, reach_hi):
    """Mark the region cells ``s`` with a frontier cell in ``s + [reach_lo, reach_hi]``.

    Returns a uint8 array over the region (C order).
    """
    n = ext.shape[0]
    strides = local_strides(ext)
    total = strides[0] * ext[0]
    mark = np.zeros(total, dtype=np.uint8)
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
    for axis in range(n):
        length = ext[axis]
        lines = total // length
        step = strides[axis]
        a = reach_lo[axis]
        b = reach_hi[axis]
        for line in prange(lines):
            base = _line_base(line, ext, strides, axis)
            prefix = np.empty(length + 1, dtype=np.int32)
            prefix[0] = 0
            for k in range(length):
                prefix[k + 1] = prefix[k] + mark[base + k * step]
            for k in range(length):
                lo = k + a
                hi = k + b
                if lo < 0:
                    lo = 0
                if hi > length - 1:
                    hi = length - 1
                if lo <= hi and prefix[hi + 1] - prefix[lo] > 0:
                    mark[base + k * step] = 1
                else:
                    mark[base + k * step] = 0
    return mark


@njit(cache=True)
def collect_marked(mark, grid_strides, origin, ext, flag_full):
    """Global flat indices of the marked region cells whose ``flag_full`` is set."""
    n = ext.shape[0]
    strides = local_strides(ext)
    total = strides[0] * ext[0]
    out = np.empty(total, dtype=np.int64)
    count = 0
    for flat in range(total):
        if mark[flat] == 0:
            continue
        rem = flat
        g = 0
        for d in range(n):
            i_d = rem // strides[d]
            rem -= i_d * strides[d]
            g += (origin[d] + i_d) * grid_strides[d]
        if flag_full[g] != 0:
            out[count] = g
            count += 1
    return out[:count]


@njit(cache=True)
def _unravel(flat, strides, out):
    rem = flat
    for d in range(strides.shape[0]):
        out[d] = rem // strides[d]
        rem -= out[d] * strides[d]


@njit(cache=True, parallel=True)
def check_states(cands, post, grid_strides, sat, sat_strides, sat_origin, bad_full, prefer, out):
    """For each candidate state, an input whose post box holds no bad cell, else -1.

    ``prefer[s]`` (an input index or -1) is tried first; the search stops at the
    first input that works.
    """
    n = grid_strides.shape[0]
    M = post.shape[1]
    for q in prange(cands.shape[0]):
        s = cands[q]
        multi = np.empty(n, dtype=np.int64)
        lo = np.empty(n, dtype=np.int64)
        hi = np.empty(n, dtype=np.int64)
        _unravel(s, grid_strides, multi)
        found = -1
        first_try = prefer[s]
        for t in range(M + 1):
            if t == 0:
                j = first_try
                if j < 0:
                    continue
            else:
                j = t - 1
                if j == first_try:
                    continue
            if post[s, j, 0, 0] > post[s, j, 1, 0]:
                continue
            g_lo = 0
            g_hi = 0
            for d in range(n):
                a = multi[d] + post[s, j, 0, d]
                b = multi[d] + post[s, j, 1, d]
                g_lo += a * grid_strides[d]
                g_hi += b * grid_strides[d]
                lo[d] = a - sat_origin[d]
                hi[d] = b - sat_origin[d]
            if bad_full[g_lo] != 0 or bad_full[g_hi] != 0:
                continue
            if _box_count(sat, sat_strides, lo, hi, n) == 0:
                found = j
                break
        out[q] = found


@njit(cache=True)
def frontier_bounds(frontier, grid_strides, n):
    """Componentwise min and max multi-index of a list of flat indices."""
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    for d in range(n):
        lo[d] = np.iinfo(np.int64).max
        hi[d] = np.iinfo(np.int64).min
    for q in range(frontier.shape[0]):
        rem = frontier[q]
        for d in range(n):
            i_d = rem // grid_strides[d]
            rem -= i_d * grid_strides[d]
            if i_d < lo[d]:
                lo[d] = i_d
            if i_d > hi[d]:
                hi[d] = i_d
    return lo, hi
