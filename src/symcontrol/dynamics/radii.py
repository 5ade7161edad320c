"""How a growth bound reaches the post kernel: radii per input, per chunk of cells, or pointwise."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["Radii"]


@dataclass(frozen=True)
class Radii:
    """How a growth bound reaches the post kernel: exactly one field is set.

    ``per_input``: radii ``(M, n)`` shared by every cell; ``per_chunk``: a function
    of the cell centres of a chunk ``(S, n)`` returning ``(S, M, n)``; ``pointwise``:
    the user's ``r(x_c, r0, u, tau)``, compiled into the kernel.
    """

    per_input: np.ndarray | None = None
    per_chunk: Callable[[np.ndarray], np.ndarray] | None = None
    pointwise: Callable | None = None
