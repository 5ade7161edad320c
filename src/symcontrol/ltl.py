"""LTL over finite words (LTLf) to deterministic automata, by formula progression.

A mission written as a formula -- ``"F (A & F (B & F W)) & G !O"`` -- becomes a
deterministic automaton with finite acceptance (:class:`~symcontrol.automata.Automaton`):
a run is accepted once the word read so far satisfies the formula. Syntax:

* labels (names), ``true``, ``false``;
* ``!``/``not``, ``&``/``and``, ``|``/``or``, ``->``, parentheses;
* ``X`` (strong next), ``F`` (eventually), ``G`` (always), ``U`` (until).

The text is parsed by a recursive-descent parser (never evaluated as Python).
The translation is progression (Bacchus and Kabanza): after reading a letter
``s`` the formula still to satisfy is ``prog(phi, s)``, with ``prog(F p) = prog(p)
| F p``, ``prog(p U q) = prog(q) | (prog(p) & p U q)``, ``prog(G p) = prog(p) & G p``
and ``prog(X p) = p``; a state accepts when its formula holds on the empty rest of
the word (``G`` does, ``X``, ``F``, ``U`` and labels do not). Conjunctions and
disjunctions are kept as sets (associativity, commutativity, idempotence), which
makes the reachable formulas finitely many; the automaton is then minimized
(Moore's partition refinement). Four chained eventualities take milliseconds.

For a syntactically co-safe formula (negations only on labels, no ``G``) a word
accepted here is a good prefix: every continuation satisfies the formula, so the
mission is met when the automaton accepts. ``G`` is accepted as LTLf reads it
(the property holds up to the end of the word); for missions "always avoid O",
give ``O`` as the mission's obstacles instead.

Examples
--------
>>> dfa = ltlf_automaton("F (A & F B)")
>>> dfa.n_states, dfa.accepts_finite([{"A"}, set(), {"B"}]), dfa.accepts_finite([{"B"}, {"A"}])
(3, True, False)
"""

from __future__ import annotations

import itertools
from typing import Iterable

from .automata import Acceptance, Automaton, FormulaParser
from .errors import SpecificationError

__all__ = ["parse_ltl", "ltlf_automaton"]

TRUE = ("const", True)
FALSE = ("const", False)

#: Most labels a formula may read (the translation enumerates their valuations).
MAX_LABELS = 10


def parse_ltl(text: str) -> tuple:
    """Parse an LTLf formula into a tree of tuples; a clear error naming the position otherwise."""
    if not isinstance(text, str):
        raise SpecificationError(f"an LTL formula must be a string such as 'F (A & F B)', got {text!r}")
    return _LtlParser(text, "formula").parse()


class _LtlParser(FormulaParser):
    """The guard grammar plus ``X``, ``F``, ``G`` (prefix) and ``U`` (right-associative, above ``&``)."""

    OPERATORS = frozenset({"X", "F", "G", "U"})
    PREFIX = {"!": "not", "X": "X", "F": "F", "G": "G"}

    def operand(self) -> tuple:
        left = self.prefixed()
        if self._peek("U"):
            self.index += 1
            return ("U", left, self.operand())
        return left


# -- normal form: negations pushed to labels, & and | as frozensets ---------------------------------

def _nnf(node, negate: bool = False):
    kind = node[0]
    if kind == "const":
        return ("const", node[1] != negate)
    if kind == "var":
        return ("nvar", node[1]) if negate else node
    if kind == "not":
        return _nnf(node[1], not negate)
    if kind in ("and", "or"):
        flipped = {"and": "or", "or": "and"}[kind] if negate else kind
        return _junction(flipped, [_nnf(node[1], negate), _nnf(node[2], negate)])
    if kind == "X":
        # !X p = end of word | X !p ("weak next" of the negation)
        return ("WX", _nnf(node[1], True)) if negate else ("X", _nnf(node[1]))
    if kind == "F":
        return ("G", _nnf(node[1], True)) if negate else ("F", _nnf(node[1]))
    if kind == "G":
        return ("F", _nnf(node[1], True)) if negate else ("G", _nnf(node[1]))
    if kind == "U":
        if not negate:
            return ("U", _nnf(node[1]), _nnf(node[2]))
        # !(p U q) = (!q) R (!p)  (release)
        return ("R", _nnf(node[2], True), _nnf(node[1], True))
    raise AssertionError(kind)


def _junction(kind: str, parts):
    unit, zero = (TRUE, FALSE) if kind == "and" else (FALSE, TRUE)
    items = set()
    for part in parts:
        if part == zero:
            return zero
        if part == unit:
            continue
        if part[0] == kind:
            items |= part[1]
        else:
            items.add(part)
    if not items:
        return unit
    if len(items) == 1:
        return next(iter(items))
    return (kind, frozenset(items))


def _progress(node, letter: frozenset):
    kind = node[0]
    if kind == "const":
        return node
    if kind == "var":
        return TRUE if node[1] in letter else FALSE
    if kind == "nvar":
        return FALSE if node[1] in letter else TRUE
    if kind in ("and", "or"):
        return _junction(kind, [_progress(p, letter) for p in node[1]])
    if kind == "X":
        return _ensure_next(node[1])
    if kind == "WX":
        return node[1]
    if kind == "F":
        return _junction("or", [_progress(node[1], letter), node])
    if kind == "G":
        return _junction("and", [_progress(node[1], letter), node])
    if kind == "U":
        return _junction("or", [_progress(node[2], letter), _junction("and", [_progress(node[1], letter), node])])
    if kind == "R":
        return _junction("and", [_progress(node[2], letter), _junction("or", [_progress(node[1], letter), node])])
    raise AssertionError(kind)


def _ensure_next(node):
    """After ``X p`` is read, ``p`` must hold on a nonempty rest: ``p`` itself where it cannot hold
    on the empty word anyway, else ``p & F true`` (strong next: a next position must exist)."""
    if _accepts_empty(node):
        return _junction("and", [node, ("F", TRUE)])
    return node


def _accepts_empty(node) -> bool:
    """Whether ``node`` holds on the empty rest of a word (the end of the run)."""
    kind = node[0]
    if kind == "const":
        return node[1]
    if kind in ("var", "nvar", "X", "F", "U"):
        return False
    if kind in ("WX", "G", "R"):
        return True
    if kind == "and":
        return all(_accepts_empty(p) for p in node[1])
    return any(_accepts_empty(p) for p in node[1])


def _labels(node, out: set) -> set:
    if node[0] in ("var", "nvar"):
        out.add(node[1])
    for child in node[1:]:
        if isinstance(child, tuple):
            _labels(child, out)
        elif isinstance(child, frozenset):
            for part in child:
                _labels(part, out)
    return out


def ltlf_automaton(text: str, *, labels: Iterable[str] | None = None) -> Automaton:
    """The minimal deterministic automaton with finite acceptance of an LTLf formula.

    ``labels`` adds labels the formula does not mention (they do not change the language).
    """
    tree = _nnf(parse_ltl(text))
    names = sorted(_labels(tree, set()) | set(labels or ()))
    if len(names) > MAX_LABELS:
        raise SpecificationError(f"formula {text!r} reads {len(names)} labels; at most {MAX_LABELS} are supported")
    letters = [frozenset(n for n, v in zip(names, values) if v)
               for values in itertools.product((False, True), repeat=len(names))]
    states = [tree]
    index = {tree: 0}
    delta = []
    i = 0
    while i < len(states):
        row = []
        for letter in letters:
            nxt = _progress(states[i], letter)
            if nxt not in index:
                index[nxt] = len(states)
                states.append(nxt)
            row.append(index[nxt])
        delta.append(row)
        i += 1
    accepting = [_accepts_empty(s) for s in states]
    blocks = _minimize(delta, accepting)
    n_blocks = max(blocks) + 1
    names_of = [f"s{b}" for b in range(n_blocks)]
    edges = []
    seen = set()
    for s, row in enumerate(delta):
        if blocks[s] in seen:
            continue
        seen.add(blocks[s])
        by_target: dict[int, list[str]] = {}
        for letter, t in zip(letters, row):
            literal = " & ".join(n if n in letter else f"!{n}" for n in names) or "true"
            by_target.setdefault(blocks[t], []).append(f"({literal})")
        for target, parts in by_target.items():
            edges.append((names_of[blocks[s]], " | ".join(parts), names_of[target]))
    accepting_names = sorted({names_of[blocks[s]] for s in range(len(states)) if accepting[s]})
    return Automaton(names_of, names_of[blocks[0]], edges, accepting_names, Acceptance.FINITE)


def _minimize(delta: list[list[int]], accepting: list[bool]) -> list[int]:
    """Moore's partition refinement: the block of each state, block 0 holding the initial state."""
    block = [int(a) for a in accepting]
    while True:
        signature = [(block[s], tuple(block[t] for t in delta[s])) for s in range(len(delta))]
        renumber: dict = {}
        new = []
        for s in range(len(delta)):       # numbered in order of first appearance: state 0 gets block 0
            new.append(renumber.setdefault(signature[s], len(renumber)))
        if len(renumber) == len(set(block)):
            return new
        block = new
