"""Automata over labels: the guard parser, determinism, completion and the patterns."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from symcontrol.specs.automata import Acceptance, Automaton, parse_guard, patrol, sequence
from symcontrol.core.errors import SpecificationError


@pytest.mark.parametrize("text", [
    "A.__class__", "__import__('os')", "f(A)", "A + B", "A == B", "lambda: A", "[a for a in A]",
    "A; B", "1", "A B", "(A", "A)", "", "!", "A &", "__dunder", "A if B else C", "A ** 99999999",
])
def test_the_guard_parser_rejects_code(text):
    with pytest.raises(SpecificationError, match="guard"):
        parse_guard(text)


def test_guards_mean_what_they_say():
    """Every valuation of three labels, against Python's own Boolean operators."""
    cases = {
        "A & !B | C": lambda a, b, c: (a and not b) or c,
        "A and not (B or C)": lambda a, b, c: a and not (b or c),
        "A -> B": lambda a, b, c: (not a) or b,
        "!A -> B -> C": lambda a, b, c: a or ((not b) or c),
        "true & ~C": lambda a, b, c: not c,
        "false | A": lambda a, b, c: a,
    }
    for text, meaning in cases.items():
        guard = parse_guard(text)
        for a, b, c in itertools.product([False, True], repeat=3):
            assert guard.evaluate({"A": a, "B": b, "C": c}) == meaning(a, b, c), (text, a, b, c)


def test_successor_sets_are_exactly_the_moves_of_consistent_valuations():
    """A completion guard 'not (...)' must not add moves no valuation makes (a three-valued
    evaluation would: with A unknown and O false, 'not ((!A & !O) | (A & !O))' reads unknown)."""
    automaton = sequence("B", "A", avoid="O")
    one = automaton.index("visited 1")
    truth = {"A": np.array([2, 2, 1, 0], dtype=np.int8), "B": np.array([0, 0, 0, 0], dtype=np.int8),
             "O": np.array([0, 2, 0, 1], dtype=np.int8)}
    moves = automaton.successor_sets(truth)[one]
    as_sets = [{q for q in range(automaton.n_states) if int(m) >> q & 1} for m in moves]
    reject, done = automaton.index("reject"), automaton.index("visited 2")
    assert as_sets == [{one, done}, {one, done, reject}, {done}, {reject}]


def test_nondeterminism_is_refused_and_missing_moves_go_to_a_sink():
    with pytest.raises(SpecificationError, match="not deterministic"):
        Automaton(["p", "q"], "p", [("p", "A", "p"), ("p", "A | B", "q")], ["q"])
    partial = Automaton(["p", "q"], "p", [("p", "A", "q"), ("q", "true", "q")], ["q"])
    assert partial.states[-1] == "reject"
    assert partial.run([set()]) == partial.index("reject")
    assert partial.run([set(), {"A"}]) == partial.index("reject")     # the sink is absorbing


def ltlf_sequence(word, labels):
    """Direct evaluation of F(A1 & F(A2 & ... F(Ak))) on a finite word (F includes the present)."""
    def holds(position, k):
        if k == len(labels):
            return True
        return any(labels[k] in word[i] and holds(i, k + 1) for i in range(position, len(word)))
    return holds(0, 0)


def test_sequence_accepts_exactly_the_ltlf_words():
    automaton = sequence("A", "B", "C")
    rng = np.random.default_rng(0)
    alphabet = [set(s) for r in range(4) for s in itertools.combinations("ABC", r)]
    for _ in range(3000):
        word = [alphabet[i] for i in rng.integers(0, len(alphabet), size=rng.integers(0, 7))]
        assert automaton.accepts_finite(word) == ltlf_sequence(word, ["A", "B", "C"]), word


def test_patrol_visits_accepting_once_per_round():
    """On a lasso word u v^omega, patrol(A, B) accepts iff v holds both A and B somewhere."""
    automaton = patrol("A", "B")
    assert automaton.acceptance == Acceptance.BUCHI
    rng = np.random.default_rng(1)
    alphabet = [set(), {"A"}, {"B"}, {"A", "B"}]
    for _ in range(500):
        prefix = [alphabet[i] for i in rng.integers(0, 4, size=rng.integers(0, 4))]
        loop = [alphabet[i] for i in rng.integers(0, 4, size=rng.integers(1, 5))]
        q = automaton.run(prefix)
        seen_accepting = False
        for _ in range(4 * len(automaton.states)):        # run the loop enough times to settle
            for letter in loop:
                q = automaton.step(q, letter)
                seen_accepting |= automaton.states[q] in automaton.accepting
        visits = set().union(*loop)
        expected = {"A", "B"} <= visits
        # once settled, one more pass around the loop visits accepting iff the word is accepted
        again = False
        for letter in loop * len(automaton.states):
            q = automaton.step(q, letter)
            again |= automaton.states[q] in automaton.accepting
        assert again == expected, (prefix, loop)
