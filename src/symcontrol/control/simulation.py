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

from symcontrol.control.contacts import CONTACT_SAMPLES, Contact, Segment, find_contacts
from symcontrol.control.controller import ConcreteController, Controller, TableController
from symcontrol.core.errors import (
    ArgumentTypeError, ControllerDomainError, DynamicsError, InvalidSetError, ModelSizeError,
)
from symcontrol.core.resources import format_bytes, memory_budget
from symcontrol.dynamics.integrators import ClosedForm, Integrator, SolveIVP
from symcontrol.dynamics.system import ControlSystem
from symcontrol.space.sets import SetLike, as_region
from symcontrol.synthesis.results import MissionResult, SynthesisResult

__all__ = ["Contact", "Trajectory", "simulate", "simulate_many", "SYSTEM_PROBE_PAIRS", "CONTACT_SAMPLES"]

#: Pairs (winning abstract state, its input) at which :func:`simulate` checks the system against the model.
SYSTEM_PROBE_PAIRS = 32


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
        """Every interval in which the real path lies in an obstacle, also between sampling instants
        (event detection on the obstacle faces, :func:`symcontrol.control.contacts.find_contacts`: a
        check of this run, not a guarantee)."""
        return find_contacts(self, obstacles, samples)

    def _need_segments(self, what: str) -> None:
        if self.tau is None or len(self.segments) != self.n_steps:
            raise InvalidSetError(
                f"{what} needs the real path between sampling instants, which this trajectory does not hold "
                "(it was not made by simulate)"
            )

    def write_csv(self, path: str | Path, state_names: Sequence[str], input_names: Sequence[str],
                  automaton_state_names: Sequence[str] | None = None) -> None:
        """One row per sampling instant: ``t``, the state, the input applied from that instant
        (empty on the last row), and for a mission's run the automaton state at that instant
        (``automaton_state``: its name from ``automaton_state_names``, else its index). Times and
        inputs are written to 12 significant digits (``0.9``, not ``0.8999999999999999``), states
        in full precision."""
        n, m = self.states.shape[1], self.inputs.shape[1]
        if len(state_names) != n or len(input_names) != m:
            raise InvalidSetError(
                f"write_csv needs {n} state names and {m} input names, got {len(state_names)} "
                f"({list(state_names)}) and {len(input_names)} ({list(input_names)})"
            )
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            memory = self.automaton_states
            writer.writerow(["t", *state_names, *input_names, *(["automaton_state"] if memory is not None else [])])
            for k, (t, x) in enumerate(zip(self.times, self.states)):
                u = [f"{v:.12g}" for v in self.inputs[k]] if k < len(self.inputs) else [""] * len(input_names)
                extra = []
                if memory is not None:
                    q = int(memory[k]) if k < len(memory) else -1
                    extra = ["" if q < 0 else (automaton_state_names[q] if automaton_state_names else str(q))]
                writer.writerow([f"{t:.12g}", *[repr(float(v)) for v in x], *u, *extra])


def simulate(
    system: ControlSystem,
    controller: "Controller | TableController | SynthesisResult | MissionResult",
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
    _check_kind(system)
    x = _initial_state(system, x0)
    _check_options(system, max_steps, dense_points, steps_after_arrival)
    target_union = _target_of(target, system)
    integ = integrator or (ClosedForm() if system.closed_form is not None else SolveIVP())
    _check_system(system, controller, integ, tau)
    run = _Run(controller, x, int(max_steps), target_union, steps_after_arrival, dense_points, tau)
    while (u := run.decide()) is not None:
        run.advance(Segment(system, integ, run.x, u, tau))
    return run.trajectory(system)


def simulate_many(
    system: ControlSystem,
    controllers: Sequence["Controller | TableController"],
    starts: np.ndarray,
    *,
    max_steps: int | Sequence[int] = 10_000,
    target: SetLike | None = None,
    steps_after_arrival: int | None = None,
    integrator: Integrator | None = None,
    dense_points: int = 10,
) -> list[Trajectory]:
    """Many closed loops in lock step: ``simulate(system, controllers[i], starts[i], ...)`` for every
    ``i``, with the real system integrated for all running loops at once.

    Each run decides exactly as :func:`simulate` decides it (one controller per run: a controller
    with memory keeps its own). The integration differs in how, not in how well: ``solve_ivp`` is
    called once per period on the stacked states of the running loops, and accepts a step only
    where each run's own error norm accepts it (:meth:`~symcontrol.control.contacts.Segment.many`),
    so each run's error is of the tolerances' order, as alone (not bit for bit the same run: the
    steps differ); a closed form is evaluated for all rows in one call. ``max_steps`` may be one number per run. The system is checked against the models
    once per distinct model (as :func:`simulate` checks it).

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box, ConcreteController, ControlSystem, GrowthBound, SymbolicModel
    >>> from symcontrol.specs.spec import Reach
    >>> from symcontrol.synthesis.solve import synthesize
    >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [6]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.0]]),
    ...                                    tau=1.5)
    >>> result = synthesize(model, Reach(Box([2.5], [5.5])))
    >>> runs = simulate_many(sys, [ConcreteController(result) for _ in range(2)], np.array([[0.2], [5.9]]))
    >>> [run.status for run in runs], [run.n_steps for run in runs]
    (['target-reached', 'target-reached'], [2, 1])
    """
    controllers = [_as_controller(c) for c in controllers]
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    if len(controllers) != len(starts):
        raise ArgumentTypeError(f"simulate_many needs one controller per start, got {len(controllers)} controllers "
                                f"and {len(starts)} starts")
    if len({id(c) for c in controllers}) != len(controllers):
        # the runs take turns: one object would carry one run's memory (automaton state, last input) into another
        raise ArgumentTypeError("simulate_many needs a controller object of its own for each run, got one object "
                                "several times: pass [ConcreteController(result) for _ in starts]")
    steps = np.asarray(max_steps, dtype=object)
    if steps.ndim == 1 and len(steps) != len(starts):
        raise ArgumentTypeError(f"max_steps must be one number, or one per start ({len(starts)}), got {len(steps)}")
    steps = np.broadcast_to(steps, (len(starts),))
    _check_kind(system)
    target_union = _target_of(target, system)
    integ = integrator or (ClosedForm() if system.closed_form is not None else SolveIVP())
    checked: set[int] = set()
    runs = []
    for controller, x0, limit in zip(controllers, starts, steps):
        tau = _sampling_time(controller)
        x = _initial_state(system, x0)
        _check_options(system, limit, dense_points, steps_after_arrival)
        model = getattr(controller, "model", None)
        if model is None or id(model) not in checked:
            _check_system(system, controller, integ, tau)
            checked.add(id(model))
        runs.append(_Run(controller, x, int(limit), target_union, steps_after_arrival, dense_points, tau))
    taus = {run.tau for run in runs}
    if len(taus) > 1:
        raise ArgumentTypeError(f"simulate_many needs controllers of one sampling time, got {sorted(taus)}")
    active = runs
    while active:
        moving = [(run, u) for run in active if (u := run.decide()) is not None]
        if not moving:
            break
        x = np.stack([run.x for run, _ in moving])
        u = np.stack([u for _, u in moving])
        for (run, _), segment in zip(moving, Segment.many(system, integ, x, u, runs[0].tau)):
            run.advance(segment)
        active = [run for run, _ in moving]
    return [run.trajectory(system) for run in runs]


def _check_kind(system) -> None:
    if not isinstance(system, ControlSystem):
        raise ArgumentTypeError(f"simulate needs the ControlSystem the model was built from, got "
                                f"{type(system).__name__}")


def _check_options(system: ControlSystem, max_steps, dense_points, steps_after_arrival) -> None:
    for name, value, least in (("max_steps", max_steps, 0), ("dense_points", dense_points, 1),
                               ("steps_after_arrival", steps_after_arrival, 0)):
        optional = name == "steps_after_arrival"
        if (value is not None or not optional) and (isinstance(value, bool) or not isinstance(value, (int, np.integer))
                                                    or value < least):
            raise InvalidSetError(f"{name} must be an integer >= {least}, got {value!r}")
    _check_run_size(int(max_steps), int(dense_points), system)


def _target_of(target: SetLike | None, system: ControlSystem):
    return None if target is None else _target(target, system.state_dim)


class _Run:
    """One closed loop, one sampling instant at a time (:func:`simulate` and :func:`simulate_many`):
    :meth:`decide` reads the state and says which input to hold (``None``: the run is over, its
    status set), :meth:`advance` takes the real path over the period."""

    def __init__(self, controller, x: np.ndarray, max_steps: int, target, steps_after_arrival: int | None,
                 dense_points: int, tau: float) -> None:
        self.controller, self.max_steps, self.target = controller, max_steps, target
        self.steps_after_arrival, self.tau = steps_after_arrival, tau
        self.grid = controller.grid               # every controller has its grid (a Controller's is its model's)
        self.period = self.grid.period if self.grid.periodic else None
        self.x = self.grid.wrap(x) if self.grid.periodic else x
        if hasattr(controller, "reset"):  # a controller with memory (automaton state, previous input) starts afresh
            controller.reset()
        self.times, self.states, self.inputs = [0.0], [self.x.copy()], []
        self.abstract, self.values, self.segments, self.memory = [], [], [], []
        self.dense_t, self.dense_x = [np.zeros(1)], [self.x[None, :].copy()]        # one array per period
        self.arrival = None
        self.fractions = np.linspace(0.0, 1.0, dense_points + 1)[1:]
        self.k = 0
        self.status: str | None = None

    def decide(self) -> np.ndarray | None:
        x, k, controller = self.x, self.k, self.controller
        if self.target is not None and self.arrival is None and bool(self.target.contains(x[None, :], self.period)[0]):
            self.arrival = k
        try:
            decision = controller.decide(x)
        except ControllerDomainError:
            self.abstract.append(-1)
            self.values.append(-1)
            self.memory.append(-1)
            # a table controller (SCOTS's) lists no input at target states: arriving there is the end
            self.status = "target-reached" if self.arrival == k and isinstance(controller, TableController) else (
                "initial-state-losing" if k == 0 else "left-winning-set")
            return None
        self.abstract.append(decision.abstract_state)
        self.values.append(decision.value)
        self.memory.append(getattr(decision, "automaton_state", -1))
        if decision.target_reached:
            self.status = "target-reached"
        elif (self.arrival is not None and self.steps_after_arrival is not None
              and k >= self.arrival + self.steps_after_arrival):
            self.status = "stayed-after-arrival"
        elif k == self.max_steps:
            self.status = "max-steps"
        else:
            return np.array(decision.input, dtype=float)
        return None

    def advance(self, segment: Segment) -> None:
        tau = self.tau
        self.segments.append(segment)
        self.dense_t.append((self.k + self.fractions) * tau)
        self.dense_x.append(np.vstack([segment(self.fractions[:-1] * tau), segment.end[None, :]]))
        # A periodic coordinate (an angle) is kept in its turn [a, a + P): the states, their sets
        # and pictures read it there. f is periodic in it, so this changes the run by an ulp.
        self.x = self.grid.wrap(segment.end) if self.grid.periodic else segment.end
        self.inputs.append(segment.u)
        self.k += 1
        self.times.append(self.k * tau)
        self.states.append(self.x)

    def trajectory(self, system: ControlSystem) -> Trajectory:
        return Trajectory(
            times=np.asarray(self.times),
            states=np.asarray(self.states),
            inputs=np.asarray(self.inputs).reshape(-1, system.input_dim),
            abstract_states=np.asarray(self.abstract, dtype=np.int64),
            values=np.asarray(self.values, dtype=np.int64),
            dense_times=np.concatenate(self.dense_t),
            dense_states=np.concatenate(self.dense_x),
            status=self.status,
            arrival_index=self.arrival,
            tau=self.tau,
            segments=tuple(self.segments),
            automaton_states=np.asarray(self.memory, dtype=np.int64) if hasattr(self.controller, "automaton_state")
            else None,
            period=None if self.period is None else self.period.copy(),
        )


def _as_controller(controller) -> Controller | TableController:
    if isinstance(controller, (Controller, TableController)):
        return controller
    if isinstance(controller, (SynthesisResult, MissionResult)):
        return ConcreteController(controller)
    raise ArgumentTypeError(f"simulate needs a ConcreteController (or a SynthesisResult), got {type(controller).__name__}")


def _sampling_time(controller: Controller | TableController) -> float:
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


def _check_system(system: ControlSystem, controller: Controller | TableController, integ: Integrator, tau: float) -> None:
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
