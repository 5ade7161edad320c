"""A pointwise function seen as a vectorized one: compiled by numba on first use, cached on disk.

A user's ``f(x, u)`` (or a flow ``post(x, u, tau)`` bound to a time) is written for one state
and one input; simulation and the reference integrators call it on arrays of pairs.
:class:`CompiledBatch` compiles a small generated loop around it (:mod:`symcontrol.kernels.generated`)
and falls back to plain Python when numba cannot compile the function.
"""

from __future__ import annotations

import logging
from typing import Callable

import numpy as np

from symcontrol.core.errors import InvalidSetError

__all__ = ["CompiledBatch"]

log = logging.getLogger(__name__)


class CompiledBatch:
    """The vectorized view of a pointwise function, compiled on first use (and cached on disk)."""

    def __init__(self, func: Callable, state_dim: int, input_dim: int = 1) -> None:
        self.func = func
        self.state_dim = state_dim
        self._input_dim = input_dim
        self._kernel = None

    def __call__(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(np.atleast_2d(x), dtype=float)
        u = np.ascontiguousarray(np.atleast_2d(u), dtype=float)
        if x.shape[0] != u.shape[0]:
            if min(x.shape[0], u.shape[0]) != 1:
                raise InvalidSetError(f"x and u must have as many rows (or one), got {x.shape[0]} and {u.shape[0]}")
            rows = max(x.shape[0], u.shape[0])
            x = np.ascontiguousarray(np.broadcast_to(x, (rows, x.shape[1])))
            u = np.ascontiguousarray(np.broadcast_to(u, (rows, u.shape[1])))
        out = np.empty((x.shape[0], self.state_dim))
        self._compiled()(x, u, out)
        return out

    def _compiled(self) -> Callable:
        if self._kernel is None:
            # lazy: numba loads only when a pointwise f is first evaluated on arrays
            from numba import njit
            from numba.core.errors import NumbaError

            from symcontrol.kernels.generated import load_module  # lazy: numba
            from symcontrol.kernels.templates import BATCH_SOURCE, HEADER

            module = load_module(HEADER + BATCH_SOURCE, {"f": njit(self.func)})
            probe = np.zeros((1, self.state_dim))
            try:
                module.rhs_batch(probe, np.zeros((1, max(1, self._input_dim))), np.empty((1, self.state_dim)))
                self._kernel = module.rhs_batch
            except NumbaError as exc:
                # f calls plain Python numba cannot compile: evaluate it in Python (slow, but right).
                log.warning("f cannot be compiled by numba as written (%s); it is evaluated in Python",
                            str(exc).splitlines()[0])
                self._kernel = self._python_batch
        return self._kernel

    def _python_batch(self, x: np.ndarray, u: np.ndarray, out: np.ndarray) -> None:
        for p in range(x.shape[0]):
            out[p] = np.asarray(self.func(x[p], u[p]), dtype=float).reshape(-1)
