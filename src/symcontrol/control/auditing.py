"""Auditing a synthesized controller against the true dynamics: posts, and closed-loop runs.

(The module is ``auditing`` so that ``symcontrol.audit`` stays the function.)

:func:`audit` checks two things no symbolic model can check about itself:

(a) **posts** -- for ``n_pairs`` sampled (state in a cell, enabled input) pairs, the
    real successor, integrated accurately (the system's closed form, else
    ``solve_ivp``'s DOP853 at ``rtol=1e-10``), must lie in the closed cells of the pair's
    post box. The margin is the infinity-norm distance by which it lies outside
    (0 when inside); any positive margin is an unsound post.
(b) **closed loop** -- from ``n_runs`` initial states sampled in winning cells, the
    concrete controller runs on the true dynamics. At sampling instants a run
    violates the specification when it enters an obstacle or leaves the safe set,
    leaves the winning set, fails to reach the target within ``max_steps`` (reach
    specifications) or leaves the target after its controller entered a stay set
    (reach-and-stay). A mission (:class:`~symcontrol.specs.missions.MissionResult`) runs its
    controller with memory: a co-safe mission must be accepted within the value of its
    initial product state, a Büchi mission must visit an accepting automaton state
    at least every (largest value + 1) periods. Between instants, contacts with obstacles are counted
    separately (:meth:`~symcontrol.control.simulation.Trajectory.contacts`; not part of
    the guarantee).

The runs go in lock step, in batches (:func:`~symcontrol.control.simulation.simulate_many`: one
``solve_ivp`` call per period for the whole batch). With ``seconds``, no batch is started that
would end past that much time, at the last batch's cost per run (the posts are all checked first,
and at least one run is made); the report says how many runs were made of those asked
(``n_runs``, ``n_runs_asked``). ``progress(stage, done, total)`` is called after the posts
(``"audit posts"``) and after each run (``"audit runs"``).

Each violation comes with a reproducer: the state, the input, what was expected, and a
``snippet`` of Python that reproduces it (given ``system``, ``result`` and ``numpy as np``).
``symcontrol verify FILE --system module:name`` runs this on a saved controller.

Examples
--------
>>> import numpy as np
>>> import symcontrol as sc
>>> sys = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=lambda x, u, t: x + u * t)
>>> same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
>>> model = sc.SymbolicModel.growth_bound(sys, same, sc.Box([0], [6]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.0]]),
...                                       tau=1.5)
>>> report = audit(sc.synthesize(model, sc.Reach(sc.Box([3.5], [5.5]))), sys, n_pairs=200, n_runs=20)
>>> report.post_violations, report.run_violations
(0, 0)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from symcontrol.control.controller import ConcreteController
from symcontrol.control.simulation import simulate_many
from symcontrol.core.checks import integer
from symcontrol.core.errors import ArgumentTypeError
from symcontrol.core.progress import Progress
from symcontrol.dynamics.integrators import ClosedForm, SolveIVP
from symcontrol.dynamics.system import ControlSystem
from symcontrol.specs.automata import Acceptance
from symcontrol.synthesis.results import MissionResult, SynthesisResult

__all__ = ["AuditReport", "audit", "MAX_BATCH"]

#: Closed-loop runs made in lock step at most (their trajectories are held together).
MAX_BATCH = 64


@dataclass(frozen=True)
class AuditReport:
    """Counts, worst margins and reproducers of :func:`audit` (see the module docstring)."""

    n_pairs: int
    post_violations: int
    worst_post_margin: float
    n_runs: int
    run_violations: int
    runs_with_contacts_between_instants: int
    worst_contact_depth: float
    integrator: str
    reproducers: tuple = field(default=())
    #: the runs asked for; ``n_runs`` is those made, and ``stop_reason`` why fewer when they are
    #: (``"time budget"``, ``"no winning cell"``, ``"winning starts"``: a mission found fewer)
    n_runs_asked: int | None = None
    stop_reason: str | None = None

    def summary(self) -> dict:
        return {"n_pairs": self.n_pairs, "post_violations": self.post_violations,
                "worst_post_margin": self.worst_post_margin, "n_runs": self.n_runs,
                "run_violations": self.run_violations,
                "runs_with_contacts_between_instants": self.runs_with_contacts_between_instants,
                "worst_contact_depth": self.worst_contact_depth, "integrator": self.integrator,
                "n_runs_asked": self.n_runs if self.n_runs_asked is None else self.n_runs_asked,
                "stop_reason": self.stop_reason,
                "reproducers": list(self.reproducers[:5])}


def audit(result, system: ControlSystem, *, n_pairs: int = 10_000, n_runs: int = 100, max_steps: int = 2000,
          seed: int = 0, seconds: float | None = None, progress: Progress | None = None) -> AuditReport:
    """Check ``result``'s model and controller against ``system``'s true dynamics (module docstring)."""
    if not isinstance(result, (SynthesisResult, MissionResult)):
        raise ArgumentTypeError(f"audit needs a SynthesisResult or a MissionResult, got {type(result).__name__}")
    if not isinstance(system, ControlSystem):
        raise ArgumentTypeError(f"audit needs the ControlSystem the model was built from, got {type(system).__name__}")
    n_pairs = integer(n_pairs, "n_pairs", minimum=0)
    n_runs = integer(n_runs, "n_runs", minimum=0)
    max_steps = integer(max_steps, "max_steps", minimum=1)
    model = result.model
    if model.tau is None:
        raise ArgumentTypeError("audit needs a model built by a construction (it records tau)")
    if seconds is not None and (isinstance(seconds, bool) or not isinstance(seconds, (int, float))
                                or not seconds > 0):
        raise ArgumentTypeError(f"seconds must be a number > 0 (a time budget) or None, got {seconds!r}")
    start = time.perf_counter()
    integ = ClosedForm() if system.closed_form is not None else SolveIVP(rtol=1e-10, atol=1e-12)
    rng = np.random.default_rng(seed)
    reproducers: list[dict] = []
    post_bad, worst = _audit_posts(model, system, integ, n_pairs, rng, reproducers)
    if progress is not None:
        progress("audit posts", n_pairs, n_pairs)
    clock = _Clock(start, seconds, n_runs, progress)
    runs = _audit_mission_runs if isinstance(result, MissionResult) else _audit_runs
    run_bad, with_contacts, deepest = runs(result, system, n_runs, max_steps, rng, reproducers, clock)
    return AuditReport(n_pairs, post_bad, worst, clock.done, run_bad, with_contacts, deepest, repr(integ),
                       tuple(reproducers), n_runs_asked=n_runs, stop_reason=clock.reason if clock.done < n_runs else None)


class _Clock:
    """Counts the runs, reports them, and starts no batch of runs that would end past the time budget
    (one run is made at least). ``reason`` says why fewer runs were made than asked, if they were."""

    def __init__(self, start: float, seconds: float | None, total: int, progress: Progress | None) -> None:
        self.start, self.seconds, self.total, self.progress = start, seconds, total, progress
        self.done = 0
        self.reason: str | None = None

    def batches(self, starts: np.ndarray):
        """``starts`` in batches run in lock step (:func:`~symcontrol.control.simulation.simulate_many`):
        one run first, then at most twice the last batch and at most :data:`MAX_BATCH` (the runs of a
        batch are held in memory together), and no more than the time left allows at the last
        batch's cost per run (lock step makes a bigger batch cheaper per run): a budget is overrun
        by one batch at most."""
        size, per_run = 1, None
        while self.done < len(starts):
            began = time.perf_counter()
            size = min(size, len(starts) - self.done, MAX_BATCH)
            if self.seconds is not None and per_run is not None:
                # a tenth kept back: runs differ in length, and the clock is shared
                size = min(size, int((0.9 * self.seconds - (began - self.start)) / per_run))
                if size < 1:
                    self.reason = "time budget"
                    return
            batch = starts[self.done:self.done + size]
            yield batch
            per_run = (time.perf_counter() - began) / len(batch)
            self.done += len(batch)
            size = 2 * len(batch)
            if self.progress is not None:
                self.progress("audit runs", self.done, self.total)


def _sample_in_cells(grid, cells: np.ndarray, rng) -> np.ndarray:
    """Uniform points in the closed lattice cells of ``cells``."""
    lattice = grid.first_index + grid.multi_index(cells)
    return (lattice + rng.uniform(-0.5, 0.5, size=lattice.shape)) * grid.eta


def _sample_enabled_pairs(model, count: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """``count`` enabled (cell, input) pairs drawn uniformly, by rejection: never a list of all the
    pairs (the aircraft has 10^8)."""
    share = model.n_enabled_pairs / (model.grid.n_cells * model.n_inputs)
    cells, inputs = [], []
    found = 0
    while found < count:
        draw = int(min(1 << 22, max(64, 1.2 * (count - found) / share)))
        c = rng.integers(0, model.grid.n_cells, size=draw)
        j = rng.integers(0, model.n_inputs, size=draw)
        keep = model.post[c, j, 0, 0] <= model.post[c, j, 1, 0]
        cells.append(c[keep])
        inputs.append(j[keep])
        found += int(keep.sum())
    return np.concatenate(cells)[:count], np.concatenate(inputs)[:count]


def _audit_posts(model, system, integ, n_pairs, rng, reproducers) -> tuple[int, float]:
    if n_pairs == 0 or model.n_enabled_pairs == 0:
        return 0, 0.0
    cells, inputs = _sample_enabled_pairs(model, n_pairs, rng)
    grid = model.grid
    x = _sample_in_cells(grid, cells, rng)
    successors = np.asarray(integ.flow(system, x, model.inputs[inputs], float(model.tau)), dtype=float)
    lattice = grid.first_index + grid.multi_index(cells)
    box = model.post[cells, inputs].astype(np.int64)
    low = (lattice + box[:, 0, :] - 0.5) * grid.eta
    high = (lattice + box[:, 1, :] + 0.5) * grid.eta
    successors = grid.nearest_turn(successors, (low + high) / 2)   # an angle: whole turns from the box
    margin = np.maximum(low - successors, successors - high).max(axis=1)
    margin = np.where(np.isfinite(margin), np.maximum(margin, 0.0), np.inf)
    bad = np.flatnonzero(margin > 0)
    for p in bad[:5]:
        state, u = x[p].tolist(), model.inputs[inputs[p]].tolist()
        snippet = (f"# the real successor of x = {state} under u = {u} lies {float(margin[p]):.3g} outside the post "
                   f"box [{low[p].tolist()}, {high[p].tolist()}] of cell {int(cells[p])}, input {int(inputs[p])}\n"
                   f"successor = sc.{integ!r}.flow(system, np.array([{state}]), np.array([{u}]), {float(model.tau)!r})[0]")
        reproducers.append({"kind": "post", "state": state, "input": u,
                            "successor": successors[p].tolist(), "box_low": low[p].tolist(),
                            "box_high": high[p].tolist(), "margin": float(margin[p]),
                            "violation": f"a real successor {float(margin[p]):.3g} outside its post box",
                            "snippet": snippet})
    return int(bad.size), float(margin.max())


def _audit_runs(result, system, n_runs, max_steps, rng, reproducers, clock) -> tuple[int, int, float]:
    winning = np.flatnonzero(result.winning & result.model.active)
    if n_runs == 0 or winning.size == 0:
        clock.reason = "no winning cell"
        return 0, 0, 0.0
    grid = result.model.grid
    starts = _sample_in_cells(grid, winning[rng.integers(0, winning.size, size=n_runs)], rng)
    spec = result.spec
    obstacles, safe, target = spec.obstacles, spec.safe, spec.target_set
    tally = _RunTally(obstacles, max_steps, reproducers)
    steps_after = 20 if spec.kind == "reach-and-stay" else None
    for batch in clock.batches(starts):
        runs = simulate_many(system, [ConcreteController(result) for _ in batch], batch, max_steps=max_steps,
                             target=target, steps_after_arrival=steps_after)
        for x0, traj in zip(batch, runs):
            tally.add(x0, traj, _violation(result, traj, obstacles, safe, target))
    return tally.counts()


def _audit_mission_runs(result, system, n_runs, max_steps, rng, reproducers, clock) -> tuple[int, int, float]:
    model, automaton = result.model, result.automaton
    cells = np.flatnonzero(result.winning.any(axis=0) & model.active)
    if n_runs == 0 or cells.size == 0:
        clock.reason = "no winning cell"
        return 0, 0, 0.0
    # initial states whose product state (read at x) wins: sampled in cells where some does
    starts = []
    for _ in range(50):
        for x in _sample_in_cells(model.grid, cells[rng.integers(0, cells.size, size=n_runs)], rng):
            if len(starts) < n_runs and result.is_winning(x):
                starts.append(x)
        if len(starts) == n_runs:
            break
    spec = result.spec
    obstacles, safe = spec.obstacles, spec.safe
    finite = automaton.acceptance == Acceptance.FINITE
    bound = int(result.value[result.winning].max()) + 1
    tally = _RunTally(obstacles, max_steps, reproducers)
    starts = np.asarray(starts, dtype=float).reshape(-1, model.grid.ndim)
    if len(starts) < n_runs:
        clock.reason = "winning starts"
    for batch in clock.batches(starts):
        promised = [result.value_at(x0) for x0 in batch]
        # a Büchi run: its first accepting visit within its value, then a whole round at most
        horizons = [max_steps if finite else min(max_steps, p + bound + 1) for p in promised]
        runs = simulate_many(system, [ConcreteController(result) for _ in batch], batch, max_steps=horizons)
        for x0, traj, promised_x0 in zip(batch, runs, promised):
            tally.add(x0, traj, _mission_violation(result, traj, obstacles, safe, finite, promised_x0, bound))
    return tally.counts()


def _mission_violation(result, traj, obstacles, safe, finite: bool, promised: int, bound: int) -> str | None:
    reason = _violation(result, traj, obstacles, safe, None)
    if reason is None:
        accepting = np.flatnonzero(result.automaton.accepting_mask[traj.automaton_states[traj.automaton_states >= 0]])
        if finite and (traj.status != "target-reached" or traj.n_steps > promised):
            reason = (f"the mission was not accepted within its value {promised} (status {traj.status!r} after "
                      f"{traj.n_steps} steps)")
        elif not finite:
            visits = np.concatenate([[-1], accepting, [traj.n_steps]])
            gap = int(np.diff(visits).max())
            if gap > bound:
                reason = f"{gap} periods without an accepting automaton state (at most {bound} promised)"
    return reason


class _RunTally:
    """Violating runs (with their reproducers) and contacts between instants, counted run by run."""

    def __init__(self, obstacles, max_steps: int, reproducers: list) -> None:
        self.obstacles, self.max_steps, self.reproducers = obstacles, max_steps, reproducers
        self.bad_runs, self.with_contacts, self.deepest = 0, 0, 0.0

    def add(self, x0: np.ndarray, traj, reason: str | None) -> None:
        if reason is not None:
            self.bad_runs += 1
            if len(self.reproducers) < 10:
                snippet = (f"# {reason}\ntrajectory = sc.simulate(system, sc.ConcreteController(result), "
                           f"{x0.tolist()}, max_steps={self.max_steps})")
                self.reproducers.append({"kind": "run", "x0": x0.tolist(), "violation": reason, "snippet": snippet})
        if self.obstacles is not None and traj.n_steps:
            contacts = traj.contacts(self.obstacles)
            if contacts:
                self.with_contacts += 1
                self.deepest = max(self.deepest, max(c.depth for c in contacts))

    def counts(self) -> tuple[int, int, float]:
        return self.bad_runs, self.with_contacts, self.deepest


def _violation(result, traj, obstacles, safe, target) -> str | None:
    if traj.status in ("left-winning-set", "initial-state-losing"):
        return f"the run ended with status {traj.status!r} at step {traj.n_steps}"
    if obstacles is not None and traj.inside(obstacles).any():
        return f"an obstacle at sampling instant {int(np.flatnonzero(traj.inside(obstacles))[0])}"
    if safe is not None and not traj.inside(safe).all():
        return f"outside the safe set at sampling instant {int(np.flatnonzero(~traj.inside(safe))[0])}"
    kind = result.spec.kind
    if kind in ("reach", "reach-avoid") and traj.status != "target-reached":
        return f"the target was not reached in {traj.n_steps} steps (status {traj.status!r})"
    if kind == "reach-and-stay":
        if traj.arrival_index is None:
            return f"the target was not reached in {traj.n_steps} steps"
        stays = np.flatnonzero(result.stay[traj.abstract_states[traj.abstract_states >= 0]])
        if stays.size and not traj.inside(target)[stays[0]:].all():
            return "left the target after entering a set kept in it"
    return None
