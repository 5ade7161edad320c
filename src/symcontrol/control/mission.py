"""The refined controller of a mission: it carries the automaton state (its memory).

``ConcreteController(mission_result)`` gives a :class:`MissionController`. Each call of
:meth:`MissionController.decide` reads the measured state, moves the automaton on its labels
(:meth:`~symcontrol.synthesis.results.MissionResult._read`), and picks, among the cells that
contain the state (exactly), the winning product state of least value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symcontrol.control.controller import Choice, Controller, Decision, determinize
from symcontrol.core.errors import ArgumentTypeError, ControllerDomainError
from symcontrol.specs.automata import Acceptance
from symcontrol.synthesis.results import MissionResult

__all__ = ["MissionController", "MissionDecision"]


@dataclass(frozen=True)
class MissionDecision(Decision):
    """A :class:`~symcontrol.control.controller.Decision` with the automaton state it was made in.

    ``target_reached`` means the automaton accepted (finite acceptance): the mission is met.
    """

    automaton_state: int = -1


class MissionController(Controller, result_type=MissionResult):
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

    def __init__(self, result: MissionResult, *, choose="least-value") -> None:
        if not isinstance(result, MissionResult):
            raise ArgumentTypeError(f"MissionController needs the result of a mission's synthesis, got "
                                    f"{type(result).__name__}: ConcreteController(result) gives each result's own")
        super().__init__(result, choose=choose)
        self._accepting = result.automaton.accepting_mask
        self._finite = result.automaton.acceptance == Acceptance.FINITE
        self.automaton_state: int | None = None
        self._moves: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the memory: the automaton state (the next decision starts from the initial one)
        and the previous input."""
        super().reset()
        self.automaton_state = None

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

    def _repr_rows(self) -> list[tuple[str, object]]:
        states = self.result.automaton.states
        rows = super()._repr_rows()
        rows.insert(5, ("n_automaton_states", len(states)))
        rows.append(("automaton_state", None if self.automaton_state is None else states[self.automaton_state]))
        return rows

    def decide_many(self, states):
        """Refused: a mission's controller has memory (the automaton state)."""
        raise ArgumentTypeError("a mission's controller has memory (the automaton state): call decide in a loop")

    def permissive_table(self):
        """Refused: a mission's admissible inputs depend on the automaton state."""
        raise ArgumentTypeError("a mission's admissible inputs depend on the automaton state: use "
                                "admissible_inputs(automaton_state, cell)")
