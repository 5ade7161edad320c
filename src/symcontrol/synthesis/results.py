"""What synthesis returns: immutable values, saved and loaded as files.

:class:`SynthesisResult` (safety, reach, reach-avoid, reach-and-stay) and
:class:`MissionResult` (missions: arrays per automaton state) hold the model, the
specification read on the grid, and the winning set, values and chosen inputs, read-only. A
result is never ``None``; "unrealizable" is a :class:`Status`. A result does not make its
controller: the controller takes the result (``sc.ConcreteController(result, choose=...)``,
:mod:`symcontrol.control`).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

from symcontrol.abstraction.model import SymbolicModel
from symcontrol.core.archive import Record, Stored, plain
from symcontrol.core.reprs import html_table, text_repr
from symcontrol.space.region import Truth
from symcontrol.specs.automata import Automaton
from symcontrol.specs.mission import Mission
from symcontrol.specs.semantics import Semantics
from symcontrol.specs.spec import CellSpec, Specification, spec_from_record
from symcontrol.synthesis.explain import explain_mission, explain_result
from symcontrol.synthesis.explanation import Explanation, Keys
from symcontrol.synthesis.measures import PAIR_LIMIT

__all__ = ["Status", "SynthesisResult", "MissionResult", "freeze", "result_from_record"]


class Status(str, enum.Enum):
    """Outcome of a synthesis: is there a controller (from x0, when one was given)?"""

    REALIZABLE = "realizable"
    UNREALIZABLE = "unrealizable"

    def __str__(self) -> str:
        return self.value


class _Result(Stored):
    """What both kinds of result share: frozen arrays, ``realizable`` and ``n_winning``, their file
    record, and the answer to the old spelling ``result.concrete_controller()``."""

    #: The result's own arrays, written under ``result/`` and frozen (set by each kind of result).
    _arrays = ()

    def __post_init__(self) -> None:
        freeze(self, self._arrays + ("x0",))

    @property
    def realizable(self) -> bool:
        return self.status == Status.REALIZABLE

    @property
    def n_winning(self) -> int:
        """Winning abstract states outside the target (all winning states for safety); for a
        mission, winning product states outside the accepting automaton states."""
        return int(self.statistics["n_winning"])

    def __getattr__(self, name: str):
        if name == "concrete_controller":
            raise AttributeError("result.concrete_controller() was removed: the controller takes the result, "
                                 "sc.ConcreteController(result, choose=...)")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def record(self) -> Record:
        """``(kind, info, arrays)``: the model's record, the specification, the cells and the result."""
        _, model_info, arrays = self.model.record()
        arrays.update({f"result/{name}": getattr(self, name) for name in self._arrays})
        arrays["cells/safe"] = self.cells.safe
        if self.cells.target is not None:
            arrays["cells/target"] = self.cells.target
        truth = getattr(self, "truth", None)
        if truth is not None:
            for label, values in truth.items():
                arrays[f"truth/{label}"] = values
        if self.x0 is not None:
            arrays["result/x0"] = self.x0
        info = {"model": model_info["model"], "status": self.status.value, "spec": self.spec.record(),
                "cells": {"kind": self.cells.kind, "semantics": self.cells.semantics.value},
                "statistics": plain(dict(self.statistics)), "message": self.message,
                "labels": sorted(truth) if truth is not None else None}
        return self._stored_kinds[0], info, arrays

    @classmethod
    def from_record(cls, kind: str, info: dict, arrays: dict):
        return result_from_record(info, arrays)

    def explain(self, x0=None, *, system=None, names=None, input_names=None, keys: Keys | str = Keys.PYTHON,
                pair_limit: int = PAIR_LIMIT) -> Explanation:
        """Why ``x0`` wins or loses, measured on the model and the fixed point, with what to try
        (:mod:`symcontrol.synthesis.explain`); ``str()`` of the answer is readable text. A mission's
        loss also names the automaton state that stops the run: winning product states per automaton
        state, and the labels on the way out of the deepest state that has none.

        Parameters
        ----------
        x0
            The initial state (default: the result's own ``x0``).
        system
            The :class:`~symcontrol.dynamics.system.ControlSystem` the model was built from: with it the
            move per period is measured from nominal successors, and a loss to posts that hold their
            own cell, or gain one cell a period, gets the eta and the tau that move far enough (the
            posts alone do not say how far a period moves).
        names, input_names
            Names of the state dimensions and of the input components, for the sentences.
        keys
            ``"python"`` (default): suggestions as Python arguments (``tau=``, ``eta=``,
            ``GrowthBound.automatic(..., local=True)``); ``"file"``: as problem-file keys
            (``[dynamics] tau``, ``[states] eta``, ``[growth_bound] local = true``).
        pair_limit
            Pairs scanned in full for the model-wide figures; above it, a seeded uniform sample of cells.
        """
        return self._explainer(self, x0, system=system, names=names, input_names=input_names, keys=keys,
                               pair_limit=pair_limit)

    # -- how a result shows itself (the dataclasses below keep these: repr=False) ---------------------
    def _repr_rows(self) -> list[tuple[str, object]]:
        """The key numbers a repr shows (:mod:`symcontrol.core.reprs`)."""
        rows: list[tuple[str, object]] = [("status", self.status.value), ("spec", self.spec.kind),
                                          ("semantics", self.cells.semantics.value),
                                          ("n_states", self.model.n_states), ("n_winning", self.n_winning)]
        rows += [(key, self.statistics[key]) for key in ("n_winning_in_target", "n_target_cells", "iterations")
                 if self.statistics.get(key) is not None]   # a safety result has no target
        if self.x0 is not None:
            rows.append(("x0", tuple(float(f"{v:.6g}") for v in self.x0)))
        return rows

    def __repr__(self) -> str:
        return text_repr(type(self).__name__, self._repr_rows())

    def _repr_html_(self) -> str:
        return html_table(type(self).__name__, self._repr_rows())


@dataclass(frozen=True, eq=False, repr=False)
class SynthesisResult(_Result):
    """Outcome of :func:`synthesize`: an immutable value (its arrays are read-only).

    Attributes
    ----------
    status
        A :class:`Status`. With ``x0`` given: whether ``x0`` is related to a winning
        abstract state, i.e. whether there is a controller from ``x0``. Without:
        whether some state wins that does not win trivially (for reach and
        reach-avoid the target cells win with no input, so only states outside the
        target count).
    winning
        Boolean array over the grid's cells (flat): the winning states.
    value
        int32 array: worst-case steps to the target (reach-avoid), a rank
        (reach-and-stay), 0 (safety); -1 on losing states.
    control
        int32 array: index into ``model.inputs`` of the input chosen at each winning
        state; -1 where no input is needed (target states of reach specifications)
        or the state is losing.
    stay
        Boolean array: winning states whose input keeps the value constant (all of
        them for safety, the sets ``Z_r`` for reach-and-stay, none for reach).
    statistics
        A read-only mapping of counts and timings: ``n_winning`` (winning states
        outside the target), ``n_winning_in_target``, ``n_target_cells``,
        ``n_safe_cells``, ``iterations``, ``seconds``, ``synthesis_kernel``, ``work``, ...
    message
        Why the result is what it is, in words.
    x0
        The initial state the status is about, or ``None``.
    """

    _stored_kinds = ("result",)
    _arrays = ("winning", "value", "control", "stay")

    status: Status
    spec: Specification
    cells: CellSpec
    model: SymbolicModel
    winning: np.ndarray
    value: np.ndarray
    control: np.ndarray
    stay: np.ndarray
    statistics: Mapping = field(default_factory=dict)
    message: str = ""
    x0: np.ndarray | None = None

    def winning_cells_containing(self, x) -> np.ndarray:
        """Winning abstract states whose cells contain the concrete state ``x`` (decided exactly)."""
        cells = self.model.grid.containing_cells(np.asarray(x, dtype=float))
        return cells[self.winning[cells]]

    def is_winning(self, x) -> bool:
        """Whether the concrete state ``x`` is related to a winning abstract state."""
        return self.winning_cells_containing(x).size > 0

    def value_at(self, x) -> int | None:
        """The least value over the winning cells containing ``x`` (what the controller uses), or ``None``."""
        cells = self.winning_cells_containing(x)
        return None if cells.size == 0 else int(self.value[cells].min())

    #: what :meth:`explain` runs for this kind of result
    _explainer = staticmethod(explain_result)

    def summary(self) -> dict:
        """Status, specification, semantics, statistics and message, as plain values."""
        return {"status": self.status.value, "spec": self.spec.kind, "semantics": self.cells.semantics.value,
                **self.statistics, "message": self.message, **verification(self.model, self.cells.semantics)}


#: What each semantics' set readings fall short of (guaranteed semantics proves its readings).
_READINGS_UNVERIFIED = {
    Semantics.SCOTS: "SCOTS's set readings (floating-point tests with a 1e-10 tolerance)",
    Semantics.EPSILON_CLOSE: "epsilon-close set readings (the real state is only within eta/2 of a correct run)",
}


def verification(model, semantics: Semantics) -> dict:
    """The model's ``verified`` / ``unverified`` / ``assumed``, with the set readings of ``semantics``:
    a result is verified when its model is and its sets are read under guaranteed semantics."""
    report = model.verification()
    reading = _READINGS_UNVERIFIED.get(semantics)
    if reading is not None:
        report = {**report, "verified": False, "unverified": report["unverified"] + [reading]}
    return report


def freeze(result, arrays: tuple[str, ...]) -> None:
    """Make a frozen result a value: private read-only copies of its ``arrays`` (and of the arrays of a
    ``truth`` mapping, when it has one), and a read-only ``statistics`` mapping."""
    def frozen(array):
        array = np.array(array)  # a private copy, so no outside reference can change it
        array.setflags(write=False)
        return array

    for name in arrays:
        if getattr(result, name) is not None:
            object.__setattr__(result, name, frozen(getattr(result, name)))
    if hasattr(result, "truth"):
        object.__setattr__(result, "truth", MappingProxyType({k: frozen(v) for k, v in result.truth.items()}))
    object.__setattr__(result, "statistics", MappingProxyType(dict(result.statistics)))


@dataclass(frozen=True, eq=False, repr=False)
class MissionResult(_Result):
    """Outcome of synthesis for a :class:`Mission`: per automaton state, arrays over the cells.

    ``winning[s, x]``, ``value[s, x]`` and ``control[s, x]`` are about the product state
    ``(x, s)``. ``statistics["n_winning"]`` counts winning product states outside the
    accepting automaton states, ``statistics["n_winning_per_automaton_state"]`` per state.
    """

    _stored_kinds = ("mission-result",)
    _arrays = ("winning", "value", "control")

    status: Status
    spec: Mission
    cells: CellSpec
    model: SymbolicModel
    winning: np.ndarray
    value: np.ndarray
    control: np.ndarray
    truth: Mapping[str, np.ndarray]
    statistics: Mapping = field(default_factory=dict)
    message: str = ""
    x0: np.ndarray | None = None

    @property
    def automaton(self) -> Automaton:
        return self.spec.automaton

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
            if t == Truth.INSIDE or (t == Truth.BORDER and bool(self.spec.labels[name].contains(
                    x[None, :], self.model.grid.period)[0])):
                present.append(name)
        return self.automaton.step(state, present)

    def value_at(self, x) -> int | None:
        """The least value over the winning product states the run from ``x`` may start in."""
        values = [int(self.value[s, c]) for c, s in self.initial_states(x) if self.winning[s, c]]
        return min(values) if values else None

    def is_winning(self, x) -> bool:
        return self.value_at(x) is not None

    #: what :meth:`explain` runs for this kind of result
    _explainer = staticmethod(explain_mission)

    def _repr_rows(self) -> list[tuple[str, object]]:
        per_state = self.statistics.get("n_winning_per_automaton_state", {})
        rows = super()._repr_rows()
        rows.insert(4, ("n_automaton_states", self.automaton.n_states))
        rows.insert(6, ("n_winning_per_automaton_state", tuple(int(count) for count in per_state.values())))
        return rows

    def summary(self) -> dict:
        return {"status": self.status.value, "spec": self.spec.kind, "semantics": self.cells.semantics.value,
                "automaton_states": list(self.automaton.states), **self.statistics, "message": self.message,
                **verification(self.model, self.cells.semantics)}




def result_from_record(info: dict, arrays: dict) -> SynthesisResult | MissionResult:
    """The result a :meth:`_Result.record` wrote (a controller's file holds one too)."""
    model = SymbolicModel.from_record("model", {"model": info["model"]}, arrays)
    cells = CellSpec(info["cells"]["kind"], arrays["cells/safe"], arrays.get("cells/target"),
                     Semantics(info["cells"]["semantics"]))
    spec = spec_from_record(info["spec"])
    common = dict(statistics=info["statistics"], message=info["message"], x0=arrays.get("result/x0"))
    if info["labels"] is not None:
        truth = {label: arrays[f"truth/{label}"] for label in info["labels"]}
        return MissionResult(Status(info["status"]), spec, cells, model, arrays["result/winning"],
                             arrays["result/value"], arrays["result/control"], truth, **common)
    return SynthesisResult(Status(info["status"]), spec, cells, model,
                           *(arrays[f"result/{n}"] for n in SynthesisResult._arrays), **common)
