"""Missions: synthesis on the product of a symbolic model and a deterministic automaton.

A :class:`Mission` names regions of the state space (labels) and gives a
deterministic automaton over them (:mod:`symcontrol.specs.automata`). The product
has states ``(x_q, s)``, an abstract state and an automaton state, where ``s``
is the automaton's state *after reading the labels of* ``x_q``. A transition
``(x_q, s) --u--> (x_q', s')`` exists when ``x_q -> x_q'`` under ``u`` in the
symbolic model and ``s -> s'`` is a move the automaton may make on the labels
of the cell of ``x_q'`` (three-valued: a cell across a region's boundary allows
both readings, and the environment picks).

The product's transitions are never stored. Per automaton state ``s`` the
solver keeps a mask over cells of the *good successors* -- cells ``x'`` such
that every move ``s -> s'`` allowed at ``x'`` leads to a winning ``(x', s')`` --
and runs the frontier kernels of :mod:`symcontrol.synthesis.solvers` on it: a state
wins in layer ``s`` when one of its post boxes holds only good cells.

* **Finite acceptance (co-safe)**: the least fixed point of "accepting, or can
  be forced one step closer"; values are rounds, decreasing along every run.
* **Büchi**: ``nu Y. mu X. (Cpre(X) or (F and Cpre(Y)))``; states of ``F and
  Cpre(Y)`` have value 0, and their input keeps the run in ``Y``. Generalized
  Büchi (several sets visited infinitely often) is a Büchi automaton with a
  round counter (:func:`symcontrol.specs.automata.patrol`).

Obstacles and the safe set of the mission hold at every sampling instant, in
every automaton state.

Examples
--------
>>> import numpy as np
>>> import symcontrol as sc
>>> from symcontrol.specs.automata import sequence
>>> g = sc.Grid(sc.Box([0], [6]), 1.0)
>>> idx = np.arange(7)[:, None, None]
>>> lower = np.concatenate([idx - 1, idx + 1], axis=1)              # input 0: left, input 1: right
>>> upper = lower.copy()
>>> lower[0, 0], upper[0, 0], lower[6, 1], upper[6, 1] = 1, 0, 1, 0  # disabled at the ends
>>> model = sc.SymbolicModel.from_boxes(g, np.array([[-1.0], [1.0]]), lower, upper)
>>> mission = Mission(sequence("A", "B"), {"A": sc.Box([5.5], [6.5]), "B": sc.Box([-0.5], [0.5])})
>>> result = sc.synthesize(model, mission, x0=[3.0], semantics="epsilon-close")
>>> result.status.value, result.value_at([3.0])                     # right 3 steps, then left 6
('realizable', 9)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from symcontrol.specs.automata import Acceptance, Automaton
from symcontrol.control.controller import Choice, Decision, determinize
from symcontrol.core.errors import ControllerDomainError, SpecificationError
from symcontrol.space.grid import Grid
from symcontrol.space.regions import Region, _as_region, cell_truth
from symcontrol.specs.spec import CellSpec, Semantics, Specification
from symcontrol.io.storage import Stored

__all__ = ["Mission", "MissionResult", "MissionController", "MissionDecision"]


@dataclass(frozen=True, eq=False)
class Mission(Specification):
    """A deterministic automaton over labelled regions, always avoiding ``obstacles``.

    Parameters
    ----------
    automaton
        An :class:`~symcontrol.specs.automata.Automaton` (or a pattern:
        :func:`~symcontrol.specs.automata.sequence`, :func:`~symcontrol.specs.automata.patrol`, ...).
    labels
        Label name -> region (a box, a union, an
        :class:`~symcontrol.space.regions.Inequality` or an
        :class:`~symcontrol.space.regions.Intersection`); every label the automaton reads
        must be defined.
    """

    automaton: Automaton = None
    labels: Mapping[str, Region] = field(default_factory=dict)

    kind = "mission"

    def __post_init__(self) -> None:
        if not isinstance(self.automaton, Automaton):
            raise SpecificationError(f"Mission needs an Automaton, got {self.automaton!r}")
        if not isinstance(self.labels, Mapping):
            raise SpecificationError(f"Mission labels must map names to regions, got {self.labels!r}")
        regions = {}
        for name, region in self.labels.items():
            try:
                regions[str(name)] = _as_region(region)
            except Exception as error:  # noqa: BLE001 -- name the label whose region is malformed
                raise SpecificationError(f"Mission label {name!r} must be a region: {error}") from None
        missing = sorted(set(self.automaton.labels) - set(regions))
        if missing:
            raise SpecificationError(f"the automaton reads labels {missing} that the mission does not define")
        object.__setattr__(self, "labels", MappingProxyType(regions))
        super().__post_init__()

    def label_truth(self, grid: Grid, semantics: Semantics, grow: Sequence[float] | None = None
                    ) -> dict[str, np.ndarray]:
        """Per label, an int8 array over the cells: 1 inside, 0 outside, 2 unknown (across the boundary).

        Under epsilon-close semantics a cell reads the label of its grid point (never unknown).
        """
        out = {}
        for name, region in self.labels.items():
            if semantics == Semantics.EPSILON_CLOSE:
                out[name] = _centre_truth(region, grid)
            else:
                out[name] = cell_truth(region, grid, grow)
        return out


def _centre_truth(region: Region, grid: Grid) -> np.ndarray:
    points = grid.all_points()
    return _point_labels(region, points).astype(np.int8)


def _point_labels(region: Region, points: np.ndarray, period: np.ndarray | None = None) -> np.ndarray:
    """Whether each point is in ``region`` (:func:`symcontrol.space.regions.contains`)."""
    from symcontrol.space.regions import contains

    return contains(region, points, period)


@dataclass(frozen=True)
class MissionDecision(Decision):
    """A :class:`~symcontrol.control.controller.Decision` with the automaton state it was made in.

    ``target_reached`` means the automaton accepted (finite acceptance): the mission is met.
    """

    automaton_state: int = -1


@dataclass(frozen=True, eq=False)
class MissionResult(Stored):
    """Outcome of synthesis for a :class:`Mission`: per automaton state, arrays over the cells.

    ``winning[s, x]``, ``value[s, x]`` and ``control[s, x]`` are about the product state
    ``(x, s)``. ``statistics["n_winning"]`` counts winning product states outside the
    accepting automaton states, ``statistics["n_winning_per_automaton_state"]`` per state.
    """

    _stored_kinds = ("mission-result",)

    status: object
    spec: Mission
    cells: CellSpec
    model: object
    winning: np.ndarray
    value: np.ndarray
    control: np.ndarray
    truth: Mapping[str, np.ndarray]
    statistics: Mapping = field(default_factory=dict)
    message: str = ""
    x0: np.ndarray | None = None

    def __post_init__(self) -> None:
        from symcontrol.synthesis.solve import freeze

        freeze(self, ("winning", "value", "control", "x0"))

    @property
    def automaton(self) -> Automaton:
        return self.spec.automaton

    @property
    def realizable(self) -> bool:
        return self.status.value == "realizable"

    @property
    def n_winning(self) -> int:
        return int(self.statistics["n_winning"])

    def initial_states(self, x) -> list[tuple[int, int]]:
        """The product states ``(cell, automaton state)`` the run from ``x`` may start in."""
        x = np.asarray(x, dtype=float)
        start = self.automaton.index(self.automaton.initial)
        return [(int(c), self._read(start, int(c), x)) for c in self.model.grid.containing_cells(x)]

    def _read(self, state: int, cell: int, x: np.ndarray) -> int:
        """The automaton's move from ``state`` on the labels of the concrete state ``x`` in ``cell``:
        a cell inside (outside) a region reads the label true (false), as the abstraction did; a cell
        across the boundary reads the label of ``x`` itself (periodic coordinates in their turn)."""
        if self.model.grid.periodic:
            x = self.model.grid.wrap(x)
        present = []
        for name, truth in self.truth.items():
            t = int(truth[cell])
            if t == 1 or (t == 2 and bool(_point_labels(self.spec.labels[name], x[None, :],
                                                         self.model.grid.period)[0])):
                present.append(name)
        return self.automaton.step(state, present)

    def value_at(self, x) -> int | None:
        """The least value over the winning product states the run from ``x`` may start in."""
        values = [int(self.value[s, c]) for c, s in self.initial_states(x) if self.winning[s, c]]
        return min(values) if values else None

    def is_winning(self, x) -> bool:
        return self.value_at(x) is not None

    def concrete_controller(self, *, choose="least-value") -> "MissionController":
        """The refined controller with memory; ``choose`` picks among the admissible inputs
        (:class:`~symcontrol.control.controller.Choice`, as for the other specifications)."""
        return MissionController(self, choose=choose)

    def summary(self) -> dict:
        return {"status": self.status.value, "spec": self.spec.kind, "semantics": self.cells.semantics.value,
                "automaton_states": list(self.automaton.states), **self.statistics, "message": self.message}


class MissionController(Stored):
    """The refined controller of a mission: it carries the automaton state (its memory).

    Each call of :meth:`decide` reads the measured state, moves the automaton on
    its labels (:meth:`MissionResult._read`), and picks, among the cells that
    contain the state (exactly), the winning product state of least value.
    :meth:`reset` forgets the memory; the first decision starts from the
    automaton's initial state. ``choose`` picks among the admissible inputs of the product
    state (:meth:`admissible_inputs`): ``"least-value"`` (the synthesized one),
    ``"least-norm"``, ``"smooth"`` or a function, as for
    :class:`~symcontrol.control.controller.ConcreteController`.
    """

    _stored_kinds = ("controller",)

    def __init__(self, result: MissionResult, *, choose="least-value") -> None:
        from symcontrol.control.controller import _as_choice

        self.result = result
        self.model = result.model
        self._accepting = result.automaton.accepting_mask
        self._finite = result.automaton.acceptance == Acceptance.FINITE
        self.choose = _as_choice(choose)
        self.automaton_state: int | None = None
        self.previous_input: np.ndarray | None = None
        self._moves: np.ndarray | None = None

    def reset(self) -> None:
        self.automaton_state = None
        self.previous_input = None

    def admissible_inputs(self, automaton_state: int, cell: int) -> np.ndarray:
        """Inputs that keep the mission's guarantee at a product state (computed, not stored): every
        successor cell, under every automaton move its labels allow, is a winning product state of
        smaller value -- or of any value after an accepting visit (value 0) of a Büchi mission."""
        if not self.result.winning[automaton_state, cell]:
            return np.empty(0, dtype=np.int64)
        return np.asarray([j for j in self.model.enabled_inputs(cell)
                           if self._admissible(automaton_state, cell, int(j))], dtype=np.int64)

    def _admissible(self, automaton_state: int, cell: int, j: int) -> bool:
        res = self.result
        if self._moves is None:  # (Q, N) bit sets of the automaton moves each cell's labels allow
            self._moves = res.automaton.successor_sets(res.truth)
        v = int(res.value[automaton_state, cell])
        succ = self.model.successors(cell, j)
        moves = self._moves[automaton_state, succ]
        for t in range(res.automaton.n_states):
            reached = succ[(moves >> np.uint64(t)) & np.uint64(1) == 1]
            if reached.size and not (res.winning[t, reached].all() and (v == 0 or (res.value[t, reached] < v).all())):
                return False
        return True

    def decide(self, x) -> MissionDecision:
        res = self.result
        x = np.asarray(x, dtype=float)
        previous = res.automaton.index(res.automaton.initial) if self.automaton_state is None \
            else self.automaton_state
        options = []
        for cell in res.model.grid.containing_cells(x):
            state = res._read(previous, int(cell), x)
            if res.winning[state, cell]:
                options.append((int(res.value[state, cell]), int(cell), state))
        if not options:
            raise ControllerDomainError(
                f"state {x.tolist()} with automaton state {res.automaton.states[previous]!r} is not in a "
                "winning product state"
            )
        value, cell, state = min(options)
        self.automaton_state = state
        done = self._finite and bool(self._accepting[state])
        j = -1 if done else int(res.control[state, cell])
        if j >= 0 and self.choose != Choice.LEAST_VALUE:
            j = determinize(self.choose, self.model.inputs, self.model.enabled_inputs(cell),
                            lambda k: self._admissible(state, cell, k), x, self.previous_input, j)
        u = None if j < 0 else self.model.inputs[j].copy()
        if u is not None:
            self.previous_input = u
        return MissionDecision(cell, value, j, u, done, automaton_state=state)

    def __call__(self, x) -> np.ndarray | None:
        return self.decide(x).input


# -- the product solver ---------------------------------------------------------------------------

def solve_mission(model, spec: Mission, cells: CellSpec, *, solver_kernel=None, progress=None,
                  x0: np.ndarray | None = None) -> MissionResult:
    """Winning product states of ``spec`` on ``model`` (called by :func:`symcontrol.synthesis.solve.synthesize`)."""
    from symcontrol.synthesis.solvers import SynthesisKernel, make_solver
    from symcontrol.synthesis.solve import Status

    start = time.perf_counter()
    automaton = spec.automaton
    grow = model.measurement_error if cells.semantics == Semantics.GUARANTEED else None
    truth = spec.label_truth(model.grid, cells.semantics, grow)
    truth = {k: v.reshape(-1) for k, v in truth.items()}
    moves = automaton.successor_sets(truth)          # (Q, N) bit sets of possible automaton moves
    safe = cells.safe
    controllable = safe & model.active
    solver = make_solver(model, SynthesisKernel.FRONTIER, controllable, progress)
    Q, N = automaton.n_states, model.grid.n_cells
    accepting = automaton.accepting_mask
    if automaton.acceptance == Acceptance.FINITE:
        winning, value, control = _reach_product(solver, moves, safe, controllable,
                                                 np.repeat(accepting[:, None], N, axis=1) & safe[None, :])
    else:
        winning, value, control = _buchi_product(solver, moves, safe, controllable, accepting)
    seconds = time.perf_counter() - start
    outside_accepting = winning & ~accepting[:, None] if automaton.acceptance == Acceptance.FINITE else winning
    per_state = {automaton.states[s]: int(winning[s].sum()) for s in range(Q)}
    stats = {"seconds": seconds, "iterations": solver.iterations, "rounds": solver.rounds,
             "n_winning": int(outside_accepting.sum()), "n_winning_per_automaton_state": per_state,
             "automaton_states": Q, "n_safe_cells": int(safe.sum()), **solver.statistics()}
    result = MissionResult(Status.UNREALIZABLE, spec, cells, model, winning, value, control, truth, stats, "", x0)
    some = bool(outside_accepting.any())
    message = f"{stats['n_winning']} winning product states over {Q} automaton states"
    status = Status.REALIZABLE if some else Status.UNREALIZABLE
    if x0 is not None:
        v = result.value_at(x0)
        status = Status.REALIZABLE if v is not None else Status.UNREALIZABLE
        message = (f"x0 = {x0.tolist()} wins with value {v}; " if v is not None
                   else f"x0 = {x0.tolist()} is losing: no controller from x0; ") + message
    return MissionResult(status, spec, cells, model, winning, value, control, truth, stats, message, x0)


def _good_cells(moves_row: np.ndarray, winning: np.ndarray, safe: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Whether each of ``cells`` is a good successor for one automaton state: safe, and every
    automaton move allowed there leads to a winning product state."""
    ok = safe[cells].copy()
    bits = moves_row[cells]
    for s in range(winning.shape[0]):
        has = (bits >> np.uint64(s)) & np.uint64(1) == 1
        ok &= ~has | winning[s, cells]
    return ok


def _reach_product(solver, moves, safe, controllable, target):
    """Least fixed point: product states in ``target`` (value 0), or with an input whose box holds
    only good successors of states won in earlier rounds (value = round)."""
    Q, N = target.shape
    winning = target.copy()
    value = np.where(winning, 0, -1).astype(np.int32)
    control = np.full((Q, N), -1, dtype=np.int32)
    all_cells = np.arange(N)
    bad = np.empty((Q, N), dtype=np.uint8)
    for s in range(Q):
        bad[s] = (~_good_cells(moves[s], winning, safe, all_cells)).astype(np.uint8)
    frontier = [np.flatnonzero(bad[s] == 0).astype(np.int64) for s in range(Q)]
    eligible = [(controllable & ~winning[s]).astype(np.uint8) for s in range(Q)]
    k = 0
    while any(f.size for f in frontier):
        k += 1
        solver.rounds += 1
        won = []
        for s in range(Q):
            if frontier[s].size == 0:
                won.append(np.empty(0, dtype=np.int64))
                continue
            cands = solver._candidates(frontier[s], eligible[s])
            found = solver._check(cands, bad[s], control[s]) if cands.size else np.empty(0, dtype=np.int32)
            new = cands[found >= 0]
            control[s, new] = found[found >= 0]
            won.append(new)
        solver._tick()
        for s in range(Q):  # apply the round at once: values are rounds, successors from earlier rounds
            winning[s, won[s]] = True
            value[s, won[s]] = k
            eligible[s][won[s]] = 0
        changed = np.unique(np.concatenate(won)) if won else np.empty(0, dtype=np.int64)
        frontier = []
        for s in range(Q):
            if changed.size == 0:
                frontier.append(changed)
                continue
            now_good = _good_cells(moves[s], winning, safe, changed) & (bad[s, changed] == 1)
            flipped = changed[now_good]
            bad[s, flipped] = 0
            frontier.append(flipped)
    return winning, value, control


def _buchi_product(solver, moves, safe, controllable, accepting):
    """``nu Y. mu X. (Cpre(X) or (F and Cpre(Y)))`` on the product; F = accepting automaton states."""
    Q, N = moves.shape
    Y = np.repeat(safe[None, :], Q, axis=0) & controllable[None, :]
    all_cells = np.arange(N)
    while True:
        solver.rounds += 1
        # T = F and Cpre(Y): accepting product states with an input into good successors of Y
        target = np.zeros((Q, N), dtype=bool)
        recur = np.full((Q, N), -1, dtype=np.int32)
        for s in np.flatnonzero(accepting):
            bad = (~_good_cells(moves[s], Y, safe, all_cells)).astype(np.uint8)
            cands = np.flatnonzero(Y[s]).astype(np.int64)
            if cands.size:
                found = solver._check(cands, bad, recur[s])
                target[s, cands[found >= 0]] = True
                recur[s, cands[found >= 0]] = found[found >= 0]
        winning, value, control = _reach_product(solver, moves, safe, controllable, target)
        control[target] = recur[target]
        if np.array_equal(winning, Y):
            return winning, value, control
        Y = winning
