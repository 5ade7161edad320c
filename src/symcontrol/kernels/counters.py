"""Kernels of the predecessor-counter solver (Gallo et al.'s hyperpath counters, SCOTS's ``GameSolver``).

Each pair ``p = s * M + j`` of a live state keeps ``counters[p]``, the number of
cells of its post box that are *bad* (not winning, for a least fixed point; not
in the set, for a greatest one). The solver works off a queue of cells whose
status flips:

* least fixed point (``reach=True``): a cell becoming winning decrements the
  counter of every live pair whose box holds it; a counter reaching 0 makes its
  state win, at the level after the cell's (so values are BFS levels);
* greatest fixed point (``reach=False``): only "counter is 0" matters (the set
  only shrinks); a cell leaving the set breaks every live pair whose box holds
  it, and a state whose last unbroken pair breaks leaves the set.

Each pair is touched once per successor cell that flips, so the work is at most
the number of transitions, whatever the number of iterations.

The model stores boxes, not predecessors. The predecessor pairs of a cell are
enumerated either from a CSR table built once (:func:`csr_count`,
:func:`csr_fill`; 4 or 8 bytes per transition) or by testing the boxes of the
live states that can reach the cell (:func:`propagate_scan`: the window
``t - reach_hi .. t - reach_lo`` of the model's extreme offsets).
"""

from __future__ import annotations

from symcontrol.kernels import startup  # numba's registries, loaded lean, before any kernel

import numpy as np
from numba import njit

from symcontrol.kernels.fixpoint import _unravel, next_index, wrap_box, wrapped_flat
from symcontrol.kernels.posts import _box_count

startup.invalidate_stale_cache(__file__, "posts.py", "rules.py", "fixpoint.py")


@njit(cache=True)
def largest_volume(post):
    """The most cells any enabled pair's box holds (0 when none is enabled)."""
    S, M, _, n = post.shape
    largest = np.int64(0)
    for s in range(S):
        for j in range(M):
            if post[s, j, 0, 0] > post[s, j, 1, 0]:
                continue
            volume = np.int64(1)
            for d in range(n):
                volume *= np.int64(post[s, j, 1, d]) - np.int64(post[s, j, 0, d]) + 1
            largest = max(largest, volume)
    return largest


@njit(cache=True, nogil=True)
def count_bad(begin, end, states, post, grid_strides, period, sat, sat_strides, cap, counters, n_good, first_good):
    """For states ``states[begin:end]``: per enabled pair, the bad cells in its box (clipped to
    ``cap``) into ``counters``; per state, the number of pairs with none into ``n_good`` and the
    first such input (or -1) into ``first_good``. ``sat`` is the padded table of the whole grid
    (two turns along a periodic axis, see :mod:`.fixpoint`)."""
    n = grid_strides.shape[0]
    M = post.shape[1]
    multi = np.empty(n, dtype=np.int64)
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    for q in range(begin, end):
        s = states[q]
        _unravel(s, grid_strides, multi)
        good = 0
        first = -1
        for j in range(M):
            if post[s, j, 0, 0] > post[s, j, 1, 0]:
                continue
            for d in range(n):
                lo[d] = multi[d] + post[s, j, 0, d]
                hi[d] = multi[d] + post[s, j, 1, d]
                if period[d] > 0:
                    wrap_box(lo, hi, d, period[d])
            bad = _box_count(sat, sat_strides, lo, hi, n)
            counters[s * M + j] = min(bad, cap)
            if bad == 0:
                good += 1
                if first < 0:
                    first = j
        n_good[s] = good
        first_good[q] = first


@njit(cache=True, nogil=True)
def pick_good(begin, end, states, post, counters, control):
    """``control[s]`` for ``s`` in ``states[begin:end]``: kept if its counter is 0, else the first
    enabled input with counter 0, else -1."""
    M = post.shape[1]
    for q in range(begin, end):
        s = states[q]
        keep = control[s]
        if keep >= 0 and counters[s * M + keep] == 0:
            continue
        control[s] = -1
        for j in range(M):
            if post[s, j, 0, 0] <= post[s, j, 1, 0] and counters[s * M + j] == 0:
                control[s] = j
                break


@njit(cache=True)
def _row_start(idx, grid_strides):
    flat = np.int64(0)
    for d in range(idx.shape[0]):
        flat += idx[d] * grid_strides[d]
    return flat


# -- CSR of predecessor pairs ------------------------------------------------------------------
# Both passes split the *cells* over threads: a task owns the rows of cells ``begin .. end - 1``
# and visits only the states whose boxes can reach them (a box of ``s`` lies in the flat range
# ``s + flat_lo .. s + flat_hi``), so no two tasks write the same row and each row lists its
# pairs in increasing order, whatever the split.

@njit(cache=True)
def _pairs_into(begin, end, post, grid_strides, listed, flat_lo, flat_hi, offsets, entries, fill):
    """Visit the pairs of listed states whose boxes hold listed cells in ``begin .. end - 1``;
    count them into ``offsets[t + 1]``, or (``fill``) write them at ``entries[offsets[t] ..]``."""
    n = grid_strides.shape[0]
    M = post.shape[1]
    multi = np.empty(n, dtype=np.int64)
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    idx = np.empty(n, dtype=np.int64)
    cursor = offsets[begin:end].copy() if fill else offsets[:0].copy()
    first_state = max(begin - flat_hi, 0)
    last_state = min(end - 1 - flat_lo, listed.shape[0] - 1)
    for s in range(first_state, last_state + 1):
        if not listed[s]:
            continue
        _unravel(s, grid_strides, multi)
        for j in range(M):
            if post[s, j, 0, 0] > post[s, j, 1, 0]:
                continue
            for d in range(n):
                lo[d] = multi[d] + post[s, j, 0, d]
                hi[d] = multi[d] + post[s, j, 1, d]
                idx[d] = lo[d]
            if _row_start(hi, grid_strides) < begin or _row_start(lo, grid_strides) >= end:
                continue
            while True:
                row = _row_start(idx, grid_strides)
                for t in range(max(row, begin), min(row + hi[n - 1] - lo[n - 1] + 1, end)):
                    if not listed[t]:
                        continue
                    if fill:
                        entries[cursor[t - begin]] = s * M + j
                        cursor[t - begin] += 1
                    else:
                        offsets[t + 1] += 1
                if not next_index(idx, lo, hi, n - 1):
                    break


@njit(cache=True, nogil=True)
def csr_count(begin, end, post, grid_strides, listed, flat_lo, flat_hi, offsets):
    """``offsets[t + 1]`` = the number of pairs of listed states whose boxes hold the listed cell
    ``t``, for ``t`` in ``begin .. end - 1`` (``offsets`` zero there on entry)."""
    _pairs_into(begin, end, post, grid_strides, listed, flat_lo, flat_hi, offsets, offsets, False)


@njit(cache=True, nogil=True)
def csr_fill(begin, end, post, grid_strides, listed, flat_lo, flat_hi, offsets, entries):
    """The rows of cells ``begin .. end - 1`` of the CSR table: pair ids ``s * M + j`` at
    ``entries[offsets[t] : offsets[t + 1]]`` (``offsets`` the cumulated counts)."""
    _pairs_into(begin, end, post, grid_strides, listed, flat_lo, flat_hi, offsets, entries, True)


# -- propagation -------------------------------------------------------------------------------

@njit(cache=True)
def _hit(reach, s, p, counters, n_good):
    """Pair ``p`` of live state ``s`` saw a cell of its box flip; whether ``s`` flips now."""
    if reach:
        counters[p] -= 1
        return counters[p] == 0
    if counters[p] != 0:          # already broken by an earlier cell
        return False
    counters[p] = 1
    n_good[s] -= 1
    return n_good[s] == 0


@njit(cache=True)
def _flip(reach, s, j, level, live, bad, value, control, queue, tail):
    """State ``s`` is decided (wins with input ``j`` at ``level + 1``, or leaves the set): record it
    and queue it as a flipped cell; returns the new queue tail."""
    live[s] = 0
    queue[tail] = s
    if reach:
        bad[s] = 0
        value[s] = level + 1
        control[s] = j
    else:
        bad[s] = 1
        control[s] = -1
    return tail + 1


@njit(cache=True, nogil=True)
def propagate_csr(reach, queue, tail, level, offsets, entries, M, counters, n_good, live, bad, value, control):
    """Work off ``queue[:tail]`` (cells that flipped at ``level``) with CSR predecessors.

    Returns ``(tail, last_level, pairs_visited)``; flipped states are appended to ``queue``.
    """
    head = 0
    level_end = tail
    visited = np.int64(0)
    while head < tail:
        if head == level_end:
            level += 1
            level_end = tail
        t = queue[head]
        head += 1
        for e in range(offsets[t], offsets[t + 1]):
            p = np.int64(entries[e])
            s = p // M
            visited += 1
            if live[s] and _hit(reach, s, p, counters, n_good):
                tail = _flip(reach, s, p - s * M, level, live, bad, value, control, queue, tail)
    return tail, level, visited


@njit(cache=True, nogil=True)
def propagate_scan(reach, queue, tail, level, post, grid_strides, grid_shape, period, reach_lo, reach_hi,
                   counters, n_good, live, bad, value, control):
    """As :func:`propagate_csr`, finding the predecessor pairs of a cell ``t`` by testing the
    boxes of the live states in the window ``t - reach_hi .. t - reach_lo``."""
    if period.any():
        return _propagate_scan_periodic(reach, queue, tail, level, post, grid_strides, grid_shape, period,
                                        reach_lo, reach_hi, counters, n_good, live, bad, value, control)
    n = grid_strides.shape[0]
    M = post.shape[1]
    cell = np.empty(n, dtype=np.int64)
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    idx = np.empty(n, dtype=np.int64)
    offset = np.empty(n, dtype=np.int64)
    head = 0
    level_end = tail
    visited = np.int64(0)
    while head < tail:
        if head == level_end:
            level += 1
            level_end = tail
        t = queue[head]
        head += 1
        _unravel(t, grid_strides, cell)
        for d in range(n):
            lo[d] = max(cell[d] - reach_hi[d], 0)
            hi[d] = min(cell[d] - reach_lo[d], grid_shape[d] - 1)
            idx[d] = lo[d]
        while True:
            row = _row_start(idx, grid_strides)
            for d in range(n - 1):
                offset[d] = cell[d] - idx[d]
            for last in range(lo[n - 1], hi[n - 1] + 1):
                s = row + last - lo[n - 1]
                if not live[s]:
                    continue
                offset[n - 1] = cell[n - 1] - last
                for j in range(M):
                    visited += 1
                    # a disabled pair fails on axis 0 (its lower corner lies above its upper one)
                    inside = True
                    for d in range(n):
                        if offset[d] < post[s, j, 0, d] or offset[d] > post[s, j, 1, d]:
                            inside = False
                            break
                    if inside and _hit(reach, s, s * M + j, counters, n_good):
                        tail = _flip(reach, s, j, level, live, bad, value, control, queue, tail)
                        break
            if not next_index(idx, lo, hi, n - 1):
                break
    return tail, level, visited


@njit(cache=True)
def _propagate_scan_periodic(reach, queue, tail, level, post, grid_strides, grid_shape, period, reach_lo,
                             reach_hi, counters, n_good, live, bad, value, control):
    """:func:`propagate_scan` on a grid with periodic axes: the window wraps there (at most one
    turn of source positions, so each state is met once), and a box of offsets ``[a, b]`` holds
    the cell when ``(offset - a) mod period <= b - a``."""
    n = grid_strides.shape[0]
    M = post.shape[1]
    cell = np.empty(n, dtype=np.int64)
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    pos = np.empty(n, dtype=np.int64)
    head = 0
    level_end = tail
    visited = np.int64(0)
    while head < tail:
        if head == level_end:
            level += 1
            level_end = tail
        t = queue[head]
        head += 1
        _unravel(t, grid_strides, cell)
        for d in range(n):
            if period[d] > 0:
                lo[d] = cell[d] - reach_hi[d]
                hi[d] = min(cell[d] - reach_lo[d], lo[d] + period[d] - 1)
            else:
                lo[d] = max(cell[d] - reach_hi[d], 0)
                hi[d] = min(cell[d] - reach_lo[d], grid_shape[d] - 1)
            pos[d] = lo[d]
        empty = False
        for d in range(n):
            if lo[d] > hi[d]:
                empty = True
        if empty:
            continue
        while True:
            s = wrapped_flat(pos, period, grid_strides)
            if live[s]:
                for j in range(M):
                    visited += 1
                    if post[s, j, 0, 0] > post[s, j, 1, 0]:
                        continue
                    inside = True
                    for d in range(n):
                        offset = cell[d] - pos[d]
                        a = post[s, j, 0, d]
                        b = post[s, j, 1, d]
                        if period[d] > 0:
                            if (offset - a) % period[d] > b - a:
                                inside = False
                                break
                        elif offset < a or offset > b:
                            inside = False
                            break
                    if inside and _hit(reach, s, s * M + j, counters, n_good):
                        tail = _flip(reach, s, j, level, live, bad, value, control, queue, tail)
                        break
            if not next_index(pos, lo, hi):      # the window, last axis fastest
                break
    return tail, level, visited
