"""Kernel of the permissive controller table (:func:`symcontrol.scots.permissive_table`).

A pair (state ``s``, input ``j``) of a winning state is admissible when every cell
of its post box is winning with a value at most ``bound[s]``: the state's own value
in a stay set, one less elsewhere (what
:meth:`symcontrol.controller.ConcreteController.admissible_inputs` tests successor
by successor). The box is walked cell by cell and the walk stops at the first
cell that fails, so a rejected pair usually costs a few cells.
"""

from __future__ import annotations

from . import startup  # noqa: F401  (numba's registries, loaded lean, before any kernel)

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def admissible_pairs(begin, end, states, post, shape, strides, period, winning, value, bound, out):
    """For ``states[begin:end]``: ``out[s, j] = True`` for every enabled pair whose post box holds
    only winning cells of value ``<= bound[s]``. Box indices along a periodic axis (``period[d] >
    0``) are read modulo ``period[d]``; a box leaving the grid along another axis is not
    admissible (its successors are no states)."""
    n = shape.shape[0]
    M = post.shape[1]
    multi = np.empty(n, dtype=np.int64)
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    index = np.empty(n, dtype=np.int64)
    for q in range(begin, end):
        s = states[q]
        rem = s
        for d in range(n):
            multi[d] = rem // strides[d]
            rem -= multi[d] * strides[d]
        limit = bound[s]
        for j in range(M):
            if post[s, j, 0, 0] > post[s, j, 1, 0]:
                continue
            inside = True
            for d in range(n):
                lo[d] = multi[d] + post[s, j, 0, d]
                hi[d] = multi[d] + post[s, j, 1, d]
                index[d] = lo[d]
                if period[d] == 0 and (lo[d] < 0 or hi[d] >= shape[d]):
                    inside = False
            if not inside:
                continue
            good = True
            while good:
                flat = np.int64(0)
                for d in range(n):
                    k = index[d]
                    if period[d] > 0:
                        k = k % period[d]
                    flat += k * strides[d]
                if not winning[flat] or value[flat] > limit:
                    good = False
                    break
                d = n - 1  # odometer over the box, last axis fastest
                while d >= 0:
                    index[d] += 1
                    if index[d] <= hi[d]:
                        break
                    index[d] = lo[d]
                    d -= 1
                if d < 0:
                    break
            if good:
                out[s, j] = True
