"""Solving a problem with files: build, synthesize, simulate from x0, audit, and write it all down."""

from __future__ import annotations

import dataclasses
import json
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
from symcontrol.io.plotting import (
    plot_controller,
    plot_inputs,
    plot_states,
    plot_winning_by_automaton_state,
    plot_winning_set,
    plot_workspace,
    save_figure,
)
from symcontrol.synthesis.results import MissionResult, verification

__all__ = ["Solution", "closed_loop", "solve", "write_outputs"]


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
    if problem.x0 is not None and not result.realizable:
        # why x0 loses, measured on the model, with the keys of this file to change
        with watch("explain"):
            explanation = result.explain(problem.x0, system=problem.system, names=problem.state_names,
                                         input_names=problem.input_names, keys="file")
        summary["explanation"] = {**explanation.to_dict(), "text": str(explanation)}
    if mission:
        summary["automaton_states"] = list(result.automaton.states)
        summary["acceptance"] = result.automaton.acceptance.value
        summary["n_winning_per_automaton_state"] = dict(result.statistics["n_winning_per_automaton_state"])
    if trajectory is not None:
        summary["simulation_seconds"] = watch.seconds["simulation"]
        summary.update(closed_loop(problem, result, trajectory))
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


def closed_loop(problem: Problem, result, trajectory) -> dict[str, Any]:
    """What the simulated run shows at its sampling instants, per kind of specification (``closed_loop``:
    the same in one sentence)."""
    spec = problem.spec
    out: dict[str, Any] = {"closed_loop_status": trajectory.status, "steps_simulated": trajectory.n_steps}
    if spec.kind != "safety":   # a safety run arrives nowhere
        out["arrival_step"] = trajectory.arrival_index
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
    out["closed_loop"] = _closed_loop_words(problem, result, trajectory, out, safe)
    return out


def _closed_loop_words(problem: Problem, result, trajectory, facts: dict[str, Any], safe: np.ndarray) -> str:
    """What the run did, in one sentence a reader understands once (the summary's ``closed_loop``)."""
    n, tau = trajectory.n_steps, trajectory.tau   # the controller's tau, which a simulated file may not repeat
    period = f"{n} sampling periods ({n * tau:g} s)"
    if not safe.all():
        k = int(np.flatnonzero(~safe)[0])
        return f"left the safe set (or met an obstacle) at step {k} (t = {k * tau:g} s) of {period}"
    if trajectory.status == "initial-state-losing":
        return "x0 is in no winning cell: no controller from there, nothing simulated"
    if trajectory.status == "left-winning-set":
        return f"left the winning set at step {n} (t = {n * tau:g} s): no guarantee from there"
    kind = problem.spec.kind
    if isinstance(result, MissionResult):
        visits = ", ".join(f"{name} at step {steps[0]}" for name, steps in facts["visit_steps"].items() if steps)
        if result.automaton.acceptance.value == "finite":
            return (f"completed the mission at step {n} (t = {n * tau:g} s); first visits: {visits or 'none'}"
                    if facts["closed_loop_meets_spec"] else
                    f"did not complete the mission within {period}; first visits: {visits or 'none'}")
        return f"entered an accepting automaton state {facts['accepting_visits']} times in {period}"
    if kind == "safety":
        return f"stayed safe for all {period}"
    arrival = trajectory.arrival_index
    if arrival is None:
        return f"did not reach the target within {period}"
    reached = f"reached the target at step {arrival} (t = {arrival * tau:g} s)"
    if kind == "reach-and-stay":
        inside = trajectory.inside(problem.spec.target_set)[arrival:]
        if not inside.all():
            k = arrival + int(np.flatnonzero(~inside)[0])
            return f"{reached}, and was outside it again at step {k}"
        if trajectory.status != "stayed-after-arrival":
            return f"{reached} and was in it for the {n - arrival} steps simulated after (max_steps ended the run)"
        return f"{reached} and stayed in it for the {n - arrival} steps simulated after"
    return reached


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
        trajectory.write_csv(files[-1], problem.state_names, problem.input_names,
                             automaton_state_names=list(result.automaton.states)
                             if isinstance(result, MissionResult) else None)
    if problem.figures and problem.plot_dims is not None:
        files += _write_figures(out, problem, result, trajectory, controller)
    summary["files"] = [p.name for p in files]
    return files


def _write_figures(out: Path, problem: Problem, result, trajectory, controller) -> list[Path]:
    """The figures, named and in units as the problem file says: the path in the two plotted states
    (``figure1_states``), the inputs (``figure2_inputs``) and the states (``states_against_time``)
    against time, the winning set (``winning_set``; a mission's also per automaton state,
    ``winning_set_per_automaton_state``) and the controller's input per cell on the slice through x0
    (``controller_map``, one per input coordinate that takes more than one value)."""
    dims = problem.plot_dims
    names = dict(state_names=problem.state_names, state_units=getattr(problem, "state_units", None))
    inputs = dict(input_names=problem.input_names, input_units=getattr(problem, "input_units", None))
    lo, hi = problem.domain.bounds_in(len(problem.state_names))
    limits = ((lo[dims[0]], hi[dims[0]]), (lo[dims[1]], hi[dims[1]]))
    mission = isinstance(result, MissionResult)
    spec = problem.spec
    regions = dict(obstacles=spec.obstacles, target=getattr(spec, "target_set", None), safe=spec.safe)
    labels = automaton_states = None
    if mission and problem.kind in ("reach", "reach-avoid"):   # the mission "visit the target": draw a target
        regions["target"] = next(iter(spec.labels.values()))
    elif mission:
        labels = dict(spec.labels)
        automaton_states = list(result.automaton.states)
    files: list[Path] = []
    if trajectory is not None:
        fig = plot_workspace(trajectory, **regions, labels=labels, automaton_states=automaton_states, limits=limits,
                             dims=dims, **names, title=f"{problem.name}: closed loop from x0 ({problem.kind})")
        files += save_figure(fig, out / "figure1_states")
        files += save_figure(plot_inputs(trajectory, **inputs, title=f"{problem.name}: inputs"),
                             out / "figure2_inputs")
        turns = [(lo[d], hi[d]) if d in problem.periodic else None for d in range(len(problem.state_names))]
        files += save_figure(plot_states(trajectory, **names, limits=turns, safe=spec.safe, target=regions["target"],
                                         title=f"{problem.name}: states"), out / "states_against_time")
    files += save_figure(plot_winning_set(result, dims=dims, **regions, labels=labels, **names),
                         out / "winning_set")
    if mission and automaton_states is not None:
        files += save_figure(plot_winning_by_automaton_state(
            result, dims=dims, obstacles=spec.obstacles, safe=spec.safe, labels=labels, **names,
            title=f"{problem.name}: winning set per automaton state"), out / "winning_set_per_automaton_state")
    if controller is not None:
        varying = [j for j in range(len(problem.input_names)) if np.unique(result.model.inputs[:, j]).size > 1]
        for j in varying:
            stem = "controller_map" if len(varying) == 1 else f"controller_map_{problem.input_names[j]}"
            files += save_figure(plot_controller(controller, dims=dims, at=problem.x0, input_dim=j, **regions, labels=labels,
                                                 **names, **inputs), out / stem)
    return files
