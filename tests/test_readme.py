"""The README's tour runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def tour_text() -> str:
    """The README from the tour's heading to its first code block."""
    text = README.read_text()
    start = text.index("## A tour of the API")
    return text[start : text.index("```python", start)]


def test_readme_tour_runs_and_wins_from_x0(capsys):
    scope: dict = {}
    for block in python_blocks()[:2]:          # the tour, then the check between instants on its trajectory
        exec(compile(block, "README.md", "exec"), scope)
    result, model = scope["result"], scope["model"]
    assert model.provenance["build_path"] == "numpy (translation invariant in [0, 1] detected)"
    assert result.status == "realizable" and result.is_winning((0.4, 0.4, 0.0))
    assert scope["trajectory"].status == "target-reached"
    # The tour shows the build's progress as it goes, ending at every state of the model.
    printed = capsys.readouterr().out
    assert f"abstraction: {model.grid.n_cells:,} of {model.grid.n_cells:,} states" in printed


def test_readme_says_what_the_tour_costs_before_it():
    text = tour_text()
    assert re.search(r"takes about \d+ s\s+and \d+ MB", text)
    assert "progress=" in text
