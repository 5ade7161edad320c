"""LTL over finite words (LTLf) to deterministic automata, by formula progression.

A mission written as a formula -- ``"F (A & F (B & F W)) & G !O"`` -- becomes a
deterministic automaton with finite acceptance (:class:`~symcontrol.specs.automata.Automaton`):
a run is accepted once the word read so far satisfies the formula. Syntax:

* labels (names), ``true``, ``false``;
* ``!``/``not``, ``&``/``and``, ``|``/``or``, ``->``, parentheses;
* ``X`` (strong next), ``F`` (eventually), ``G`` (always), ``U`` (until).

The text is parsed by a recursive-descent parser (never evaluated as Python).
The translation is progression (Bacchus and Kabanza): after reading a letter
``s`` the formula still to satisfy is ``prog(phi, s)``, with ``prog(F p) = prog(p)
| F p``, ``prog(p U q) = prog(q) | (prog(p) & p U q)``, ``prog(G p) = prog(p) & G p``
``prog(X p) = p`` and, for the weak next ``!X !p``, ``prog = p | G false`` (``p``, or
the word has ended); a state accepts when its formula holds on the empty rest of the
word (``G`` does, ``X``, ``F``, ``U`` and labels do not). Conjunctions and
disjunctions are kept as sets (associativity, commutativity, idempotence), which
makes the reachable formulas finitely many; the automaton is then minimized
(Moore's partition refinement). Four chained eventualities take milliseconds.

For a syntactically co-safe formula (negations only on labels, no ``G``) a word
accepted here is a good prefix: every continuation satisfies the formula, so the
mission is met when the automaton accepts. ``G`` is accepted as LTLf reads it
(the property holds up to the end of the word); for missions "always avoid O",
give ``O`` as the mission's obstacles instead.

On infinite words, :func:`ltl_buchi_automaton` translates recurrence formulas
(``G F A & G (B -> F C) & G !O``, conjoined with co-safe formulas) to deterministic
Büchi automata.

Examples
--------
>>> dfa = ltlf_automaton("F (A & F B)")
>>> dfa.n_states, dfa.accepts_finite([{"A"}, set(), {"B"}]), dfa.accepts_finite([{"B"}, {"A"}])
(3, True, False)
"""

from __future__ import annotations

import itertools
from typing import Callable, Iterable

from symcontrol.specs.automata import Acceptance, Automaton, FormulaParser
from symcontrol.core.errors import SpecificationError

__all__ = ["parse_ltl", "ltlf_automaton", "ltl_buchi_automaton"]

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
    PREFIX_RUNS = frozenset({"X", "F", "G"})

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
        # weak next: p holds next, or there is no next position (G false holds on the empty rest only)
        return _junction("or", [node[1], ("G", FALSE)])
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


def _alphabet(tree, labels: Iterable[str] | None, text: str) -> tuple[list[str], list[frozenset]]:
    """The label names a translation reads and every letter (set of present labels) over them."""
    names = sorted(_labels(tree, set()) | set(labels or ()))
    if len(names) > MAX_LABELS:
        raise SpecificationError(f"formula {text!r} reads {len(names)} labels; at most {MAX_LABELS} are supported")
    letters = [frozenset(n for n, v in zip(names, values) if v)
               for values in itertools.product((False, True), repeat=len(names))]
    return names, letters


def _explore(start, successor: Callable, n_letters: int) -> tuple[list, list[list[int]]]:
    """The states reachable from ``start`` and their successor table ``delta[state][letter]``."""
    states = [start]
    index = {start: 0}
    delta = []
    i = 0
    while i < len(states):
        row = []
        for letter in range(n_letters):
            nxt = successor(states[i], letter)
            if nxt not in index:
                index[nxt] = len(states)
                states.append(nxt)
            row.append(index[nxt])
        delta.append(row)
        i += 1
    return states, delta


def ltlf_automaton(text: str, *, labels: Iterable[str] | None = None) -> Automaton:
    """The minimal deterministic automaton with finite acceptance of an LTLf formula.

    ``labels`` adds labels the formula does not mention (they do not change the language).
    """
    tree = _nnf(parse_ltl(text))
    names, letters = _alphabet(tree, labels, text)
    states, delta = _explore(tree, lambda node, letter: _progress(node, letters[letter]), len(letters))
    accepting = [_accepts_empty(s) for s in states]
    return _quotient_automaton(delta, accepting, names, letters, Acceptance.FINITE)


def _quotient_automaton(delta: list[list[int]], accepting: list[bool], names: list[str],
                        letters: list[frozenset], acceptance: Acceptance,
                        live: list[bool] | None = None) -> Automaton:
    """The automaton of ``delta`` with its states merged by Moore's partition refinement.

    The quotient is by a bisimulation that keeps whether a state accepts, so a run and its
    image see the same sequence of accepting states: it accepts the same words under
    finite and under Büchi acceptance alike (minimal for the former only). States marked
    not ``live`` accept no word; they are made rejecting and merged into one sink.
    """
    if live is not None:
        accepting = [a and alive for a, alive in zip(accepting, live)]
    blocks = _minimize(delta, list(zip(accepting, live or accepting)))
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
    accepting_names = sorted({names_of[blocks[s]] for s in range(len(delta)) if accepting[s]})
    return Automaton(names_of, names_of[blocks[0]], edges, accepting_names, acceptance)


def _minimize(delta: list[list[int]], labels: list) -> list[int]:
    """Moore's partition refinement from the partition by ``labels``: the block of each state,
    block 0 holding the initial state."""
    first: dict = {}
    block = [first.setdefault(label, len(first)) for label in labels]
    while True:
        signature = [(block[s], tuple(block[t] for t in delta[s])) for s in range(len(delta))]
        renumber: dict = {}
        new = []
        for s in range(len(delta)):       # numbered in order of first appearance: state 0 gets block 0
            new.append(renumber.setdefault(signature[s], len(renumber)))
        if len(renumber) == len(set(block)):
            return new
        block = new


# -- infinite words: recurrence formulas to deterministic Büchi automata ---------------------------

_FRAGMENT = ("the fragment translated to deterministic Büchi automata is a conjunction of 'G F p' "
             "(recurrence), 'G (p -> F q)' (response) and 'G p' (invariant), p and q propositional, "
             "with syntactically co-safe formulas (negations on labels only; X, F, U, no G)")


def _is_propositional(node) -> bool:
    kind = node[0]
    if kind in ("and", "or"):
        return all(_is_propositional(p) for p in node[1])
    return kind in ("const", "var", "nvar")


def _is_cosafe(node) -> bool:
    kind = node[0]
    if kind in ("and", "or"):
        return all(_is_cosafe(p) for p in node[1])
    if kind in ("X", "WX", "F"):
        return _is_cosafe(node[1])
    if kind == "U":
        return _is_cosafe(node[1]) and _is_cosafe(node[2])
    return kind in ("const", "var", "nvar")


def _strong_next(node):
    """``node`` with every weak next made strong: on infinite words a next position always exists."""
    kind = node[0]
    if kind in ("and", "or"):
        return _junction(kind, [_strong_next(p) for p in node[1]])
    if kind in ("X", "WX", "F", "G"):
        return ("X" if kind == "WX" else kind, _strong_next(node[1]))
    if kind in ("U", "R"):
        return (kind, _strong_next(node[1]), _strong_next(node[2]))
    return node


def _has_persistence(node, eventually: bool = False) -> bool:
    """Whether an ``always`` (``G``, ``R``) is nested in an ``eventually`` (``F``, right of ``U``)."""
    kind = node[0]
    if kind in ("G", "R") and eventually:
        return True
    if kind in ("and", "or"):
        return any(_has_persistence(p, eventually) for p in node[1])
    if kind == "F":
        return _has_persistence(node[1], True)
    if kind == "U":
        return _has_persistence(node[1], eventually) or _has_persistence(node[2], True)
    if kind == "R":
        return _has_persistence(node[1], eventually) or _has_persistence(node[2], eventually)
    return any(_has_persistence(c, eventually) for c in node[1:] if isinstance(c, tuple))


def _recurrence_parts(tree, text: str) -> tuple[list, list, list]:
    """Split a formula of the fragment into invariants ``p`` (``G p``), responses ``(quiet, goal)``
    (``G (quiet | F goal)``; ``G F goal`` has ``quiet`` false) and co-safe conjuncts."""
    if _has_persistence(tree):
        raise SpecificationError(
            f"formula {text!r} asks for persistence ('F G p', eventually always p), which no "
            f"deterministic Büchi automaton recognizes in general; give it as a ReachAndStay "
            f"specification (reach the set where p holds and stay there); {_FRAGMENT}")
    invariants: list = []
    responses: list = []
    cosafe: list = []

    def outside():
        raise SpecificationError(f"formula {text!r} is outside the supported fragment: {_FRAGMENT}")

    def always(body) -> None:
        if _is_propositional(body):
            invariants.append(body)
        elif body[0] == "and":          # G (a & b) = G a & G b
            for part in sorted(body[1], key=_canonical):
                always(part)
        elif body[0] == "G":            # G G a = G a
            always(body[1])
        elif body[0] in ("F", "or"):
            parts = [body] if body[0] == "F" else list(body[1])
            quiet = [p for p in parts if _is_propositional(p)]
            goals = [_eventual_goal(p) for p in parts if not _is_propositional(p)]
            if not goals or any(g is None for g in goals):
                outside()
            responses.append((_junction("or", quiet), _junction("or", goals)))
        else:
            outside()

    # in a fixed order, so one formula always gives the same automaton (sets iterate by hash)
    for part in sorted(tree[1], key=_canonical) if tree[0] == "and" else [tree]:
        if _is_cosafe(part):
            cosafe.append(part)
        elif part[0] == "G":
            always(part[1])
        else:
            outside()
    return invariants, responses, cosafe


def _canonical(node) -> str:
    """A text of ``node`` that does not depend on the iteration order of its sets."""
    if node[0] in ("and", "or"):
        return f"{node[0]}({', '.join(sorted(_canonical(p) for p in node[1]))})"
    return f"{node[0]}({', '.join(_canonical(c) if isinstance(c, tuple) else repr(c) for c in node[1:])})"


def _eventual_goal(node):
    """``q`` where ``node`` is ``F q`` (or ``F F q``) with ``q`` propositional; None otherwise."""
    while node[0] == "F":
        node = node[1]
        if _is_propositional(node):
            return node
    return None


def _holds_now(node, letter: frozenset) -> bool:
    """A propositional formula on one letter."""
    return _progress(node, letter) == TRUE


def ltl_buchi_automaton(text: str, *, labels: Iterable[str] | None = None) -> Automaton:
    """A deterministic Büchi automaton of a recurrence formula on infinite words.

    Supported is a conjunction of

    * ``G F p`` (recurrence) and ``G (p -> F q)`` (response), p and q propositional:
      each is a Büchi condition, "its last obligation is met" infinitely often
      (a response remembers whether a trigger ``p`` awaits its ``q``);
    * ``G p`` (invariant): a letter that breaks ``p`` leads to a rejecting sink;
    * syntactically co-safe formulas (negations on labels only; ``X``, ``F``, ``U``),
      such as ``F (A & F B)``: their minimal LTLf automaton accepts exactly the good
      prefixes, and the product accepts only once it has.

    The conditions are degeneralized by a round counter, as :func:`~symcontrol.specs.automata.patrol`
    does: the counter passes condition ``i`` when a letter meets it, and a finished
    round is the accepting state. States from which no accepting cycle is reachable are
    merged into one rejecting sink, and bisimilar states are merged (a quotient that
    keeps the language; deterministic Büchi automata have no Moore-style minimization,
    so the result is small but not always minimal).

    Parameters
    ----------
    text
        The formula, in the syntax of :func:`ltlf_automaton`, read on infinite words.
    labels
        Labels the formula does not mention (they do not change the language).

    Returns
    -------
    Automaton
        Complete and deterministic, with ``acceptance`` :attr:`Acceptance.BUCHI`.

    Raises
    ------
    SpecificationError
        The text is not a formula, or the formula lies outside the fragment; ``F G p``
        (persistence) is refused with a pointer to :class:`~symcontrol.specs.spec.ReachAndStay`.

    Examples
    --------
    >>> dba = ltl_buchi_automaton("G F A & G F B & G !O")
    >>> dba.acceptance.value, dba.n_states
    ('buchi', 4)
    >>> round_done, touched_o = dba.run([{"B"}, {"A"}, {"B"}]), dba.run([{"A"}, {"B", "O"}])
    >>> dba.states[round_done] in dba.accepting, dba.run([{"A", "B"}] * 5, start=touched_o) == touched_o
    (True, True)
    >>> ltl_buchi_automaton("G (request -> F grant)").n_states
    2
    """
    tree = _nnf(parse_ltl(text))
    invariants, responses, cosafe = _recurrence_parts(tree, text)
    names, letters = _alphabet(tree, labels, text)
    goal = _strong_next(_junction("and", cosafe))
    goal_states, goal_delta = _explore(goal, lambda node, letter: _progress(node, letters[letter]), len(letters))
    goal_met = [_accepts_empty(s) for s in goal_states]   # closed under successors: co-safe is monotone
    safe = [all(_holds_now(p, letter) for p in invariants) for letter in letters]
    quiet = [[_holds_now(q, letter) for letter in letters] for q, _ in responses]
    answered = [[_holds_now(g, letter) for letter in letters] for _, g in responses]
    triggered = [q != FALSE for q, _ in responses]     # "G F q" needs no memory of a trigger
    k = len(responses)

    def successor(state, letter: int):
        # a state is (co-safe state, waiting flag per response, conditions passed this round)
        if state is None or not safe[letter]:
            return None
        dfa, waiting, passed = state
        met = [answered[i][letter] or (quiet[i][letter] and not waiting[i]) for i in range(k)]
        passed = 0 if passed == k else passed
        while passed < k and met[passed]:
            passed += 1
        waiting = tuple(triggered[i] and not met[i] for i in range(k))
        return goal_delta[dfa][letter], waiting, passed

    # starting with a finished round changes nothing but the initial state's label, which no
    # Büchi condition reads (the successors are those of round 0) -- and it saves a state
    states, delta = _explore((0, (False,) * k, k), successor, len(letters))
    accepting = [s is not None and s[2] == k and goal_met[s[0]] for s in states]
    return _quotient_automaton(delta, accepting, names, letters, Acceptance.BUCHI,
                               live=_live_states(delta, accepting))


def _live_states(delta: list[list[int]], accepting: list[bool]) -> list[bool]:
    """The states from which some run visits an accepting state infinitely often (reaches an
    accepting state that lies on a cycle); the others accept nothing."""
    successors = [set(row) for row in delta]
    predecessors: list[set[int]] = [set() for _ in delta]
    for s, targets in enumerate(successors):
        for t in targets:
            predecessors[t].add(s)

    def closure(seeds, edges) -> set[int]:
        found, stack = set(seeds), list(seeds)
        while stack:
            for t in edges[stack.pop()]:
                if t not in found:
                    found.add(t)
                    stack.append(t)
        return found

    recurrent = [s for s in range(len(delta)) if accepting[s] and s in closure(successors[s], successors)]
    alive = closure(recurrent, predecessors)
    return [s in alive for s in range(len(delta))]
