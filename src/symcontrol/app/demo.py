"""The vehicle example of Section 5, end to end (``symcontrol demo vehicle``).

Two constructions are offered:

``growth-bound`` (default, eta = 0.2)
    the shipped problem file ``vehicle.toml`` (``symcontrol solve`` reads the same file):
    cells with the vehicle's growth bound and the exact cover, on the paper's
    ``D = [0, 10]^2 x [-pi, pi]`` with the heading periodic (32 cells of
    ``2 pi / 32`` per turn: eta refined to tile it). A stationary input keeps a
    cell to itself, so the paper's full specification -- reach W avoiding the
    obstacles, then remain in W forever -- is realizable. (Without wrapping, the
    cells of ``[-pi, pi]`` stop short of a turn and x0 loses; SCOTS's example
    uses ``[-3.5, 3.5]`` instead, kept for the parity benchmark.)
``paper`` (default eta = theta = epsilon = 0.05)
    the paper's S_qD. Its successor sets reach at least two grid points beyond
    the nominal successor in every direction, so no nonempty part of W can be
    kept in W: the full specification is unrealizable at any resolution this
    machine can hold. The demo says so and then solves and simulates the
    reach-avoid part, which the construction does solve at eta = 0.05 (not at
    0.2 or 0.1, where every successor box is wider than W allows).

The demo writes the figures, ``trajectory.csv`` and ``summary.json``. The
summary keeps guarantees and checks apart: ``guarantee`` says what the
abstraction guarantees (the sampling instants), ``check_between_instants`` what
event detection found on the one simulated path between instants (a check, not
a guarantee). Times are in seconds (``*_seconds``, ``*_time_s``), counts of
sampling periods in ``*_step`` / ``steps_*`` fields; ``units`` lists them all.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from importlib import resources

from symcontrol.abstraction.model import SymbolicModel
from symcontrol.app.problems import Problem
from symcontrol.control.auditing import audit
from symcontrol.control.controller import ConcreteController
from symcontrol.control.contacts import CONTACT_SAMPLES, Contact
from symcontrol.control.simulation import Trajectory, simulate
from symcontrol.core.errors import SpecificationError
from symcontrol.core.progress import Progress
from symcontrol.core.resources import Stopwatch, peak_memory_mb
from symcontrol.io.plotting import plot_inputs, plot_winning_set, plot_workspace, save_figure
from symcontrol.space.quantization import Quantization
from symcontrol.space.sets import Box, lattice_points
from symcontrol.specs.automata import patrol, sequence
from symcontrol.specs.mission import Mission
from symcontrol.specs.semantics import as_semantics
from symcontrol.specs.spec import ReachAndStay, ReachAvoid
from symcontrol.synthesis.results import MissionResult, SynthesisResult, verification
from symcontrol.synthesis.solve import synthesize
from symcontrol.systems import vehicle

__all__ = ["VehicleDemoConfig", "VehicleDemoResult", "run_vehicle_demo", "DEFAULT_ETA"]

#: The demo's specifications: the paper's (reach-and-stay), its reach-avoid part, and two missions.
SPECS = ("reach-and-stay", "reach-avoid", "sequence", "patrol")

#: Sampling periods a patrol is simulated for (several rounds; it never ends by itself).
PATROL_STEPS = 1500

#: Default state quantization per construction.
DEFAULT_ETA = {"growth-bound": 0.2, "paper": 0.05}


@dataclass
class VehicleDemoConfig:
    """Options of the vehicle demo (the CLI's flags)."""

    construction: str = "growth-bound"
    spec: str = "reach-and-stay"
    eta: float | None = None
    theta: float | None = None
    epsilon: float | None = None
    tau: float = 0.3
    mu: float = 0.3
    semantics: str = "guaranteed"
    x0: tuple[float, float, float] = vehicle.X0
    steps_after_arrival: int = 100
    max_steps: int = 5000
    audit_pairs: int = 2000
    audit_runs: int = 10
    choose: str = "smooth"
    #: Avoid the obstacles at every time, not only at the sampling instants (tubes, --between-instants).
    between_instants: bool = False

    def __post_init__(self) -> None:
        for name, flag in (("steps_after_arrival", " (--steps-after-arrival)"), ("max_steps", ""),
                           ("audit_pairs", " (--audit-pairs)"), ("audit_runs", " (--audit-runs)")):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise SpecificationError(f"{name}{flag} must be an integer >= 0, got {value!r}")
        if self.construction not in DEFAULT_ETA:
            raise SpecificationError(
                f"construction must be one of {sorted(DEFAULT_ETA)}, got {self.construction!r}"
            )
        if self.spec not in SPECS:
            raise SpecificationError(f"spec must be one of {', '.join(map(repr, SPECS))}, got {self.spec!r}")
        as_semantics(self.semantics)
        if self.choose not in ("least-value", "least-norm", "smooth"):
            raise SpecificationError(
                f"choose (--choose) must be 'least-value', 'least-norm' or 'smooth', got {self.choose!r}")
        if self.between_instants and (self.construction != "growth-bound" or self.spec in ("sequence", "patrol")):
            raise SpecificationError(
                "--between-instants reads the tubes of the growth-bound construction, for reach-and-stay and "
                f"reach-avoid; got --construction {self.construction} --spec {self.spec}")
        if self.construction == "growth-bound" and (self.theta is not None or self.epsilon is not None):
            raise SpecificationError(
                "theta and epsilon belong to the paper's construction (--construction paper); the "
                "growth-bound construction relates each state to its cell (epsilon = eta/2)"
            )
        if self.eta is None:
            self.eta = DEFAULT_ETA[self.construction]


@dataclass
class VehicleDemoResult:
    summary: dict
    model: SymbolicModel
    result: SynthesisResult
    simulated: SynthesisResult
    trajectory: Trajectory
    files: list[Path] = field(default_factory=list)


def _spec(kind: str, between_instants: bool = False):
    """The paper's specification: reach W avoiding the obstacles (and, for reach-and-stay, remain in W).

    The workspace boundary is not an obstacle in the paper; the abstraction's domain
    D keeps abstract states in it, and the summary reports whether the closed loop
    stayed inside it.
    """
    if kind == "sequence":
        return Mission(sequence("A", "B", "W"), MISSION_LABELS, obstacles=vehicle.OBSTACLES)
    if kind == "patrol":
        return Mission(patrol("A", "W"), {k: MISSION_LABELS[k] for k in ("A", "W")}, obstacles=vehicle.OBSTACLES)
    cls = ReachAndStay if kind == "reach-and-stay" else ReachAvoid
    return cls(vehicle.TARGET, obstacles=vehicle.OBSTACLES, between_instants=between_instants)


#: The regions of the demo's sequence mission ("visit A, then B, then W, avoiding the obstacles").
MISSION_LABELS = {
    "A": Box([1.4, 5.0], [2.0, 5.6], dims=(0, 1)),
    "B": Box([6.2, 8.0], [6.8, 8.6], dims=(0, 1)),
    "W": vehicle.TARGET,
}


#: The problem file the growth-bound demo solves (shipped in the package; ``examples/`` in the repository).
EXAMPLE = "vehicle.toml"


def example_problem(name: str = EXAMPLE):
    """A problem file shipped with symcontrol (``symcontrol/examples/``), read."""
    path = resources.files("symcontrol") / "examples" / name
    return Problem.from_text(path.read_text(), f"symcontrol/examples/{name}")


def build_model(config: VehicleDemoConfig, progress: Progress | None = None) -> SymbolicModel:
    """The symbolic model the demo uses: the shipped ``vehicle.toml`` (with the demo's eta, tau and mu)
    for the growth-bound construction, the paper's S_qD otherwise. Every cell is built (the demo
    reports the whole model; the obstacles are the specification's)."""
    if config.construction == "paper":
        q = Quantization(tau=config.tau, eta=config.eta, mu=config.mu, theta=config.theta, epsilon=config.epsilon)
        return SymbolicModel.paper(vehicle.system(), vehicle.delta_fc_bound(), q, vehicle.PAPER_DOMAIN,
                                   progress=progress)
    problem = example_problem()
    problem.eta = [config.eta] * len(problem.state_names)
    problem.tau = config.tau
    problem.inputs = lattice_points(vehicle.INPUT_SET, config.mu)
    return problem.build(progress, avoid=False, tubes=config.between_instants)


def run_vehicle_demo(
    config: VehicleDemoConfig | None = None,
    out_dir: str | Path | None = None,
    *,
    progress: Progress | None = None,
    figures: bool = True,
) -> VehicleDemoResult:
    """Run the whole example: model, synthesis, refinement, closed loop, files.

    When the requested reach-and-stay is not winning from ``x0``, the reach-avoid
    part is solved and simulated instead, and the summary says so
    (``simulated_spec``, ``fallback_reason``).
    """
    config = config or VehicleDemoConfig()
    watch = Stopwatch()
    with watch("abstraction"):
        model = build_model(config, progress)
    semantics = as_semantics(config.semantics)
    x0 = np.asarray(config.x0, dtype=float)
    with watch("synthesis"):
        result = synthesize(model, _spec(config.spec, config.between_instants), semantics=semantics, x0=x0,
                            progress=progress)
    simulated, fallback_reason = result, None
    if not result.realizable and config.spec == "reach-and-stay":
        with watch("synthesis"):
            simulated = synthesize(model, _spec("reach-avoid", config.between_instants), semantics=semantics, x0=x0,
                                   progress=progress)
        fallback_reason = "reach-and-stay has no controller from x0 (see message); " + (
            "the reach-avoid part was solved and simulated instead" if simulated.realizable
            else "nor has its reach-avoid part (see simulated_message)"
        )
    system = vehicle.system()
    # Every controller picks among its admissible inputs; a mission's also carries its automaton state.
    controller = ConcreteController(simulated, choose=config.choose)
    after = config.steps_after_arrival if simulated.spec.kind == "reach-and-stay" else None
    trajectory = simulate(
        system, controller, x0, max_steps=min(config.max_steps, PATROL_STEPS) if config.spec == "patrol"
        else config.max_steps, target=vehicle.TARGET, steps_after_arrival=after,
    )
    contacts = trajectory.contacts(vehicle.OBSTACLES)
    summary = {
        **_run_summary(config, semantics, model, watch),
        "status": result.status.value,
        "message": result.message,
        "n_winning": result.n_winning,
        "n_winning_in_target": result.statistics.get("n_winning_in_target"),
        "x0_winning": result.realizable,
        "simulated_spec": simulated.spec.kind,
        "simulated_status": simulated.status.value,
        "simulated_message": simulated.message,
        "simulated_n_winning": simulated.n_winning,
        "simulated_x0_winning": simulated.realizable,
        "fallback_reason": fallback_reason,
        "value_at_x0": simulated.value_at(x0),
        "value_at_x0_meaning": VALUE_MEANING[simulated.spec.kind],
        **_closed_loop_summary(trajectory, config.tau),
        "check_between_instants": _check_summary(trajectory, contacts, config.between_instants),
        "guarantee": (
            f"{semantics.value} semantics at the sampling instants: the real state stays in the cell "
            "(radius eta/2) of a winning abstract state"
            + ("; between the instants every path stays in its pair's tube, which meets no obstacle"
               if config.between_instants else "")
            if simulated.realizable else "none: x0 is not related to a winning abstract state"
        ),
        "between_instants": config.between_instants,
        "units": UNITS,
        "input_choice": config.choose,
        **verification(simulated.model, simulated.cells.semantics),
    }
    if isinstance(result, MissionResult):
        summary.update(_mission_summary(result, trajectory, config.tau))
    if config.audit_pairs or config.audit_runs:
        with watch("audit"):
            report = audit(simulated, system, n_pairs=config.audit_pairs, n_runs=config.audit_runs)
        summary["audit"] = {
            **report.summary(),
            "what": ("sc.audit: real successors (closed-form flow) of states sampled in cells against their post "
                     "boxes, and closed loops from states sampled in winning cells against the specification"),
            "seconds": round(watch.seconds["audit"], 3),
        }
    files: list[Path] = []
    if out_dir is not None:
        files = _write_outputs(Path(out_dir), config, model, simulated, trajectory, contacts, summary, figures)
    summary["peak_memory_mb"] = peak_memory_mb()
    if out_dir is not None:
        (Path(out_dir) / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return VehicleDemoResult(summary, model, result, simulated, trajectory, files)


def _mission_summary(result: MissionResult, trajectory: Trajectory, tau: float) -> dict:
    """Automaton states, winning product states per automaton state, and when each label was visited
    (the sampling instants at which the run entered its region)."""
    first, times = {}, {}
    for name, region in result.spec.labels.items():
        inside = trajectory.inside(region)
        entries = np.flatnonzero(inside & ~np.concatenate([[False], inside[:-1]]))
        first[name] = None if entries.size == 0 else {"step": int(entries[0]),
                                                      "time_s": time_of_step(int(entries[0]), tau)}
        times[name] = [time_of_step(int(k), tau) for k in entries]
    memory = trajectory.automaton_states
    accepting = result.automaton.accepting_mask
    visits = 0 if memory is None else int(np.count_nonzero(
        accepting[memory[memory >= 0]] & ~np.concatenate([[False], accepting[memory[memory >= 0]][:-1]])))
    return {
        "automaton_states": list(result.automaton.states),
        "acceptance": result.automaton.acceptance.value,
        "n_winning_per_automaton_state": dict(result.statistics["n_winning_per_automaton_state"]),
        "automaton_state_at_end": (None if memory is None or not memory.size
                                   else result.automaton.states[int(memory[-1])]),
        "first_visits": first,
        "visit_times_s": times,
        "accepting_visits": visits,
    }


#: What ``value_at_x0`` counts, per simulated specification (see :mod:`symcontrol.synthesis.solve`).
VALUE_MEANING = {
    "mission": "rounds of the product fixed point: the worst-case number of sampling periods from x0 until "
               "the automaton accepts (sequence: every label visited in order) or, for a patrol, until its "
               "next accepting automaton state",
    "reach-avoid": "worst-case number of sampling periods from x0 to W (an upper bound on the arrival step)",
    "reach-and-stay": ("rank of the reach-and-stay fixed point: it decreases strictly outside the sets kept in W "
                       "and never increases, so it bounds the sampling periods the closed loop spends outside W, "
                       "in all (worst case)"),
}

#: Units of the summary's numbers.
UNITS = {
    "eta": "state units per cell side (x, y as the workspace, theta in rad)",
    "theta": "state units", "epsilon": "state units",
    "tau": "s", "mu": "input units per lattice step",
    "x0": "state (x, y, theta in rad)",
    "n_states": "abstract states", "n_inputs": "abstract inputs", "n_enabled_pairs": "(state, input) pairs",
    "n_transitions": "transitions", "n_winning": "abstract states outside the target",
    "n_winning_in_target": "target abstract states", "simulated_n_winning": "abstract states outside the target",
    "stored_abstraction_mb": "MiB", "peak_memory_mb": "MiB",
    "abstraction_seconds": "s (wall clock)", "synthesis_seconds": "s (wall clock)",
    "value_at_x0": "see value_at_x0_meaning",
    "steps_simulated": "sampling periods", "arrival_step": "sampling periods from x0",
    "arrival_time_s": "s", "steps_after_arrival": "sampling periods",
    "steps_in_target_after_arrival": "sampling instants",
    "check_between_instants.contacts.entry_time_s": "s", "check_between_instants.contacts.exit_time_s": "s",
    "check_between_instants.max_depth": "state units (infinity norm), how far inside an obstacle",
}


def _run_summary(config: VehicleDemoConfig, semantics, model: SymbolicModel, watch: Stopwatch) -> dict:
    """Parameters, model sizes and timings."""
    paper = config.construction == "paper"
    return {
        "construction": config.construction,
        "spec": config.spec,
        "semantics": semantics.value,
        "eta": config.eta,
        "theta": model.parameters["theta"] if paper else None,
        "epsilon": model.parameters["epsilon"] if paper else None,
        "tau": config.tau,
        "mu": config.mu,
        "x0": list(config.x0),
        **{k: v for k, v in model.summary().items() if k != "construction"},
        "abstraction_seconds": watch.seconds["abstraction"],
        "synthesis_seconds": watch.seconds["synthesis"],
    }


def _closed_loop_summary(trajectory: Trajectory, tau: float) -> dict:
    """What the simulated real system did at the sampling instants: arrival, staying, collisions."""
    arrival = trajectory.arrival_index
    ran = trajectory.n_steps > 0 or arrival is not None
    return {
        "closed_loop_status": trajectory.status,
        "steps_simulated": trajectory.n_steps,
        "reached_target": arrival is not None,
        "arrival_step": arrival,
        "arrival_time_s": None if arrival is None else time_of_step(arrival, tau),
        "steps_after_arrival": None if arrival is None else trajectory.n_steps - arrival,
        "steps_in_target_after_arrival": None if arrival is None else trajectory.steps_in(vehicle.TARGET, arrival),
        # Nothing to report about a run that did not start.
        "collision_free": not trajectory.collides(vehicle.OBSTACLES) if ran else None,
        "inside_workspace": bool(trajectory.inside(vehicle.WORKSPACE).all()) if ran else None,
    }


def _check_summary(trajectory: Trajectory, contacts: list[Contact], between_instants: bool = False) -> dict:
    """Event detection on the real path between instants: reported as a check of this run only (with
    ``between_instants`` the tubes guarantee it besides)."""
    ran = trajectory.n_steps > 0
    check = {
        "kind": ("check of this simulated run; the tubes (--between-instants) guarantee every path between "
                 "the instants" if between_instants else
                 "check of this simulated run, not a guarantee (the abstraction guarantees the sampling "
                 "instants only; --between-instants guarantees the paths between them too)"),
        "method": (f"signed distance to each obstacle box sampled {CONTACT_SAMPLES} times per sampling period "
                   "on the real path (closed-form flow), entries and exits by brentq, dips between samples by "
                   "bounded minimization"),
        "contact_free": (not contacts) if ran else None,
        "n_contacts": len(contacts),
        "max_depth": max((c.depth for c in contacts), default=0.0) if ran else None,
        "contacts": [
            {"obstacle_lower": list(c.box.lower), "obstacle_upper": list(c.box.upper),
             "entry_time_s": round(c.entry_time, 6), "exit_time_s": round(c.exit_time, 6),
             "depth": float(f"{c.depth:.6g}")}
            for c in contacts
        ],
    }
    if contacts:
        first = contacts[0]
        check["note"] = (
            f"the simulated path is inside an obstacle between sampling instants {len(contacts)} "
            f"time{'s' if len(contacts) != 1 else ''} (first at t = {first.entry_time:.3f} s, deepest "
            f"{check['max_depth']:.3g}); the guarantee covers the sampling instants only "
            "(--between-instants covers the paths too). Marked in red on Figure 1."
        )
    return check


def time_of_step(step: int, tau: float) -> float:
    """``step * tau`` rounded to what tau resolves (``58.2``, not ``58.199999999999996``)."""
    for decimals in range(13):
        if round(tau, decimals) == tau:
            return round(step * tau, decimals)
    return float(f"{step * tau:.12g}")


def _write_outputs(out: Path, config, model, simulated, trajectory, contacts, summary, figures) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "trajectory.csv", out / "summary.json", out / "controller.scz"]
    trajectory.write_csv(files[0], ("x", "y", "theta"), ("v0", "delta"))
    # the controller as a file: `symcontrol verify`, `symcontrol info` and the exports read it
    ConcreteController(simulated, choose=config.choose).save(files[2])
    if figures:

        label = f"{config.construction} construction, eta = {config.eta:g}, {simulated.spec.kind}"
        x0 = ", ".join(f"{v:g}" for v in config.x0)
        notes = []
        if summary["arrival_time_s"] is not None:
            reached = f"reached W at t = {summary['arrival_time_s']:g} s (step {summary['arrival_step']})"
            if summary["steps_after_arrival"]:
                reached += (f"; in W at {summary['steps_in_target_after_arrival']} of the "
                            f"{summary['steps_after_arrival']} sampling instants after")
            notes.append(reached)
        if contacts:
            n = len(contacts)
            notes.append(f"between sampling instants the path is inside an obstacle {n} time{'s' if n != 1 else ''} "
                         f"(red; deepest {summary['check_between_instants']['max_depth']:.2g}): a check, "
                         "not covered by the guarantee")
        files += save_figure(
            plot_workspace(trajectory, obstacles=vehicle.OBSTACLES, target=vehicle.TARGET, contacts=contacts,
                           labels=dict(simulated.spec.labels) if isinstance(simulated, MissionResult) else None,
                           automaton_states=(list(simulated.automaton.states) if config.spec == "patrol"
                                             else None),
                           limits=((0.0, 10.0), (0.0, 10.0)), state_names=("x", "y", "theta"),
                           title=f"Evolution of the vehicle from x0 = ({x0})\n{label}",
                           note="\n".join(notes) or None),
            out / "figure1_workspace",
        )
        files += save_figure(plot_inputs(trajectory, ("v0", "delta"),
                                         title=f"Evolution of the input signals ({summary['input_choice']} inputs)\n{label}"),
            out / "figure2_inputs")
        files += save_figure(
            plot_winning_set(simulated, obstacles=vehicle.OBSTACLES, target=vehicle.TARGET,
                             state_names=("x", "y", "theta"), title=f"Winning set projected on (x, y)\n{label}"),
            out / "winning_set",
        )
    summary["files"] = [str(p.name) for p in files]
    return files
