"""Refinement: the concrete controller for the real system.

Every abstract state ``x_q`` stands for its closed cell ``B_{eta/2}(x_q)``
(infinity norm), where ``x_q = k eta`` is the exact lattice point (the stored
floating-point grid point is its rounding; see
:meth:`~symcontrol.space.grid.Grid.containing_cells`). Every ``tau`` the concrete
controller measures the real state ``x``, takes the cells that contain it --
decided in exact rational arithmetic, with no tolerance: one cell, or several
when ``x`` lies exactly on a face -- keeps the winning ones, picks the one of
least value and applies that abstract state's input, held constant for ``tau``.
The relation it maintains is exactly ``|x - x_q| <= eta/2``.

Why this is sound, for both constructions:

* paper's S_qD (Theorem 4.1): with ``|x - x_q| <= eta/2 <= theta`` the successor
  ``x'`` of the real system is within ``beta(theta, tau)`` of ``xi_{x_q,u}(tau)``
  (delta-FC, identical inputs), so every grid point within ``eta`` of ``x'`` -- in
  particular every cell containing ``x'`` -- is a successor of ``(x_q, u)`` in S_qD;
* cell abstraction: ``x'`` lies in the growth-bound box, hence in one of the
  covering cells ``A``. With the exact cover, ``x'`` may lie on a face shared by
  ``A`` and a cell ``B`` that is not a successor. Picking the winning cell of
  least value among those containing ``x'`` is still correct: ``A`` is winning
  with value below the current one (reach) or in the invariant set (stay), so
  the chosen cell is winning and its value is at most ``A``'s. The closed loop
  therefore keeps the value decreasing (reach) or the state in the winning set
  (stay), whichever cell is chosen.

The controller takes the result: ``ConcreteController(result, choose=...)`` (a mission's
result gives a :class:`~symcontrol.control.mission.MissionController`, which carries the
automaton state).

Examples
--------
>>> import numpy as np
>>> from symcontrol import Box, Grid, SymbolicModel, synthesize
>>> from symcontrol.specs.spec import Reach
>>> g = Grid(Box([0], [4]), 1.0)
>>> idx = np.arange(5)[:, None, None]
>>> res = synthesize(SymbolicModel.from_boxes(g, np.array([[1.0]]), idx + 1, idx + 1), Reach(Box([4], [4])),
...                  semantics="epsilon-close")
>>> ctrl = ConcreteController(res)
>>> ctrl(np.array([2.2])).tolist()
[1.0]
>>> ctrl(np.array([4.1])) is None            # in the target: the reach specification is met
True
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Callable

import numpy as np

from symcontrol.core.archive import Record, Stored
from symcontrol.core.checks import sampling_time
from symcontrol.core.errors import (
    ArgumentTypeError,
    ControllerDomainError,
    FileFormatError,
    ModelSizeError,
    SpecificationError,
)
from symcontrol.core.registry import register
from symcontrol.core.reprs import html_table, text_repr
from symcontrol.synthesis.results import SynthesisResult, result_from_record

__all__ = ["Choice", "Decision", "Controller", "ConcreteController", "TableController", "determinize", "permissive_table", "as_choice"]


class Choice(str, enum.Enum):
    """Which admissible input the concrete controller applies (every one keeps the guarantee).

    ``LEAST_VALUE`` the synthesized input (fastest descent of the value); ``LEAST_NORM`` the
    smallest input (infinity norm); ``SMOOTH`` the closest to the previous input applied. A
    function ``choose(x, inputs) -> index`` picks among the admissible ``inputs`` itself.
    """

    LEAST_VALUE = "least-value"
    LEAST_NORM = "least-norm"
    SMOOTH = "smooth"
    USER = "user"


def as_choice(choose):
    if callable(choose) and not isinstance(choose, (str, Choice)):
        return _UserChoice(choose)
    try:
        choice = Choice(choose)
    except ValueError:
        names = ", ".join(repr(c.value) for c in Choice if c != Choice.USER)
        raise ArgumentTypeError(f"choose must be one of {names} or a function (x, inputs) -> index, "
                                f"got {choose!r}") from None
    if choice == Choice.USER:
        raise ArgumentTypeError("choose='user' needs the function itself: pass choose=my_function")
    return choice


class _UserChoice(str):
    """The ``Choice.USER`` value carrying the user's function."""

    def __new__(cls, function):
        obj = super().__new__(cls, Choice.USER.value)
        obj.function = function
        return obj


@dataclass(frozen=True)
class Decision:
    """What the concrete controller decided at one sampling instant."""

    abstract_state: int
    value: int
    input_index: int
    input: np.ndarray | None
    in_target: bool

    @property
    def target_reached(self) -> bool:
        """The state is in a target cell of a reach specification: it is met, no input is needed."""
        return self.input is None


def determinize(choose: Choice, all_inputs: np.ndarray, enabled: np.ndarray, admissible: Callable[[int], bool],
                x: np.ndarray, previous_input: np.ndarray | None, stored: int) -> int:
    """The input index ``choose`` picks among the admissible ones (``admissible(j)``: input ``j``
    keeps the guarantee) of the ``enabled`` input indices at the measured state ``x``; ``stored``
    (the synthesized input, admissible) for least-value, and for smooth with no previous input.
    Least-norm and smooth test the inputs in order of preference and stop at the first admissible."""
    if choose == Choice.LEAST_VALUE or (choose == Choice.SMOOTH and previous_input is None):
        return stored
    inputs = all_inputs[enabled]
    if choose in (Choice.LEAST_NORM, Choice.SMOOTH):
        centre = 0.0 if choose == Choice.LEAST_NORM else previous_input
        order = np.argsort(np.abs(inputs - centre).max(axis=1), kind="stable")
        for k in order:
            if admissible(int(enabled[k])):
                return int(enabled[k])
        return stored  # cannot happen: the stored input is admissible
    keep = np.asarray([j for j in enabled if admissible(int(j))], dtype=np.int64)
    if keep.size == 0:
        return stored
    picked = int(choose.function(x, all_inputs[keep]))
    if not 0 <= picked < len(keep):
        raise ControllerDomainError(
            f"choose returned {picked!r}; it must index the {len(keep)} admissible inputs it was given")
    return int(keep[picked])


def permissive_table(result) -> tuple[np.ndarray, np.ndarray]:
    """Every admissible input of every cell of a synthesis result, as a CSR table.

    An input ``j`` is admissible at a winning state ``x`` when it is enabled and every
    successor in ``Post_j(x)`` wins with a value no larger than ``x``'s (in a stay
    set: safety, the sets ``Z_r`` of reach-and-stay) or strictly smaller (elsewhere):
    exactly the inputs :meth:`~symcontrol.control.controller.ConcreteController.admissible_inputs`
    accepts, each of which keeps the guarantee. Target cells of reach and reach-avoid
    specifications need no input (their ``control`` is -1) and list none, as in SCOTS
    v0.2, whose ``solve_reachability_game`` marks its target states losing
    (``win_domain[i]=loosing``): they are not in the winning domain it writes, and a
    closed loop stops there.

    Parameters
    ----------
    result
        A :class:`~symcontrol.synthesis.solve.SynthesisResult`.

    Returns
    -------
    offsets, entries
        int64 arrays: the admissible inputs of cell ``c`` (flat, C order) are
        ``entries[offsets[c]:offsets[c + 1]]``, ascending; ``offsets`` has
        ``n_cells + 1`` entries, and a cell with none is losing or a target.

    Examples
    --------
    >>> import numpy as np
    >>> import symcontrol as sc
    >>> grid = sc.Grid(sc.Box([0], [4]), 1.0)
    >>> idx = np.arange(5)[:, None, None]                 # input 0 moves left, input 1 right
    >>> model = sc.SymbolicModel.from_boxes(grid, np.array([[-1.0], [1.0]]), idx + [[-1], [1]], idx + [[-1], [1]])
    >>> result = sc.synthesize(model, sc.Reach(sc.Box([2], [2])), semantics="epsilon-close")
    >>> offsets, entries = permissive_table(result)
    >>> [entries[offsets[c]:offsets[c + 1]].tolist() for c in range(5)]   # cell 2 is the target
    [[1], [1], [], [0], [0]]
    """
    from symcontrol.kernels.tables import admissible_pairs  # lazy: numba loads only when the table is built
    from symcontrol.kernels.threads import run_split

    if not isinstance(result, SynthesisResult):
        raise ArgumentTypeError(f"permissive_table needs a SynthesisResult, got {type(result).__name__}")
    model = result.model
    if model.post_storage == "workers":
        raise ModelSizeError("the permissive table reads every winning state's post boxes, which stay on the "
                             "workers of this model: synthesize on model.gather() for it, or choose "
                             "'least-value' (no post boxes needed)")
    grid = model.grid
    winning = np.ascontiguousarray(result.winning, dtype=np.bool_)
    value = np.ascontiguousarray(result.value, dtype=np.int64)
    # successors may keep the value in a stay set, must lower it elsewhere
    bound = np.where(result.stay, value, value - 1)
    states = np.flatnonzero(winning & (np.asarray(result.control) >= 0))
    admissible = np.zeros((grid.n_cells, model.n_inputs), dtype=np.bool_)
    run_split(admissible_pairs, states.size, states, model.post, np.asarray(grid.shape, dtype=np.int64),
              np.ascontiguousarray(grid.strides), np.ascontiguousarray(grid.period_cells), winning, value, bound,
              admissible, balance=4)
    offsets = np.zeros(grid.n_cells + 1, dtype=np.int64)
    np.cumsum(admissible.sum(axis=1), out=offsets[1:])
    return offsets, np.nonzero(admissible)[1].astype(np.int64)


def _check_memoryless(choose: Choice, what: str) -> None:
    if choose not in (Choice.LEAST_VALUE, Choice.LEAST_NORM):
        raise ArgumentTypeError(f"{what} needs a choice without memory (least-value or least-norm), this "
                                f"controller's is {choose.value!r}: call decide in a loop")


class Controller(Stored):
    """What every controller refined from a result is: made from a synthesis result (``result``, its ``model``
    and ``grid``), it measures ``x`` and answers :meth:`decide` (a :class:`Decision`) and
    :meth:`__call__` (the input to hold for ``tau``; ``None`` once the specification is met),
    and :meth:`reset` forgets its memory. Saved with the result it refines.

    :class:`ConcreteController` is the memoryless one of a specification;
    :class:`~symcontrol.control.mission.MissionController` carries a mission's automaton
    state. A controller for another kind of result is one subclass naming it,
    ``class C(Controller, result_type=R)``: ``ConcreteController(r)`` then gives a ``C``.
    """

    _stored_kinds = ("controller",)

    #: The controller class of each kind of result that needs its own.
    _by_result: dict[type, type] = {}

    def __init_subclass__(cls, result_type: type | None = None, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if result_type is not None:
            cls._result_type = result_type    # kept, so that a class made again (slots=True) registers again
        if cls.__dict__.get("_result_type") is not None:
            register(Controller._by_result, cls._result_type, cls, "the controller of")

    @staticmethod
    def registered_for(result) -> type | None:
        """The controller class registered for ``result``'s type or the nearest of its bases."""
        for kind in type(result).__mro__:
            if kind in Controller._by_result:
                return Controller._by_result[kind]
        return None

    def __init__(self, result, *, choose: "Choice | str | Callable" = "least-value") -> None:
        self.result = result
        self.model = result.model
        self.grid = result.model.grid
        self.choose = as_choice(choose)
        self.previous_input: np.ndarray | None = None

    def decide(self, x) -> Decision:
        """The decision at the measured state ``x``."""
        raise NotImplementedError

    def reset(self) -> None:
        """Forget the memory (the previous input of ``choose="smooth"``); a run starts afresh."""
        self.previous_input = None

    def __call__(self, x) -> np.ndarray | None:
        """The input to apply at ``x`` for the next ``tau``; ``None`` once the specification is met
        (:attr:`Decision.target_reached`: at a target cell of a reach or reach-avoid
        specification, or a mission accepted).

        Raises
        ------
        ControllerDomainError
            If ``x`` is not related to a winning state.
        """
        return self.decide(x).input

    # -- how a controller shows itself ------------------------------------------------------------------
    def _repr_rows(self) -> list[tuple[str, object]]:
        """The key numbers a repr shows (:mod:`symcontrol.core.reprs`)."""
        result = self.result
        return [("spec", result.spec.kind), ("status", result.status.value),
                ("semantics", result.cells.semantics.value), ("n_states", self.model.n_states),
                ("n_winning", result.n_winning), ("n_inputs", self.model.n_inputs), ("tau", self.model.tau),
                ("choose", Choice(self.choose).value)]

    def __repr__(self) -> str:
        return text_repr(type(self).__name__, self._repr_rows())

    def _repr_html_(self) -> str:
        return html_table(type(self).__name__, self._repr_rows())

    # -- files ------------------------------------------------------------------------------------
    def record(self) -> Record:
        """The result's record and the input choice (a choice by a Python function cannot be saved)."""
        if self.choose == Choice.USER:
            raise SpecificationError("a controller that chooses its inputs with a Python function cannot be saved: "
                                     "save its result, and give the function again after loading")
        _, info, arrays = self.result.record()
        info["choose"] = self.choose.value
        return "controller", info, arrays

    @classmethod
    def from_record(cls, kind: str, info: dict, arrays: dict) -> "Controller":
        controller = ConcreteController(result_from_record(info, arrays), choose=info["choose"])
        # ConcreteController(result) gives any result's controller, so ConcreteController.load does too
        if cls not in (Controller, ConcreteController) and not isinstance(controller, cls):
            raise FileFormatError(f"this file holds a {type(controller).__name__}, not a {cls.__name__}: "
                                  "read it with symcontrol.load(path)")
        return controller


class ConcreteController(Controller):
    """The refined controller of a :class:`~symcontrol.synthesis.results.SynthesisResult`; given a
    mission's result, ``ConcreteController(result)`` gives its
    :class:`~symcontrol.control.mission.MissionController`.

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box, ControlSystem, GrowthBound, SymbolicModel, synthesize
    >>> from symcontrol.specs.spec import ReachAndStay
    >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [6]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.0]]),
    ...                                    tau=1.5)
    >>> ctrl = ConcreteController(synthesize(model, ReachAndStay(Box([3.5], [5.5]))))
    >>> ctrl(np.array([1.3])).tolist(), ctrl(np.array([4.1])).tolist(), ctrl(np.array([6.2])).tolist()
    ([1.0], [0.0], [-1.0])
    """

    def __new__(cls, result=None, *args, **kwargs):
        # One way to get a controller: ConcreteController(result), and the result decides which one.
        # Another class's instance is returned made (Python then skips this class's __init__).
        if cls is ConcreteController:
            other = Controller.registered_for(result)
            if other is not None and not issubclass(other, ConcreteController):
                return other(result, *args, **kwargs)
            cls = other or cls                # a ConcreteController of its own: Python runs its __init__
        return super().__new__(cls)

    def __init__(self, result, *, choose: "Choice | str | Callable" = "least-value") -> None:
        if not isinstance(result, SynthesisResult):
            raise ArgumentTypeError(f"ConcreteController needs the result of synthesize, got {type(result).__name__}")
        super().__init__(result, choose=choose)
        target = result.cells.target
        self._target = np.zeros(self.grid.n_cells, dtype=bool) if target is None else target
        self._table: tuple[np.ndarray, np.ndarray] | None = None

    def decide(self, x) -> Decision:
        """Pick the abstract state for the measured state ``x`` and its input.

        Raises
        ------
        ControllerDomainError
            If no winning abstract state's cell contains ``x``.
        """
        x = np.asarray(x, dtype=float)
        cells = self.result.winning_cells_containing(x)
        if cells.size == 0:
            raise ControllerDomainError(
                f"state {x.tolist()} is not in the cell of any winning abstract state"
            )
        values = self.result.value[cells]
        best = cells[np.argmin(values)]
        j = int(self.result.control[best])
        if j >= 0 and self.choose != Choice.LEAST_VALUE:
            j = self._determinize(x, int(best), j)
        u = None if j < 0 else self.model.inputs[j].copy()
        if u is not None:
            self.previous_input = u
        return Decision(int(best), int(self.result.value[best]), j, u, bool(self._target[best]))

    def decide_many(self, states) -> tuple[np.ndarray, np.ndarray]:
        """The abstract states and input indices the controller picks at each row of ``states``
        (``(N, n)``), as :meth:`decide` would from a fresh start, vectorized (for checks on many
        states and for exports): -1 / -1 where a state is not winning, input -1 at a target.
        Only for choices without memory (``least-value``, ``least-norm``)."""
        _check_memoryless(self.choose, "decide_many")
        pts = np.asarray(states, dtype=float)
        cells = self.grid.locate(pts)
        abstract = np.full(pts.shape[0], -1, dtype=np.int64)
        inputs = np.full(pts.shape[0], -1, dtype=np.int64)
        quick = cells >= 0
        winning = np.zeros(pts.shape[0], dtype=bool)
        winning[quick] = self.result.winning[cells[quick]]
        abstract[winning] = cells[winning]
        inputs[winning] = self.result.control[cells[winning]]
        for k in np.flatnonzero(cells == -2):
            try:
                decision = self.decide(pts[k])
            except ControllerDomainError:
                continue
            abstract[k], inputs[k] = decision.abstract_state, decision.input_index
        if self.choose == Choice.LEAST_NORM:   # a choice per cell, whatever the state in it
            chosen: dict[int, int] = {}
            for k in np.flatnonzero(winning & (inputs >= 0)):
                cell = int(abstract[k])
                if cell not in chosen:
                    chosen[cell] = self._determinize(pts[k], cell, int(inputs[k]))
                inputs[k] = chosen[cell]
        return abstract, inputs

    def _determinize(self, x: np.ndarray, abstract_state: int, stored: int) -> int:
        """Among the admissible inputs of ``abstract_state`` (each keeps the guarantee), the chosen one."""
        return determinize(self.choose, self.model.inputs, self.model.enabled_inputs(abstract_state),
                           lambda j: self._admissible(abstract_state, j), x, self.previous_input, stored)

    def admissible_inputs(self, abstract_state: int) -> np.ndarray:
        """All inputs that keep the winning guarantee at an abstract state (computed, not stored).

        For reach-avoid these are the inputs whose successors all have a smaller
        value; for safety and reach-and-stay, those whose successors all win with a
        value no larger than the state's (strictly smaller outside the stay sets).
        """
        offsets, entries = self.permissive_table()
        return entries[offsets[abstract_state]:offsets[abstract_state + 1]].copy()

    def permissive_table(self) -> tuple[np.ndarray, np.ndarray]:
        """Every admissible input of every cell (:func:`permissive_table`), computed once."""
        if self._table is None:
            self._table = permissive_table(self.result)
        return self._table

    def _admissible(self, abstract_state: int, j: int) -> bool:
        offsets, entries = self.permissive_table()
        row = entries[offsets[abstract_state]:offsets[abstract_state + 1]]
        return bool(np.any(row == j))


class TableController:
    """A static controller given as a table: per winning cell of ``grid``, the admissible input
    indices (SCOTS's ``StaticController``; see :mod:`symcontrol.io.scs`). No model comes with it,
    so it carries the guarantee its maker gave it, for the sampling time ``tau``.

    Parameters
    ----------
    grid
        The abstract states.
    inputs
        The abstract inputs, ``(M, m)``.
    offsets, entries
        CSR table: the admissible inputs of cell ``c`` are ``entries[offsets[c]:offsets[c + 1]]``
        (a cell with none is not winning).
    tau
        The sampling time the table was computed for (``simulate`` needs it).
    choose
        Which admissible input to apply: ``"least-value"`` means the first listed (the table
        has no values), ``"least-norm"``, ``"smooth"`` or a function, as for
        :class:`ConcreteController`.

    Notes
    -----
    The cell of a state is decided exactly (:meth:`~symcontrol.space.grid.Grid.containing_cells`);
    on a face shared by two winning cells the one of least index is used.
    """

    def __init__(self, grid, inputs, offsets, entries, *, tau: float | None = None,
                 choose: "Choice | str | Callable" = "least-value") -> None:
        self.grid = grid
        self.inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        self.offsets = np.asarray(offsets, dtype=np.int64)
        self.entries = np.asarray(entries, dtype=np.int64)
        if self.offsets.shape != (grid.n_cells + 1,) or self.offsets[0] != 0 or np.any(np.diff(self.offsets) < 0) \
                or self.offsets[-1] != self.entries.size:
            raise ArgumentTypeError(f"offsets must be a CSR offset array of {grid.n_cells + 1} non-decreasing "
                                    f"entries from 0 to len(entries) = {self.entries.size}")
        if self.entries.size and (self.entries.min() < 0 or self.entries.max() >= self.inputs.shape[0]):
            raise ArgumentTypeError(f"entries must index the {self.inputs.shape[0]} inputs")
        self.tau = None if tau is None else sampling_time(tau)
        self.choose = as_choice(choose)
        self.model = None
        self.winning = np.diff(self.offsets) > 0
        self.previous_input: np.ndarray | None = None

    def reset(self) -> None:
        self.previous_input = None

    def admissible_inputs(self, cell: int) -> np.ndarray:
        return self.entries[self.offsets[cell]:self.offsets[cell + 1]]

    def decide_many(self, states) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`ConcreteController.decide_many`: the cell and input index :meth:`decide` picks from a
        fresh start at each row of ``states`` (-1 where no winning cell holds it); choices without
        memory only."""
        _check_memoryless(self.choose, "decide_many")
        pts = np.asarray(states, dtype=float)
        cells = self.grid.locate(pts)
        abstract = np.full(pts.shape[0], -1, dtype=np.int64)
        inputs = np.full(pts.shape[0], -1, dtype=np.int64)
        for k in range(pts.shape[0]):
            if cells[k] == -1 or (cells[k] >= 0 and not self.winning[cells[k]]):
                continue
            self.reset()
            try:
                decision = self.decide(pts[k])
            except ControllerDomainError:
                continue
            abstract[k], inputs[k] = decision.abstract_state, decision.input_index
        return abstract, inputs

    def decide(self, x) -> Decision:
        x = np.asarray(x, dtype=float)
        cells = self.grid.containing_cells(x)
        cells = cells[self.winning[cells]]
        if cells.size == 0:
            raise ControllerDomainError(f"state {x.tolist()} is not in a cell of the controller's table")
        cell = int(cells.min())
        listed = self.admissible_inputs(cell)
        j = determinize(self.choose, self.inputs, listed, lambda k: True, x, self.previous_input, int(listed[0]))
        self.previous_input = self.inputs[j].copy()
        return Decision(cell, 0, j, self.inputs[j].copy(), False)

    def __call__(self, x) -> np.ndarray:
        return self.decide(x).input

    def _repr_rows(self) -> list[tuple[str, object]]:
        return [("n_states", self.grid.n_states), ("n_winning", int(self.winning.sum())),
                ("n_inputs", self.inputs.shape[0]), ("n_entries", int(self.entries.size)), ("tau", self.tau),
                ("choose", Choice(self.choose).value)]

    def __repr__(self) -> str:
        return text_repr("TableController", self._repr_rows())

    def _repr_html_(self) -> str:
        return html_table("TableController", self._repr_rows())

