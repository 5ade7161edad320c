"""Closed-loop simulation of the real system under a concrete controller.

The plant is integrated accurately: with the system's closed-form flow when it
has one (exact up to rounding; the vehicle's is tested against ``solve_ivp``),
else with ``solve_ivp`` at tight tolerances -- never with RK4, whatever the
abstraction used. Pass ``integrator=SolveIVP()`` for a run independent of the
closed form. Inputs are held constant over each sampling period ``tau``.

See :func:`simulate` for an example.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .controller import ConcreteController
from .errors import ArgumentTypeError, ControllerDomainError, InvalidSetError
from .sets import SetLike, as_union
from .system import ClosedForm, ControlSystem, Integrator, SolveIVP

__all__ = ["Trajectory", "simulate"]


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
        The path between instants, for plotting.
    status
        How the run ended (see :func:`simulate`).
    arrival_index
        First instant at which the state lies in ``target`` (if one was given).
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

    @property
    def n_steps(self) -> int:
        return len(self.inputs)

    def inside(self, region: SetLike) -> np.ndarray:
        """Which sampling instants lie in ``region``."""
        return as_union(region).contains(self.states)

    def steps_in(self, region: SetLike, after: int) -> int:
        """Number of sampling instants after index ``after`` that lie in ``region``."""
        return int(self.inside(region)[after + 1 :].sum())

    def collides(self, obstacles: SetLike, *, dense: bool = False) -> bool:
        """Whether a sampling instant (or, with ``dense``, any plotted point) lies in an obstacle."""
        points = self.dense_states if dense else self.states
        return bool(as_union(obstacles).contains(points).any())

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
        The real system (integrated accurately, see the module docstring).
    controller
        A :class:`~symcontrol.controller.ConcreteController` (a
        :class:`~symcontrol.synthesis.SynthesisResult` is refined first).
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
        Points per period in the dense path.

    Returns
    -------
    Trajectory
        ``status`` is ``"target-reached"`` (a reach specification is met),
        ``"stayed-after-arrival"`` (``steps_after_arrival`` periods simulated after
        arriving), ``"max-steps"``, ``"initial-state-losing"`` (``x0`` is related to no
        winning abstract state) or ``"left-winning-set"``.

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box, ControlSystem, GrowthBound, SymbolicModel
    >>> from symcontrol.spec import ReachAndStay
    >>> from symcontrol.synthesis import synthesize
    >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [5]), 1.0, np.array([[-1.0], [0.0], [1.0]]), 1.0)
    >>> ctrl = synthesize(model, ReachAndStay(Box([3.5], [4.5]))).concrete_controller()
    >>> traj = simulate(sys, ctrl, [0.2], target=Box([3.5], [4.5]), steps_after_arrival=3)
    >>> traj.states[:, 0].round(6).tolist(), traj.arrival_index, traj.status
    ([0.2, 1.2, 2.2, 3.2, 4.2, 4.2, 4.2, 4.2], 4, 'stayed-after-arrival')
    """
    controller = _as_controller(controller)
    tau = _sampling_time(controller)
    x = _initial_state(system, x0)
    for name, value, least in (("max_steps", max_steps, 0), ("dense_points", dense_points, 1),
                               ("steps_after_arrival", steps_after_arrival, 0)):
        if value is not None and (int(value) != value or value < least):
            raise InvalidSetError(f"{name} must be an integer >= {least}, got {value!r}")
    integ = integrator or (ClosedForm() if system.closed_form is not None else SolveIVP())
    target_union = None if target is None else as_union(target)
    times, states, inputs, abstract, values = [0.0], [x.copy()], [], [], []
    dense_t, dense_x = [0.0], [x.copy()]
    arrival = None
    fractions = np.linspace(0.0, 1.0, dense_points + 1)[1:]
    k = 0
    while True:
        if target_union is not None and arrival is None and bool(target_union.contains(x)):
            arrival = k
        try:
            decision = controller.decide(x)
        except ControllerDomainError:
            abstract.append(-1)
            values.append(-1)
            status = "initial-state-losing" if k == 0 else "left-winning-set"
            break
        abstract.append(decision.abstract_state)
        values.append(decision.value)
        if decision.input is None:
            status = "target-reached"
            break
        if arrival is not None and steps_after_arrival is not None and k >= arrival + steps_after_arrival:
            status = "stayed-after-arrival"
            break
        if k == max_steps:
            status = "max-steps"
            break
        u = decision.input
        path = _period(system, integ, x, u, tau, fractions)
        dense_t.extend((k + fractions) * tau)
        dense_x.extend(path)
        x = path[-1].copy()
        inputs.append(u.copy())
        k += 1
        times.append(k * tau)
        states.append(x.copy())
    return Trajectory(
        times=np.asarray(times),
        states=np.asarray(states),
        inputs=np.asarray(inputs).reshape(-1, system.input_dim),
        abstract_states=np.asarray(abstract, dtype=np.int64),
        values=np.asarray(values, dtype=np.int64),
        dense_times=np.asarray(dense_t),
        dense_states=np.asarray(dense_x),
        status=status,
        arrival_index=arrival,
    )


def _as_controller(controller) -> ConcreteController:
    if isinstance(controller, ConcreteController):
        return controller
    if hasattr(controller, "concrete_controller"):
        return controller.concrete_controller()
    raise ArgumentTypeError(f"simulate needs a ConcreteController (or a SynthesisResult), got {type(controller).__name__}")


def _sampling_time(controller: ConcreteController) -> float:
    """tau lives on the model: the controller's guarantee holds for that sampling time only."""
    tau = controller.model.tau
    if tau is None:
        raise InvalidSetError("this controller's model has no sampling time (it was made from bare boxes): "
                              "build it with a construction, which records tau")
    return tau


def _initial_state(system: ControlSystem, x0: Sequence[float]) -> np.ndarray:
    x = np.asarray(x0, dtype=float).copy()
    if x.shape != (system.state_dim,) or not np.all(np.isfinite(x)):
        raise InvalidSetError(f"x0 must be {system.state_dim} finite numbers, got {np.asarray(x0).tolist()}")
    return x


def _period(system, integ, x, u, tau, fractions) -> np.ndarray:
    """States at ``fractions * tau`` within one sampling period (last row: the instant ``tau``)."""
    if isinstance(integ, SolveIVP):
        return integ.trajectory(system, x[None, :], u[None, :], fractions * tau)[0]
    return np.concatenate([integ.flow(system, x[None, :], u[None, :], float(f * tau)) for f in fractions])
