"""Kernel of the permissive controller table (:func:`symcontrol.control.controller.permissive_table`).

A pair (state ``s``, input ``j``) of a winning state is admissible when every cell
of its post box is winning with a value at most ``bound[s]``: the state's own value
in a stay set, one less elsewhere (what
:meth:`symcontrol.control.controller.ConcreteController.admissible_inputs` tests successor
by successor). The box is walked cell by cell and the walk stops at the first
cell that fails, so a rejected pair usually costs a few cells.
"""

from __future__ import annotations

from symcontrol.kernels import startup  # numba's registries, loaded lean, before any kernel

import numpy as np
from numba import njit

from symcontrol.kernels.fixpoint import _unravel, next_index, wrapped_flat

startup.invalidate_stale_cache(__file__, "fixpoint.py", "posts.py", "rules.py")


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
        _unravel(s, strides, multi)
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
            while True:
                flat = wrapped_flat(index, period, strides)
                if not winning[flat] or value[flat] > limit:
                    good = False
                    break
                if not next_index(index, lo, hi):
                    break
            if good:
                out[s, j] = True
