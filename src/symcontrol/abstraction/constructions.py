"""How successors are computed: the paper's S_qD and the growth-bound cell abstraction.

A construction turns a nominal successor ``xi_{x,u}(tau)`` into a box of grid
indices. :class:`PaperConstruction` is the transition relation of S_qD
(Section 4); :class:`GrowthBoundConstruction` covers the growth-bound box of a
cell (Remark 4.3). :func:`covering` gives the kernel's rule, radii and padding.

A new construction is one class here with ``name``, ``covering(grid, inputs, tau)``,
``measurement(eta)``, ``margin_for(sampled)`` and ``parameters()``: the builder asks
nothing else of it (:mod:`symcontrol.abstraction.builder`), and
:class:`~symcontrol.abstraction.model.SymbolicModel` offers it to users as one factory.

:data:`SCOTS` is the one word users say for SCOTS v0.2's conventions (``profile=sc.SCOTS``,
``sc.SCOTS(substeps=5)`` for its examples with 5 RK4 steps); :class:`Cover` and
:class:`ScotsProfile` are what it sets, internally.
"""

from __future__ import annotations

import enum
import math
from fractions import Fraction
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from symcontrol.core.checks import member, show
from symcontrol.core.errors import ArgumentTypeError, BoundError, InvalidSetError
from symcontrol.dynamics.deltafc import DeltaFCBound
from symcontrol.dynamics.margins import IntegrationMargin, NoMargin, default_margin
from symcontrol.dynamics.system import SampledSystem
from symcontrol.kernels import rules as _posts
from symcontrol.space.grid import Grid
from symcontrol.space.quantization import Quantization

__all__ = ["Cover", "Covering", "PaperConstruction", "GrowthBoundConstruction", "Construction", "ScotsProfile",
           "SCOTS", "covering"]


@dataclass(frozen=True)
class Covering:
    """What the post kernel needs from a construction.

    Attributes
    ----------
    rule
        ``RULE_LATTICE``, ``RULE_EXACT_COVER`` or ``RULE_SCOTS`` of :mod:`symcontrol.kernels.posts`.
    radius
        Half-width of the post box per input ``(M, n)``, measurement error included;
        ``None`` when the growth bound is evaluated per cell (``radii`` below).
    z
        ``RULE_SCOTS``: SCOTS's padding of the box by the measurement error.
        ``RULE_EXACT_COVER``: the radius of a stationary dimension (``r0``, or -1 where a
        measurement error rules it out; see :mod:`symcontrol.kernels.posts`).
    r0
        Cell radius the growth bound starts from (eta/2 + measurement error).
    radii
        The growth bound itself when it depends on the cell (a :class:`~symcontrol.dynamics.growth.Radii`).
    pad
        Added to the radius after the growth bound (the measurement error for the exact cover).
    """

    rule: int
    radius: np.ndarray | None
    z: np.ndarray
    r0: np.ndarray
    radii: object = None
    pad: np.ndarray | None = None
    #: Also enclose each cell's reachable set directly and cover the intersection (see
    #: :class:`GrowthBoundConstruction`'s ``cell_enclosure``).
    cell_enclosure: bool = False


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
        :func:`~symcontrol.dynamics.growth.default_margin` (none for closed-form flows).
    """

    bound: DeltaFCBound
    quantization: Quantization
    finite_inputs: bool = True
    integration_margin: IntegrationMargin | None = None
    name: str = field(default="paper", init=False)

    def rigour(self, sampled: SampledSystem) -> tuple[list[str], list[str]]:
        """What is estimated (not bounded) and what is assumed in this construction's models."""
        estimated, assumed = _integration_rigour(sampled)
        assumed.append(f"the delta-FC bound beta, gamma given by hand ({self.bound.description})")
        return estimated, assumed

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

    def covering(self, grid: Grid, inputs: np.ndarray, tau: float) -> Covering:
        """The lattice rule of S_qD with radius ``beta(theta, tau) + eta`` for every input."""
        q = self.quantization
        # A periodic dimension refines eta to tile its turn (never coarser): the radius keeps the
        # quantization's eta, which is then at least the spacing -- sound (the argument of
        # docs/guarantees.md needs spacing <= eta), only as conservative as asked.
        line = np.array([d not in grid.periodic for d in range(grid.ndim)])
        q_eta = np.broadcast_to(np.asarray(q.eta, dtype=float), (grid.ndim,))
        if not np.allclose(grid.eta[line], q_eta[line]) or np.any(grid.eta > q_eta * (1 + 1e-12)):
            raise InvalidSetError(f"grid spacing {grid.eta.tolist()} differs from the quantization's eta={q.eta}")
        if abs(q.tau - tau) > 1e-15 * max(1.0, q.tau):
            raise InvalidSetError(f"sampling time {tau} differs from the quantization's tau={q.tau}")
        n = grid.ndim
        radius = np.full((inputs.shape[0], n), self.radius())
        return Covering(_posts.RULE_LATTICE, radius, np.zeros(n), grid.eta / 2.0)

    def measurement(self, eta: np.ndarray) -> np.ndarray:
        """S_qD assumes exact measurements."""
        return np.zeros_like(eta)

    def parameters(self) -> dict:
        q = self.quantization
        return {"tau": q.tau, "eta": q.eta, "mu": q.mu, "theta": q.theta, "epsilon": q.epsilon,
                "radius": self.radius(), "finite_inputs": self.finite_inputs,
                "bound": self.bound.description}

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
    return member(Cover, value, InvalidSetError, "cover must be 'exact' or 'scots', got {value}")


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
        SCOTS v0.2's rule (what ``profile=sc.SCOTS`` sets).
    measurement_error
        Bound ``z`` on the state measurement error, added to the cell radius
        before the growth bound and to the box after it (as SCOTS does).
        ``None`` means SCOTS's default ``eta / 1e10`` with ``cover="scots"`` and 0
        otherwise.
    integration_margin
        Extra radius for the integration error of the nominal successor; ``None``
        means :func:`~symcontrol.dynamics.growth.default_margin` for ``cover="exact"`` and no
        margin for ``cover="scots"`` (SCOTS adds none).
    cell_enclosure
        ``True``: also enclose the reachable set of the whole cell directly, by validated Taylor
        integration from the cell's box (:meth:`Taylor.enclose(..., upper=)
        <symcontrol.dynamics.taylor.Taylor.enclose>`), and cover the intersection of that box with
        the growth-bound box: two sound enclosures intersect to a sound one. Needs a validated
        integrator and a growth bound per input.
    """

    growth_bound: object  # GrowthBound, PointwiseGrowthBound or LocalGrowthBound: anything with .radii()
    cover: Cover | str = Cover.EXACT
    measurement_error: float | Sequence[float] | None = None
    integration_margin: IntegrationMargin | None = None
    cell_enclosure: bool = False
    name: str = field(default="growth-bound", init=False)

    def __post_init__(self) -> None:
        if not callable(getattr(self.growth_bound, "radii", None)):
            raise ArgumentTypeError(
                f"growth_bound must be a GrowthBound, PointwiseGrowthBound or LocalGrowthBound, got "
                f"{type(self.growth_bound).__name__}; wrap a function r(r0, inputs, tau) as GrowthBound(r)"
            )
        object.__setattr__(self, "cover", as_cover(self.cover))

    def measurement(self, eta: np.ndarray) -> np.ndarray:
        """The measurement-error bound ``z`` per dimension."""
        if self.measurement_error is None:
            return eta / 1e10 if self.cover == Cover.SCOTS else np.zeros_like(eta)
        try:
            z = np.broadcast_to(np.asarray(self.measurement_error, dtype=float), eta.shape).copy()
        except (TypeError, ValueError, OverflowError):
            raise BoundError(
                f"measurement_error must be a number or one per dimension ({eta.shape[0]}), "
                f"got {show(self.measurement_error)}"
            ) from None
        if not np.all(np.isfinite(z)) or np.any(z < 0):
            raise BoundError(f"measurement_error must be finite and >= 0, got {self.measurement_error}")
        return z

    def rigour(self, sampled: SampledSystem) -> tuple[list[str], list[str]]:
        """What is estimated (not bounded) and what is assumed in this construction's models."""
        estimated, assumed = _integration_rigour(sampled)
        bound = self.growth_bound
        default = f"the growth bound {getattr(bound, 'description', type(bound).__name__)!r} (assumed sound)"
        for kind, items, fallback in (("estimated", estimated, None), ("assumed", assumed, default)):
            text = getattr(bound, kind, fallback)
            if text:
                items.append(text)
        if self.cover == Cover.SCOTS:
            estimated.append("SCOTS's cover (floating-point faces, not rounded outward)")
        if self.measurement_error is not None and np.any(np.asarray(self.measurement_error, dtype=float) > 0):
            assumed.append(f"the measurement error is at most {show(self.measurement_error)}")
        return estimated, assumed

    def margin_for(self, sampled: SampledSystem) -> IntegrationMargin:
        if self.integration_margin is not None:
            return self.integration_margin
        return NoMargin() if self.cover == Cover.SCOTS else default_margin(sampled)

    def covering(self, grid: Grid, inputs: np.ndarray, tau: float) -> Covering:
        """The exact cover of ``[xi - r - z, xi + r + z]`` with ``r`` the growth bound from radius
        ``eta/2 + z``, or SCOTS's rule (box padded by ``z`` in the kernel)."""
        z = self.measurement(grid.eta)
        if self.cover == Cover.SCOTS:
            r0 = grid.eta / 2.0 + z
            rule, pad, kernel_z = _posts.RULE_SCOTS, np.zeros_like(z), z
        else:
            # The stored grid point is the rounding of the lattice point k eta: the cell the
            # growth bound starts from is grown by a bound on that difference, so it travels
            # through the dynamics (to coupled coordinates too).
            r0 = grid.eta / 2.0 + z + grid_point_rounding(grid)
            # For the exact cover the kernel's z marks a stationary dimension's radius (see
            # kernels.posts); with a measurement error the cell must grow, so none is stationary.
            rule, pad, kernel_z = _posts.RULE_EXACT_COVER, z, np.where(z == 0.0, r0, -1.0)
        radii = self.growth_bound.radii(r0, inputs, tau)
        if radii.per_input is None:
            if self.cell_enclosure:
                raise InvalidSetError("cell_enclosure=True intersects with a growth bound per input; this growth "
                                      f"bound ({self.growth_bound!r}) depends on the cell")
            return Covering(rule, None, kernel_z, r0, radii, pad)
        radius = np.ascontiguousarray(radii.per_input + pad)
        return Covering(rule, radius, kernel_z, r0, radii, pad, self.cell_enclosure and rule != _posts.RULE_SCOTS)

    def parameters(self) -> dict:
        return {"cover": self.cover.value, "growth_bound": getattr(self.growth_bound, "description", ""),
                "cell_enclosure": self.cell_enclosure}


Construction = PaperConstruction | GrowthBoundConstruction


def _integration_rigour(sampled: SampledSystem) -> tuple[list[str], list[str]]:
    """The integrator's estimated and assumed parts, and the structure the system declares."""
    integ, system = sampled.integrator, sampled.system
    estimated = [text for text in [getattr(integ, "estimated", f"the integrator {integ!r} (no error bound)")] if text]
    assumed = [text for text in [getattr(integ, "assumed", None)] if text]
    if system.translation_invariant and not getattr(system, "invariance_detected", False):
        assumed.append(f"f does not read the coordinates {list(system.translation_invariant)} (declared, "
                       "checked at samples)")
    return estimated, assumed


def grid_point_rounding(grid: Grid) -> np.ndarray:
    """A bound, per dimension, on ``|(first + i eta) - k eta|``: the stored grid point against the
    lattice point it rounds (three roundings, each at most half an ulp of the largest magnitude),
    plus, in a periodic dimension, the seam ``|P - n eta|`` (a state there may lie that far beyond
    the cell it is assigned, see :meth:`~symcontrol.space.grid.Grid.containing_cells`; a post box's
    index read a turn away stands for a cell shifted by ``n eta``, not ``P``, a difference far
    below the cover's guard)."""
    extent = np.maximum(np.maximum(np.abs(grid.first), np.abs(grid.last)),
                        (np.asarray(grid.shape) - 1) * grid.eta)
    return np.where(exact_lattice(grid), 0.0, extent * 2.0**-49 + 2.0 * grid.seam)


def exact_lattice(grid: Grid) -> np.ndarray:
    """Per dimension, whether every stored grid point ``first + i eta`` is computed exactly and
    equals its lattice point ``k eta`` (dyadic spacing and first point, and few enough bits), so
    that no rounding of the grid point needs to travel through the dynamics. Never on a
    periodic dimension (its seam)."""
    out = np.zeros(grid.ndim, dtype=bool)
    for d in range(grid.ndim):
        eta, first = Fraction(float(grid.eta[d])), Fraction(float(grid.first[d]))
        k0 = int(grid.first_index[d])
        dyadic = all(v.denominator & (v.denominator - 1) == 0 for v in (eta, first))
        if d in grid.periodic or not dyadic or first != k0 * eta:
            continue
        # first + i eta for i < shape: multiples of the finer denominator below 2^53 of it are exact
        unit = Fraction(1, max(eta.denominator, first.denominator))
        largest = (abs(first) + (grid.shape[d] - 1) * eta) / unit
        out[d] = largest < 2**52
    return out


def covering(construction: Construction, grid: Grid, inputs: np.ndarray, sampled: SampledSystem) -> Covering:
    """The kernel's covering rule and radii for ``construction`` (each construction owns its rule)."""
    if not hasattr(construction, "covering"):
        raise ArgumentTypeError(f"unknown construction {construction!r}: it has no covering rule")
    return construction.covering(grid, inputs, sampled.tau)


@dataclass(frozen=True)
class ScotsProfile:
    """Everything that makes a model SCOTS v0.2's, in one named setting.

    SCOTS rounds the grid with ``llround`` and ``eta/1e10``, pads post boxes by
    a measurement error of ``eta/1e10`` and rounds their faces up
    (:attr:`Cover.SCOTS`), integrates with RK4 of ``substeps`` steps and adds no
    integration margin, avoids the cells whose centre lies in an obstacle grown
    by ``eta/2 + 1e-10``, and reads targets and obstacles the same way in
    synthesis (:attr:`~symcontrol.specs.spec.Semantics.SCOTS`). Its examples use 10
    substeps for the vehicle and 5 for the aircraft.
    """

    substeps: int = 10
    name: str = field(default="scots", init=False)

    def __post_init__(self) -> None:
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, (int, np.integer)) or self.substeps < 1:
            raise InvalidSetError(f"the SCOTS profile needs an integer number of RK4 substeps >= 1, got {self.substeps!r}")

    def __call__(self, *, substeps: int) -> "ScotsProfile":
        """The same conventions with another number of RK4 substeps: ``sc.SCOTS(substeps=5)``."""
        return ScotsProfile(substeps)

    def __repr__(self) -> str:
        return "SCOTS" if self.substeps == 10 else f"SCOTS(substeps={self.substeps})"


#: SCOTS v0.2's conventions with its vehicle example's 10 RK4 substeps.
SCOTS = ScotsProfile()
