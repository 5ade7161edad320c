"""The product solver of missions: a symbolic model times a deterministic automaton, never stored.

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
>>> mission = sc.Mission(sequence("A", "B"), {"A": sc.Box([5.5], [6.5]), "B": sc.Box([-0.5], [0.5])})
>>> result = sc.synthesize(model, mission, x0=[3.0], semantics="epsilon-close")
>>> result.status.value, result.value_at([3.0])                     # right 3 steps, then left 6
('realizable', 9)
"""

from __future__ import annotations

import time

import numpy as np

from symcontrol.core.progress import Progress
from symcontrol.specs.automata import Acceptance
from symcontrol.specs.mission import Mission
from symcontrol.specs.spec import CellSpec
from symcontrol.synthesis.kernel import SynthesisKernel
from symcontrol.synthesis.results import MissionResult, Status
from symcontrol.synthesis.solvers import make_solver

__all__ = ["solve_mission"]


def solve_mission(model, spec: Mission, cells: CellSpec, *, progress: Progress | None = None,
                  x0: np.ndarray | None = None) -> MissionResult:
    """Winning product states of ``spec`` on ``model`` (called by :func:`symcontrol.synthesize`),
    by the frontier kernel."""
    start = time.perf_counter()
    automaton = spec.automaton
    truth = spec.label_truth(model.grid, cells.semantics, model.measurement_error)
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
