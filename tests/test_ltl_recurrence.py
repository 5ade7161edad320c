"""Recurrence formulas to deterministic Büchi automata: language equivalence on lasso words.

Ground truth is a direct evaluator of LTL on ultimately periodic words ``u v^omega``
(the standard fixed points on the finite lasso), written from the definitions and
independent of the translation; a lasso is accepted by a deterministic Büchi automaton
when the cycle its run settles into visits an accepting state.
"""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from symcontrol.specs.automata import Acceptance
from symcontrol.core.errors import SpecificationError
from symcontrol.specs.ltl import ltl_buchi_automaton, parse_ltl

LABELS = ("A", "B", "C", "O")


def holds_on_lasso(node, prefix, loop) -> bool:
    """Whether ``prefix loop loop ...`` satisfies the parsed formula ``node`` (infinite-word LTL)."""
    word = list(prefix) + list(loop)
    n = len(word)

    def after(i: int) -> int:        # the position following i on the lasso
        return i + 1 if i + 1 < n else len(prefix)

    def fixed_point(start: bool, step) -> list[bool]:
        # Kleene iteration: from all-false it reaches the least fixed point, from all-true the greatest
        values = [start] * n
        while True:
            new = [step(i, values) for i in range(n)]
            if new == values:
                return values
            values = new

    def value(node) -> list[bool]:
        kind = node[0]
        if kind == "const":
            return [node[1]] * n
        if kind == "var":
            return [node[1] in letter for letter in word]
        if kind == "not":
            return [not v for v in value(node[1])]
        if kind in ("and", "or"):
            left, right = value(node[1]), value(node[2])
            return [(a and b) if kind == "and" else (a or b) for a, b in zip(left, right)]
        if kind == "X":
            inner = value(node[1])
            return [inner[after(i)] for i in range(n)]
        if kind == "F":           # F p = p | X F p, least
            inner = value(node[1])
            return fixed_point(False, lambda i, f: inner[i] or f[after(i)])
        if kind == "G":           # G p = p & X G p, greatest
            inner = value(node[1])
            return fixed_point(True, lambda i, g: inner[i] and g[after(i)])
        if kind == "U":           # p U q = q | (p & X (p U q)), least
            left, right = value(node[1]), value(node[2])
            return fixed_point(False, lambda i, u: right[i] or (left[i] and u[after(i)]))
        raise AssertionError(kind)

    return value(node)[0]


def lasso_acceptance(automaton):
    """Büchi acceptance of lasso words by ``automaton``, through its own ``step`` (tabulated)."""
    letters = [frozenset(s) for r in range(len(LABELS) + 1) for s in itertools.combinations(LABELS, r)]
    table = {(q, letter): automaton.step(q, letter) for q in range(automaton.n_states) for letter in letters}
    accepting = automaton.accepting_mask

    def accepts(prefix, loop) -> bool:
        q = automaton.index(automaton.initial)
        for letter in prefix:
            q = table[q, frozenset(letter)]
        first_seen: dict[int, int] = {}     # state at the start of a pass through the loop
        starts = []
        while q not in first_seen:
            first_seen[q] = len(starts)
            starts.append(q)
            for letter in loop:
                q = table[q, frozenset(letter)]
        # the run now repeats the passes starting at starts[first_seen[q]:] forever
        for q in starts[first_seen[q]:]:
            for letter in loop:
                q = table[q, frozenset(letter)]
                if accepting[q]:
                    return True
        return False

    return accepts


def random_lasso(rng):
    """A lasso over LABELS; each label is present with its own probability, so rare and frequent
    labels (an obstacle touched now and then, a target seen often) both occur."""
    presence = rng.uniform(0.0, 1.0, size=len(LABELS)) ** 2

    def letters(count):
        return [{name for name, p in zip(LABELS, presence) if rng.uniform() < p} for _ in range(count)]

    return letters(int(rng.integers(0, 5))), letters(int(rng.integers(1, 6)))


def test_the_lasso_evaluator_agrees_with_hand_checked_cases():
    a, b, none = {"A"}, {"B"}, set()
    tree = parse_ltl
    assert holds_on_lasso(tree("G F A"), [none], [none, a])
    assert not holds_on_lasso(tree("G F A"), [a, a], [none])
    assert holds_on_lasso(tree("F G A"), [none, b], [a])
    assert not holds_on_lasso(tree("F G A"), [a], [a, none])
    assert holds_on_lasso(tree("G (A -> F B)"), [a], [none, b, a])
    assert not holds_on_lasso(tree("G (A -> F B)"), [b], [a, none])
    assert holds_on_lasso(tree("A U B"), [a, a], [b])
    assert not holds_on_lasso(tree("A U B"), [], [a])            # B never comes
    # the word is none none A none A ...: positions 2 and 4 hold A, position 3 does not
    assert holds_on_lasso(tree("X X A"), [none], [none, a])
    assert not holds_on_lasso(tree("X X X A"), [none], [none, a])
    assert holds_on_lasso(tree("X X X X A"), [none], [none, a])


FORMULAS = [
    "G F A",
    "G F A & G F B",
    "G F A & G F B & G !O",
    "G (A -> F B)",
    "F A & G F B",
    "G (A -> F B) & G (B -> F A)",
    "G (A -> F (B & C)) & G F !A & G !O",
    "F (A & X B) & G F C",
    "!F O & G F (A | B)",
    "G (A & F B)",
    "(A U B) & G (B -> F C)",
    "!X !A & G F B",
    "F (A & !X !B) & G F C",          # a weak next, which on infinite words is the strong one
    "G (!A | F B | F C) & F (C & X !C)",
    "G F F A & G (O -> A)",
    "F (A & F (B & F C)) & G !O",
    "A & G F B",
    "G A",
    "true",
    "false",
]


@pytest.mark.parametrize("text", FORMULAS)
def test_the_buchi_automaton_accepts_exactly_the_lassos_that_satisfy_the_formula(text):
    automaton = ltl_buchi_automaton(text, labels=LABELS)
    assert automaton.acceptance == Acceptance.BUCHI
    accepts = lasso_acceptance(automaton)
    tree = parse_ltl(text)
    rng = np.random.default_rng(8)
    verdicts = []
    for _ in range(2000):
        prefix, loop = random_lasso(rng)
        expected = holds_on_lasso(tree, prefix, loop)
        assert accepts(prefix, loop) == expected, (text, prefix, loop)
        verdicts.append(expected)
    if text not in ("true", "false"):
        # the sample tells the languages apart: both verdicts occur often
        assert 0.03 < np.mean(verdicts) < 0.97, (text, np.mean(verdicts))


@pytest.mark.parametrize("text, n_states", [
    ("G F A", 2),                    # waiting for A, A just seen
    ("G F A & G F B", 3),            # patrol's round counter
    ("G F A & G F B & G !O", 4),     # ... and the rejecting sink
    ("G (A -> F B)", 2),             # idle, waiting for B
    ("F A & G F B", 3),              # A not seen yet, then as G F B
])
def test_known_small_automata(text, n_states):
    assert ltl_buchi_automaton(text).n_states == n_states


def test_the_translation_does_not_depend_on_the_order_of_conjuncts():
    one = ltl_buchi_automaton("G F A & G (B -> F C) & G !O")
    other = ltl_buchi_automaton("G !O & G (B -> F C) & G F A")
    assert (one.states, one.initial, one.accepting) == (other.states, other.initial, other.accepting)
    assert [(s, g.text, t) for s, g, t in one.transitions] == [(s, g.text, t) for s, g, t in other.transitions]


@pytest.mark.parametrize("text", ["F G A", "A U G B", "!G F A", "G F A & F (B & G C)"])
def test_persistence_is_refused_with_a_pointer_to_reach_and_stay(text):
    with pytest.raises(SpecificationError, match=re.escape(repr(text))) as error:
        ltl_buchi_automaton(text)
    assert "ReachAndStay" in str(error.value)


@pytest.mark.parametrize("text", [
    "G F A | G F B", "X G A", "G (A -> X B)", "G F (A & X B)", "G (A U B)", "!(A U B)", "G A | F B",
])
def test_formulas_outside_the_fragment_are_refused_naming_the_fragment(text):
    with pytest.raises(SpecificationError, match=re.escape(repr(text))) as error:
        ltl_buchi_automaton(text)
    assert "G F p" in str(error.value) and "co-safe" in str(error.value)


@pytest.mark.parametrize("text", ["A.b", "G F", "G F (A", "__import__", "A ; B", "lambda: A", "F 1"])
def test_the_parser_rejects_what_is_not_a_formula(text):
    with pytest.raises(SpecificationError, match=re.escape(repr(text))):
        ltl_buchi_automaton(text)


def test_operator_runs_read_as_nested_prefix_operators():
    """``GF A`` is ``G F A`` (as Spot reads it); ``FG A`` is persistence and refused as such."""
    from symcontrol.specs.ltl import parse_ltl

    assert parse_ltl("GF A & XF B") == parse_ltl("G F A & X F B")
    with pytest.raises(SpecificationError, match="persistence"):
        ltl_buchi_automaton("FG A")
