"""docs/first-problem.md runs as written: every fenced block, in order, in an empty folder.

The page marks its blocks with an HTML comment on the line above the fence:

* ```` ```toml ```` blocks build files: ``<!-- file: NAME -->`` writes NAME, ``<!-- append: NAME -->``
  adds the block to it, ``<!-- whole: NAME -->`` is the file shown whole and must say what the steps
  wrote (the same TOML);
* ```` ```bash ```` blocks are ``symcontrol`` commands, run as a user runs them; ``<!-- fails with: TEXT -->``
  expects a refusal whose message holds TEXT;
* ```` ```python ```` blocks run in order in one namespace;
* ```` ```text ```` blocks marked ``<!-- output -->`` are what the block above them prints.
"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "first-problem.md"
BLOCK = re.compile(r"(?:<!-- (?P<marker>[^\n]*?) -->\n)?```(?P<language>\w+)\n(?P<body>.*?)^```$", re.S | re.M)


def blocks() -> list[tuple[str, str, str]]:
    """(marker or "", language, body) of every fenced block of the page, in order."""
    return [(m["marker"] or "", m["language"], m["body"]) for m in BLOCK.finditer(DOC.read_text(encoding="utf-8"))]


def symcontrol_command() -> list[str]:
    """The ``symcontrol`` the environment installed (beside this Python), as a user's shell finds it."""
    beside = Path(sys.executable).with_name("symcontrol")
    found = str(beside) if beside.exists() else shutil.which("symcontrol")
    assert found, "the symcontrol command is not installed"
    return [found]


def run_shell(body: str, marker: str) -> str:
    output = ""
    for line in body.splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        words = shlex.split(line, comments=True)
        assert words[0] == "symcontrol", f"a bash block of the page runs symcontrol only, got {line!r}"
        done = subprocess.run(symcontrol_command() + words[1:], capture_output=True, text=True, timeout=300)
        output = done.stdout + done.stderr
        if marker.startswith("fails with: "):
            assert done.returncode != 0, f"{line!r} was expected to fail:\n{output}"
            expected = marker.removeprefix("fails with: ")
            assert expected in " ".join(output.split()), f"{line!r} failed without saying {expected!r}:\n{output}"
        else:
            assert done.returncode == 0, f"{line!r} failed:\n{output}"
    return output


@pytest.mark.slow   # about 10 s: each `symcontrol` block is a process of its own (CI runs it)
def test_every_block_of_the_first_problem_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    found = blocks()
    fences = re.findall(r"^```", DOC.read_text(encoding="utf-8"), flags=re.M)
    assert len(fences) == 2 * len(found), "every fenced block of the page names its language"
    assert {language for _, language, _ in found} <= {"toml", "bash", "python", "text"}
    assert [language for _, language, _ in found].count("python") >= 5
    scope: dict = {"__name__": "__main__"}   # as a script of the reader's own
    printed = ""
    for number, (marker, language, body) in enumerate(found, 1):
        where = f"docs/first-problem.md, block {number} ({language})"
        if language == "toml":
            action, _, name = marker.partition(": ")
            assert action in ("file", "append", "whole") and name, f"{where}: mark it file:, append: or whole:"
            path = tmp_path / name
            if action == "file":
                path.write_text(body)
            elif action == "append":
                path.write_text(path.read_text() + "\n" + body)
            else:
                assert tomllib.loads(body) == tomllib.loads(path.read_text()), f"{where}: not what the steps wrote"
        elif language == "bash":
            printed = run_shell(body, marker)
        elif language == "python":
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                exec(compile(body, where, "exec"), scope)
            printed = out.getvalue()
        elif marker == "output":
            assert printed == body, f"{where}: the block above printed\n{printed}"
    # what the page says the run wrote
    for name in ("summary.json", "trajectory.csv", "controller.scz", "figure1_states.png", "figure2_inputs.png",
                 "winning_set.png"):
        assert (tmp_path / "out" / name).exists(), name
    assert (tmp_path / "tanks_winning_set.png").exists()
    # the last block: a diagnosis with numbers
    assert "loses" in printed and re.search(r"\d", printed)
