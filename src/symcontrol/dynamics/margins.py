"""Integration margins: extra radius covering the error of the computed nominal successor.

A growth-bound abstraction is only as sound as the computation of the nominal successor
``xi_{x_c,u}(tau)``:

* :class:`~symcontrol.dynamics.integrators.ClosedForm` flows are exact up to rounding, so
  no margin is needed;
* :class:`~symcontrol.dynamics.integrators.RK4` has a truncation error; :class:`StepDoublingMargin`
  estimates it per pair as ``safety * |RK4_n - RK4_2n|`` (Richardson: the error of
  RK4_n is about ``16/15`` of that difference), which is an estimate, not a proof;
* :class:`~symcontrol.dynamics.integrators.SolveIVP` is as accurate as its tolerances;
  :class:`AbsoluteMargin` adds a fixed amount.

SCOTS adds no margin; its profile in symcontrol does the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from symcontrol.core.errors import BoundError
from symcontrol.dynamics.integrators import RK4
from symcontrol.dynamics.system import SampledSystem

__all__ = ["IntegrationMargin", "NoMargin", "AbsoluteMargin", "StepDoublingMargin", "ToleranceMargin",
           "default_margin"]


class IntegrationMargin(Protocol):
    """Extra radius covering the error of the computed nominal successor."""

    def __call__(self, sampled: SampledSystem, x: np.ndarray, u: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """Margin per pair, shape ``(P, n)`` (or broadcastable to it)."""
        ...


@dataclass(frozen=True)
class NoMargin:
    """No margin: right for exact (closed-form) flows, and SCOTS's convention."""

    def __call__(self, sampled, x, u, xi):
        return np.zeros((1, xi.shape[-1]))


@dataclass(frozen=True)
class AbsoluteMargin:
    """A fixed margin, scalar or per component."""

    value: float | tuple[float, ...]

    def __call__(self, sampled, x, u, xi):
        value = np.asarray(self.value, dtype=float)
        if np.any(value < 0):
            raise BoundError(f"an integration margin must be >= 0, got {self.value}")
        return np.broadcast_to(value, (1, xi.shape[-1])).copy()


@dataclass(frozen=True)
class StepDoublingMargin:
    """``safety * |xi_RK4(n) - xi_RK4(2n)|`` per pair and component (an error estimate)."""

    safety: float = 2.0

    def __call__(self, sampled, x, u, xi):
        integ = sampled.integrator
        if not isinstance(integ, RK4):
            raise BoundError(f"StepDoublingMargin needs an RK4 integrator, got {integ!r}")
        finer = RK4(2 * integ.substeps).flow(sampled.system, x, u, sampled.tau)
        return self.safety * np.abs(xi - finer)


@dataclass(frozen=True)
class ToleranceMargin:
    """``factor * (rtol * |xi| + atol)`` from an adaptive integrator's tolerances."""

    factor: float = 10.0

    def __call__(self, sampled, x, u, xi):
        integ = sampled.integrator
        rtol = float(integ.rtol)
        atol = float(integ.atol)
        return self.factor * (rtol * np.abs(xi) + atol)


def default_margin(sampled: SampledSystem) -> IntegrationMargin:
    """The margin symcontrol adds unless told otherwise: none for exact (closed-form) flows and
    for validated enclosures (:class:`~symcontrol.dynamics.taylor.Taylor`: the build covers the
    enclosure itself), :class:`StepDoublingMargin` for RK4, :class:`ToleranceMargin` for solve_ivp."""
    integ = sampled.integrator
    if getattr(integ, "exact", False) or (getattr(integ, "verified", False) and hasattr(integ, "enclose")):
        return NoMargin()  # exact, or a validated enclosure whose radius the build adds itself
    if isinstance(integ, RK4):
        return StepDoublingMargin()
    if hasattr(integ, "rtol") and hasattr(integ, "atol"):
        return ToleranceMargin()
    raise BoundError(f"no default integration margin for {integ!r}; pass integration_margin=...")
