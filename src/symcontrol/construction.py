"""How successors are computed: the paper's S_qD and the growth-bound cell abstraction.

A construction turns a nominal successor ``xi_{x,u}(tau)`` into a box of grid
indices. :class:`PaperConstruction` is the transition relation of S_qD
(Section 4); :class:`GrowthBoundConstruction` covers the growth-bound box of a
cell (Remark 4.3). :func:`covering` gives the kernel's rule, radii and padding.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .bounds import DeltaFCBound
from .errors import ArgumentTypeError, BoundError, InvalidSetError
from .grid import Grid
from .growth import GrowthBound, IntegrationMargin, NoMargin, default_margin
from .kernels import posts as _posts
from .quantization import Quantization
from .system import SampledSystem

__all__ = ["Cover", "PaperConstruction", "GrowthBoundConstruction", "Construction", "covering"]


@dataclass(frozen=True)
class PaperConstruction:
    """The transition relation of S_qD (Section 4).

    Parameters
    ----------
    bound
        The delta-FC functions beta, gamma.
    quantization
        ``(tau, eta, mu, theta)`` and ``epsilon``.
    finite_inputs
        Remark 4.2: the concrete system is driven only by the finitely many input
        values of ``[U]_mu`` (the refined controller applies exactly those), so
        ``gamma(mu, tau)`` is left out of the radius. ``False`` keeps it and then
        needs a bound with gamma.
    integration_margin
        Extra radius for the integration error of ``xi``; ``None`` means
        :func:`~symcontrol.growth.default_margin` (none for closed-form flows).
    """

    bound: DeltaFCBound
    quantization: Quantization
    finite_inputs: bool = True
    integration_margin: IntegrationMargin | None = None
    name: str = field(default="paper", init=False)

    def margin_for(self, sampled: SampledSystem) -> IntegrationMargin:
        """Theorem 4.1 assumes exact ``xi``; an approximate flow gets :func:`default_margin`."""
        return self.integration_margin if self.integration_margin is not None else default_margin(sampled)

    def __post_init__(self) -> None:
        if not isinstance(self.bound, DeltaFCBound):
            raise ArgumentTypeError(
                f"bound must be a DeltaFCBound, got {type(self.bound).__name__}; "
                "wrap functions beta(r, t) (and gamma) as DeltaFCBound(beta, gamma)"
            )
        if not isinstance(self.quantization, Quantization):
            raise ArgumentTypeError(f"quantization must be a Quantization, got {type(self.quantization).__name__}")

    def radius(self) -> float:
        """``beta(theta, tau) + gamma(mu, tau) + eta`` (gamma dropped under Remark 4.2)."""
        q = self.quantization
        value = float(self.bound.beta(q.theta, q.tau)) + q.eta
        if not self.finite_inputs:
            value += float(self.bound.gamma(q.mu, q.tau))
        if not math.isfinite(value) or value < 0:
            raise BoundError(f"beta(theta, tau) + gamma + eta must be a finite non-negative number, got {value}")
        return value


class Cover(str, enum.Enum):
    """How the cells covering a growth-bound box are chosen."""

    #: The fewest closed cells; a box that is exactly a cell gives that cell alone.
    EXACT = "exact"
    #: SCOTS v0.2's rule: boxes padded by ``z`` on both sides, faces rounded up.
    SCOTS = "scots"


def as_cover(value: "Cover | str") -> Cover:
    try:
        return Cover(value)
    except ValueError:
        raise InvalidSetError(f"cover must be 'exact' or 'scots', got {value!r}") from None


@dataclass(frozen=True)
class GrowthBoundConstruction:
    """Cell abstraction: successors cover ``[xi - r(u), xi + r(u)]`` (Remark 4.3).

    Parameters
    ----------
    growth_bound
        ``r(r0, u, tau)``; the cell radius ``r0`` is ``eta/2 + measurement_error``.
    cover
        :attr:`Cover.EXACT` (``"exact"``): the fewest closed cells covering the box
        (see :mod:`symcontrol.kernels.posts`); :attr:`Cover.SCOTS` (``"scots"``):
        SCOTS v0.2's rule.
    measurement_error
        Bound ``z`` on the state measurement error, added to the cell radius
        before the growth bound and to the box after it (as SCOTS does).
        ``None`` means SCOTS's default ``eta / 1e10`` with ``cover="scots"`` and 0
        otherwise.
    integration_margin
        Extra radius for the integration error of the nominal successor; ``None``
        means :func:`~symcontrol.growth.default_margin` for ``cover="exact"`` and no
        margin for ``cover="scots"`` (SCOTS adds none).
    """

    growth_bound: GrowthBound
    cover: Cover | str = Cover.EXACT
    measurement_error: float | Sequence[float] | None = None
    integration_margin: IntegrationMargin | None = None
    name: str = field(default="growth-bound", init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.growth_bound, GrowthBound):
            raise ArgumentTypeError(
                f"growth_bound must be a GrowthBound, got {type(self.growth_bound).__name__}; "
                "wrap a function r(r0, inputs, tau) as GrowthBound(r)"
            )
        object.__setattr__(self, "cover", as_cover(self.cover))

    def measurement(self, eta: np.ndarray) -> np.ndarray:
        """The measurement-error bound ``z`` per dimension."""
        if self.measurement_error is None:
            return eta / 1e10 if self.cover == Cover.SCOTS else np.zeros_like(eta)
        try:
            z = np.broadcast_to(np.asarray(self.measurement_error, dtype=float), eta.shape).copy()
        except (TypeError, ValueError):
            raise BoundError(
                f"measurement_error must be a number or one per dimension ({eta.shape[0]}), "
                f"got {self.measurement_error!r}"
            ) from None
        if not np.all(np.isfinite(z)) or np.any(z < 0):
            raise BoundError(f"measurement_error must be finite and >= 0, got {self.measurement_error}")
        return z

    def margin_for(self, sampled: SampledSystem) -> IntegrationMargin:
        if self.integration_margin is not None:
            return self.integration_margin
        return NoMargin() if self.cover == Cover.SCOTS else default_margin(sampled)


Construction = PaperConstruction | GrowthBoundConstruction


def covering(
    construction: Construction, grid: Grid, inputs: np.ndarray, sampled: SampledSystem
) -> tuple[int, np.ndarray, np.ndarray]:
    """The kernel's covering rule, the radius per input ``(M, n)`` and SCOTS's padding ``z``."""
    n, M = grid.ndim, inputs.shape[0]
    if isinstance(construction, PaperConstruction):
        q = construction.quantization
        if not np.allclose(grid.eta, q.eta):
            raise InvalidSetError(f"grid spacing {grid.eta.tolist()} differs from the quantization's eta={q.eta}")
        if abs(q.tau - sampled.tau) > 1e-15 * max(1.0, q.tau):
            raise InvalidSetError(f"sampling time {sampled.tau} differs from the quantization's tau={q.tau}")
        radius = np.full((M, n), construction.radius())
        return _posts.RULE_LATTICE, radius, np.zeros(n)
    if isinstance(construction, GrowthBoundConstruction):
        z = construction.measurement(grid.eta)
        r0 = grid.eta / 2.0 + z
        radius = construction.growth_bound(r0, inputs, sampled.tau)
        if construction.cover == Cover.SCOTS:
            return _posts.RULE_SCOTS, np.ascontiguousarray(radius), z
        return _posts.RULE_EXACT_COVER, np.ascontiguousarray(radius + z), np.zeros(n)
    raise InvalidSetError(f"unknown construction {construction!r}")
