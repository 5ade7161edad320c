"""The vehicle example of Section 5, end to end (``symcontrol demo vehicle``).

Two constructions are offered:

``growth-bound`` (default, eta = 0.2)
    cells with the vehicle's growth bound and the exact cover. A stationary
    input keeps a cell to itself, so the paper's full specification -- reach W
    avoiding the obstacles, then remain in W forever -- is realizable. The
    domain is SCOTS's ``[0, 10]^2 x [-3.5, 3.5]``: headings are not wrapped, and
    with the paper's ``[-pi, pi]`` the cells at eta = 0.2 stop at +-3.1, which
    leaves the car no room to turn while heading left in the last corridors
    (x0 is then losing).
``paper`` (default eta = theta = epsilon = 0.05)
    the paper's S_qD. Its successor sets reach at least two grid points beyond
    the nominal successor in every direction, so no nonempty part of W can be
    kept in W: the full specification is unrealizable at any resolution this
    machine can hold. The demo says so and then solves and simulates the
    reach-avoid part, which the construction does solve at eta = 0.05 (not at
    0.2 or 0.1, where every successor box is wider than W allows).

The demo writes the figures, ``trajectory.csv`` and ``summary.json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .abstraction import SymbolicModel
from .errors import SpecificationError
from .quantization import Quantization
from .resources import Stopwatch, peak_memory_mb
from .sets import lattice_points
from .simulation import Trajectory, simulate
from .spec import ReachAndStay, ReachAvoid, as_semantics
from .synthesis import SynthesisResult, synthesize
from .systems import vehicle

__all__ = ["VehicleDemoConfig", "VehicleDemoResult", "run_vehicle_demo", "DEFAULT_ETA"]

Progress = Callable[[str, float, float | None], None]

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

    def __post_init__(self) -> None:
        if self.construction not in DEFAULT_ETA:
            raise SpecificationError(
                f"construction must be one of {sorted(DEFAULT_ETA)}, got {self.construction!r}"
            )
        if self.spec not in ("reach-and-stay", "reach-avoid"):
            raise SpecificationError(f"spec must be 'reach-and-stay' or 'reach-avoid', got {self.spec!r}")
        as_semantics(self.semantics)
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


def _spec(kind: str):
    """The paper's specification: reach W avoiding the obstacles (and, for reach-and-stay, remain in W).

    The workspace boundary is not an obstacle in the paper; the abstraction's domain
    D keeps abstract states in it, and the summary reports whether the closed loop
    stayed inside it.
    """
    cls = ReachAndStay if kind == "reach-and-stay" else ReachAvoid
    return cls(vehicle.TARGET, obstacles=vehicle.OBSTACLES)


def build_model(config: VehicleDemoConfig, progress: Progress | None = None) -> SymbolicModel:
    """The symbolic model the demo uses."""
    system = vehicle.system()
    if config.construction == "paper":
        q = Quantization(tau=config.tau, eta=config.eta, mu=config.mu, theta=config.theta, epsilon=config.epsilon)
        return SymbolicModel.paper(system, vehicle.delta_fc_bound(), q, vehicle.PAPER_DOMAIN, progress=progress)
    inputs = lattice_points(vehicle.INPUT_SET, config.mu)
    return SymbolicModel.growth_bound(
        system, vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, config.eta, inputs, config.tau, progress=progress,
    )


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
    with watch("synthesis"):
        result = synthesize(model, _spec(config.spec), semantics=semantics, progress=progress)
    x0 = np.asarray(config.x0, dtype=float)
    x0_winning = result.is_winning(x0)
    simulated, fallback_reason = result, None
    if not x0_winning and config.spec == "reach-and-stay":
        with watch("synthesis"):
            simulated = synthesize(model, _spec("reach-avoid"), semantics=semantics, progress=progress)
        fallback_reason = f"reach-and-stay is not winning from x0 ({result.message}); " + (
            "the reach-avoid part was solved and simulated instead" if simulated.is_winning(x0)
            else f"reach-avoid is not winning from x0 either ({simulated.message})"
        )
    system = vehicle.system()
    controller = simulated.concrete_controller()
    after = config.steps_after_arrival if simulated.spec.kind == "reach-and-stay" else None
    trajectory = simulate(
        system, controller, x0, max_steps=config.max_steps,
        target=vehicle.TARGET, steps_after_arrival=after,
    )
    summary = {
        **_run_summary(config, semantics, model, watch),
        "status": result.status,
        "message": result.message,
        "n_winning": result.n_winning,
        "x0_winning": bool(x0_winning),
        "simulated_spec": simulated.spec.kind,
        "simulated_status": simulated.status,
        "simulated_message": simulated.message,
        "simulated_x0_winning": bool(simulated.is_winning(x0)),
        "fallback_reason": fallback_reason,
        "value_at_x0": _value_at(simulated, x0),
        **_closed_loop_summary(trajectory),
        "guarantee": (
            f"{semantics.value} semantics at the sampling instants: the real state stays in the cell "
            "(radius eta/2) of a winning abstract state"
            if simulated.is_winning(x0) else "none: x0 is not related to a winning abstract state"
        ),
    }
    files: list[Path] = []
    if out_dir is not None:
        files = _write_outputs(Path(out_dir), config, model, simulated, trajectory, summary, figures)
    summary["peak_memory_mb"] = peak_memory_mb()
    if out_dir is not None:
        (Path(out_dir) / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return VehicleDemoResult(summary, model, result, simulated, trajectory, files)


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


def _closed_loop_summary(trajectory: Trajectory) -> dict:
    """What the simulated real system did: arrival, staying, collisions."""
    arrival = trajectory.arrival_index
    ran = trajectory.n_steps > 0 or arrival is not None
    return {
        "closed_loop_status": trajectory.status,
        "steps_simulated": trajectory.n_steps,
        "reached_target": arrival is not None,
        "arrival_time": None if arrival is None else float(trajectory.times[arrival]),
        "steps_after_arrival": None if arrival is None else trajectory.n_steps - arrival,
        "steps_in_target_after_arrival": None if arrival is None else trajectory.steps_in(vehicle.TARGET, arrival),
        # Nothing to report about a run that did not start.
        "collision_free": not trajectory.collides(vehicle.OBSTACLES) if ran else None,
        "inside_workspace": bool(trajectory.inside(vehicle.WORKSPACE).all()) if ran else None,
        "collision_free_between_samples": not trajectory.collides(vehicle.OBSTACLES, dense=True) if ran else None,
    }


def _value_at(result: SynthesisResult, x0: np.ndarray) -> int | None:
    cells = result.winning_cells_containing(x0)
    return int(result.value[cells].min()) if cells.size else None


def _write_outputs(out: Path, config, model, simulated, trajectory, summary, figures) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "trajectory.csv", out / "summary.json"]
    trajectory.write_csv(files[0], ("x", "y", "theta"), ("v0", "delta"))
    if figures:
        from .plotting import plot_inputs, plot_winning_set, plot_workspace, save_figure

        label = f"{config.construction} construction, eta = {config.eta:g}, {simulated.spec.kind}"
        x0 = ", ".join(f"{v:g}" for v in config.x0)
        note = None
        if summary["arrival_time"] is not None:
            note = f"reached W at t = {summary['arrival_time']:g}"
            if summary["steps_after_arrival"]:
                note += (f"; in W at {summary['steps_in_target_after_arrival']} of the "
                         f"{summary['steps_after_arrival']} sampling instants after")
        files += save_figure(
            plot_workspace(trajectory, obstacles=vehicle.OBSTACLES, target=vehicle.TARGET,
                           title=f"Evolution of the vehicle from x0 = ({x0})\n{label}", note=note),
            out / "figure1_workspace",
        )
        files += save_figure(plot_inputs(trajectory, ("v0", "delta"),
                                         title=f"Evolution of the input signals\n{label}"), out / "figure2_inputs")
        files += save_figure(
            plot_winning_set(simulated, obstacles=vehicle.OBSTACLES, target=vehicle.TARGET,
                             title=f"Winning set projected on (x, y): share of winning headings\n{label}"),
            out / "winning_set",
        )
    summary["files"] = [str(p.name) for p in files]
    return files

