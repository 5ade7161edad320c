"""Integrators: how ``xi_{x,u}(t)`` is computed for inputs held constant on ``[0, t]``.

* :class:`RK4` -- fixed-step classical Runge-Kutta with ``substeps`` steps, in
  exactly the arithmetic order of SCOTS v0.2's ``runge_kutta_fixed4``. An
  approximation with error ``O(h^4)``; nothing is guaranteed about its error
  unless a margin is added (see :mod:`symcontrol.dynamics.margins`).
* :class:`ClosedForm` -- the user's exact flow ``phi(x, u, t)``; exact up to
  floating-point rounding.
* :class:`SolveIVP` -- scipy's adaptive ``solve_ivp`` for accurate reference
  runs; its error is controlled by ``rtol``/``atol`` but not bounded rigorously.
* :class:`CompiledFlow` -- the user's own ``post(x, u, tau)`` for one state, SCOTS's
  ``system_post``; compiled into the abstraction kernel and taken as exact.

An integrator takes the system (:class:`~symcontrol.dynamics.system.ControlSystem`) as an
argument and reads its ``rhs``, ``closed_form``, dimensions and name. A new integrator is one
class here with ``exact``, :meth:`Integrator.flow` and :meth:`Integrator.increments`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol, Sequence

import numpy as np

from symcontrol.core.checks import integer, number
from symcontrol.core.errors import ArgumentTypeError, BoundError, InvalidSetError
from symcontrol.dynamics.compiled import CompiledBatch

__all__ = ["Integrator", "RK4", "ClosedForm", "SolveIVP", "CompiledFlow", "rk4"]

RightHandSide = Callable[[np.ndarray, np.ndarray], np.ndarray]


class Integrator(Protocol):
    """How ``xi_{x,u}(t)`` is computed for inputs constant on ``[0, t]``."""

    #: ``True`` when the result is exact up to floating-point rounding.
    exact: bool
    #: What is computed without an error bound (``None`` for a validated enclosure): a model built
    #: with it is not verified.
    estimated: str | None
    #: What the user claims and symcontrol takes as given (a closed-form flow is the flow of f).
    assumed: str | None

    def flow(self, system, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray: ...

    def increments(
        self, system, x: np.ndarray, u: np.ndarray, t: float, dims: Sequence[int]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Final states and the increments of the translation-invariant ``dims``.

        Returns ``(final, inc)`` with ``inc`` of shape ``(P, K, len(dims))`` such that
        starting from ``x[:, dims]`` and adding ``inc[:, 0], ..., inc[:, K-1]`` in order
        reproduces the integrator's arithmetic for any translate of ``x``.
        """
        ...


@dataclass(frozen=True)
class RK4:
    """Fixed-step classical Runge-Kutta, SCOTS v0.2's ``runge_kutta_fixed4``.

    Not exact: the error is ``O((tau/substeps)^4)``. Use a margin
    (:class:`symcontrol.dynamics.margins.StepDoublingMargin`) for a growth-bound
    abstraction that must contain the true successors.
    """

    substeps: int = 10
    exact = False
    #: What is not proven about the successors (the model's provenance lists it).
    estimated = "RK4 integration (its truncation error is estimated by step doubling, not bounded)"
    assumed = None

    def __post_init__(self) -> None:
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, (int, np.integer)) or self.substeps < 1:
            raise InvalidSetError(f"RK4 needs an integer number of substeps >= 1, got {self.substeps!r}")

    def flow(self, system, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        return self._run(system, x, u, t, None)[0]

    def increments(self, system, x, u, t, dims):
        return self._run(system, x, u, t, list(dims))

    def _run(self, system, x, u, t, dims):
        return rk4(system.rhs, x, u, t, self.substeps, dims)


def rk4(f: RightHandSide, x: np.ndarray, u: np.ndarray, t: float, substeps: int,
         dims: list[int] | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """``substeps`` classical RK4 steps of ``x' = f(x, u)`` over ``[0, t]``, and the increments of ``dims``."""
    x = np.array(x, dtype=float, copy=True)
    u = np.asarray(u, dtype=float)
    h = float(t) / substeps
    inc = None if dims is None else np.empty((x.shape[0], substeps, len(dims)))
    # Same operation order as SCOTS's runge_kutta_fixed4, so results agree bitwise.
    for s in range(substeps):
        k0 = f(x, u)
        k1 = f(x + h / 2 * k0, u)
        k2 = f(x + h / 2 * k1, u)
        k3 = f(x + h * k2, u)
        step = (h / 6) * (k0 + 2 * k1 + 2 * k2 + k3)
        if inc is not None:
            inc[:, s, :] = step[:, dims]
        x = x + step
    return x, inc


@dataclass(frozen=True)
class ClosedForm:
    """The system's closed-form flow ``phi(x, u, t)``: exact up to rounding."""

    exact = True
    estimated = None
    assumed = ("the closed-form flow is the flow of f (checked against f at sample points, not proven; its "
               "rounding is covered by the cover's relative allowance)")

    def flow(self, system, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        if system.closed_form is None:
            raise BoundError(f"{system.name!r} has no closed-form flow; pass flow=... to ControlSystem")
        x = np.asarray(x, dtype=float)
        out = np.asarray(system.closed_form(x, np.asarray(u, dtype=float), float(t)))
        if out.shape != x.shape:
            raise InvalidSetError(
                f"the flow of {system.name!r} must map x of shape (P, {system.state_dim}) to shape "
                f"(P, {system.state_dim}); for x of shape {x.shape} it returned shape {out.shape}"
            )
        return out

    def increments(self, system, x, u, t, dims):
        # A closed-form flow of an invariant coordinate has the shape x_d + g(other coords, u, t);
        # evaluating at x_d = 0 gives g exactly, and x_d + g is then the flow's own arithmetic.
        x0 = np.array(x, dtype=float, copy=True)
        x0[:, list(dims)] = 0.0
        final = self.flow(system, x0, u, t)
        inc = final[:, list(dims)][:, None, :].copy()
        final[:, list(dims)] = x[:, list(dims)] + inc[:, 0, :]
        return final, inc


@dataclass(frozen=True)
class SolveIVP:
    """scipy's ``solve_ivp`` (adaptive), for accurate reference trajectories.

    Pairs are integrated together as one stacked ODE, in batches of ``batch``.
    """

    method: str = "DOP853"
    rtol: float = 1e-11
    atol: float = 1e-12
    batch: int = 2048
    exact = False
    estimated = "solve_ivp integration (its error is estimated from the tolerances, not bounded)"
    assumed = None

    def __post_init__(self) -> None:
        methods = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
        if self.method not in methods:
            raise ArgumentTypeError(f"SolveIVP method must be one of solve_ivp's methods {list(methods)}, "
                                    f"got {self.method!r}")
        object.__setattr__(self, "rtol", number(self.rtol, "SolveIVP rtol", positive=True))
        object.__setattr__(self, "atol", number(self.atol, "SolveIVP atol", positive=True))
        object.__setattr__(self, "batch", integer(self.batch, "SolveIVP batch", minimum=1))

    def flow(self, system, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        return self.trajectory(system, x, u, np.array([float(t)]))[:, -1, :]

    def increments(self, system, x, u, t, dims):
        final = self.flow(system, x, u, t)
        inc = (final[:, list(dims)] - np.asarray(x)[:, list(dims)])[:, None, :]
        return final, inc

    def trajectory(self, system, x: np.ndarray, u: np.ndarray, times: np.ndarray) -> np.ndarray:
        """States at ``times`` (increasing, >= 0) for each pair: shape ``(P, len(times), n)``."""
        from scipy.integrate import solve_ivp  # lazy: scipy loads only for reference runs

        x = np.atleast_2d(np.asarray(x, dtype=float))
        u = np.atleast_2d(np.asarray(u, dtype=float))
        times = np.asarray(times, dtype=float)
        n = x.shape[1]
        out = np.empty((x.shape[0], len(times), n))
        for start in range(0, x.shape[0], self.batch):
            xb = x[start : start + self.batch]
            ub = u[start : start + self.batch]
            p = xb.shape[0]
            # A pair whose f is not finite somewhere on its way gets a NaN successor; meanwhile its
            # derivative is 0, so that scipy's step control (which never returns on NaN) goes on.
            poisoned = np.zeros(p, dtype=bool)

            def rhs(_t, y, ub=ub, p=p, poisoned=poisoned):
                with np.errstate(all="ignore"):
                    values = np.array(system.rhs(y.reshape(p, n), ub), dtype=float).reshape(p, n)
                bad = ~np.all(np.isfinite(values), axis=1) | ~np.all(np.isfinite(y.reshape(p, n)), axis=1)
                poisoned |= bad
                values[poisoned] = 0.0
                return values.ravel()

            t_end = float(times[-1])
            if t_end == 0.0:
                out[start : start + p] = xb[:, None, :]
                continue
            sol = solve_ivp(
                rhs, (0.0, t_end), xb.ravel(), method=self.method, t_eval=times,
                rtol=self.rtol, atol=self.atol,
            )
            if not sol.success:
                raise BoundError(f"solve_ivp failed on {system.name!r}: {sol.message}")
            out[start : start + p] = sol.y.reshape(p, n, len(times)).transpose(0, 2, 1)
            out[start : start + p][poisoned] = np.nan
        return out


class CompiledFlow:
    """The user's own flow ``post(x, u, tau)`` for one state and one input (SCOTS's ``system_post``).

    ``post`` is plain Python returning ``n`` numbers; it is compiled by numba into
    the abstraction kernel. symcontrol takes it as exact (no integration margin):
    pass ``integration_margin=`` to the construction when it is not.
    """

    exact = True
    estimated = None
    assumed = "the compiled post function is exact"

    def __init__(self, post: Callable) -> None:
        if not callable(post):
            raise ArgumentTypeError(f"CompiledFlow needs a function post(x, u, tau), got {type(post).__name__}")
        self.post = getattr(post, "py_func", post)
        self._batch: dict[float, CompiledBatch] = {}

    def flow(self, system, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        t = float(t)
        if t not in self._batch:
            post = self.post
            self._batch[t] = CompiledBatch(_bind_time(post, t), system.state_dim, system.input_dim)
        return self._batch[t](x, u)

    def increments(self, system, x, u, t, dims):
        final = self.flow(system, x, u, t)
        inc = (final[:, list(dims)] - np.asarray(x)[:, list(dims)])[:, None, :]
        return final, inc

    def __repr__(self) -> str:
        return f"CompiledFlow({getattr(self.post, '__name__', 'post')})"


def _bind_time(post: Callable, t: float) -> Callable:
    from numba import njit  # lazy: numba loads only when a compiled flow is evaluated on arrays

    compiled = njit(post)

    def at_time(x, u):
        return compiled(x, u, t)

    return at_time
