"""The command line: ``symcontrol demo vehicle``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import symcontrol.app.demo
from symcontrol.app.cli import app
from symcontrol.control.simulation import Trajectory
from symcontrol.systems import vehicle

runner = CliRunner()


def test_demo_vehicle_command(tmp_path):
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["x0_winning"] and summary["reached_target"] and summary["collision_free"]
    assert summary["steps_in_target_after_arrival"] == 100
    assert "vehicle demo" in result.output
    # The table names units and tells the check between instants from the guarantee.
    assert "│ arrival time (s)" in result.output and f"{summary['arrival_time_s']:.4g}" in result.output
    assert "between instants (check, not a" in result.output and "no contact with an obstacle" in result.output
    assert "(periods outside W, at most)" in result.output


def test_demo_vehicle_epsilon_close_semantics(tmp_path):
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "-q",
                                 "--semantics", "epsilon-close", "--spec", "reach-avoid"])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["semantics"] == "epsilon-close" and summary["spec"] == "reach-avoid"
    assert summary["x0_winning"]
    # For reach-avoid the value is the worst case of the periods to W: the closed loop takes no more.
    assert summary["value_at_x0_meaning"].startswith("worst-case number of sampling periods")
    assert 0 < summary["steps_simulated"] <= summary["value_at_x0"]
    assert "(worst-case periods to W)" in result.output


def test_bad_option_combination_is_a_clear_error(tmp_path):
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "--theta", "0.3", "--quiet"])
    assert result.exit_code == 2
    assert "paper" in result.output


def test_quantization_error_is_reported(tmp_path):
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "--construction", "paper",
                                 "--eta", "0.2", "--epsilon", "0.1", "--quiet"])
    assert result.exit_code == 2
    assert "eta <= epsilon" in result.output


@pytest.fixture
def no_computation(monkeypatch):
    """Fails the test if the demo starts computing."""
    def refuse(*args, **kwargs):
        raise AssertionError("the demo ran although its options are invalid")

    monkeypatch.setattr(symcontrol.app.demo, "run_vehicle_demo", refuse)


def one_line(output: str) -> str:
    return " ".join(output.split())


def test_out_that_is_a_file_fails_before_any_computation(tmp_path, no_computation):
    existing = tmp_path / "summary.txt"
    existing.write_text("not a directory")
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(existing), "-q"])
    assert result.exit_code == 2, result.output
    assert one_line(result.output) == f"error: --out {existing} is an existing file, not a directory"


def test_out_whose_parent_cannot_be_created_fails_before_any_computation(tmp_path, no_computation):
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(blocker / "sub" / "dir"), "-q"])
    assert result.exit_code == 2, result.output
    text = one_line(result.output)
    assert text.startswith(f"error: --out {blocker / 'sub' / 'dir'}: cannot create the directory (")
    assert "Not a directory" in text or "File exists" in text
    assert "Traceback" not in result.output and text.endswith("Not a directory)")   # short, no traceback


def test_empty_out_is_an_error(no_computation):
    result = runner.invoke(app, ["demo", "vehicle", "--out", "", "-q"])
    assert result.exit_code == 2, result.output
    assert one_line(result.output).startswith("error: --out '' names no directory")


def test_negative_steps_after_arrival_is_rejected_before_any_computation(tmp_path, no_computation):
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "--steps-after-arrival", "-5"])
    assert result.exit_code == 2, result.output
    assert one_line(result.output) == ("error: steps_after_arrival (--steps-after-arrival) must be an integer "
                                       ">= 0, got -5")
    assert not (tmp_path / "summary.json").exists()


def test_quiet_is_a_plain_flag():
    result = runner.invoke(app, ["demo", "vehicle", "--help"], env={"COLUMNS": "120"})
    assert result.exit_code == 0
    assert "<bool>" not in result.output and "--quiet" in result.output and "-q" in result.output
    assert "<bool>" not in runner.invoke(app, ["--help"], env={"COLUMNS": "120"}).output
    wrong = runner.invoke(app, ["demo", "vehicle", "--quiet", "true"])
    assert wrong.exit_code == 2                                  # a flag takes no value


def test_contacts_between_instants_get_a_visible_note(tmp_path, monkeypatch):
    """A run whose path enters an obstacle between instants (as at eta = 0.05) gets a note, not just a row."""
    start, end = np.array([0.5, 0.4, 0.0]), np.array([1.5, 0.4, 0.0])

    def segment(s):
        return start + np.asarray(s, dtype=float)[:, None] * (end - start)

    crossing = Trajectory(np.array([0.0, 1.0]), np.stack([start, end]), np.array([[1.0, 0.0]]), np.zeros(2, int),
                          np.zeros(2, int), np.array([0.0, 1.0]), np.stack([start, end]), "max-steps", tau=1.0,
                          segments=(segment,))
    real = symcontrol.app.demo.run_vehicle_demo

    def with_a_contact(config, out_dir, **kwargs):
        result = real(config, out_dir, **kwargs)
        result.summary["check_between_instants"] = symcontrol.app.demo._check_summary(
            crossing, crossing.contacts(vehicle.OBSTACLES))
        return result

    monkeypatch.setattr(symcontrol.app.demo, "run_vehicle_demo", with_a_contact)
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "-q"])
    assert result.exit_code == 0, result.output
    text = one_line(result.output)
    assert "1 contact with obstacles, deepest" in text          # the table row (its cell may wrap)
    assert ("note: the simulated path is inside an obstacle between sampling instants 1 time (first at "
            "t = 0.500 s, deepest 0.1); the guarantee covers the sampling instants only (--between-instants "
            "covers the paths too). Marked in red on Figure 1.") in text


def test_a_failed_run_leaves_no_new_output_directory(tmp_path):
    """--eta nan is refused when the grid is made, after --out was created: the empty directory goes."""
    out = tmp_path / "new"
    result = CliRunner().invoke(app, ["demo", "vehicle", "--eta", "nan", "--out", str(out), "--quiet"])
    assert result.exit_code == 2 and "eta" in result.output
    assert not out.exists()


@pytest.mark.slow
def test_verify_a_saved_controller_clean_and_unsound(tmp_path, vehicle_inputs):
    """`symcontrol verify`: the demo's controller audits clean (exit 0); one built on a halved growth
    bound has unsound posts (exit 1) and prints a reproducer."""
    import symcontrol as sc

    spec = sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    result = runner.invoke(app, ["demo", "vehicle", "--out", str(tmp_path / "demo"), "-q", "--spec", "reach-avoid",
                                 "--audit-pairs", "0", "--audit-runs", "0"])
    assert result.exit_code == 0, result.output
    clean = runner.invoke(app, ["verify", str(tmp_path / "demo" / "controller.scz"), "--system",
                                "symcontrol.systems.vehicle:system", "--pairs", "3000", "--runs", "5",
                                "--json", str(tmp_path / "clean.json")])
    assert clean.exit_code == 0, clean.output
    report = json.loads((tmp_path / "clean.json").read_text())
    assert report["post_violations"] == 0 and report["run_violations"] == 0 and report["n_pairs"] == 3000
    bound = vehicle.growth_bound()
    half = sc.GrowthBound(lambda r0, u, t: 0.5 * bound(r0, u, t), description="halved")
    model = sc.SymbolicModel.growth_bound(vehicle.system(), half, vehicle.PAPER_DOMAIN, eta=0.2, inputs=vehicle_inputs, tau=0.3,
                                          periodic=[2])
    sc.synthesize(model, spec).save(tmp_path / "halved.scz")
    unsound = runner.invoke(app, ["verify", str(tmp_path / "halved.scz"), "--system",
                                  "symcontrol.systems.vehicle:system", "--pairs", "3000", "--runs", "0"])
    assert unsound.exit_code == 1, unsound.output
    assert "violation (post)" in unsound.output and "successor = sc.ClosedForm().flow(system" in unsound.output
    bad = runner.invoke(app, ["verify", str(tmp_path / "halved.scz"), "--system", "symcontrol.systems.vehicle"])
    assert bad.exit_code == 2 and "must be module:name" in bad.output


LINE_PROBLEM = """
[problem]
name = "line"
[states]
names = ["x"]
lower = [0]
upper = [6]
eta = 1.0
[inputs]
names = ["u"]
lower = [-1]
upper = [1]
mu = 1.0
[dynamics]
f = ["u"]
tau = 1.5
[growth_bound]
kind = "metzler"
L = [["0"]]
[regions]
W = { lower = [2.5], upper = [5.5] }
[specification]
kind = "reach-and-stay"
target = "W"
[simulation]
x0 = [0.2]
"""


def test_solve_simulate_plot_export_and_info_on_a_problem_file(tmp_path):
    problem = tmp_path / "line.toml"
    problem.write_text(LINE_PROBLEM)
    solved = runner.invoke(app, ["solve", str(problem), "--out", str(tmp_path / "out"), "-q"])
    assert solved.exit_code == 0, solved.output
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["x0_winning"] and summary["closed_loop_status"] == "stayed-after-arrival"
    assert summary["audit"]["post_violations"] == 0 and summary["audit"]["run_violations"] == 0
    controller = tmp_path / "out" / "controller.scz"
    ran = runner.invoke(app, ["simulate", str(controller), "--system", str(problem), "--x0", "5.9",
                              "--out", str(tmp_path / "sim")])
    assert ran.exit_code == 0, ran.output
    rows = (tmp_path / "sim" / "trajectory.csv").read_text().splitlines()
    assert rows[1].split(",")[1] == "5.9" and abs(float(rows[2].split(",")[1]) - 4.4) < 1e-12   # left, into W
    plotted = runner.invoke(app, ["plot", str(controller), "--dims", "0,0", "--out", str(tmp_path / "plot")])
    assert plotted.exit_code == 2          # one state dimension cannot be projected on two: a clear error
    exported = runner.invoke(app, ["export", str(controller), "--c", str(tmp_path / "c")])
    assert exported.exit_code == 0, exported.output
    assert (tmp_path / "c" / "symcontrol_controller.c").exists() and "compressed_table_bytes" in exported.output
    info = runner.invoke(app, ["info", str(controller)])
    assert info.exit_code == 0 and '"kind": "controller"' in info.output
    broken = tmp_path / "broken.toml"
    broken.write_text(LINE_PROBLEM.replace('f = ["u"]', 'f = ["u.__class__"]'))
    failed = runner.invoke(app, ["solve", str(broken), "--out", str(tmp_path / "never")])
    assert failed.exit_code == 2 and "broken.toml: [dynamics] f[0]: attribute access" in " ".join(failed.output.split())
    assert not (tmp_path / "never").exists()


def test_solve_with_a_budget_a_storage_directory_and_a_local_dask_cluster(tmp_path):
    """--storage DIR keeps the post boxes there; --budget too small refuses with the estimate;
    --scheduler local solves on 2 workers with the same summary and the same controller file."""
    pytest.importorskip("distributed")
    import symcontrol as sc

    problem = tmp_path / "line.toml"
    problem.write_text(LINE_PROBLEM)
    boxes = tmp_path / "boxes"
    boxes.mkdir()
    on_disk = runner.invoke(app, ["solve", str(problem), "--out", str(tmp_path / "disk"), "-q", "--storage", str(boxes)])
    assert on_disk.exit_code == 0, on_disk.output
    assert [p.suffix for p in boxes.iterdir()] == [".npy"]
    refused = runner.invoke(app, ["solve", str(problem), "--out", str(tmp_path / "no"), "--budget", "1kB",
                                  "--storage", "memory"])
    assert refused.exit_code == 2 and "above the memory budget of 1000 B" in " ".join(refused.output.split())
    bad = runner.invoke(app, ["solve", str(problem), "--out", str(tmp_path / "no"), "--budget", "lots"])
    assert bad.exit_code == 2 and "memory budget must be a number of bytes" in bad.output
    dask = runner.invoke(app, ["solve", str(problem), "--out", str(tmp_path / "dask"), "-q", "--scheduler", "local"])
    assert dask.exit_code == 0, dask.output
    assert "Dask cluster tcp://" in dask.output and "2 workers" in dask.output
    local, remote = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("disk", "dask"))
    for key in ("n_states", "n_transitions", "n_winning", "x0_winning", "closed_loop_status", "status"):
        assert local[key] == remote[key], key
    a, b = (sc.load(tmp_path / d / "controller.scz").result for d in ("disk", "dask"))
    assert np.array_equal(a.value, b.value) and np.array_equal(a.control, b.control)

