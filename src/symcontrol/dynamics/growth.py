"""Componentwise growth bounds (cell abstractions).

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
* :meth:`GrowthBound.automatic` (:func:`automatic_growth_bound`) derives a sound bound
  from ``f`` alone, by interval Jacobians over a-priori enclosures
  (:mod:`symcontrol.dynamics.jacobian`);
* :class:`PointwiseGrowthBound` is SCOTS's ``radius_post``, compiled into the kernel.

The nominal successor itself is as exact as its integrator: see
:mod:`symcontrol.dynamics.margins`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import numpy as np

from symcontrol.core.checks import float_array, integer, sampling_time, show
from symcontrol.core.errors import ArgumentTypeError, BoundError, SymcontrolError
from symcontrol.dynamics.deltafc import DeltaFCBound
from symcontrol.dynamics.radii import Radii
from symcontrol.space.sets import SetLike

if TYPE_CHECKING:
    from symcontrol.dynamics.jacobian import LocalGrowthBound

__all__ = ["GrowthBound", "PointwiseGrowthBound", "automatic_growth_bound"]

RadiusFunction = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


class GrowthBound:
    """Growth bound ``r(r0, u, tau)``, vectorized over inputs.

    Parameters
    ----------
    func
        ``func(r0, inputs, tau)`` with ``r0`` of shape ``(n,)`` and ``inputs`` of
        shape ``(M, m)``, returning radii of shape ``(M, n)``.
    description
        Shown in reports.
    assumed, estimated
        What the model's provenance says of the bound: ``assumed`` is a claim about ``f`` the user
        makes and symcontrol takes as given (by default, that a function given by hand is sound),
        ``estimated`` a step that is computed without a bound on its error (which makes a model
        unverified). Both ``None`` for the bounds symcontrol proves from ``f`` (:meth:`automatic`).

    Examples
    --------
    >>> import numpy as np
    >>> gb = GrowthBound.metzler(np.array([[0.0, 1.0], [0.0, 0.0]]))
    >>> gb(np.array([0.1, 0.1]), np.zeros((1, 1)), 1.0).round(12).tolist()
    [[0.2, 0.1]]
    """

    def __init__(self, func: RadiusFunction, *, description: str = "",
                 assumed: str | None = "a growth bound given as a function r(r0, u, tau) (its soundness is assumed)",
                 estimated: str | None = None) -> None:
        if not callable(func):
            raise ArgumentTypeError(f"GrowthBound needs a function r(r0, inputs, tau), got {show(func)}")
        self._func = func
        self.description = description or "user-supplied growth bound"
        self.assumed = assumed
        self.estimated = estimated

    def __call__(self, r0: np.ndarray, inputs: np.ndarray, tau: float) -> np.ndarray:
        tau = sampling_time(tau)
        r0 = np.asarray(r0, dtype=float)
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        try:
            raw = self._func(r0, inputs, tau)
        except SymcontrolError:
            raise   # symcontrol's own bounds (automatic, metzler) say what failed, and how to fix it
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
        f = getattr(system, "pointwise", None)
        if f is None:
            raise BoundError(
                f"GrowthBound.automatic needs f written for one state and one input (ControlSystem(f, ...)); "
                f"{getattr(system, 'name', system)!r} is Vectorized",
                fix=("write a GrowthBound for it (for example GrowthBound.metzler)",
                     "use [growth_bound] kind = \"metzler\" with L"))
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
            from symcontrol.dynamics.jacobian import metzler_exponential  # lazy: the kernels load numba

            # [[L, w], [0, 0]] is Metzler too, and its exponential applied to (r0, 1) gives both terms at once.
            augmented = np.zeros((len(matrices), n + 1, n + 1))
            augmented[:, :n, :n] = matrices
            augmented[:, :n, n] = ww
            return metzler_exponential(augmented, np.append(r0, 1.0), tau)[:, :n]

        how = "matrix exponential" if substeps is None else f"RK4 with {substeps} substeps"
        # The exponential is bounded rigorously; L itself is the user's claim about f (checked by
        # falsify_growth, not proven), RK4 of the radius ODE is SCOTS's convention.
        estimated = ("the Metzler growth bound integrated by RK4 (SCOTS's convention: e^{L tau} is "
                     "under-approximated, not bounded)" if substeps is not None else None)
        return cls(radius, description=f"Metzler linear growth bound ({how})", estimated=estimated,
                   assumed="a Metzler matrix L given by hand bounds the Jacobian of f (its exponential is proven)")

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

        return cls(radius, description=f"from delta-FC bound ({bound.description})",
                   assumed="a delta-FC bound beta, gamma given by hand (assumed)")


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
        self.assumed = "a pointwise growth bound given by hand (its soundness is assumed)"
        self.estimated = None

    def radii(self, r0: np.ndarray, inputs: np.ndarray, tau: float) -> Radii:
        return Radii(pointwise=self.func)

    def __repr__(self) -> str:
        return f"PointwiseGrowthBound({self.description})"


def automatic_growth_bound(f: Callable, state_dim: int, domain: SetLike, *,
                           local: bool = False) -> "GrowthBound | LocalGrowthBound":
    """A sound growth bound computed from ``f`` alone (see the module docstring).

    Parameters
    ----------
    f
        Pointwise right-hand side ``f(x, u)`` (one state, one input as a 1-D array),
        traceable: it must not branch on the state.
    state_dim
        ``n``.
    domain
        The state domain (a box or anything :func:`symcontrol.space.sets.as_union` takes);
        the global bound covers every cell of radius ``r0`` centred in its bounding box.
    local
        ``False``: one bound per input (a :class:`~symcontrol.dynamics.growth.GrowthBound`), which
        raises :class:`~symcontrol.core.errors.BoundError` naming the inputs whose enclosure
        fails. ``True``: a :class:`~symcontrol.dynamics.jacobian.LocalGrowthBound`, per (cell, input).

    Raises
    ------
    BoundError
        When ``f`` cannot be traced at some input (it branches on the state): such a
        system needs a hand-written growth bound.

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box
    >>> gb = automatic_growth_bound(lambda x, u: (x[1], u[0]), 2, Box([-1, -1], [1, 1]))
    >>> gb(np.array([0.1, 0.1]), np.array([[0.5]]), 1.0).round(12).tolist()    # e^{[[0,1],[0,0]]} r0
    [[0.2, 0.1]]
    """
    from symcontrol.dynamics import jacobian  # lazy: the interval kernels load numba

    if local:
        return jacobian.LocalGrowthBound(f, state_dim, domain=domain)
    return GrowthBound(jacobian.global_radius(f, state_dim, domain),
                       description="automatic global growth bound (interval Jacobian over the domain's enclosure)",
                       assumed=None, estimated=None)
