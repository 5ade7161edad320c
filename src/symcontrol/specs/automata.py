"""Deterministic automata over labels: missions beyond reach-and-stay.

A mission is a deterministic automaton whose transitions are guarded by Boolean
formulas over *labels* -- names of regions of the state space ("A", "B", "W",
"obstacle"). Reading the labels of the states a run visits, the automaton
accepts

* a **finite** word when it enters an accepting state (co-safe missions:
  "visit A, then B, then W"), or
* an **infinite** word when it visits an accepting state infinitely often
  (Büchi: "patrol A and B forever").

Guards are parsed by a small recursive-descent parser (never evaluated as
Python): names, ``true``, ``false``, ``!``/``not``, ``&``/``and``, ``|``/``or``,
``->`` and parentheses. The automaton is made complete: a valuation no guard
of a state accepts leads to a rejecting sink.

On grid cells a label is three-valued: a cell lies inside the region (true),
outside it (false) or across its boundary (unknown). The automaton moves
considered at a cell are those of every valuation consistent with its truth
(:meth:`Automaton.successor_sets`): exactly the moves some state of the cell can
make, and the environment may pick any of them.

Examples
--------
>>> dfa = sequence("A", "B")
>>> dfa.run([{"A"}, set(), {"B"}])
2
>>> dfa.accepts_finite([{"A"}, set(), {"B"}]), dfa.accepts_finite([{"B"}, {"A"}])
(True, False)
>>> parse_guard("A & !(B | C)").evaluate({"A": True, "B": False, "C": False})
True
"""

from __future__ import annotations

import enum
import itertools
import re
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

import numpy as np

from symcontrol.core.errors import SpecificationError
from symcontrol.space.region import Truth

__all__ = ["Acceptance", "Guard", "parse_guard", "Automaton", "sequence", "patrol", "recurrence"]

_MAX_LABELS = 16


class Acceptance(str, enum.Enum):
    """How an automaton accepts: on finite words (co-safe) or infinitely often (Büchi)."""

    FINITE = "finite"
    BUCHI = "buchi"


# -- guards ---------------------------------------------------------------------------------------

_TOKEN = re.compile(r"\s*(?:(->)|([!~&|()])|([A-Za-z_][A-Za-z0-9_]*)|(\S))")
_KEYWORDS = {"and": "&", "or": "|", "not": "!", "true": "true", "false": "false"}


@dataclass(frozen=True)
class Guard:
    """A parsed Boolean formula over labels (an immutable tree of tuples).

    Nodes are ``("var", name)``, ``("const", bool)``, ``("not", a)``, ``("and", a, b)``,
    ``("or", a, b)``.
    """

    text: str
    tree: tuple

    @property
    def labels(self) -> frozenset[str]:
        found: set[str] = set()

        def walk(node: tuple) -> None:
            if node[0] == "var":
                found.add(node[1])
            for child in node[1:]:
                if isinstance(child, tuple):
                    walk(child)

        walk(self.tree)
        return frozenset(found)

    def evaluate(self, valuation: Mapping[str, bool]) -> bool:
        """Two-valued evaluation; a label missing from ``valuation`` is false."""
        return bool(_eval2(self.tree, valuation))

    def __str__(self) -> str:
        return self.text


def parse_guard(text: str) -> Guard:
    """Parse a guard such as ``"A & !obstacle"``; a clear error, naming the position, otherwise.

    Only names, ``true``, ``false``, ``! ~ not``, ``& and``, ``| or``, ``->`` and
    parentheses are accepted: anything else (calls, attributes, numbers,
    operators of Python) is a :class:`~symcontrol.core.errors.SpecificationError`.
    """
    if not isinstance(text, str):
        raise SpecificationError(f"a guard must be a string such as 'A & !B', got {text!r}")
    return Guard(text, FormulaParser(text, "guard").parse())


class FormulaParser:
    """Tokenizer and recursive descent for Boolean formulas over labels (never Python's ``eval``).

    Precedence: implication < or < and < :meth:`operand` < prefix operators < atom.
    Subclasses add operators: :attr:`OPERATORS` are the names read as operators (the
    temporal ones of :mod:`symcontrol.specs.ltl`), :attr:`PREFIX` the prefix operators and
    the node each makes, and :meth:`operand` a binary operator above ``and``.
    """

    OPERATORS: frozenset = frozenset()
    PREFIX = {"!": "not"}

    #: Letters of prefix operators that may be written together (``GF``); none in guards.
    PREFIX_RUNS: frozenset = frozenset()

    def __init__(self, text: str, what: str) -> None:
        self.text, self.what, self.index = text, what, 0
        self.tokens = self._tokenize()

    def parse(self) -> tuple:
        tree = self.implication()
        if self.index != len(self.tokens):
            kind, value, start = self.tokens[self.index]
            self.fail(f"unexpected {value!r} at position {start}")
        return tree

    def fail(self, message: str):
        raise SpecificationError(f"{self.what} {self.text!r}: {message}")

    def _tokenize(self) -> list[tuple]:
        tokens: list[tuple] = []
        position = 0
        while position < len(self.text):
            match = _TOKEN.match(self.text, position)
            if match is None:  # only trailing whitespace is left
                break
            arrow, symbol, name, other = match.groups()
            start = match.start(match.lastindex)
            if other is not None:
                self.fail(f"unexpected character {other!r} at position {start}")
            if arrow:
                tokens.append(("op", "->", start))
            elif symbol:
                tokens.append(("op", "!" if symbol == "~" else symbol, start))
            elif name in self.OPERATORS:
                tokens.append(("op", name, start))
            elif len(name) > 1 and set(name) <= self.PREFIX_RUNS:
                # "GF", "FG", "XX": a run of prefix operators written together, as Spot reads it
                tokens.extend(("op", letter, start + k) for k, letter in enumerate(name))
            elif _KEYWORDS.get(name.lower()) in ("true", "false"):
                tokens.append(("const", name.lower() == "true", start))
            elif name.lower() in _KEYWORDS:
                tokens.append(("op", _KEYWORDS[name.lower()], start))
            elif name.startswith("__"):
                self.fail(f"the name {name!r} at position {start} is not a label")
            else:
                tokens.append(("var", name, start))
            position = match.end()
        return tokens

    def _peek(self, value: str) -> bool:
        return self.index < len(self.tokens) and self.tokens[self.index][:2] == ("op", value)

    def implication(self) -> tuple:
        left = self.disjunction()
        if self._peek("->"):
            self.index += 1
            right = self.implication()
            return ("or", ("not", left), right)
        return left

    def disjunction(self) -> tuple:
        node = self.conjunction()
        while self._peek("|"):
            self.index += 1
            node = ("or", node, self.conjunction())
        return node

    def conjunction(self) -> tuple:
        node = self.operand()
        while self._peek("&"):
            self.index += 1
            node = ("and", node, self.operand())
        return node

    def operand(self) -> tuple:
        return self.prefixed()

    def prefixed(self) -> tuple:
        for op, node in self.PREFIX.items():
            if self._peek(op):
                self.index += 1
                return (node, self.prefixed())
        return self.atom()

    def atom(self) -> tuple:
        if self.index >= len(self.tokens):
            self.fail("ends where a label or '(' is expected")
        kind, value, start = self.tokens[self.index]
        self.index += 1
        if kind == "var":
            return ("var", value)
        if kind == "const":
            return ("const", value)
        if value == "(":
            node = self.implication()
            if not self._peek(")"):
                self.fail(f"'(' at position {start} is not closed")
            self.index += 1
            return node
        self.fail(f"unexpected {value!r} at position {start}")


def _eval2(node: tuple, valuation: Mapping[str, bool]) -> bool:
    kind = node[0]
    if kind == "var":
        return bool(valuation.get(node[1], False))
    if kind == "const":
        return node[1]
    if kind == "not":
        return not _eval2(node[1], valuation)
    if kind == "and":
        return _eval2(node[1], valuation) and _eval2(node[2], valuation)
    return _eval2(node[1], valuation) or _eval2(node[2], valuation)


# -- automata --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Automaton:
    """A deterministic automaton with guarded transitions over labels.

    Parameters
    ----------
    states
        State names, in order (their indices are the automaton states of results).
    initial
        The initial state.
    transitions
        ``(source, guard, target)`` triples; a guard is a string such as
        ``"A & !obstacle"`` (parsed by :func:`parse_guard`, never evaluated as Python).
    accepting
        The accepting states.
    acceptance
        :class:`Acceptance`: ``"finite"`` (co-safe: accept on entering an accepting
        state) or ``"buchi"`` (accept when accepting states are visited infinitely often).

    Determinism is checked on every valuation of the labels: two guards of one
    state may not hold together. A valuation no guard of a state accepts goes to a
    rejecting sink (added as the last state, named ``"reject"``, when needed).
    """

    states: tuple[str, ...]
    initial: str
    transitions: tuple[tuple[str, Guard, str], ...]
    accepting: frozenset[str]
    acceptance: Acceptance = Acceptance.FINITE
    labels: tuple[str, ...] = field(default=(), compare=False)

    def __init__(self, states: Sequence[str], initial: str,
                 transitions: Iterable[tuple[str, str | Guard, str]], accepting: Iterable[str],
                 acceptance: Acceptance | str = Acceptance.FINITE) -> None:
        states_t = tuple(str(s) for s in states)
        if len(set(states_t)) != len(states_t) or not states_t:
            raise SpecificationError(f"automaton states must be distinct names, at least one, got {list(states)!r}")
        try:
            acceptance = Acceptance(acceptance)
        except ValueError:
            raise SpecificationError(f"acceptance must be 'finite' or 'buchi', got {acceptance!r}") from None
        if initial not in states_t:
            raise SpecificationError(f"the initial state {initial!r} is not among the states {list(states_t)}")
        accepting_f = frozenset(accepting)
        for q in accepting_f:
            if q not in states_t:
                raise SpecificationError(f"the accepting state {q!r} is not among the states {list(states_t)}")
        edges = []
        for edge in transitions:
            try:
                source, guard, target = edge
            except (TypeError, ValueError):
                raise SpecificationError(f"a transition is (source, guard, target), got {edge!r}") from None
            for name, q in (("source", source), ("target", target)):
                if q not in states_t:
                    raise SpecificationError(f"transition {edge!r}: the {name} {q!r} is not a state")
            edges.append((source, guard if isinstance(guard, Guard) else parse_guard(guard), target))
        labels = sorted(set().union(*(g.labels for _, g, _ in edges)) if edges else set())
        if len(labels) > _MAX_LABELS:
            raise SpecificationError(f"at most {_MAX_LABELS} labels are supported, got {len(labels)}: {labels}")
        needs_sink = False
        for source in states_t:
            for values in itertools.product((False, True), repeat=len(labels)):
                valuation = dict(zip(labels, values))
                taken = [t for s, g, t in edges if s == source and g.evaluate(valuation)]
                if len(set(taken)) > 1:
                    true = sorted(k for k, v in valuation.items() if v)
                    raise SpecificationError(
                        f"the automaton is not deterministic: from {source!r} with labels {true} "
                        f"it may go to {sorted(set(taken))}"
                    )
                needs_sink |= not taken
        if needs_sink:
            sink = "reject"
            while sink in states_t:
                sink += "_"
            states_t = states_t + (sink,)
            edges.append((sink, parse_guard("true"), sink))
            # the missing valuations of every state go to the sink
            for source in states_t[:-1]:
                guards = [g for s, g, _ in edges if s == source]
                if guards:
                    tree = ("not", _disjunction([g.tree for g in guards]))
                    edges.append((source, Guard(f"not ({' | '.join(g.text for g in guards)})", tree), sink))
                else:
                    edges.append((source, parse_guard("true"), sink))
        object.__setattr__(self, "states", states_t)
        object.__setattr__(self, "initial", initial)
        object.__setattr__(self, "transitions", tuple(edges))
        object.__setattr__(self, "accepting", accepting_f)
        object.__setattr__(self, "acceptance", acceptance)
        object.__setattr__(self, "labels", tuple(labels))

    @property
    def n_states(self) -> int:
        return len(self.states)

    def record(self) -> dict:
        """The automaton as JSON-ready data (guards as their text)."""
        return {"states": list(self.states), "initial": self.initial,
                "transitions": [[s, str(g), t] for s, g, t in self.transitions],
                "accepting": sorted(self.accepting), "acceptance": self.acceptance.value}

    @classmethod
    def from_record(cls, data: dict) -> "Automaton":
        return cls(data["states"], data["initial"], [tuple(e) for e in data["transitions"]], data["accepting"],
                   data["acceptance"])

    def index(self, state: str) -> int:
        return self.states.index(state)

    @property
    def accepting_mask(self) -> np.ndarray:
        return np.array([q in self.accepting for q in self.states], dtype=bool)

    def step(self, state: int, labels: Iterable[str]) -> int:
        """The successor of automaton state ``state`` (an index) on reading the set ``labels``."""
        present = set(labels)
        valuation = {name: name in present for name in self.labels}
        source = self.states[state]
        for s, g, t in self.transitions:
            if s == source and g.evaluate(valuation):
                return self.states.index(t)
        raise AssertionError("the automaton is complete by construction")

    def run(self, word: Iterable[Iterable[str]], start: int | None = None) -> int:
        """The state after reading ``word`` (a sequence of label sets) from the initial state."""
        q = self.index(self.initial) if start is None else start
        for letter in word:
            q = self.step(q, letter)
        return q

    def accepts_finite(self, word: Sequence[Iterable[str]]) -> bool:
        """Whether some prefix of ``word`` (the empty one included) enters an accepting state."""
        q = self.index(self.initial)
        if self.states[q] in self.accepting:
            return True
        for letter in word:
            q = self.step(q, letter)
            if self.states[q] in self.accepting:
                return True
        return False

    def successor_sets(self, truth: Mapping[str, np.ndarray]) -> np.ndarray:
        """Per automaton state q and cell, the bit set of the automaton states a move may reach.

        ``truth`` maps each label to an int8 array over cells of
        :class:`~symcontrol.space.region.Truth` values (a label on a cell across its region's
        border may be read either way). Returns an ``(n_states, n_cells)`` array of uint64 bit masks: bit
        ``q'`` is set when some valuation of the labels consistent with the cell's
        truth moves ``q -> q'``. Exact: the valuations are enumerated, once per
        distinct truth pattern among the cells.
        """
        if self.n_states > 64:
            raise SpecificationError(f"at most 64 automaton states are supported, got {self.n_states}")
        missing = [name for name in self.labels if name not in truth]
        if missing:
            raise SpecificationError(f"the automaton reads labels {missing} that no region defines")
        n_cells = len(next(iter(truth.values()))) if truth else 1
        if not self.labels:
            patterns, which = np.zeros((1, 0), dtype=np.int8), np.zeros(n_cells, dtype=np.int64)
        else:
            table = np.stack([np.asarray(truth[name], dtype=np.int8).reshape(-1) for name in self.labels], axis=1)
            patterns, which = np.unique(table, axis=0, return_inverse=True)
        per_pattern = np.zeros((self.n_states, len(patterns)), dtype=np.uint64)
        for p, pattern in enumerate(patterns):
            choices = [[False, True] if t == Truth.BORDER else [t == Truth.INSIDE] for t in pattern]
            for values in itertools.product(*choices):
                present = [name for name, v in zip(self.labels, values) if v]
                for q in range(self.n_states):
                    per_pattern[q, p] |= np.uint64(1) << np.uint64(self.step(q, present))
        return per_pattern[:, np.asarray(which).reshape(-1)]


def _disjunction(trees: list[tuple]) -> tuple:
    node = trees[0]
    for tree in trees[1:]:
        node = ("or", node, tree)
    return node


def _conj(names: Sequence[str]) -> str:
    return " & ".join(names) if names else "true"


# -- patterns -----------------------------------------------------------------------------------

def sequence(*labels: str, avoid: str | None = None) -> Automaton:
    """Visit ``labels[0]``, then ``labels[1]``, ... in order (co-safe), optionally never touching ``avoid``.

    A letter holding several of the next labels advances past all of them, as the
    formula ``F(A1 & F(A2 & ...))`` reads it (``F`` includes the present).
    """
    if not labels:
        raise SpecificationError("sequence needs at least one label")
    k = len(labels)
    states = [f"visited {i}" for i in range(k + 1)]
    edges = []
    bad = f" & !{avoid}" if avoid else ""
    for i in range(k):
        # from i, the letter advances to the furthest j with labels[i:j] all present
        for j in range(i, k + 1):
            present = list(labels[i:j])
            absent = [f"!{labels[j]}"] if j < k else []
            edges.append((states[i], f"{_conj(present + absent)}{bad}", states[j]))
    edges.append((states[k], "true", states[k]))
    return Automaton(states, states[0], edges, [states[k]], Acceptance.FINITE)


def patrol(*labels: str, avoid: str | None = None) -> Automaton:
    """Visit every one of ``labels`` infinitely often (generalized Büchi, by a round counter).

    States ``waiting i`` wait for ``labels[i]``; finishing a round enters
    ``round done`` (accepting), which then waits for ``labels[0]`` again.
    """
    if not labels:
        raise SpecificationError("patrol needs at least one label")
    k = len(labels)
    waiting = [f"waiting {i}" for i in range(k)]
    done = "round done"
    bad = f" & !{avoid}" if avoid else ""
    edges = []
    for source, start in [(waiting[i], i) for i in range(k)] + [(done, 0)]:
        for j in range(start, k + 1):
            present = list(labels[start:j])
            absent = [f"!{labels[j]}"] if j < k else []
            target = done if j == k else waiting[j]
            edges.append((source, f"{_conj(present + absent)}{bad}", target))
    return Automaton(waiting + [done], waiting[0], edges, [done], Acceptance.BUCHI)


def recurrence(label: str, avoid: str | None = None) -> Automaton:
    """Always eventually ``label`` (``GF label``): a deterministic Büchi automaton of two states."""
    return patrol(label, avoid=avoid)
