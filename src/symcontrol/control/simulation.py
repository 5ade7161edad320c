"""Closed-loop simulation of the real system under a concrete controller.

The plant is integrated accurately: with the system's closed-form flow when it
has one (exact up to rounding; the vehicle's is tested against ``solve_ivp``),
else with ``solve_ivp`` at tight tolerances -- never with RK4, whatever the
abstraction used. Pass ``integrator=SolveIVP()`` for a run independent of the
closed form. Inputs are held constant over each sampling period ``tau``.

The run keeps the real path over every period (the closed form, or
``solve_ivp``'s dense output), so :meth:`Trajectory.contacts` can look between
sampling instants: it finds where the path is inside an obstacle by root finding
on the signed distance to each box. That is a check of one simulated run, not a
guarantee: the symbolic model speaks of sampling instants only.

:func:`simulate` first checks that the system it is given is the one the
controller's model was built from, since the controller carries no guarantee
for another system (see :func:`simulate`).

See :func:`simulate` for an example.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from symcontrol.control.controller import ConcreteController, TableController
from symcontrol.core.errors import (
    ArgumentTypeError, BoundError, ControllerDomainError, DynamicsError, InvalidSetError, ModelSizeError,
)
from symcontrol.core.resources import format_bytes, memory_budget
from symcontrol.dynamics.integrators import ClosedForm, Integrator, SolveIVP
from symcontrol.dynamics.system import ControlSystem
from symcontrol.space.sets import Box, SetLike, as_region, as_union
from symcontrol.synthesis.results import MissionResult, SynthesisResult

__all__ = ["Contact", "Trajectory", "simulate", "SYSTEM_PROBE_PAIRS", "CONTACT_SAMPLES"]

#: Pairs (winning abstract state, its input) at which :func:`simulate` checks the system against the model.
SYSTEM_PROBE_PAIRS = 32
#: Points per sampling period at which :meth:`Trajectory.contacts` samples the path before root finding.
CONTACT_SAMPLES = 32


@dataclass(frozen=True)
class Contact:
    """A time interval in which the real path lies in one obstacle box (closed box: touching counts).

    Attributes
    ----------
    box
        The obstacle box.
    entry_time, exit_time
        Start and end of the interval, in the trajectory's time (seconds from ``x0``).
    depth
        Largest distance (infinity norm) from the path to the box's boundary in the interval:
        how far inside the obstacle the path went (0 when it only touches a face).
    deepest_time, deepest_state
        Where that depth is reached.
    """

    box: Box
    entry_time: float
    exit_time: float
    depth: float
    deepest_time: float
    deepest_state: np.ndarray


@dataclass
class Trajectory:
    """A closed-loop run sampled every ``tau``.

    Attributes
    ----------
    times, states
        Sampling instants ``k tau`` and the real states there, ``(K+1,)`` and ``(K+1, n)``.
    inputs
        Input applied from each instant to the next, ``(K, m)``.
    abstract_states, values
        The abstract state the controller picked at each instant and its value
        (-1 when it picked none, e.g. after leaving the winning set).
    dense_times, dense_states
        The path between instants at a few points per period, for plotting.
    status
        How the run ended (see :func:`simulate`).
    arrival_index
        First instant at which the state lies in ``target`` (if one was given).
    tau
        The sampling time.
    segments
        The real path over each period: ``segments[k](s)`` gives the states at offsets
        ``s`` (seconds, in ``[0, tau]``) after instant ``k``, shape ``(len(s), n)``.
        Empty for a trajectory not made by :func:`simulate`.
    """

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    abstract_states: np.ndarray
    values: np.ndarray
    dense_times: np.ndarray
    dense_states: np.ndarray
    status: str
    arrival_index: int | None = None
    tau: float | None = None
    segments: Sequence[Callable[[np.ndarray], np.ndarray]] = ()
    automaton_states: np.ndarray | None = None
    period: np.ndarray | None = None

    @property
    def n_steps(self) -> int:
        return len(self.inputs)

    def inside(self, region: SetLike) -> np.ndarray:
        """Which sampling instants lie in ``region`` (periodic coordinates, per :attr:`period`, read
        modulo their period, as the controller's grid reads them)."""
        return as_region(region).contains(np.atleast_2d(self.states), self.period)

    def steps_in(self, region: SetLike, after: int) -> int:
        """Number of sampling instants after index ``after`` that lie in ``region``."""
        return int(self.inside(region)[after + 1 :].sum())

    def collides(self, obstacles: SetLike, *, dense: bool = False) -> bool:
        """Whether a sampling instant lies in an obstacle; with ``dense``, whether the real path
        does at any time (:meth:`contacts`: a check of this run, not a guarantee)."""
        if dense:
            return bool(self.contacts(obstacles))
        return bool(self.inside(obstacles).any())

    def states_at(self, times: Sequence[float] | np.ndarray) -> np.ndarray:
        """The real states at ``times`` (seconds from ``x0``, within the run), shape ``(len(times), n)``."""
        self._need_segments("states_at")
        t = np.atleast_1d(np.asarray(times, dtype=float))
        end = self.n_steps * self.tau
        if t.size and (not np.all(np.isfinite(t)) or t.min() < 0 or t.max() > end * (1 + 1e-12)):
            raise InvalidSetError(f"times must lie in the run [0, {end:g}], got {t.min():g} .. {t.max():g}")
        if self.n_steps == 0:                                   # the run is the one instant x0
            return np.repeat(self.states[:1], t.size, axis=0)
        out = np.empty((t.size, self.states.shape[1]))
        period = np.minimum((t / self.tau).astype(np.int64), self.n_steps - 1)
        for k in np.unique(period):
            chosen = period == k
            out[chosen] = self.segments[int(k)](np.clip(t[chosen] - k * self.tau, 0.0, self.tau))
        return out

    def contacts(self, obstacles: SetLike, *, samples: int = CONTACT_SAMPLES) -> list[Contact]:
        """Every interval in which the real path lies in an obstacle, also between sampling instants.

        Event detection on the obstacle faces: per period and box, the signed distance
        ``g(t) = max_d max(lo_d - x_d(t), x_d(t) - hi_d)`` (negative inside) is sampled at
        ``samples + 1`` points; where a sample is inside, the entry and exit are found by
        ``brentq`` between samples; between two outside samples that the path could
        bridge into the box (their distances add up to less than twice the largest step
        between samples), ``g`` is minimized (bounded Brent) and a minimum ``<= 0`` is
        bracketed the same way. Contacts that continue across an instant are merged.

        This checks one simulated run; it is not a guarantee (the abstraction guarantees
        the sampling instants only), and a dip into a box shorter than the sample spacing
        with no sign of it at the samples could still be missed, as can the crossing of a
        wall thinner than about 2e-9 (its depth, the half-width, is below the root
        finder's resolution).
        """
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
            raise InvalidSetError(f"samples must be an integer >= 2, got {samples!r}")
        boxes = list(as_union(obstacles))
        n = self.states.shape[1]
        lower, upper = (np.stack(b) for b in zip(*(box.bounds_in(n) for box in boxes)))
        if self.n_steps == 0:  # the run is the one instant x0: a contact there is a contact
            x0 = self.states[0]
            depth = np.minimum(x0 - lower, upper - x0).min(axis=1)
            return [Contact(boxes[b], 0.0, 0.0, float(depth[b]), 0.0, x0.copy()) for b in np.flatnonzero(depth >= 0)]
        self._need_segments("contacts")
        found: list[tuple[int, float, float, float, float]] = []
        paths = _sampled_paths(self.segments, self.tau, int(samples))
        for k, segment in enumerate(self.segments):
            for b, entry, exit_, depth, deepest in _period_contacts(segment, self.tau, lower, upper, int(samples),
                                                                    None if paths is None else paths[k]):
                t0 = k * self.tau
                found.append((b, t0 + entry, t0 + exit_, depth, t0 + deepest))
        merged: list[list] = []
        for item in sorted(found):
            last = merged[-1] if merged else None
            if last is not None and last[0] == item[0] and item[1] <= last[2] + 1e-9 * self.tau:
                last[2] = max(last[2], item[2])
                if item[3] > last[3]:
                    last[3], last[4] = item[3], item[4]
            else:
                merged.append(list(item))
        merged.sort(key=lambda c: c[1])
        return [Contact(boxes[b], float(entry), float(exit_), float(depth), float(deepest),
                        self.states_at([deepest])[0]) for b, entry, exit_, depth, deepest in merged]

    def _need_segments(self, what: str) -> None:
        if self.tau is None or len(self.segments) != self.n_steps:
            raise InvalidSetError(
                f"{what} needs the real path between sampling instants, which this trajectory does not hold "
                "(it was not made by simulate)"
            )

    def write_csv(self, path: str | Path, state_names: Sequence[str], input_names: Sequence[str]) -> None:
        """One row per sampling instant: ``t``, the state, the input applied from that instant
        (empty on the last row). Times and inputs are written to 12 significant digits
        (``0.9``, not ``0.8999999999999999``), states in full precision."""
        n, m = self.states.shape[1], self.inputs.shape[1]
        if len(state_names) != n or len(input_names) != m:
            raise InvalidSetError(
                f"write_csv needs {n} state names and {m} input names, got {len(state_names)} "
                f"({list(state_names)}) and {len(input_names)} ({list(input_names)})"
            )
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["t", *state_names, *input_names])
            for k, (t, x) in enumerate(zip(self.times, self.states)):
                u = [f"{v:.12g}" for v in self.inputs[k]] if k < len(self.inputs) else [""] * len(input_names)
                writer.writerow([f"{t:.12g}", *[repr(float(v)) for v in x], *u])


def simulate(
    system: ControlSystem,
    controller: ConcreteController,
    x0: Sequence[float],
    *,
    max_steps: int = 10_000,
    target: SetLike | None = None,
    steps_after_arrival: int | None = None,
    integrator: Integrator | None = None,
    dense_points: int = 10,
) -> Trajectory:
    """Run the real system in closed loop with a concrete controller.

    Parameters
    ----------
    system
        The real system (integrated accurately, see the module docstring). It must be
        the system the controller's model was built from: a model is a value and keeps
        no functions, so it cannot supply the system itself, but it records its name
        (``model.provenance["system"]``), and the model's successor cells say where the
        system goes. Before running, ``simulate`` checks the dimensions, the name, and
        that at :data:`SYSTEM_PROBE_PAIRS` sampled winning abstract states the real
        successor under the controller's input lies in the model's successor cells --
        which holds for the system the model was built from, by soundness.
    controller
        A :class:`~symcontrol.control.controller.ConcreteController` (a
        :class:`~symcontrol.synthesis.solve.SynthesisResult` is refined first).
    x0
        Initial state. The sampling time is the model's own ``tau`` (the guarantee
        holds at that sampling time only).
    max_steps
        Upper bound on the number of sampling periods.
    target
        Continuous target; records the first arrival.
    steps_after_arrival
        With ``target``: stop this many periods after the first arrival.
    integrator
        Override the accurate integrator.
    dense_points
        Points per period in the plotted path (:attr:`Trajectory.dense_states`); the
        real path itself is kept whole (:attr:`Trajectory.segments`).

    Returns
    -------
    Trajectory
        ``status`` is ``"target-reached"`` (a reach specification is met),
        ``"stayed-after-arrival"`` (``steps_after_arrival`` periods simulated after
        arriving), ``"max-steps"``, ``"initial-state-losing"`` (``x0`` is related to no
        winning abstract state) or ``"left-winning-set"``.

    Raises
    ------
    DynamicsError
        If ``system`` is not the one the controller's model was built from (other
        dimensions, another name, or successors outside the model's successor cells).

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box, ConcreteController, ControlSystem, GrowthBound, SymbolicModel
    >>> from symcontrol.specs.spec import ReachAndStay
    >>> from symcontrol.synthesis.solve import synthesize
    >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [6]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.0]]),
    ...                                    tau=1.5)
    >>> ctrl = ConcreteController(synthesize(model, ReachAndStay(Box([2.5], [5.5]))))
    >>> traj = simulate(sys, ctrl, [0.2], target=Box([2.5], [5.5]), steps_after_arrival=3)
    >>> traj.states[:, 0].round(6).tolist(), traj.arrival_index, traj.status
    ([0.2, 1.7, 3.2, 3.2, 3.2, 3.2], 2, 'stayed-after-arrival')
    >>> traj.states_at([0.75]).round(6).tolist()          # the real path between instants
    [[0.95]]
    >>> round(traj.contacts(Box([1.0], [1.1]))[0].entry_time, 9)   # where it crosses a (hypothetical) obstacle
    0.8
    """
    controller = _as_controller(controller)
    tau = _sampling_time(controller)
    if not isinstance(system, ControlSystem):
        raise ArgumentTypeError(f"simulate needs the ControlSystem the model was built from, got "
                                f"{type(system).__name__}")
    x = _initial_state(system, x0)
    for name, value, least in (("max_steps", max_steps, 0), ("dense_points", dense_points, 1),
                               ("steps_after_arrival", steps_after_arrival, 0)):
        optional = name == "steps_after_arrival"
        if (value is not None or not optional) and (isinstance(value, bool) or not isinstance(value, (int, np.integer))
                                                    or value < least):
            raise InvalidSetError(f"{name} must be an integer >= {least}, got {value!r}")
    _check_run_size(int(max_steps), int(dense_points), system)
    target_union = None if target is None else _target(target, system.state_dim)
    integ = integrator or (ClosedForm() if system.closed_form is not None else SolveIVP())
    _check_system(system, controller, integ, tau)
    grid = controller.grid if isinstance(controller, TableController) else controller.model.grid
    period = grid.period if grid.periodic else None
    if grid.periodic:
        x = grid.wrap(x)
    if hasattr(controller, "reset"):  # a controller with memory (automaton state, previous input) starts afresh
        controller.reset()
    times, states, inputs, abstract, values, segments = [0.0], [x.copy()], [], [], [], []
    memory = []
    dense_t, dense_x = [np.zeros(1)], [x[None, :].copy()]        # one array per period
    arrival = None
    fractions = np.linspace(0.0, 1.0, dense_points + 1)[1:]
    k = 0
    while True:
        if target_union is not None and arrival is None and bool(target_union.contains(x[None, :], period)[0]):
            arrival = k
        try:
            decision = controller.decide(x)
        except ControllerDomainError:
            abstract.append(-1)
            values.append(-1)
            memory.append(-1)
            # a table controller (SCOTS's) lists no input at target states: arriving there is the end
            status = "target-reached" if arrival == k and isinstance(controller, TableController) else (
                "initial-state-losing" if k == 0 else "left-winning-set")
            break
        abstract.append(decision.abstract_state)
        values.append(decision.value)
        memory.append(getattr(decision, "automaton_state", -1))
        if decision.target_reached:
            status = "target-reached"
            break
        if arrival is not None and steps_after_arrival is not None and k >= arrival + steps_after_arrival:
            status = "stayed-after-arrival"
            break
        if k == max_steps:
            status = "max-steps"
            break
        u = np.array(decision.input, dtype=float)
        segment = _Segment(system, integ, x, u, tau)
        segments.append(segment)
        dense_t.append((k + fractions) * tau)
        dense_x.append(np.vstack([segment(fractions[:-1] * tau), segment.end[None, :]]))
        # A periodic coordinate (an angle) is kept in its turn [a, a + P): the states, their sets
        # and pictures read it there. f is periodic in it, so this changes the run by an ulp.
        x = grid.wrap(segment.end) if grid.periodic else segment.end
        inputs.append(u)
        k += 1
        times.append(k * tau)
        states.append(x)
    return Trajectory(
        times=np.asarray(times),
        states=np.asarray(states),
        inputs=np.asarray(inputs).reshape(-1, system.input_dim),
        abstract_states=np.asarray(abstract, dtype=np.int64),
        values=np.asarray(values, dtype=np.int64),
        dense_times=np.concatenate(dense_t),
        dense_states=np.concatenate(dense_x),
        status=status,
        arrival_index=arrival,
        tau=tau,
        segments=tuple(segments),
        automaton_states=np.asarray(memory, dtype=np.int64) if hasattr(controller, "automaton_state") else None,
        period=None if period is None else period.copy(),
    )


class _Segment:
    """The real path over one sampling period from ``x`` under the held input ``u``.

    ``solve_ivp`` is run once with dense output (its interpolant has the solver's
    accuracy); a closed form or another integrator is evaluated at each offset.
    """

    __slots__ = ("system", "integ", "x", "u", "end", "_dense")

    def __init__(self, system: ControlSystem, integ: Integrator, x: np.ndarray, u: np.ndarray, tau: float) -> None:
        self.system, self.integ = system, integ
        self.x, self.u = x, u                # the run's own arrays, never written to afterwards
        self._dense = None
        if isinstance(integ, SolveIVP):
            from scipy.integrate import solve_ivp  # lazy: scipy loads only for dense paths

            def rhs(_t, y):
                return np.asarray(system.rhs(y[None, :], self.u[None, :]), dtype=float)[0]

            sol = solve_ivp(rhs, (0.0, tau), self.x, method=integ.method, rtol=integ.rtol, atol=integ.atol,
                            dense_output=True)
            if not sol.success:
                raise BoundError(f"solve_ivp failed on {system.name!r} from {self.x.tolist()}: {sol.message}")
            self._dense = sol.sol
            self.end = sol.y[:, -1].copy()
        else:
            self.end = np.asarray(integ.flow(system, self.x[None, :], self.u[None, :], float(tau)), dtype=float)[0]

    def __call__(self, offsets: np.ndarray) -> np.ndarray:
        s = np.atleast_1d(np.asarray(offsets, dtype=float))
        if self._dense is not None:
            return np.asarray(self._dense(s), dtype=float).T.reshape(s.size, -1)
        if s.size == 0:
            return np.empty((0, self.x.size))
        return np.concatenate([
            self.integ.flow(self.system, self.x[None, :], self.u[None, :], float(t)) for t in s
        ]).reshape(s.size, -1)


def _signed_distance(states: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``(n_boxes, n_points)``: infinity-norm signed distance to each closed box (<= 0 inside)."""
    below = lower[:, None, :] - states[None, :, :]
    above = states[None, :, :] - upper[:, None, :]
    return np.maximum(below, above).max(axis=2)


def _sampled_paths(segments: list[_Segment], tau: float, samples: int) -> np.ndarray | None:
    """``(periods, samples + 1, n)``: closed-form paths at the sample offsets of every period, one flow
    call per offset over all periods at once (``None`` for paths integrated by ``solve_ivp``)."""
    if not segments or any(not isinstance(seg, _Segment) or seg._dense is not None for seg in segments):
        return None
    first = segments[0]
    x = np.stack([seg.x for seg in segments])
    u = np.stack([seg.u for seg in segments])
    offsets = np.linspace(0.0, tau, samples + 1)
    out = np.empty((len(segments), offsets.size, x.shape[1]))
    for i, t in enumerate(offsets):
        out[:, i] = np.asarray(first.integ.flow(first.system, x, u, float(t)), dtype=float).reshape(len(segments), -1)
    return out


def _period_contacts(segment: _Segment, tau: float, lower: np.ndarray, upper: np.ndarray, samples: int,
                     path: np.ndarray | None = None):
    """``(box, entry, exit, depth, deepest)`` offsets within one period where the path is in a box
    (``path``: the samples, when already computed)."""
    s = np.linspace(0.0, tau, samples + 1)
    if path is None:
        path = segment(s)
    distances = _signed_distance(path, lower, upper)
    step = float(np.abs(np.diff(path, axis=0)).max())
    # Between two outside samples the path can reach the box only if it can cover both distances
    # at the speed it shows between samples; twice that speed leaves room for curvature.
    bridges = distances[:, :-1] + distances[:, 1:] <= 2.0 * step
    for b in np.flatnonzero((distances <= 0).any(axis=1) | bridges.any(axis=1)):
        lo, hi = lower[b : b + 1], upper[b : b + 1]

        def g(t, lo=lo, hi=hi):
            return float(_signed_distance(segment([t]), lo, hi)[0, 0])

        for entry, exit_, depth, deepest in _box_contacts(g, s, distances[b], bridges[b]):
            yield int(b), entry, exit_, depth, deepest


def _box_contacts(g, s: np.ndarray, dist: np.ndarray, bridge: np.ndarray):
    """Contacts with one box: runs of inside samples, and dips between two outside samples."""
    from scipy.optimize import brentq, minimize_scalar  # lazy: scipy loads only to locate contacts

    last = len(s) - 1
    xtol = 1e-12 * max(float(s[-1]), 1.0)

    def deepest(a, c):
        # bounded Brent's tolerance is relative to |t| (about 1.5e-8 t): search over [0, 1] of the bracket
        width = c - a
        res = minimize_scalar(lambda r: g(a + r * width), bounds=(0.0, 1.0), method="bounded",
                              options={"xatol": 1e-12})
        t = a + float(res.x) * width
        return t, float(g(t))

    inside = dist <= 0
    i = 0
    while i <= last:
        if inside[i]:
            j = i
            while j < last and inside[j + 1]:
                j += 1
            entry = 0.0 if i == 0 else _crossing(g, s[i - 1], s[i], dist[i], deepest, xtol, entering=True)
            exit_ = float(s[-1]) if j == last else _crossing(g, s[j], s[j + 1], dist[j], deepest, xtol,
                                                             entering=False)
            m = i + int(np.argmin(dist[i : j + 1]))
            t_deep, g_deep = deepest(s[max(m - 1, 0)], s[min(m + 1, last)])
            if g_deep > dist[m]:
                t_deep, g_deep = float(s[m]), float(dist[m])
            yield float(entry), float(exit_), -g_deep, t_deep
            i = j + 1
            continue
        if i < last and not inside[i + 1] and bridge[i]:
            t_deep, g_deep = deepest(s[i], s[i + 1])
            if g_deep <= 0:
                yield (float(brentq(g, s[i], t_deep, xtol=xtol)), float(brentq(g, t_deep, s[i + 1], xtol=xtol)),
                       -g_deep, t_deep)
        i += 1


def _crossing(g, a: float, b: float, g_inside: float, deepest, xtol: float, *, entering: bool) -> float:
    """Where ``g`` crosses 0 between an outside and an inside sample (``a < b``; the inside one is
    ``b`` when ``entering``, else ``a``). An inside sample exactly on a face (``g == 0``) may be where
    the path only touches: then the crossing lies beyond it if ``g`` goes below 0 in between."""
    from scipy.optimize import brentq  # lazy: scipy

    if g_inside < 0:
        return float(brentq(g, a, b, xtol=xtol))
    t_min, g_min = deepest(a, b)
    if g_min >= 0:
        return b if entering else a
    return float(brentq(g, a, t_min, xtol=xtol) if entering else brentq(g, t_min, b, xtol=xtol))


def _as_controller(controller) -> ConcreteController:
    if isinstance(controller, (ConcreteController, TableController)):
        return controller
    if isinstance(controller, (SynthesisResult, MissionResult)):
        return ConcreteController(controller)
    raise ArgumentTypeError(f"simulate needs a ConcreteController (or a SynthesisResult), got {type(controller).__name__}")


def _sampling_time(controller: ConcreteController) -> float:
    """tau lives on the model: the controller's guarantee holds for that sampling time only."""
    tau = controller.tau if isinstance(controller, TableController) else controller.model.tau
    if tau is None:
        raise InvalidSetError("this controller's model has no sampling time (it was made from bare boxes): "
                              "build it with a construction, which records tau")
    return tau


def _initial_state(system: ControlSystem, x0: Sequence[float]) -> np.ndarray:
    try:
        x = np.array(x0, dtype=float)
    except (TypeError, ValueError, OverflowError):
        x = None
    if x is None or x.shape != (system.state_dim,) or not np.all(np.isfinite(x)):
        shown = x.tolist() if x is not None else x0
        raise InvalidSetError(f"x0 must be {system.state_dim} finite numbers, got {shown!r}")
    return x


def _target(target: SetLike, ndim: int):
    """``target`` as a region of the state space, or an error that names it."""
    try:
        region = as_region(target)
        region.check_dimension(ndim)
    except InvalidSetError as exc:
        raise InvalidSetError(f"target must be a region of the {ndim}-dimensional state space (a Box, a union of "
                              f"boxes, an Inequality or an Intersection): {exc}") from None
    return region


#: Bytes a run keeps per sampling period besides its dense points (states, input, decision, path object).
_BYTES_PER_PERIOD = 1200


def _check_run_size(max_steps: int, dense_points: int, system: ControlSystem) -> None:
    """A run of ``max_steps`` periods must fit the memory budget (see :mod:`symcontrol.core.resources`)."""

    per_period = _BYTES_PER_PERIOD + 8 * (dense_points + 1) * (system.state_dim + 1)
    need, budget = max_steps * per_period, memory_budget()          # ints: max_steps may be huge
    if need > budget:
        fit = budget // per_period
        size = format_bytes(need) if need < 2**80 else f"more than {format_bytes(2**80)}"
        steps = max_steps if max_steps < 10**15 else f"~10^{len(str(max_steps)) - 1}"
        raise ModelSizeError(
            f"a run of max_steps={steps} sampling periods with dense_points={dense_points} could need about "
            f"{size}, above the memory budget of {format_bytes(budget)}; max_steps={fit} or fewer "
            "would fit (raise the budget with SYMCONTROL_MEMORY_BUDGET or symcontrol.set_memory_budget)"
        )


def _check_system(system: ControlSystem, controller: ConcreteController, integ: Integrator, tau: float) -> None:
    """The controller's guarantee is for the system its model was built from: refuse another one.

    The model keeps no functions (it is a value), so the check uses what it records:
    its dimensions, the system's name in its provenance, and its successor cells. For
    the system it was built from, the real successor of a grid point under an enabled
    input lies in the closed cells of the pair's successor box (both constructions
    cover it: the growth-bound box contains it, and S_qD keeps every grid point within
    beta(theta, tau) + eta >= eta/2 of it).
    """
    if isinstance(controller, TableController):  # no model to check against: only the dimensions
        n, m = controller.grid.ndim, controller.inputs.shape[1]
        if (system.state_dim, system.input_dim) != (n, m):
            raise DynamicsError(f"simulate was given {system!r}, but the controller's table has {n} states and "
                                f"{m} inputs")
        return
    model = controller.model
    built_from = model.provenance.get("system")
    origin = f"built from {built_from!r}" if built_from is not None else "made from boxes"
    n, m = model.grid.ndim, model.inputs.shape[1]
    if (system.state_dim, system.input_dim) != (n, m):
        raise DynamicsError(
            f"simulate was given {system!r}, but the controller's model ({origin}) has {n} states and {m} inputs"
        )
    if built_from is not None and built_from != system.name:
        raise DynamicsError(
            f"simulate was given the system {system.name!r}, but the controller's model was built from "
            f"{built_from!r} (model.provenance['system']); pass the system the model was built from"
        )
    result = controller.result
    control = np.asarray(result.control)
    if control.ndim == 2:  # a mission: inputs per automaton state; any layer's input is enabled there
        control = control.max(axis=0)
    controlled = np.flatnonzero(control >= 0)
    if controlled.size == 0:
        return
    rng = np.random.default_rng(0)
    cells = np.sort(rng.choice(controlled, size=min(SYSTEM_PROBE_PAIRS, controlled.size), replace=False))
    chosen = control[cells].astype(np.int64)
    grid = model.grid
    points = grid.point(cells)
    applied = model.inputs[chosen]
    successors = np.asarray(integ.flow(system, points, applied, float(tau)), dtype=float)
    box = model.post[cells, chosen]                                  # (P, 2, n) offsets from the cell
    lattice = grid.first_index + grid.multi_index(cells)
    eta = grid.eta
    low = (lattice + box[:, 0, :] - 0.5) * eta
    high = (lattice + box[:, 1, :] + 0.5) * eta
    slack = 1e-6 * eta
    successors = grid.nearest_turn(successors, (low + high) / 2)
    outside = ~np.all((successors >= low - slack) & (successors <= high + slack), axis=1)
    if outside.any():
        p = int(np.flatnonzero(outside)[0])
        raise DynamicsError(
            f"the system {system.name!r} does not match the controller's model ({origin}): from the grid "
            f"point {points[p].tolist()} under the input {applied[p].tolist()} it reaches "
            f"{successors[p].tolist()} after tau = {tau:g}, outside the model's successor cells "
            f"[{low[p].tolist()}, {high[p].tolist()}] ({int(outside.sum())} of {outside.size} sampled pairs "
            "disagree); pass the system the model was built from"
        )
