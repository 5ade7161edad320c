"""Componentwise growth bounds and integration margins (cell abstractions).

A growth bound maps the radius ``r0`` of a cell around ``x_c`` to a radius
``r(u)`` such that every trajectory from the cell under the constant input
``u`` ends, after ``tau``, within ``[xi_{x_c,u}(tau) - r(u), xi_{x_c,u}(tau) + r(u)]``
(componentwise). Remark 4.3 of the paper allows any such over-approximation
of ``Post_u(B_epsilon(x_q))`` in place of the ball of Section 4.

* :class:`GrowthBound` wraps a user function ``r(r0, u, tau)``;
* :meth:`GrowthBound.metzler` is the linear bound of SCOTS v0.2: with a Metzler
  matrix ``L(u)`` bounding the Jacobian (``L_ii >= d f_i/d x_i``,
  ``L_ij >= |d f_i/d x_j|``) and a disturbance bound ``w``,
  ``r(tau) = e^{L tau} r0 + int_0^tau e^{L s} w ds``;
* :meth:`GrowthBound.from_delta_fc` bridges the paper's scalar delta-FC bound:
  ``r_i = beta(max r0, tau) + gamma(mu, tau)`` in every component.

The nominal successor ``xi_{x_c,u}(tau)`` is computed by an integrator, and a
growth-bound abstraction is only as sound as that computation:

* :class:`~symcontrol.dynamics.system.ClosedForm` flows are exact up to rounding, so
  no margin is needed;
* :class:`~symcontrol.dynamics.system.RK4` has a truncation error; :class:`StepDoublingMargin`
  estimates it per pair as ``safety * |RK4_n - RK4_2n|`` (Richardson: the error of
  RK4_n is about ``16/15`` of that difference), which is an estimate, not a proof;
* :class:`~symcontrol.dynamics.system.SolveIVP` is as accurate as its tolerances;
  :class:`AbsoluteMargin` adds a fixed amount.

SCOTS adds no margin; its profile in symcontrol does the same.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from symcontrol.dynamics.bounds import DeltaFCBound
from symcontrol.core.checks import float_array, integer, show
from symcontrol.core.errors import ArgumentTypeError, BoundError
from symcontrol.dynamics.system import RK4, SampledSystem

__all__ = [
    "GrowthBound",
    "PointwiseGrowthBound",
    "Radii",
    "IntegrationMargin",
    "NoMargin",
    "AbsoluteMargin",
    "StepDoublingMargin",
    "ToleranceMargin",
    "default_margin",
]

RadiusFunction = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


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


class GrowthBound:
    """Growth bound ``r(r0, u, tau)``, vectorized over inputs.

    Parameters
    ----------
    func
        ``func(r0, inputs, tau)`` with ``r0`` of shape ``(n,)`` and ``inputs`` of
        shape ``(M, m)``, returning radii of shape ``(M, n)``.
    description
        Shown in reports.

    Examples
    --------
    >>> import numpy as np
    >>> gb = GrowthBound.metzler(np.array([[0.0, 1.0], [0.0, 0.0]]))
    >>> gb(np.array([0.1, 0.1]), np.zeros((1, 1)), 1.0).round(12).tolist()
    [[0.2, 0.1]]
    """

    def __init__(self, func: RadiusFunction, *, description: str = "") -> None:
        if not callable(func):
            raise ArgumentTypeError(f"GrowthBound needs a function r(r0, inputs, tau), got {show(func)}")
        self._func = func
        self.description = description or "user-supplied growth bound"

    def __call__(self, r0: np.ndarray, inputs: np.ndarray, tau: float) -> np.ndarray:
        r0 = np.asarray(r0, dtype=float)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        try:
            raw = self._func(r0, inputs, float(tau))
        except Exception as error:  # noqa: BLE001 -- the user's function: say which one failed, and how
            raise BoundError(
                f"growth bound {self.description!r} failed when called as r(r0, inputs, tau) with r0 of shape "
                f"{r0.shape}, inputs of shape {inputs.shape}: {type(error).__name__}: {error}"
            ) from error
        radius = float_array(raw, f"the radii returned by growth bound {self.description!r}", BoundError)
        expected = (inputs.shape[0], r0.shape[0])
        if radius.shape != expected:
            try:
                radius = np.broadcast_to(radius, expected).copy()
            except ValueError:
                raise BoundError(
                    f"growth bound {self.description!r} returned shape {radius.shape}, expected {expected}"
                ) from None
        if np.any(~np.isfinite(radius)) or np.any(radius < r0 * 0):
            raise BoundError(f"growth bound {self.description!r} returned a negative or non-finite radius")
        return radius

    def __repr__(self) -> str:
        return f"GrowthBound({self.description})"

    def radii(self, r0: np.ndarray, inputs: np.ndarray, tau: float) -> Radii:
        """The radii per input, once for all cells."""
        return Radii(per_input=self(r0, inputs, tau))

    @classmethod
    def automatic(cls, system, domain, *, local: bool = False):
        """A sound growth bound derived from ``f`` alone (Dionysos.jl and ROCS do the same).

        The Jacobian of the system's pointwise ``f`` is bounded by interval
        arithmetic with outward rounding over an a-priori enclosure of the
        trajectories over ``[0, tau]``, for each input; its Metzler bound ``L(u)``
        gives ``r = e^{L tau} r0`` (:mod:`symcontrol.dynamics.jacobian`). ``local=False``:
        one bound per input over the domain's bounding box (cheap); ``local=True``:
        one per cell and input over the cell's own enclosure (tighter for
        nonlinear systems; pairs without an enclosure get no transitions).

        Raises :class:`~symcontrol.core.errors.BoundError` when ``f`` branches on the state
        (it cannot be traced) or the system is :class:`~symcontrol.dynamics.system.Vectorized`.
        """
        from symcontrol.dynamics.jacobian import automatic_growth_bound

        f = getattr(system, "pointwise", None)
        if f is None:
            raise BoundError(
                f"GrowthBound.automatic needs f written for one state and one input (ControlSystem(f, ...)); "
                f"{getattr(system, 'name', system)!r} is Vectorized: write a GrowthBound for it"
            )
        return automatic_growth_bound(f, system.state_dim, domain, local=local)

    @classmethod
    def metzler(
        cls,
        L: np.ndarray | Callable[[np.ndarray], np.ndarray],
        w: np.ndarray | None = None,
        *,
        substeps: int | None = None,
    ) -> "GrowthBound":
        """Linear growth bound ``r(tau) = e^{L(u) tau} r0 + int_0^tau e^{L(u) s} w ds``.

        ``L`` is a constant Metzler matrix or a function of one input returning one.
        By default both terms come from one matrix exponential of
        ``[[L, w], [0, 0]] tau``, bounded from above in floating point (a Taylor sum
        with a rigorous remainder, every operation rounded up:
        :func:`symcontrol.dynamics.jacobian.metzler_exponential`). ``substeps=k`` instead integrates the ODE
        ``r' = L(u) r + w`` from ``r0`` by RK4 with ``k`` steps, in the arithmetic of
        SCOTS's examples (``radius_post``), which makes SCOTS's models reproducible;
        RK4's truncation error is then not bounded.
        """
        if substeps is not None:
            substeps = integer(substeps, "substeps", minimum=1, error=BoundError)

        def radius(r0, inputs, tau):
            n = r0.shape[0]
            ww = np.zeros(n) if w is None else np.broadcast_to(np.asarray(w, dtype=float), (n,))
            if np.any(ww < 0) or not np.all(np.isfinite(ww)):
                raise BoundError(f"the disturbance bound w must be finite and >= 0, got {ww.tolist()}")
            matrices = np.stack([_metzler_matrix(L, u, n) for u in inputs])
            if substeps is not None:
                return np.stack([_rk4_linear(Lu, ww, r0, tau, int(substeps)) for Lu in matrices])
            from symcontrol.dynamics.jacobian import metzler_exponential

            # [[L, w], [0, 0]] is Metzler too, and its exponential applied to (r0, 1) gives both terms at once.
            augmented = np.zeros((len(matrices), n + 1, n + 1))
            augmented[:, :n, :n] = matrices
            augmented[:, :n, n] = ww
            return metzler_exponential(augmented, np.append(r0, 1.0), tau)[:, :n]

        how = "matrix exponential" if substeps is None else f"RK4 with {substeps} substeps"
        return cls(radius, description=f"Metzler linear growth bound ({how})")

    @classmethod
    def from_delta_fc(cls, bound: DeltaFCBound, *, mu: float | None = None) -> "GrowthBound":
        """The paper's scalar bound as a growth bound: ``beta(|r0|, tau) + gamma(mu, tau)``.

        ``mu=None`` means the abstraction uses the finitely many input curves of the
        input grid (Remark 4.2), so gamma is not needed.
        """

        def radius(r0, inputs, tau):
            value = float(bound.beta(np.max(r0), tau))
            if mu is not None:
                value += float(bound.gamma(mu, tau))
            return np.full((inputs.shape[0], r0.shape[0]), value)

        return cls(radius, description=f"from delta-FC bound ({bound.description})")


def _metzler_matrix(L, u: np.ndarray, n: int) -> np.ndarray:
    Lu = np.asarray(L(u) if callable(L) else L, dtype=float)
    if Lu.shape != (n, n):
        raise BoundError(f"Metzler matrix must have shape ({n}, {n}), got {Lu.shape}")
    off = Lu - np.diag(np.diag(Lu))
    if np.any(off < 0):
        raise BoundError(f"growth-bound matrix L must be Metzler (off-diagonal >= 0), got {Lu.tolist()}")
    return Lu


def _rk4_linear(L: np.ndarray, w: np.ndarray, r0: np.ndarray, tau: float, substeps: int) -> np.ndarray:
    """``r' = L r + w`` by RK4, in the operation order of SCOTS's ``runge_kutta_fixed4``."""
    h = tau / substeps
    r = np.array(r0, dtype=float)
    n = r.shape[0]

    def rhs(y):
        out = np.empty(n)
        for i in range(n):
            total = 0.0
            for k in range(n):
                total = total + L[i, k] * y[k]
            out[i] = total + w[i]
        return out

    for _ in range(substeps):
        k0 = rhs(r)
        k1 = rhs(r + h / 2 * k0)
        k2 = rhs(r + h / 2 * k1)
        k3 = rhs(r + h * k2)
        r = r + (h / 6) * (k0 + 2 * k1 + 2 * k2 + k3)
    return r


class PointwiseGrowthBound:
    """A growth bound that depends on the cell: ``r(x_c, r0, u, tau)``, SCOTS's ``radius_post``.

    ``r`` is plain Python for one cell centre ``x_c``, cell radius ``r0`` and input
    ``u`` (each indexable), returning ``n`` numbers; symcontrol compiles it into the
    post kernel (no Python call per pair). Local bounds are much tighter than
    global ones for nonlinear systems.

    Examples
    --------
    >>> import math
    >>> def r(x_c, r0, u, tau):          # x' = -x^3 + u contracts more where |x| is large
    ...     return (r0[0] * math.exp(-3.0 * max(abs(x_c[0]) - r0[0], 0.0) ** 2 * tau),)
    >>> gb = PointwiseGrowthBound(r)
    """

    def __init__(self, func: Callable, *, description: str = "") -> None:
        if not callable(func):
            raise BoundError(f"a pointwise growth bound must be a function r(x_c, r0, u, tau), got {func!r}")
        self.func = func
        self.description = description or f"pointwise growth bound {getattr(func, '__name__', 'r')}"

    def radii(self, r0: np.ndarray, inputs: np.ndarray, tau: float) -> Radii:
        return Radii(pointwise=self.func)

    def __repr__(self) -> str:
        return f"PointwiseGrowthBound({self.description})"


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
    """The margin symcontrol adds unless told otherwise: none for exact (closed-form)
    flows, :class:`StepDoublingMargin` for RK4, :class:`ToleranceMargin` for solve_ivp."""
    integ = sampled.integrator
    if getattr(integ, "exact", False):
        return NoMargin()
    if isinstance(integ, RK4):
        return StepDoublingMargin()
    if hasattr(integ, "rtol") and hasattr(integ, "atol"):
        return ToleranceMargin()
    raise BoundError(f"no default integration margin for {integ!r}; pass integration_margin=...")
