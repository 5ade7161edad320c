"""Which pairs' tubes meet an unsafe cell: summed-area-table queries over tube boxes.

See :mod:`symcontrol.abstraction.tubes`.
"""

from __future__ import annotations

from symcontrol.kernels import startup  # numba's registries, loaded lean, before any kernel

import numpy as np
from numba import njit

from symcontrol.kernels.posts import _box_count

startup.invalidate_stale_cache(__file__, "posts.py")


@njit(cache=True, nogil=True)
def unsafe_tubes(multi, rows, offsets, shape, period, sat, sat_strides, outside_unsafe, enabled, bad):
    """``bad[p, j]`` for every enabled pair whose tube box (``multi[p] + offsets[rows[p], j]``) holds a
    cell that ``sat`` (a padded summed-area table) counts, or leaves the grid along a dimension that
    is not periodic when ``outside_unsafe``. Along a periodic dimension (``period[d]`` cells) the box
    is read modulo the turn, as one range or two."""
    n = multi.shape[1]
    M = offsets.shape[1]
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    first_lo = np.empty(n, dtype=np.int64)
    first_hi = np.empty(n, dtype=np.int64)
    second_lo = np.empty(n, dtype=np.int64)
    second_hi = np.empty(n, dtype=np.int64)
    for p in range(multi.shape[0]):
        r = rows[p]
        for j in range(M):
            if not enabled[p, j]:
                continue
            hit = False
            empty = False
            split = 0  # bit d: the periodic range of dimension d comes in two pieces
            for d in range(n):
                a = multi[p, d] + np.int64(offsets[r, j, 0, d])
                b = multi[p, d] + np.int64(offsets[r, j, 1, d])
                if period[d] > 0:
                    turn = period[d]
                    if b - a + 1 >= turn:
                        first_lo[d] = 0
                        first_hi[d] = turn - 1
                    else:
                        start = a % turn
                        stop = start + (b - a)
                        first_lo[d] = start
                        first_hi[d] = min(stop, turn - 1)
                        if stop > turn - 1:
                            split |= 1 << d
                            second_lo[d] = 0
                            second_hi[d] = stop - turn
                else:
                    if a < 0 or b > shape[d] - 1:
                        hit = hit or outside_unsafe
                    first_lo[d] = max(a, 0)
                    first_hi[d] = min(b, shape[d] - 1)
                    if first_lo[d] > first_hi[d]:
                        empty = True
            if not hit and not empty:
                # every combination of the pieces: bit d of `choice` picks dimension d's second piece
                for choice in range(1 << n):
                    if choice & ~split:
                        continue
                    for d in range(n):
                        if (choice >> d) & 1:
                            lo[d] = second_lo[d]
                            hi[d] = second_hi[d]
                        else:
                            lo[d] = first_lo[d]
                            hi[d] = first_hi[d]
                    if _box_count(sat, sat_strides, lo, hi, n) > 0:
                        hit = True
                        break
            bad[p, j] = hit
