"""The command line: ``symcontrol demo vehicle``."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from symcontrol.cli import app

runner = CliRunner()


def test_demo_vehicle_command(tmp_path):
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["x0_winning"] and summary["reached_target"] and summary["collision_free"]
    assert summary["steps_in_target_after_arrival"] == 100
    assert "vehicle demo" in result.output


def test_demo_vehicle_epsilon_close_semantics(tmp_path):
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "--quiet",
                                 "--semantics", "epsilon-close", "--spec", "reach-avoid"])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["semantics"] == "epsilon-close" and summary["spec"] == "reach-avoid"
    assert summary["x0_winning"]


def test_bad_option_combination_is_a_clear_error(tmp_path):
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "--theta", "0.3", "--quiet"])
    assert result.exit_code == 2
    assert "paper" in result.output


def test_quantization_error_is_reported(tmp_path):
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "--construction", "paper",
                                 "--eta", "0.2", "--epsilon", "0.1", "--quiet"])
    assert result.exit_code == 2
    assert "eta <= epsilon" in result.output
