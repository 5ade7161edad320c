"""Solving a problem with files: build, synthesize, simulate from x0, audit, and write it all down."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from symcontrol.app.problems.problem import Problem
from symcontrol.control.auditing import audit
from symcontrol.control.controller import ConcreteController
from symcontrol.control.simulation import simulate
from symcontrol.core.progress import Progress
from symcontrol.core.resources import Stopwatch, peak_memory_mb
from symcontrol.io.plotting import plot_inputs, plot_winning_set, plot_workspace, save_figure
from symcontrol.synthesis.results import MissionResult, verification

__all__ = ["Solution", "solve", "write_outputs"]


@dataclass
class Solution:
    """What :func:`solve` made: the model, the synthesis result, the closed loop from x0 (``None``
    when x0 is not given or loses), the summary written to ``summary.json`` and the files."""

    problem: Problem
    model: Any
    result: Any
    trajectory: Any
    summary: dict
    files: list[Path] = field(default_factory=list)


def solve(problem: Problem, out_dir: str | Path | None = None, *, progress: Progress | None = None,
          executor=None, storage=None) -> Solution:
    """Build, synthesize, simulate from x0 (when given and winning), audit, and write
    ``summary.json``, ``trajectory.csv``, ``controller.scz`` and the figures into ``out_dir``.

    ``executor`` and ``storage``: who computes the chunks and where the post boxes live
    (:mod:`symcontrol.abstraction.executors`, :mod:`symcontrol.abstraction.poststore`); a model kept on a
    cluster's workers is gathered here (on disk if it must) for the files.

    The summary says whether the closed loop met the specification at its sampling instants
    (``closed_loop_meets_spec``: reached the target, stayed there, stayed safe, visited the
    labels), beside the abstraction's sizes, the times, the audit and the peak memory.
    """
    watch = Stopwatch()
    with watch("abstraction"):
        model = problem.build(progress, executor=executor, storage=storage)
    with watch("synthesis"):
        result = problem.synthesize(model, progress)
    if model.post_storage == "workers" and out_dir is not None:
        model = model.gather(storage=storage)
        result = dataclasses.replace(result, model=model)
    mission = isinstance(result, MissionResult)
    has_winning = bool(np.any(result.winning))
    controller = ConcreteController(result, choose=problem.choose) if has_winning else None
    trajectory = None
    target = getattr(problem.spec, "target_set", None)
    if problem.x0 is not None and result.realizable:
        after = problem.steps_after_arrival if problem.spec.kind == "reach-and-stay" else None
        with watch("simulation"):
            trajectory = simulate(problem.system, controller, problem.x0, max_steps=problem.max_steps,
                                  target=target, steps_after_arrival=after)
    summary: dict[str, Any] = {
        "problem": problem.name, "file": problem.source, "source": problem.citation, "spec": problem.kind,
        "solved_as": problem.spec.kind, **model.summary(), "abstraction_seconds": watch.seconds["abstraction"],
        "synthesis_seconds": watch.seconds["synthesis"], "status": result.status.value, "message": result.message,
        "n_winning": result.n_winning, "x0": None if problem.x0 is None else problem.x0.tolist(),
        "x0_winning": bool(problem.x0 is not None and result.realizable), "input_choice": problem.choose,
        **verification(result.model, result.cells.semantics),
    }
    if mission:
        summary["automaton_states"] = list(result.automaton.states)
        summary["n_winning_per_automaton_state"] = dict(result.statistics["n_winning_per_automaton_state"])
    if trajectory is not None:
        summary["simulation_seconds"] = watch.seconds["simulation"]
        summary.update(_closed_loop(problem, result, trajectory))
    if problem.audit_pairs or problem.audit_runs:
        with watch("audit"):
            report = audit(result, problem.system, n_pairs=problem.audit_pairs, n_runs=problem.audit_runs,
                           max_steps=problem.max_steps)
        summary["audit"] = {**report.summary(), "seconds": round(watch.seconds["audit"], 3)}
    files: list[Path] = []
    if out_dir is not None:
        files = write_outputs(Path(out_dir), problem, model, result, trajectory, summary, controller)
    summary["peak_memory_mb"] = peak_memory_mb()
    if out_dir is not None:
        (Path(out_dir) / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    return Solution(problem, model, result, trajectory, summary, files)


def _closed_loop(problem: Problem, result, trajectory) -> dict[str, Any]:
    """What the simulated run shows at its sampling instants, per kind of specification."""
    spec = problem.spec
    out: dict[str, Any] = {"closed_loop_status": trajectory.status, "steps_simulated": trajectory.n_steps,
                           "arrival_step": trajectory.arrival_index}
    safe = np.ones(len(trajectory.states), dtype=bool)
    if spec.obstacles is not None:
        safe &= ~trajectory.inside(spec.obstacles)
        out["collision_free"] = not trajectory.collides(spec.obstacles)
    if spec.safe is not None:
        safe &= trajectory.inside(spec.safe)
    out["closed_loop_safe"] = bool(safe.all())
    if isinstance(result, MissionResult):
        visits = {name: np.flatnonzero(trajectory.inside(region)) for name, region in spec.labels.items()}
        out["visit_steps"] = {name: steps.tolist()[:50] for name, steps in visits.items()}
        accepting = np.asarray(result.automaton.accepting_mask)[np.maximum(trajectory.automaton_states, 0)]
        entered = int(np.sum(accepting[1:] & ~accepting[:-1]) + accepting[0])
        out["accepting_visits"] = entered
        met = trajectory.status == "target-reached" if result.automaton.acceptance.value == "finite" else (
            trajectory.status == "max-steps" and entered >= 2)
    elif spec.kind == "safety":
        met = trajectory.status == "max-steps"
    elif spec.kind == "reach-and-stay":
        met = trajectory.status == "stayed-after-arrival" and bool(trajectory.inside(spec.target_set)[
            trajectory.arrival_index:].all())
    else:
        met = trajectory.status == "target-reached"
    out["closed_loop_meets_spec"] = bool(met and safe.all())
    return out


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON")


def write_outputs(out: Path, problem: Problem, model, result, trajectory, summary, controller=None) -> list[Path]:
    """Write the controller, the run and the figures into ``out``; lists them in ``summary["files"]``
    (``summary.json`` itself is the caller's). ``model`` is ``result.model``."""
    out.mkdir(parents=True, exist_ok=True)
    if controller is None and np.any(result.winning):
        controller = ConcreteController(result, choose=problem.choose)
    files = [out / "summary.json"]
    if controller is not None:
        files.append(controller.save(out / "controller.scz"))
    if trajectory is not None:
        files.append(out / "trajectory.csv")
        trajectory.write_csv(files[-1], problem.state_names, problem.input_names)
    if problem.figures and problem.plot_dims is not None:
        dims = problem.plot_dims
        names = [problem.state_names[d] for d in dims]
        lo, hi = problem.domain.bounds_in(len(problem.state_names))
        limits = ((lo[dims[0]], hi[dims[0]]), (lo[dims[1]], hi[dims[1]]))
        mission = isinstance(result, MissionResult)
        obstacles = problem.spec.obstacles
        target = getattr(problem.spec, "target_set", None)
        labels = automaton_states = None
        if mission and problem.kind in ("reach", "reach-avoid"):   # the mission "visit the target": draw a target
            target = next(iter(problem.spec.labels.values()))
        elif mission:
            labels = dict(problem.spec.labels)
            automaton_states = list(result.automaton.states)
        square = math.isclose(limits[0][1] - limits[0][0], limits[1][1] - limits[1][0], rel_tol=0.5)
        if trajectory is not None:
            fig = plot_workspace(trajectory, obstacles=obstacles, target=target, labels=labels,
                                 automaton_states=automaton_states, limits=limits, dims=dims,
                                 title=f"{problem.name}: closed loop from x0 ({problem.kind})")
            _label_axes(fig, names, square)
            files += save_figure(fig, out / "figure1_states")
            files += save_figure(plot_inputs(trajectory, problem.input_names, title=f"{problem.name}: inputs"),
                                 out / "figure2_inputs")
        fig = plot_winning_set(result, dims=dims, obstacles=obstacles, target=target)
        _label_axes(fig, names, square)
        files += save_figure(fig, out / "winning_set")
    summary["files"] = [p.name for p in files]
    return files


def _label_axes(fig, names: list[str], square: bool) -> None:
    ax = fig.axes[0]
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    if not square:
        ax.set_aspect("auto")
