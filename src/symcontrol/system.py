"""Control systems (Definition 2.1) and their sampled-data systems S_tau (Section 4).

A :class:`ControlSystem` is ``Sigma = (R^n, U, U, f)`` with ``x' = f(x, u)``.
Its right-hand side comes in one of two typed forms:

* a plain function ``f(x, u)`` for **one** state and **one** input (the default):
  ``x`` and ``u`` are indexable, ``f`` returns ``n`` numbers, and it may use
  ``math`` or ``numpy`` functions and ``if`` on the input (mode switches).
  symcontrol compiles it with numba: the abstraction integrates it with no
  Python call per (cell, input) pair, and terms that depend only on the input
  are computed once per input (:mod:`symcontrol.tracing`);
* :class:`Vectorized` ``(rhs)``: numpy code over arrays, ``x`` of shape
  ``(P, n)`` and ``u`` of shape ``(P, m)`` returning ``(P, n)``.

Either way :attr:`ControlSystem.rhs` is the vectorized form (compiled for a
pointwise ``f``), which simulation and the reference integrators use.

:meth:`ControlSystem.sampled` gives the sampled-data system ``S_tau`` whose
transitions are ``x -> xi_{x,u}(tau)`` for inputs held constant over ``tau``.
How ``xi`` is computed is chosen by an integrator object:

* :class:`RK4` -- fixed-step classical Runge-Kutta with ``substeps`` steps, in
  exactly the arithmetic order of SCOTS v0.2's ``runge_kutta_fixed4``. An
  approximation with error ``O(h^4)``; nothing is guaranteed about its error
  unless a margin is added (see :mod:`symcontrol.growth`).
* :class:`ClosedForm` -- the user's exact flow ``phi(x, u, t)``; exact up to
  floating-point rounding.
* :class:`SolveIVP` -- scipy's adaptive ``solve_ivp`` for accurate reference
  runs; its error is controlled by ``rtol``/``atol`` but not bounded rigorously.
* :class:`CompiledFlow` -- the user's own ``post(x, u, tau)`` for one state, SCOTS's
  ``system_post``; compiled into the abstraction kernel and taken as exact.

Translation invariance: if ``f`` does not depend on some coordinates
(``translation_invariant=(0, 1)`` for a vehicle's position), then
``xi_{x+v,u}(t) = xi_{x,u}(t) + v`` for every ``v`` along those coordinates.
The symbolic model then integrates once per distinct value of the other
coordinates and replays the increments, bit for bit the same arithmetic as a
full integration. The declaration is checked on random samples.

Examples
--------
>>> import numpy as np
>>> from symcontrol import ControlSystem, RK4, Box
>>> def f(x, u):
...     return (u[0],)
>>> sys = ControlSystem(f, 1, 1, input_set=Box([-1], [1]))
>>> S = sys.sampled(0.5, integrator=RK4(4))
>>> S.post(np.array([[1.0]]), np.array([[0.5]])).tolist()
[[1.25]]
"""

from __future__ import annotations

import logging
import types
from dataclasses import dataclass
from typing import Callable, Protocol, Sequence

import numpy as np

from .errors import ArgumentTypeError, BoundError, InvalidSetError
from .sets import SetLike, as_union, sample_points

__all__ = [
    "ControlSystem",
    "Vectorized",
    "CompiledFlow",
    "SampledSystem",
    "Integrator",
    "RK4",
    "ClosedForm",
    "SolveIVP",
]

log = logging.getLogger(__name__)

RightHandSide = Callable[[np.ndarray, np.ndarray], np.ndarray]
FlowFunction = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


@dataclass(frozen=True)
class Vectorized:
    """Marks a right-hand side written in numpy over arrays: ``rhs(x (P, n), u (P, m)) -> (P, n)``."""

    rhs: RightHandSide

    def __post_init__(self) -> None:
        if not callable(self.rhs):
            raise ArgumentTypeError(f"Vectorized needs a function rhs(x, u), got {type(self.rhs).__name__}")


class _CompiledBatch:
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
            from numba import njit
            from numba.core.errors import NumbaError

            from .kernels.generated import load_module
            from .kernels.templates import BATCH_SOURCE, HEADER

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


class ControlSystem:
    """A control system ``x' = f(x, u)`` (Definition 2.1).

    Parameters
    ----------
    rhs
        The right-hand side: a plain function ``f(x, u)`` for one state and one
        input returning ``n`` numbers (compiled by numba), or :class:`Vectorized`
        numpy code over arrays.
    state_dim, input_dim
        ``n`` and ``m``.
    input_set
        The input set ``U`` (a box or union of boxes), used for ``mu_hat`` and for
        sampling inputs; optional for systems used only with explicit input grids.
    flow
        Optional closed-form flow ``phi(x, u, t) = xi_{x,u}(t)`` for inputs constant
        on ``[0, t]`` (vectorized like ``rhs``, ``t`` a float).
    translation_invariant
        Coordinates ``f`` does not depend on (checked on random samples).
    name
        Used in messages and figures.
    """

    def __init__(
        self,
        rhs: RightHandSide,
        state_dim: int,
        input_dim: int,
        *,
        input_set: SetLike | None = None,
        flow: FlowFunction | None = None,
        translation_invariant: Sequence[int] = (),
        name: str = "system",
    ) -> None:
        for label, value in (("state_dim", state_dim), ("input_dim", input_dim)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise InvalidSetError(f"{label} must be an integer >= 1, got {value!r}")
        if isinstance(rhs, Vectorized):
            self.pointwise = None
            self.rhs = rhs.rhs
        elif isinstance(getattr(rhs, "py_func", rhs), types.FunctionType):
            #: The user's function for one state and one input (``None`` for a vectorized system).
            self.pointwise = getattr(rhs, "py_func", rhs)
            self.rhs = _CompiledBatch(self.pointwise, int(state_dim), int(input_dim))
        else:
            raise ArgumentTypeError(
                f"rhs must be a function f(x, u) (a def or lambda, compiled by numba) or Vectorized(rhs), got "
                f"{type(rhs).__name__}; wrap other callables (functools.partial, objects) in a def"
            )
        self.state_dim = int(state_dim)
        self.input_dim = int(input_dim)
        self.input_set = None if input_set is None else as_union(input_set)
        self.closed_form = flow
        self.name = name
        inv = tuple(sorted(int(d) for d in translation_invariant))
        if any(d < 0 or d >= state_dim for d in inv) or len(set(inv)) != len(inv):
            raise InvalidSetError(
                f"translation_invariant must list distinct dimensions in 0..{state_dim - 1}, got {inv}"
            )
        self.translation_invariant = inv
        self._check_output_shape()
        if inv:
            self._check_invariance()

    def __call__(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.rhs(x, u)

    def sampled(self, tau: float, *, integrator: "Integrator | None" = None) -> "SampledSystem":
        """The sampled-data system ``S_tau`` (Section 4).

        The default integrator is :class:`ClosedForm` when a flow was given, else
        :class:`RK4` with 10 substeps.
        """
        if integrator is None:
            integrator = ClosedForm() if self.closed_form is not None else RK4(10)
        return SampledSystem(self, tau, integrator)

    def sample_inputs(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """Uniform samples from ``U`` (from its boxes, in proportion to their volume)."""
        if self.input_set is None:
            raise InvalidSetError(f"system {self.name!r} has no input_set to sample from")
        return sample_points(self.input_set, count, rng, self.input_dim)[0]

    def _probe_inputs(self, count: int, rng: np.random.Generator) -> np.ndarray:
        if self.input_set is not None:
            return self.sample_inputs(count, rng)
        return rng.normal(size=(count, self.input_dim))

    def _check_output_shape(self) -> None:
        rng = np.random.default_rng(0)
        x = rng.normal(size=(3, self.state_dim))
        u = self._probe_inputs(3, rng)
        if self.pointwise is not None:
            # Called as plain Python: nothing is compiled until the system is used.
            try:
                out = np.asarray([np.asarray(self.pointwise(x[p], u[p]), dtype=float).reshape(-1)
                                  for p in range(3)])
            except (ValueError, ZeroDivisionError, OverflowError):
                # e.g. sqrt(x[0]) at a random negative probe: f may be defined only on its domain.
                return
            except (TypeError, IndexError) as exc:
                raise InvalidSetError(
                    f"f of {self.name!r} must map one state (length {self.state_dim}) and one input "
                    f"(length {self.input_dim}) to {self.state_dim} numbers; calling it failed: {exc}"
                ) from exc
            if out.shape != (3, self.state_dim):
                raise InvalidSetError(
                    f"f of {self.name!r} must return {self.state_dim} numbers for one state and one input, "
                    f"returned {out.shape[1]}"
                )
            return
        out = np.asarray(self.rhs(x, u))
        if out.shape != (3, self.state_dim):
            raise InvalidSetError(
                f"rhs of {self.name!r} must map x of shape (P, {self.state_dim}) and u of shape "
                f"(P, {self.input_dim}) to shape (P, {self.state_dim}); for P=3 it returned {out.shape}"
            )

    def _check_invariance(self) -> None:
        rng = np.random.default_rng(12345)
        x = rng.normal(scale=5.0, size=(64, self.state_dim))
        u = self._probe_inputs(64, rng)
        base = np.asarray(self.rhs(x, u))  # compiles a pointwise f: the hint is only for the numpy path
        for d in self.translation_invariant:
            shifted = x.copy()
            shifted[:, d] += rng.normal(scale=7.0, size=64)
            moved = np.asarray(self.rhs(shifted, u))
            if not np.array_equal(base, moved):
                i = int(np.flatnonzero(np.any(base != moved, axis=1))[0])
                raise BoundError(
                    f"{self.name!r} was declared translation invariant in dimension {d}, but "
                    f"f({x[i].tolist()}, u) = {base[i].tolist()} while f at x[{d}]={shifted[i, d]} "
                    f"gives {moved[i].tolist()}"
                )

    def __repr__(self) -> str:
        return f"ControlSystem({self.name!r}, n={self.state_dim}, m={self.input_dim})"


class Integrator(Protocol):
    """How ``xi_{x,u}(t)`` is computed for inputs constant on ``[0, t]``."""

    #: ``True`` when the result is exact up to floating-point rounding.
    exact: bool

    def flow(self, system: ControlSystem, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray: ...

    def increments(
        self, system: ControlSystem, x: np.ndarray, u: np.ndarray, t: float, dims: Sequence[int]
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
    (:class:`symcontrol.growth.StepDoublingMargin`) for a growth-bound
    abstraction that must contain the true successors.
    """

    substeps: int = 10
    exact = False

    def __post_init__(self) -> None:
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, (int, np.integer)) or self.substeps < 1:
            raise InvalidSetError(f"RK4 needs an integer number of substeps >= 1, got {self.substeps!r}")

    def flow(self, system: ControlSystem, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        return self._run(system, x, u, t, None)[0]

    def increments(self, system, x, u, t, dims):
        return self._run(system, x, u, t, list(dims))

    def _run(self, system, x, u, t, dims):
        x = np.array(x, dtype=float, copy=True)
        u = np.asarray(u, dtype=float)
        f = system.rhs
        h = float(t) / self.substeps
        inc = None if dims is None else np.empty((x.shape[0], self.substeps, len(dims)))
        # Same operation order as SCOTS's runge_kutta_fixed4, so results agree bitwise.
        for s in range(self.substeps):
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

    def flow(self, system: ControlSystem, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        if system.closed_form is None:
            raise BoundError(f"{system.name!r} has no closed-form flow; pass flow=... to ControlSystem")
        return np.asarray(system.closed_form(np.asarray(x, dtype=float), np.asarray(u, dtype=float), float(t)))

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

    def flow(self, system: ControlSystem, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        return self.trajectory(system, x, u, np.array([float(t)]))[:, -1, :]

    def increments(self, system, x, u, t, dims):
        final = self.flow(system, x, u, t)
        inc = (final[:, list(dims)] - np.asarray(x)[:, list(dims)])[:, None, :]
        return final, inc

    def trajectory(self, system: ControlSystem, x: np.ndarray, u: np.ndarray, times: np.ndarray) -> np.ndarray:
        """States at ``times`` (increasing, >= 0) for each pair: shape ``(P, len(times), n)``."""
        from scipy.integrate import solve_ivp

        x = np.atleast_2d(np.asarray(x, dtype=float))
        u = np.atleast_2d(np.asarray(u, dtype=float))
        times = np.asarray(times, dtype=float)
        n = x.shape[1]
        out = np.empty((x.shape[0], len(times), n))
        for start in range(0, x.shape[0], self.batch):
            xb = x[start : start + self.batch]
            ub = u[start : start + self.batch]
            p = xb.shape[0]

            def rhs(_t, y, ub=ub, p=p):
                return np.asarray(system.rhs(y.reshape(p, n), ub)).ravel()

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
        return out


class CompiledFlow:
    """The user's own flow ``post(x, u, tau)`` for one state and one input (SCOTS's ``system_post``).

    ``post`` is plain Python returning ``n`` numbers; it is compiled by numba into
    the abstraction kernel. symcontrol takes it as exact (no integration margin):
    pass ``integration_margin=`` to the construction when it is not.
    """

    exact = True

    def __init__(self, post: Callable) -> None:
        if not callable(post):
            raise ArgumentTypeError(f"CompiledFlow needs a function post(x, u, tau), got {type(post).__name__}")
        self.post = getattr(post, "py_func", post)
        self._batch: dict[float, _CompiledBatch] = {}

    def flow(self, system: ControlSystem, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        t = float(t)
        if t not in self._batch:
            post = self.post
            self._batch[t] = _CompiledBatch(_bind_time(post, t), system.state_dim, system.input_dim)
        return self._batch[t](x, u)

    def increments(self, system, x, u, t, dims):
        final = self.flow(system, x, u, t)
        inc = (final[:, list(dims)] - np.asarray(x)[:, list(dims)])[:, None, :]
        return final, inc

    def __repr__(self) -> str:
        return f"CompiledFlow({getattr(self.post, '__name__', 'post')})"


def _bind_time(post: Callable, t: float) -> Callable:
    from numba import njit

    compiled = njit(post)

    def at_time(x, u):
        return compiled(x, u, t)

    return at_time


def check_sampling_time(tau) -> float:
    """tau as a float, or :class:`InvalidSetError` unless it is a finite positive number."""
    if isinstance(tau, bool):
        raise InvalidSetError(f"the sampling time tau must be a finite positive number, got {tau!r}")
    try:
        value = float(tau)
    except (TypeError, ValueError):
        raise InvalidSetError(f"the sampling time tau must be a finite positive number, got {tau!r}") from None
    if not (0 < value < float("inf")):
        raise InvalidSetError(f"the sampling time tau must be a finite positive number, got {tau!r}")
    return value


class SampledSystem:
    """The sampled-data system ``S_tau(Sigma)`` of Section 4.

    States ``R^n``, inputs the constant curves of duration ``tau``, transitions
    ``x -> xi_{x,u}(tau)``. :meth:`post` evaluates many pairs at once.
    """

    def __init__(self, system: ControlSystem, tau: float, integrator: Integrator) -> None:
        self.system = system
        self.tau = check_sampling_time(tau)
        self.integrator = integrator

    def post(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``xi_{x,u}(tau)`` for each row of ``x`` and ``u``."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        u = np.atleast_2d(np.asarray(u, dtype=float))
        return self.integrator.flow(self.system, x, u, self.tau)

    def post_increments(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Final states and the invariant coordinates' increments (see :class:`Integrator`)."""
        return self.integrator.increments(self.system, x, u, self.tau, self.system.translation_invariant)

    def __repr__(self) -> str:
        return f"SampledSystem({self.system.name!r}, tau={self.tau}, integrator={self.integrator!r})"
