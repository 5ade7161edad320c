"""Control systems (Definition 2.1) and their sampled-data systems S_tau (Section 4).

A :class:`ControlSystem` is ``Sigma = (R^n, U, U, f)`` with ``x' = f(x, u)``.
Its right-hand side comes in one of two typed forms:

* a plain function ``f(x, u)`` for **one** state and **one** input (the default):
  ``x`` and ``u`` are indexable, ``f`` returns ``n`` numbers, and it may use
  ``math`` or ``numpy`` functions and ``if`` on the input (mode switches).
  symcontrol compiles it with numba: the abstraction integrates it with no
  Python call per (cell, input) pair, and terms that depend only on the input
  are computed once per input (:mod:`symcontrol.lang.tracing`);
* :class:`Vectorized` ``(rhs)``: numpy code over arrays, ``x`` of shape
  ``(P, n)`` and ``u`` of shape ``(P, m)`` returning ``(P, n)``.

Either way :attr:`ControlSystem.rhs` is the vectorized form (compiled for a
pointwise ``f``), which simulation and the reference integrators use.

:meth:`ControlSystem.sampled` gives the sampled-data system ``S_tau`` whose
transitions are ``x -> xi_{x,u}(tau)`` for inputs held constant over ``tau``.
How ``xi`` is computed is chosen by an integrator object (:mod:`symcontrol.dynamics.integrators`:
RK4, a closed-form flow, ``solve_ivp``, a compiled flow).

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
from typing import Callable, Sequence

import numpy as np

from symcontrol.core.checks import sampling_time
from symcontrol.core.errors import ArgumentTypeError, BoundError, DynamicsError, InvalidSetError
from symcontrol.dynamics.compiled import CompiledBatch
from symcontrol.dynamics.integrators import RK4, ClosedForm, Integrator, rk4
from symcontrol.dynamics.taylor import Taylor
from symcontrol.lang.tracing import trace
from symcontrol.space.sets import SetLike, as_union, sample_points

__all__ = ["ControlSystem", "Vectorized", "SampledSystem"]

log = logging.getLogger(__name__)

RightHandSide = Callable[[np.ndarray, np.ndarray], np.ndarray]
FlowFunction = Callable[[np.ndarray, np.ndarray, float], np.ndarray]

#: Largest state or input dimension accepted: far beyond any symbolic model, small enough to probe.
MAX_DIMENSION = 2**16
#: Spans ``T`` across which a closed-form flow is compared with an integration of ``f`` at construction
#: (at the points ``k T / FLOW_CHECK_FRACTIONS``, ``k = 1 .. FLOW_CHECK_FRACTIONS``); ``sampled(tau)`` adds tau.
FLOW_CHECK_TIMES = (0.1, 1.0)
#: Points of each span: a flow right at the span's end only (tubes and ``Trajectory.contacts`` read the
#: path inside the sampling period) must fail in between.
FLOW_CHECK_FRACTIONS = 8
#: ``flow(x, u, 0)`` must be ``x`` up to rounding: this much relative to ``1 + |x| + max |u|`` (a flow
#: written ``x + ...`` is exact there; ``(x + c) e^t - c`` is off by an ulp or so).
FLOW_START_RTOL = 1e-12
#: Random (state, input) pairs of that comparison (one or two more when that is a dimension).
FLOW_CHECK_PAIRS = 8
#: RK4 substeps of the coarse reference integration (the fine one takes twice as many).
FLOW_CHECK_SUBSTEPS = 16
#: Relative tolerance of that comparison, on top of the reference's own error estimate.
FLOW_CHECK_RTOL = 1e-6

_VECTORIZED_HINT = "Vectorized needs numpy code over arrays; pass f directly for a pointwise function"


@dataclass(frozen=True)
class Vectorized:
    """Marks a right-hand side written in numpy over arrays: ``rhs(x (P, n), u (P, m)) -> (P, n)``."""

    rhs: RightHandSide

    def __post_init__(self) -> None:
        if not callable(self.rhs):
            raise ArgumentTypeError(f"Vectorized needs a function rhs(x, u), got {type(self.rhs).__name__}")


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
        on ``[0, t]``: numpy code over arrays, ``x`` of shape ``(P, n)``, ``u`` of shape
        ``(P, m)`` and ``t`` a float, returning ``(P, n)``. It is taken as exact, so it
        is checked at a few sampled states and inputs: at ``t = 0`` it must return ``x``
        (up to rounding; a NaN there is an error), and at points across ``(0, T]`` for the
        spans :data:`FLOW_CHECK_TIMES`, and across ``(0, tau]`` when :meth:`sampled` is
        given a new tau, it must agree with RK4 of ``f`` refined until it converges; a
        disagreement is a :class:`~symcontrol.core.errors.DynamicsError`.
    check_flow
        ``False`` skips these checks of ``flow`` (for a flow that holds only on part of the
        state space away from the origin, where the check samples). The flow is then
        trusted as it is.
    translation_invariant
        Coordinates ``f`` does not depend on (checked on random samples).
    detect_invariance
        ``True`` (default): when no coordinates are declared, the builder finds those a
        pointwise ``f`` never reads (on its traces) and integrates once per value of the
        others when that saves at least 64 times the work (the aircraft's altitude: 335
        times fewer integrations). ``False`` integrates every cell (the compiled kernel's
        own arithmetic, bit for bit).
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
        check_flow: bool = True,
        detect_invariance: bool = True,
    ) -> None:
        for label, value in (("state_dim", state_dim), ("input_dim", input_dim)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise InvalidSetError(f"{label} must be an integer >= 1, got {value!r}")
            if value > MAX_DIMENSION:
                raise InvalidSetError(f"{label} must be at most {MAX_DIMENSION} (a grid has at least 2^n cells, and "
                                      f"the construction's probes hold a few states), got {value}")
        if isinstance(rhs, Vectorized):
            self.pointwise = None
            self.rhs = rhs.rhs
        elif isinstance(getattr(rhs, "py_func", rhs), types.FunctionType):
            #: The user's function for one state and one input (``None`` for a vectorized system).
            self.pointwise = getattr(rhs, "py_func", rhs)
            self.rhs = CompiledBatch(self.pointwise, int(state_dim), int(input_dim))
        else:
            raise ArgumentTypeError(
                f"rhs must be a function f(x, u) (a def or lambda, compiled by numba) or Vectorized(rhs), got "
                f"{type(rhs).__name__}; wrap other callables (functools.partial, objects) in a def"
            )
        self.state_dim = int(state_dim)
        self.input_dim = int(input_dim)
        self.input_set = None if input_set is None else as_union(input_set)
        self._traces: bool | None = None
        self.closed_form = flow
        self.name = name
        inv = _invariant_dimensions(translation_invariant, self.state_dim)
        self.translation_invariant = inv
        self.detect_invariance = bool(detect_invariance)
        #: True on the copy the builder makes when it detected the invariance itself.
        self.invariance_detected = False
        rng = np.random.default_rng(0)
        x, u = self._probe_pairs(3, rng)
        self._check_output_shape(x, u)
        #: The probes the flow was checked on and the spans checked, for ``sampled(tau)``'s own span
        #: (``None``: no flow, or ``check_flow=False``).
        self._flow_probes: tuple[np.ndarray, np.ndarray] | None = None
        self._flow_spans: set[float] = set()
        if flow is not None:
            self._check_flow(*self._probe_pairs(FLOW_CHECK_PAIRS, rng), solves_f=bool(check_flow))
        if inv:
            self._check_invariance()

    def __call__(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.rhs(x, u)

    def sampled(self, tau: float, *, integrator: "Integrator | None" = None) -> "SampledSystem":
        """The sampled-data system ``S_tau`` (Section 4).

        The default integrator is :class:`ClosedForm` when a flow was given, else the validated
        :class:`~symcontrol.dynamics.taylor.Taylor` when ``f`` is pointwise and traces (a
        straight-line program of math functions: :mod:`symcontrol.lang.tracing`), else
        :class:`RK4` with 10 substeps (unverified: the model's provenance says so).
        """
        if integrator is None:
            integrator = self.default_integrator()
        sampled = SampledSystem(self, tau, integrator)
        self._check_flow_across(sampled.tau)
        return sampled

    def default_integrator(self) -> "Integrator":
        """:class:`ClosedForm` for a given flow, :class:`~symcontrol.dynamics.taylor.Taylor` for a
        pointwise ``f`` that traces (tried at one input, the centre of the input set or 0), else
        :class:`RK4` (10 substeps)."""
        if self.closed_form is not None:
            return ClosedForm()
        if self.pointwise is None:
            return RK4(10)
        if self._traces is None:
            u = np.zeros(self.input_dim)
            if self.input_set is not None:
                lower, upper = self.input_set.bounding_box(self.input_dim)
                u = 0.5 * (np.asarray(lower, dtype=float) + np.asarray(upper, dtype=float))
            try:
                trace(self.pointwise, self.state_dim, u)
                self._traces = True
            except Exception as exc:  # noqa: BLE001 -- any failure to trace means "integrate as written"
                log.info("f of %r does not trace (%s): the default integrator is RK4(10), unverified", self.name, exc)
                self._traces = False
        return Taylor() if self._traces else RK4(10)

    def sample_inputs(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """Uniform samples from ``U`` (from its boxes, in proportion to their volume)."""
        if self.input_set is None:
            raise InvalidSetError(f"system {self.name!r} has no input_set to sample from")
        return sample_points(self.input_set, count, rng, self.input_dim)[0]

    def _probe_pairs(self, at_least: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Random states and inputs, as many as no dimension (``at_least`` or one or two more), so that
        a transposed ``(n, P)`` result cannot pass for ``(P, n)``; few, so that probing costs O(n)."""
        rows = next(p for p in range(at_least, at_least + 3) if p not in (self.state_dim, self.input_dim))
        return rng.normal(size=(rows, self.state_dim)), self._probe_inputs(rows, rng)

    def _probe_inputs(self, count: int, rng: np.random.Generator) -> np.ndarray:
        if self.input_set is not None:
            return self.sample_inputs(count, rng)
        return rng.normal(size=(count, self.input_dim))

    def _check_output_shape(self, x: np.ndarray, u: np.ndarray) -> None:
        rows = x.shape[0]
        n, m = self.state_dim, self.input_dim
        if self.pointwise is not None:
            # Called as plain Python: nothing is compiled until the system is used.
            try:
                out = np.asarray([np.asarray(self.pointwise(x[p], u[p]), dtype=float).reshape(-1)
                                  for p in range(rows)])
            except (ValueError, ZeroDivisionError, OverflowError):
                # e.g. sqrt(x[0]) at a random negative probe: f may be defined only on its domain.
                return
            except (TypeError, IndexError) as exc:
                raise InvalidSetError(
                    f"f of {self.name!r} must map one state (length {n}) and one input "
                    f"(length {m}) to {n} numbers; calling it failed: {exc}"
                ) from exc
            except Exception as exc:
                raise DynamicsError(f"f of {self.name!r} failed on a state of length {n} and an input of length "
                                    f"{m}: {type(exc).__name__}: {exc}") from exc
            if out.shape != (rows, n):
                raise InvalidSetError(
                    f"f of {self.name!r} must return state_dim = {n} numbers for one state and one input, "
                    f"returned {out.shape[1]}"
                )
            return
        expected = f"must map x of shape (P, {n}) and u of shape (P, {m}) to shape (P, {n})"
        try:
            with np.errstate(all="ignore"):
                out = np.asarray(self.rhs(x, u), dtype=float)
        except TypeError as exc:
            # math.sin(x[0]) and the like: code written for one state, handed arrays.
            raise ArgumentTypeError(
                f"rhs of {self.name!r} {expected}; calling it with P={rows} failed: {exc}. {_VECTORIZED_HINT}"
            ) from exc
        except (ValueError, IndexError) as exc:
            raise InvalidSetError(f"rhs of {self.name!r} {expected}; calling it with P={rows} failed: {exc}") from exc
        except Exception as exc:
            raise DynamicsError(f"rhs of {self.name!r} failed on x of shape {x.shape} and u of shape {u.shape}: "
                                f"{type(exc).__name__}: {exc}") from exc
        if out.shape == (rows, n):
            return
        if out.shape == (n, rows):
            why = f"shape {out.shape}, the transpose (one row per pair is needed)"
        elif out.ndim < 2:
            why = f"shape {out.shape}. {_VECTORIZED_HINT}"
        else:
            why = f"shape {out.shape}"
        raise InvalidSetError(f"rhs of {self.name!r} {expected}; for P={rows} it returned {why}")

    def _check_flow(self, x: np.ndarray, u: np.ndarray, *, solves_f: bool = True) -> None:
        """The flow's shape, then the flow against an integration of ``f`` (it is trusted as exact)."""
        flow = self.closed_form
        if not callable(flow):
            raise ArgumentTypeError(f"flow must be a function phi(x, u, t), got {type(flow).__name__}")
        rows, n, m = x.shape[0], self.state_dim, self.input_dim
        expected = (f"must map x of shape (P, {n}), u of shape (P, {m}) and a time t (a float) to shape "
                    f"(P, {n})")
        try:
            with np.errstate(all="ignore"):
                out = np.asarray(flow(x, u, FLOW_CHECK_TIMES[0]), dtype=float)
        except TypeError as exc:
            raise ArgumentTypeError(
                f"the flow of {self.name!r} {expected}; calling it with P={rows} failed: {exc}. flow= needs "
                "numpy code over arrays; for a post(x, u, tau) written for one state use integrator=CompiledFlow(post)"
            ) from exc
        except (ValueError, IndexError) as exc:
            raise InvalidSetError(f"the flow of {self.name!r} {expected}; calling it with P={rows} failed: {exc}") \
                from exc
        except Exception as exc:
            raise DynamicsError(f"the flow of {self.name!r} failed on x of shape {x.shape}, u of shape {u.shape} "
                                f"and t = {FLOW_CHECK_TIMES[0]}: {type(exc).__name__}: {exc}") from exc
        if out.shape != (rows, n):
            raise InvalidSetError(f"the flow of {self.name!r} {expected}; for P={rows} it returned shape {out.shape}")
        if solves_f:
            self._flow_probes = (x, u)
            self._check_flow_solves_f(x, u, FLOW_CHECK_TIMES, start=True)
            self._flow_spans.update(FLOW_CHECK_TIMES)

    def _check_flow_across(self, tau: float) -> None:
        """The flow against ``f`` across ``(0, tau]``, S_tau's own period, once per tau."""
        if self._flow_probes is None or tau in self._flow_spans:
            return
        self._check_flow_solves_f(*self._flow_probes, (tau,))
        self._flow_spans.add(tau)

    def _flow_at(self, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        try:
            with np.errstate(all="ignore"):
                return np.asarray(self.closed_form(x, u, t), dtype=float)
        except Exception as exc:
            raise DynamicsError(f"the flow of {self.name!r} failed at t = {t}: {type(exc).__name__}: {exc}; a flow "
                                "must be defined for every t >= 0, t = 0 included, where it returns x") from exc

    def _check_flow_solves_f(self, x: np.ndarray, u: np.ndarray, spans: Sequence[float], *,
                             start: bool = False) -> None:
        """``flow(x, u, 0) = x`` (with ``start``), then ``flow(x, u, t)`` against RK4 of ``f`` at ``k`` and
        ``2 k`` substeps at the points ``j T / FLOW_CHECK_FRACTIONS`` of each span ``T``.

        The tolerance is :data:`FLOW_CHECK_RTOL` relative plus ten times the difference of the two
        integrations (an estimate of the reference's own error, about 15 times that error for RK4),
        so a stiff or escaping sample widens its own tolerance instead of failing a right flow.
        Samples where either side is not finite are skipped (a flow may hold only on a domain).
        """
        rhs = self._python_rhs if self.pointwise is not None else self.rhs
        grids = [[span * j / FLOW_CHECK_FRACTIONS for j in range(1, FLOW_CHECK_FRACTIONS + 1)] for span in spans]
        phis = [[self._flow_at(x, u, t) for t in times] for times in grids]
        if start:
            defined_later = np.any([np.isfinite(phi) for row in phis for phi in row], axis=0)
            self._check_flow_starts_at_x(x, u, defined_later)
        for span, times, flows in zip(spans, grids, phis):
            with np.errstate(all="ignore"):
                fines, coarses = self._converged_references(rhs, x, u, span)
            for t, phi, fine, coarse in zip(times, flows, fines, coarses):
                self._compare_flow(x, u, t, phi, fine, coarse)

    def _check_flow_starts_at_x(self, x: np.ndarray, u: np.ndarray, defined_later: np.ndarray) -> None:
        """``flow(x, u, 0) = x``: the path of a sampling period starts at its state. A NaN there counts
        where the flow is finite at later times (elsewhere the flow may hold only on a domain)."""
        phi = self._flow_at(x, u, 0.0)
        with np.errstate(all="ignore"):
            scale = 1.0 + np.abs(x) + np.abs(u).max(axis=1, keepdims=True)
            gap = np.abs(phi - x)
        undefined = ~np.isfinite(phi) & defined_later
        moved = np.isfinite(phi) & (gap > FLOW_START_RTOL * scale)
        if not (undefined.any() or moved.any()):
            return
        p, d = (int(k) for k in np.argwhere(undefined if undefined.any() else moved)[0])
        where = (f"the flow of {self.name!r} does not start at x: at the state x = {_listed(x[p])} with the input "
                 f"u = {_listed(u[p])}, flow(x, u, 0) = {_listed(phi[p])}")
        rule = ("a closed-form flow is xi_{x,u}(t), the path from x, so flow(x, u, 0) must return x (the paths "
                "between sampling instants, as Trajectory.contacts reads them, start there)")
        if undefined.any():
            raise DynamicsError(
                f"{where}, which is not finite in coordinate {d} although the flow is finite there at later times; "
                f"{rule}. A 0/0 at t = 0 is usually a guard on the input alone: a sinc "
                "`sin(omega * t / 2) / (omega * t / 2) if omega != 0 else 1` is NaN at t = 0: guard on "
                "`omega * t != 0`, the quotient's own argument"
            )
        raise DynamicsError(
            f"{where} (coordinate {d} differs from x by {gap[p, d]:.3g}); {rule}, up to rounding. Look for a term "
            "that does not vanish at t = 0, such as a constant or a shifted time (if the flow holds only on part of "
            "the state space, which the check samples around the origin, pass check_flow=False and keep the domain "
            "inside that part)"
        )

    def _compare_flow(self, x: np.ndarray, u: np.ndarray, t: float, phi: np.ndarray, fine: np.ndarray,
                      coarse: np.ndarray) -> None:
        """``flow(x, u, t)`` against the reference ``fine`` (``coarse``: the same with half the substeps)."""
        with np.errstate(all="ignore"):
            gap = np.abs(phi - fine)
            reference_error = np.abs(fine - coarse)
            tolerance = FLOW_CHECK_RTOL * (1.0 + np.maximum(np.abs(x), np.abs(fine))) + 10.0 * reference_error
            # Only where the reference converged (a stiff or fast sample proves nothing), and where both
            # sides are finite (the flow may hold only on a domain; the builder checks successors).
            trusted = reference_error <= FLOW_CHECK_RTOL * 1e-2 * (1.0 + np.abs(fine))
            wrong = (gap > tolerance) & np.isfinite(phi) & trusted
        if wrong.any():
            p, d = (int(k) for k in np.argwhere(wrong)[0])
            raise DynamicsError(
                f"the flow of {self.name!r} does not solve x' = f(x, u): at the state x = {_listed(x[p])} with "
                f"the input u = {_listed(u[p])} and t = {t}, flow(x, u, t) = {_listed(phi[p])} but integrating f "
                f"gives {_listed(fine[p])} (coordinate {d} differs by {gap[p, d]:.3g}, tolerance "
                f"{tolerance[p, d]:.3g}); a closed-form flow is taken as exact, so it must be xi_{{x,u}}(t) for "
                "the input held constant (if it holds only on part of the state space, which the check "
                "samples around the origin, pass check_flow=False and keep the domain inside that part)"
            )

    @staticmethod
    def _converged_references(rhs, x, u, span):
        """RK4 of ``f`` at the points ``j span / FLOW_CHECK_FRACTIONS`` (one leg each), ``(legs, P, n)``,
        with ``k`` and ``2 k`` substeps over the span, doubling ``k`` (up to 2^12) until they agree."""
        legs = FLOW_CHECK_FRACTIONS
        leg = span / legs

        def march(substeps_per_leg):
            points, state = [], x
            for _ in range(legs):
                state = rk4(rhs, state, u, leg, substeps_per_leg)[0]
                points.append(state)
            return np.stack(points)

        per_leg = max(1, FLOW_CHECK_SUBSTEPS // legs)
        coarse = march(per_leg)
        while True:
            fine = march(2 * per_leg)
            converged = np.abs(fine - coarse) <= FLOW_CHECK_RTOL * 1e-2 * (1.0 + np.abs(fine))
            if converged.all() or 2 * per_leg * legs >= 4096:
                return fine, coarse
            per_leg, coarse = 2 * per_leg, fine

    def _python_rhs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The pointwise ``f`` over rows in plain Python (NaN where it raises), for small checks."""
        out = np.empty_like(x)
        for p in range(x.shape[0]):
            try:
                out[p] = np.asarray(self.pointwise(x[p], u[p]), dtype=float).reshape(-1)
            except (ValueError, ZeroDivisionError, OverflowError):
                out[p] = np.nan
        return out

    def _check_invariance(self) -> None:
        rng = np.random.default_rng(12345)
        x = rng.normal(scale=5.0, size=(64, self.state_dim))
        u = self._probe_inputs(64, rng)
        base = np.asarray(self.rhs(x, u))  # compiles a pointwise f: the hint is only for the numpy path
        for d in self.translation_invariant:
            shifted = x.copy()
            shifted[:, d] += rng.normal(scale=7.0, size=64)
            moved = np.asarray(self.rhs(shifted, u))
            # NaN where f is undefined is the same value wherever it is undefined.
            differ = (base != moved) & ~(np.isnan(base) & np.isnan(moved))
            if differ.any():
                i = int(np.flatnonzero(np.any(differ, axis=1))[0])
                raise BoundError(
                    f"{self.name!r} was declared translation invariant in dimension {d}, but "
                    f"f({x[i].tolist()}, u) = {base[i].tolist()} while f at x[{d}]={shifted[i, d]} "
                    f"gives {moved[i].tolist()}"
                )

    def __repr__(self) -> str:
        return f"ControlSystem({self.name!r}, n={self.state_dim}, m={self.input_dim})"


def _invariant_dimensions(value, state_dim: int) -> tuple[int, ...]:
    """``translation_invariant`` as sorted dimensions, or :class:`InvalidSetError`."""
    problem = InvalidSetError(
        f"translation_invariant must list distinct dimensions in 0..{state_dim - 1} (integers), got {value!r}"
    )
    try:
        dims = list(value)
    except TypeError:
        raise problem from None
    if not all(isinstance(d, (int, np.integer)) and not isinstance(d, (bool, np.bool_)) for d in dims):
        raise problem
    inv = tuple(sorted(int(d) for d in dims))
    if any(d < 0 or d >= state_dim for d in inv) or len(set(inv)) != len(inv):
        raise problem
    return inv


def _listed(values: np.ndarray, most: int = 12) -> str:
    """A vector for a message: in full, or its first ``most`` values when it is longer."""
    values = np.asarray(values).tolist()
    if len(values) <= most:
        return str(values)
    return str(values[:most])[:-1] + f", ... ({len(values)} values)]"


class SampledSystem:
    """The sampled-data system ``S_tau(Sigma)`` of Section 4.

    States ``R^n``, inputs the constant curves of duration ``tau``, transitions
    ``x -> xi_{x,u}(tau)``. :meth:`post` evaluates many pairs at once.
    """

    def __init__(self, system: ControlSystem, tau: float, integrator: Integrator) -> None:
        self.system = system
        self.tau = sampling_time(tau)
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
