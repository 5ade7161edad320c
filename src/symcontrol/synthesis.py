"""Controller synthesis on a symbolic model by fixed points.

With ``Cpre(Z) = {x : exists u in U(x), Post_u(x) subset of Z}`` (the controllable
predecessor; the controller picks u, the environment any successor):

* safety (invariance):  ``nu Z. Safe n Cpre(Z)``;
* reach-avoid:          ``mu X. (T n Safe) u (Safe n Cpre(X))`` -- reach is the case Safe = D;
* reach-and-stay (``<>[] T`` while always safe):
  ``mu X. nu Y. (T n Safe n Cpre(Y)) u (Safe n Cpre(X))``.

The reach-and-stay fixed point is evaluated round by round: round r computes
the largest set ``Z_r`` of not-yet-winning target states that can be kept in
``Z_r u X_{r-1}`` (an inner greatest fixed point), then the attractor ``X_r`` of
``X_{r-1} u Z_r``; it stops when a round adds nothing. This is the same least
fixed point (checked against the textbook iteration in the tests), but each
state is touched by few rounds. It differs from "reach the largest controlled
invariant subset of T": a target state from which the environment may push the
system out of T, but only into states that surely come back and stay, wins
``<>[] T`` without being in any invariant subset of T.

Two kernels evaluate these fixed points on the post boxes (:class:`SynthesisKernel`):
the *frontier* solver, where "Post_u(x) subset of Z" is a constant-time
summed-area-table query and each iteration re-tests only the states whose
boxes can reach the cells that changed (:mod:`symcontrol.kernels.fixpoint`),
and *predecessor counters* (Gallo et al.'s hyperpath counters, SCOTS's
``GameSolver``), which touch each transition at most once
(:mod:`symcontrol.kernels.counters`). The frontier's cost grows with the
iterations times the frontier dilated by the model's reach window, but not with
the box size; the counters' grows with the transitions, but not with the
iterations. ``AUTO`` (the default) starts with the frontier and hands over to
counters when they are clearly cheaper for the rest.

Values: for reach-avoid, ``value[x]`` is the worst-case number of steps to the
target (0 on the target); the controller's input makes it decrease strictly.
For reach-and-stay, ``value`` is a rank that never increases along closed-loop
runs and strictly decreases outside the sets ``Z_r`` (where it stays constant
and the state stays in T). Losing states have value -1.

Examples
--------
>>> import numpy as np
>>> from symcontrol import Box, Grid, SymbolicModel
>>> from symcontrol.spec import Reach
>>> from symcontrol.synthesis import synthesize
>>> g = Grid(Box([0], [4]), 1.0)                      # states 0..4, one input: move right
>>> idx = np.arange(5)[:, None, None]
>>> model = SymbolicModel.from_boxes(g, np.zeros((1, 1)), idx + 1, idx + 1)
>>> synthesize(model, Reach(Box([4], [4])), semantics="epsilon-close").value.tolist()
[4, 3, 2, 1, 0]
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .abstraction import SymbolicModel
from .errors import ArgumentTypeError, SpecificationError
from .solvers import SynthesisKernel, make_solver
from .spec import CellSpec, Semantics, Specification

__all__ = ["SynthesisKernel", "SynthesisResult", "synthesize"]

log = logging.getLogger(__name__)

Progress = Callable[[str, float, float | None], None]


@dataclass
class SynthesisResult:
    """Outcome of :func:`synthesize`.

    Attributes
    ----------
    status
        ``"realizable"`` or ``"unrealizable"``. For reach specifications the target
        cells win trivially, so the status counts only states outside the target:
        it is ``"unrealizable"`` when nothing can be steered into the target.
    winning
        Boolean array over the grid's cells (flat): the winning states.
    value
        int32 array: steps to the target (reach-avoid), rank (reach-and-stay), 0
        (safety); -1 on losing states.
    control
        int32 array: index into ``model.inputs`` of the input chosen at each winning
        state; -1 where no input is needed (target states of reach specifications)
        or the state is losing.
    stay
        Boolean array: winning states whose input keeps the value constant (all of
        them for safety, the sets ``Z_r`` for reach-and-stay, none for reach).
    statistics
        Counts and timings (``iterations``, ``seconds``, ``n_winning``,
        ``synthesis_kernel``, ``work``, ...).
    message
        Why the result is what it is, in words.
    """

    status: str
    spec: Specification
    cells: CellSpec
    model: SymbolicModel
    winning: np.ndarray
    value: np.ndarray
    control: np.ndarray
    stay: np.ndarray
    statistics: dict = field(default_factory=dict)
    message: str = ""

    @property
    def realizable(self) -> bool:
        return self.status == "realizable"

    @property
    def n_winning(self) -> int:
        return int(self.winning.sum())

    def winning_cells_containing(self, x) -> np.ndarray:
        """Winning abstract states whose cells contain the concrete state ``x``."""
        cells = self.model.grid.containing_cells(np.asarray(x, dtype=float))
        return cells[self.winning[cells]]

    def is_winning(self, x) -> bool:
        """Whether the concrete state ``x`` is related to a winning abstract state."""
        return self.winning_cells_containing(x).size > 0

    def concrete_controller(self):
        """The refined controller for the real system (:class:`~symcontrol.controller.ConcreteController`)."""
        from .controller import ConcreteController

        return ConcreteController(self)

    def summary(self) -> dict:
        """Status, specification, semantics, statistics and message, as plain values."""
        return {"status": self.status, "spec": self.spec.kind, "semantics": self.cells.semantics.value,
                **self.statistics, "message": self.message}


def synthesize(
    model: SymbolicModel,
    spec: Specification,
    *,
    semantics: Semantics | str | None = None,
    solver: SynthesisKernel | str = SynthesisKernel.AUTO,
    progress: Progress | None = None,
) -> SynthesisResult:
    """Synthesize a controller for ``spec`` on ``model`` by fixed points.

    Parameters
    ----------
    model
        A symbolic model.
    spec
        :class:`~symcontrol.spec.Safety`, :class:`~symcontrol.spec.Reach`,
        :class:`~symcontrol.spec.ReachAvoid` or :class:`~symcontrol.spec.ReachAndStay`.
    semantics
        How the specification's sets become abstract states (:mod:`symcontrol.spec`);
        ``None`` means ``"scots"`` for a model built with the SCOTS profile and
        ``"guaranteed"`` otherwise.
    solver
        A :class:`SynthesisKernel` (or its value): the frontier solver, predecessor
        counters, or ``AUTO`` (the frontier, handing over to counters when they are
        clearly cheaper). The winning set and values are the same (the chosen inputs
        may differ); ``statistics["synthesis_kernel"]`` says which kernel finished,
        ``statistics["work"]`` how many elementary steps (box tests, cells swept,
        predecessor pairs visited) the run took.
    progress
        Called as ``progress("synthesis", iteration, None)``.

    Returns
    -------
    SynthesisResult
        Never ``None``; an impossible specification has status ``"unrealizable"``.

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box, ControlSystem, GrowthBound, SymbolicModel
    >>> from symcontrol.spec import ReachAndStay
    >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))        # |x - x'| is preserved
    >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [5]), 1.0, np.array([[-1.0], [0.0], [1.0]]), 1.0)
    >>> result = synthesize(model, ReachAndStay(Box([3.5], [4.5])))
    >>> result.status, result.value.tolist()
    ('realizable', [4, 3, 2, 1, 0, 1])
    """
    if not isinstance(model, SymbolicModel):
        raise ArgumentTypeError(f"synthesize needs a SymbolicModel, got {type(model).__name__}")
    if not isinstance(spec, Specification):
        raise ArgumentTypeError(
            f"synthesize needs a specification (Safety, Reach, ReachAvoid, ReachAndStay), got {type(spec).__name__}"
        )
    kernel = _as_kernel(solver)
    start = time.perf_counter()
    if semantics is None:
        # The SCOTS profile is one setting: a model built with it is read as SCOTS reads specifications.
        semantics = Semantics.SCOTS if model.profile == "scots" else Semantics.GUARANTEED
    cells = spec.cells(model.grid, semantics, measurement_error=model.measurement_error)
    safe = cells.safe
    # States that can take part in Cpre: safe, and with outgoing transitions (in D, not avoided).
    controllable = safe & model.active
    solver = make_solver(model, kernel, controllable, progress)
    if cells.kind == "safety":
        winning, value, control, stay = solver.safety(controllable)
    elif cells.kind in ("reach", "reach-avoid"):
        winning, value, control, stay = solver.reach_avoid(cells.target & safe, controllable)
    elif cells.kind == "reach-and-stay":
        winning, value, control, stay = solver.reach_and_stay(cells.target & safe, controllable)
    else:
        raise SpecificationError(f"unsupported specification kind {cells.kind!r}")
    seconds = time.perf_counter() - start
    n_win = int(winning.sum())
    n_target = None if cells.target is None else int((cells.target & safe).sum())
    stats = {
        "seconds": seconds,
        "iterations": solver.iterations,
        "rounds": solver.rounds,
        "n_winning": n_win,
        "n_target_cells": n_target,
        "n_safe_cells": int(safe.sum()),
        "max_value": int(value.max()) if n_win else -1,
        **solver.statistics(),
    }
    n_steered = n_win if cells.target is None else n_win - int((winning & cells.target).sum())
    stats["n_winning_outside_target"] = n_steered
    # For reach the target wins trivially: realizable means something outside it wins too,
    # unless nothing lies outside it.
    nothing_to_steer = cells.target is not None and not (controllable & ~cells.target).any()
    if n_win == 0 or (cells.kind in ("reach", "reach-avoid") and n_steered == 0 and not nothing_to_steer):
        status = "unrealizable"
        message = _explain_empty(cells, n_target)
    else:
        status = "realizable"
        message = f"{n_win} winning abstract states"
        if n_target is not None:
            message += f" ({n_steered} outside the {n_target} target cells)"
    log.info("synthesis %s: %s in %.3f s", spec.kind, message, seconds)
    return SynthesisResult(status, spec, cells, model, winning, value, control, stay, stats, message)


def _explain_empty(cells: CellSpec, n_target: int | None) -> str:
    if n_target == 0:
        return (f"no abstract state counts as target under {cells.semantics.value} semantics "
                "(the target holds no safe cell of this grid)")
    if cells.kind == "reach-and-stay":
        return "no nonempty set of target states can be kept in the target (no controlled invariant part)"
    if cells.kind == "safety":
        return "no safe abstract state can be kept safe forever"
    return ("no abstract state outside the target can be steered into it: every post box that would "
            "enter the target also sticks out of it")


def _as_kernel(value: SynthesisKernel | str) -> SynthesisKernel:
    try:
        return SynthesisKernel(value)
    except ValueError:
        names = ", ".join(repr(k.value) for k in SynthesisKernel)
        raise ArgumentTypeError(f"solver must be a SynthesisKernel ({names}), got {value!r}") from None
