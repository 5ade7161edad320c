"""Post-box offsets, stored in the smallest signed integer type that holds them.

Every model stores, per (state, input) pair, the lower and upper corner of its successor
box as offsets from the state's own multi-index (:class:`~symcontrol.abstraction.model.SymbolicModel`).
They are small: int8 for every model so far.
"""

from __future__ import annotations

import numpy as np

from symcontrol.core.errors import ModelSizeError

__all__ = ["OFFSET_DTYPES", "narrow", "fitting_dtype"]

#: The integer types offsets are stored in, narrowest first.
OFFSET_DTYPES = (np.int8, np.int16, np.int32)


def narrow(post: np.ndarray) -> np.ndarray:
    """Smallest signed integer type holding every offset."""
    lo, hi = (int(post.min()), int(post.max())) if post.size else (0, 0)
    for dtype in OFFSET_DTYPES:
        info = np.iinfo(dtype)
        if info.min <= lo and hi <= info.max:
            return post.astype(dtype, copy=False)
    raise ModelSizeError(f"post-box offsets {lo}..{hi} do not fit 32-bit integers")


def fitting_dtype(stats: np.ndarray, current: np.dtype, n: int) -> np.dtype:
    """The smallest offset type, no narrower than ``current``, holding the chunk's offsets."""
    some = stats[:, 0] > 0
    if not some.any():
        return np.dtype(current)
    lo = int(stats[some, 2 : 2 + n].min())
    hi = int(stats[some, 2 + n :].max())
    for dtype in OFFSET_DTYPES:
        info = np.iinfo(dtype)
        if info.min <= lo and hi <= info.max and np.dtype(dtype).itemsize >= np.dtype(current).itemsize:
            return np.dtype(dtype)
    raise ModelSizeError(f"post-box offsets {lo}..{hi} do not fit 32-bit integers")
