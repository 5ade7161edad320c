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

Two kernels evaluate these fixed points on the post boxes
(:class:`~symcontrol.synthesis.kernel.SynthesisKernel`, :mod:`symcontrol.synthesis.solvers`):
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
>>> from symcontrol.specs.spec import Reach
>>> g = Grid(Box([0], [4]), 1.0)                      # states 0..4, one input: move right
>>> idx = np.arange(5)[:, None, None]
>>> model = SymbolicModel.from_boxes(g, np.zeros((1, 1)), idx + 1, idx + 1)
>>> synthesize(model, Reach(Box([4], [4])), semantics="epsilon-close").value.tolist()
[4, 3, 2, 1, 0]
"""

from __future__ import annotations

import logging
import time
import warnings
from typing import Sequence

import numpy as np

from symcontrol.abstraction.model import SymbolicModel
from symcontrol.abstraction.tubes import restrict_to_safe_tubes
from symcontrol.core.checks import float_array
from symcontrol.core.errors import ArgumentTypeError, InvalidSetError, SpecificationError
from symcontrol.core.progress import Progress
from symcontrol.space.placement import check_region_in_domain, check_state
from symcontrol.specs.mission import Mission
from symcontrol.specs.semantics import Semantics, as_semantics
from symcontrol.specs.spec import CellSpec, Specification
from symcontrol.synthesis.kernel import SynthesisKernel
from symcontrol.synthesis.product import solve_mission
from symcontrol.synthesis.explanation import value_meaning
from symcontrol.synthesis.results import MissionResult, Status, SynthesisResult
from symcontrol.synthesis.solvers import as_kernel, make_solver

__all__ = ["synthesize"]

log = logging.getLogger(__name__)


def synthesize(
    model: SymbolicModel,
    spec: Specification,
    *,
    semantics: Semantics | str | None = None,
    solver: SynthesisKernel | str = SynthesisKernel.AUTO,
    x0: Sequence[float] | np.ndarray | None = None,
    progress: Progress | None = None,
) -> SynthesisResult | MissionResult:
    """Synthesize a controller for ``spec`` on ``model`` by fixed points.

    Parameters
    ----------
    model
        A symbolic model.
    spec
        :class:`~symcontrol.specs.spec.Safety`, :class:`~symcontrol.specs.spec.Reach`,
        :class:`~symcontrol.specs.spec.ReachAvoid`, :class:`~symcontrol.specs.spec.ReachAndStay`
        or a :class:`~symcontrol.specs.mission.Mission` (then a
        :class:`~symcontrol.synthesis.results.MissionResult`).
    semantics
        How the specification's sets become abstract states (:mod:`symcontrol.specs.semantics`):
        ``"guaranteed"`` or ``"epsilon-close"``. ``None`` means guaranteed, or SCOTS's own reading
        for a model built with ``profile=sc.SCOTS`` (that reading comes with the profile).
    solver
        A :class:`SynthesisKernel` (or its value): the frontier solver, predecessor
        counters, or ``AUTO`` (the frontier, handing over to counters when they are
        clearly cheaper). The winning set and values are the same (the chosen inputs
        may differ); ``statistics["synthesis_kernel"]`` says which kernel finished,
        ``statistics["work"]`` how many elementary steps (box tests, cells swept,
        predecessor pairs visited) the run took. Missions are solved by the frontier kernel
        (``"auto"`` or ``"frontier"``); ``"counters"`` is refused for them.
    x0
        An initial state: the status then says whether there is a controller from
        ``x0`` (``x0`` is related to a winning abstract state), and the message gives
        its value.
    progress
        Called as ``progress("synthesis", iteration, None)``.

    Returns
    -------
    SynthesisResult
        Never ``None``; an impossible specification has status ``Status.UNREALIZABLE``.

    Raises
    ------
    SpecificationError
        If the model was built skipping cells (``avoid=``) that the specification
        does not forbid: the obstacles belong to the specification, and a model may
        only skip cells the specification makes unsafe.

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box, ControlSystem, GrowthBound, SymbolicModel
    >>> from symcontrol.specs.spec import ReachAndStay
    >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))        # |x - x'| is preserved
    >>> # tau = 1.5: a move covers 1.5 cells, so no box end falls on a cell face (see kernels.posts)
    >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [6]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.0]]),
    ...                                    tau=1.5)
    >>> result = synthesize(model, ReachAndStay(Box([3.5], [5.5])))
    >>> result.status.value, result.value.tolist(), result.n_winning
    ('realizable', [4, 3, 2, 1, 0, 0, 1], 5)
    """
    if not isinstance(model, SymbolicModel):
        raise ArgumentTypeError(f"synthesize needs a SymbolicModel, got {type(model).__name__}")
    if not isinstance(spec, Specification):
        raise ArgumentTypeError(
            f"synthesize needs a specification (Safety, Reach, ReachAvoid, ReachAndStay, Mission), got "
            f"{type(spec).__name__}"
        )
    kernel = as_kernel(solver)
    if isinstance(spec, Mission) and kernel == SynthesisKernel.COUNTERS:
        raise ArgumentTypeError("solver='counters' is not available for missions: the product solver runs the "
                                "frontier kernel; pass solver='auto' (the default) or 'frontier'")
    x0 = _initial_state(model, x0)
    for name, region in spec.regions().items():   # one that misses D is an error, one sticking out a warning
        check_region_in_domain(region, model.grid, f"the specification's {name}", stacklevel=3)
    start = time.perf_counter()
    if semantics is None:
        # The SCOTS profile is one setting: a model built with it is read as SCOTS reads specifications.
        semantics = Semantics.SCOTS if model.profile == "scots" else Semantics.GUARANTEED
    elif as_semantics(semantics) == Semantics.SCOTS:
        warnings.warn("semantics='scots' is deprecated: SCOTS's reading of a specification comes with "
                      "profile=sc.SCOTS (synthesize reads such a model that way by itself)", DeprecationWarning,
                      stacklevel=2)
    cells = spec.cells(model.grid, semantics, measurement_error=model.measurement_error)
    safe = cells.safe
    _check_skipped_cells(model, cells)
    if getattr(spec, "between_instants", False):
        # A pair whose tube meets an unsafe cell could touch an obstacle between two instants.
        model = restrict_to_safe_tubes(model, safe, outside_unsafe=_outside_is_unsafe(spec, model.grid, cells))
    if isinstance(spec, Mission):
        return solve_mission(model, spec, cells, progress=progress, x0=x0)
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
    n_total = int(winning.sum())
    n_target = None if cells.target is None else int((cells.target & safe).sum())
    n_in_target = 0 if cells.target is None else int((winning & cells.target).sum())
    n_win = n_total - n_in_target
    stats = {
        "seconds": seconds,
        "iterations": solver.iterations,
        "rounds": solver.rounds,
        "n_winning": n_win,
        "n_winning_in_target": n_in_target,
        "n_target_cells": n_target,
        "n_safe_cells": int(safe.sum()),
        "max_value": int(value.max()) if n_total else -1,
        **solver.statistics(),
    }
    # For reach the target wins trivially: something outside it must win too,
    # unless nothing lies outside it.
    trivial = cells.kind in ("reach", "reach-avoid")
    nothing_to_steer = cells.target is not None and not (controllable & ~cells.target).any()
    some_win = n_win > 0 or (n_in_target > 0 and (not trivial or nothing_to_steer))
    if some_win:
        message = f"{n_win} winning abstract states"
        if n_target is not None:
            message = f"{n_win} winning abstract states outside the {n_target} target cells"
            if not trivial:
                message += f" ({n_in_target} target cells can stay)"
    else:
        message = _explain_empty(cells, n_target)
        skipped_pairs = model.parameters.get("n_nonfinite_pairs", 0)
        if skipped_pairs:
            message += (f"; {skipped_pairs} (state, input) pairs have no transitions because their successor "
                        "is not finite (nonfinite='unsafe')")
    status = Status.REALIZABLE if some_win else Status.UNREALIZABLE
    if x0 is not None:
        cells_x0 = model.grid.containing_cells(x0)
        won = cells_x0[winning[cells_x0]]
        if won.size:
            status = Status.REALIZABLE
            message = (f"x0 = {x0.tolist()} wins with value {int(value[won].min())} "
                       f"({value_meaning(cells.kind)}); " + message)
        else:
            status = Status.UNREALIZABLE
            where = f"x0 = {x0.tolist()} is in a losing cell"
            if cells_x0.size == 0:
                try:
                    check_state(x0, model.grid)
                except InvalidSetError as outside:   # which coordinate, and the hint for an angle
                    where = str(outside)
            message = f"{where}: no controller from x0; " + message
    log.info("synthesis %s: %s in %.3f s", spec.kind, message, seconds)
    return SynthesisResult(status, spec, cells, model, winning, value, control, stay, stats, message, x0)


def _outside_is_unsafe(spec, grid, cells) -> bool:
    """Whether a tube that leaves the grid may meet an unsafe point there: the specification keeps to
    a safe set (or is a safety one: the domain), or an obstacle reaches beyond the cells of the grid
    (one given by inequalities may, as far as is known)."""
    if spec.safe is not None or cells.kind == "safety":
        return True
    if spec.obstacles is None:
        return False
    boxes = spec.obstacles.as_boxes()
    if boxes is None:
        return True
    low, high = boxes.bounding_box(grid.ndim)
    inner_lo = grid.first - grid.eta / 2
    inner_hi = grid.last + grid.eta / 2
    along = [d for d in range(grid.ndim) if d not in grid.periodic]
    return bool(np.any(low[along] < inner_lo[along]) or np.any(high[along] > inner_hi[along]))


def _initial_state(model: SymbolicModel, x0) -> np.ndarray | None:
    if x0 is None:
        return None
    x = float_array(x0, f"x0 (a state of {model.grid.ndim} numbers)")
    if x.shape != (model.grid.ndim,) or not np.all(np.isfinite(x)):
        raise ArgumentTypeError(f"x0 must be a finite state of {model.grid.ndim} numbers, got {x.tolist()}")
    return x


def _check_skipped_cells(model: SymbolicModel, cells: CellSpec) -> None:
    """The specification owns the obstacles: a model may only skip (avoid) cells it forbids."""
    in_domain = np.ones(model.grid.n_cells, dtype=bool)
    if model.grid.domain_mask is not None:
        in_domain = model.grid.domain_mask.reshape(-1)
    skipped = in_domain & ~model.active & cells.safe
    if skipped.any():
        first = int(np.flatnonzero(skipped)[0])
        raise SpecificationError(
            f"the model skips {int(skipped.sum())} cells (avoid=...) that this specification does not "
            f"forbid, e.g. the cell at {model.grid.point(first).tolist()}: the obstacles belong to the "
            "specification; build the model with avoid=<this specification> (or without avoid=)"
        )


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


