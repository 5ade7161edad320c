"""Models, results and controllers show their key numbers: one line of text, and a small HTML table for notebooks."""

from __future__ import annotations

import re
from html.parser import HTMLParser

import numpy as np

import symcontrol as sc
from symcontrol.control.controller import TableController
from symcontrol.core.reprs import html_table, text_repr
from symcontrol.specs.automata import sequence
from symcontrol.specs.mission import Mission
from symcontrol.specs.spec import ReachAvoid


class _Cells(HTMLParser):
    """The caption and the (header, value) rows of a table, as a browser reads them."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.caption, self.rows, self._tag, self._row = "", [], None, []
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self._tag = tag
        if tag == "tr":
            self._row = []

    def handle_endtag(self, tag):
        if tag == "tr":
            self.rows.append(tuple(self._row))
        self._tag = None

    def handle_data(self, data):
        if self._tag in ("th", "td"):
            self._row.append(data)
        elif self._tag == "b":
            self.caption += data


def table(obj) -> dict[str, str]:
    cells = _Cells(obj._repr_html_())
    return {"caption": cells.caption, **dict(cells.rows)}


def line_model():
    """States 0..6 on a line; input 0 moves left, input 1 right (disabled at the ends)."""
    grid = sc.Grid(sc.Box([0], [6]), 1.0)
    idx = np.arange(7)[:, None, None]
    lower = np.concatenate([idx - 1, idx + 1], axis=1)
    upper = lower.copy()
    lower[0, 0], upper[0, 0], lower[6, 1], upper[6, 1] = 1, 0, 1, 0
    return sc.SymbolicModel.from_boxes(grid, np.array([[-1.0], [1.0]]), lower, upper)


def test_the_shared_table_escapes_and_groups_digits():
    assert text_repr("M", [("n", 3), ("name", "a<b"), ("tau", 0.30000000000000004)]) == "M(n=3, name='a<b', tau=0.3)"
    cells = _Cells(html_table("M<1>", [("n_states", 1234567), ("name", "a<b&c"), ("flag", True)]))
    assert cells.caption == "M<1>" and cells.rows == [("n_states", "1,234,567"), ("name", "a<b&c"), ("flag", "True")]
    assert "<1>" not in html_table("M<1>", []) and "a<b" not in html_table("M", [("x", "a<b")])


def test_a_model_shows_its_sizes():
    model = line_model()
    text = repr(model)
    enabled = int((model.post[:, :, 0, 0] <= model.post[:, :, 1, 0]).sum())     # counted from the boxes
    assert text.startswith(f"SymbolicModel(n_states=7, n_inputs=2, n_enabled_pairs={enabled}, n_transitions={enabled}, ")
    assert "construction='boxes'" in text and "eta=(1.0,)" in text
    rows = table(model)
    assert rows["caption"] == "SymbolicModel" and rows["n_states"] == "7" and rows["n_transitions"] == str(enabled)


def test_a_result_shows_its_status_semantics_and_winning_count():
    model = line_model()
    result = sc.synthesize(model, ReachAvoid(sc.Box([5.5], [6.0]), obstacles=sc.Box([0.0], [0.5])), x0=[3.0],
                          semantics="epsilon-close")
    outside = int((result.winning & ~result.cells.target).sum())                # winning, outside the target
    text = repr(result)
    assert re.fullmatch(r"SynthesisResult\(status='realizable', spec='reach-avoid', semantics='epsilon-close', "
                        rf"n_states=7, n_winning={outside}, .*x0=\(3\.0,\)\)", text), text
    rows = table(result)
    assert rows["status"] == "realizable" and rows["n_winning"] == str(outside)
    assert rows["semantics"] == result.cells.semantics.value and rows["spec"] == "reach-avoid"
    unrealizable = sc.synthesize(model, ReachAvoid(sc.Box([5.5], [6.0]), obstacles=sc.Box([3.5], [4.5])), x0=[3.0],
                                  semantics="epsilon-close")
    assert "status='unrealizable'" in repr(unrealizable)


def test_a_mission_result_and_its_controller_show_the_automaton():
    mission = Mission(sequence("A", "B"), {"A": sc.Box([5.5], [6.0]), "B": sc.Box([0.0], [0.5])})
    result = sc.synthesize(line_model(), mission, x0=[3.0], semantics="epsilon-close")
    per_state = tuple(int(n) for n in result.winning.sum(axis=1))               # counted from the arrays
    text = repr(result)
    assert text.startswith("MissionResult(status='realizable', spec='mission', semantics='epsilon-close', n_states=7, ")
    assert "n_automaton_states=3" in text and f"n_winning_per_automaton_state={per_state}" in text
    controller = sc.ConcreteController(result)
    assert "automaton_state=None" in repr(controller)
    controller.decide([6.0])                                                    # in A: the automaton moves on
    assert f"automaton_state={result.automaton.states[1]!r}" in repr(controller)
    rows = table(controller)
    assert rows["caption"] == "MissionController" and rows["automaton_state"] == result.automaton.states[1]


def test_a_controller_shows_its_result_and_its_choice():
    model = line_model()
    result = sc.synthesize(model, ReachAvoid(sc.Box([5.5], [6.0])), semantics="epsilon-close")
    controller = sc.ConcreteController(result, choose="least-norm")
    text = repr(controller)
    assert text.startswith("ConcreteController(spec='reach-avoid', status='realizable', ")
    assert f"n_winning={result.n_winning}" in text and "n_inputs=2" in text and text.endswith("choose='least-norm')")
    assert table(controller)["choose"] == "least-norm"
    user = sc.ConcreteController(result, choose=lambda x, inputs: 0)
    assert repr(user).endswith("choose='user')")
    grid = sc.Grid(sc.Box([0], [2]), 1.0)
    table_controller = TableController(grid, [[-1.0], [1.0]], [0, 1, 1, 3], [0, 0, 1], tau=0.5)
    assert repr(table_controller) == ("TableController(n_states=3, n_winning=2, n_inputs=2, n_entries=3, tau=0.5, "
                                      "choose='least-value')")
    assert table(table_controller)["n_winning"] == "2"
