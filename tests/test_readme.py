"""The README's tour runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_tour_runs_and_wins_from_x0():
    scope: dict = {}
    exec(compile(python_blocks()[0], "README.md", "exec"), scope)
    result, model = scope["result"], scope["model"]
    assert model.provenance["build_path"] == "compiled (traced)"
    assert result.status == "realizable" and result.is_winning((0.4, 0.4, 0.0))
    assert scope["trajectory"].status == "target-reached"
