"""LTLf formulas to automata: language equivalence with a direct evaluator on sampled words."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from symcontrol.core.errors import SpecificationError
from symcontrol.specs.ltl import ltlf_automaton, parse_ltl


def holds(node, word, i=0):
    """LTLf semantics on the finite word ``word`` (a list of label sets) at position ``i``, written
    from the definitions (independent of progression)."""
    n = len(word)
    kind = node[0]
    if kind == "const":
        return node[1]
    if kind == "var":
        return node[1] in word[i]
    if kind == "not":
        return not holds(node[1], word, i)
    if kind == "and":
        return holds(node[1], word, i) and holds(node[2], word, i)
    if kind == "or":
        return holds(node[1], word, i) or holds(node[2], word, i)
    if kind == "X":
        return i + 1 < n and holds(node[1], word, i + 1)
    if kind == "F":
        return any(holds(node[1], word, j) for j in range(i, n))
    if kind == "G":
        return all(holds(node[1], word, j) for j in range(i, n))
    if kind == "U":
        return any(holds(node[2], word, j) and all(holds(node[1], word, k) for k in range(i, j))
                   for j in range(i, n))
    raise AssertionError(kind)


FORMULAS = [
    "F (A & F B)",
    "F A & F B",
    "A U B",
    "!A U (B & X C)",
    "G !C & F A",
    "F (A & X (B | C))",
    "G (A -> F B)",
    "(A | B) U (C & !A)",
    "X X A",
    "!F (A & B)",
    "F (A & F (B & F (C & F A)))",
    "G (A -> X !A) & F C",
    "!X A",                        # weak next: holds at the last position
    "G (A -> !X !B)",
    "F (A & !X !B)",
]


@pytest.mark.parametrize("text", FORMULAS)
def test_the_automaton_accepts_exactly_the_words_that_satisfy_the_formula(text):
    automaton = ltlf_automaton(text, labels=["A", "B", "C"])
    tree = parse_ltl(text)
    rng = np.random.default_rng(0)
    alphabet = [set(s) for r in range(4) for s in itertools.combinations("ABC", r)]
    for _ in range(1500):
        word = [alphabet[i] for i in rng.integers(0, len(alphabet), size=rng.integers(1, 8))]
        state = automaton.run(word)
        assert (automaton.states[state] in automaton.accepting) == holds(tree, word), (text, word)


def test_minimal_sizes_and_speed():
    """Known minimal DFAs: F(A & F B) has 3 states; four chained eventualities 5 (flloat: 166 s)."""
    assert ltlf_automaton("F (A & F B)").n_states == 3
    start = time.perf_counter()
    chained = ltlf_automaton("F (A & F (B & F (C & F D)))")
    assert chained.n_states == 5 and time.perf_counter() - start < 5.0


@pytest.mark.parametrize("text", ["A.b", "F(", "f(A)", "__import__", "A U", "X", "1 U A", "A ; B", "lambda: A"])
def test_the_parser_rejects_what_is_not_a_formula(text):
    with pytest.raises(SpecificationError, match="formula"):
        ltlf_automaton(text)
