"""The vehicle demo end to end: the closed loop meets the specification and the files are written."""

from __future__ import annotations

import csv
import json
from fractions import Fraction

import numpy as np
import pytest

from symcontrol.app.demo import VehicleDemoConfig, _check_summary, run_vehicle_demo, time_of_step
from symcontrol.core.errors import SpecificationError
from symcontrol.systems import vehicle
from paths import crossing_trajectory

SUMMARY_KEYS = {
    "n_states", "n_inputs", "n_enabled_pairs", "n_transitions", "abstraction_seconds", "synthesis_seconds",
    "peak_memory_mb", "status", "n_winning", "n_winning_in_target", "x0_winning", "reached_target",
    "collision_free", "steps_in_target_after_arrival", "arrival_step", "arrival_time_s", "value_at_x0",
    "value_at_x0_meaning", "check_between_instants", "guarantee", "units",
}


def check_files(out, summary):
    written = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(written)
    for stem in ("figure1_workspace", "figure2_inputs", "winning_set"):
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert "<svg" in (out / f"{stem}.svg").read_text()[:2000]
    rows = list(csv.reader(open(out / "trajectory.csv")))
    assert rows[0] == ["t", "x", "y", "theta", "v0", "delta"]
    assert len(rows) == summary["steps_simulated"] + 2
    times = np.array([float(r[0]) for r in rows[1:]])
    np.testing.assert_allclose(np.diff(times), 0.3)


def brute_force_contact_free(trajectory, points_per_period=1000):
    """Whether the closed form, sampled finely, ever puts the path in an obstacle (independent of the check)."""
    t = np.linspace(0.0, 0.3, points_per_period + 1)[1:-1]
    x = np.repeat(trajectory.states[:-1], t.size, axis=0)
    u = np.repeat(trajectory.inputs, t.size, axis=0)
    times = np.tile(t, trajectory.n_steps)                    # vehicle.flow is numpy, elementwise in t too
    return not vehicle.OBSTACLES.contains(vehicle.flow(x, u, times)).any()


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """``symcontrol demo vehicle`` with its defaults, run once for the tests that read it."""
    out = tmp_path_factory.mktemp("demo")
    return out, run_vehicle_demo(out_dir=out)


def test_default_demo_meets_the_full_specification(default_run):
    tmp_path, result = default_run
    s = result.summary
    assert s["construction"] == "growth-bound" and s["spec"] == "reach-and-stay"
    assert s["status"] == "realizable" and s["x0_winning"] and s["fallback_reason"] is None
    assert s["reached_target"] and s["collision_free"]
    assert s["steps_after_arrival"] == 100 and s["steps_in_target_after_arrival"] == 100
    traj = result.trajectory
    assert not vehicle.OBSTACLES.contains(traj.states).any()
    assert vehicle.TARGET.contains(traj.states[traj.arrival_index:]).all()
    check_files(tmp_path, s)


def test_demo_status_is_about_x0_and_counts_leave_the_target_out(default_run):
    _, result = default_run
    s, res = result.summary, result.result
    np.testing.assert_array_equal(res.x0, vehicle.X0)         # synthesis was asked about x0
    assert s["message"].startswith("x0 = [0.4, 0.4, 0.0] wins with value")
    target = res.cells.target
    assert s["n_winning"] == int((res.winning & ~target).sum())
    assert s["n_winning_in_target"] == int((res.winning & target).sum()) > 0
    assert s["value_at_x0"] == int(res.value[res.winning_cells_containing(vehicle.X0)].min())
    assert "rank" in s["value_at_x0_meaning"] and "outside W" in s["value_at_x0_meaning"]
    # what the value promises, read off the run: it spends at most that many periods outside W in all
    outside = ~result.trajectory.inside(vehicle.TARGET)
    assert 0 < int(outside.sum()) <= s["value_at_x0"]


def test_summary_times_are_decimal_seconds_and_fields_say_their_units(default_run):
    tmp_path, result = default_run
    s = result.summary
    # tau = 0.3 s: the arrival time is the decimal k * 3/10, not its floating-point product.
    assert s["arrival_time_s"] == float(Fraction(3, 10) * s["arrival_step"])
    assert len(repr(s["arrival_time_s"]).split(".")[1]) == 1
    assert "arrival_time" not in s                             # every time field names its unit
    assert s["units"]["arrival_time_s"] == "s" and s["units"]["tau"] == "s"
    assert s["units"]["arrival_step"].startswith("sampling periods")
    assert s["units"]["value_at_x0"] == "see value_at_x0_meaning"
    assert json.loads((tmp_path / "summary.json").read_text())["arrival_time_s"] == s["arrival_time_s"]


def test_time_of_step_rounds_to_what_tau_resolves():
    assert 194 * 0.3 == 58.199999999999996                    # the product the issue saw
    assert time_of_step(194, 0.3) == 58.2
    assert time_of_step(1361, 0.05) == 68.05
    assert time_of_step(7, 0.125) == 0.875
    assert time_of_step(3, 1 / 3) == 1.0


def test_the_check_between_instants_is_reported_as_a_check(default_run):
    _, result = default_run
    check = result.summary["check_between_instants"]
    assert "not a guarantee" in check["kind"]
    assert check["contact_free"] is True and check["n_contacts"] == 0 and check["contacts"] == []
    assert brute_force_contact_free(result.trajectory)          # agrees with fine sampling of the closed form
    assert "collision_free_between_samples" not in result.summary


def test_contacts_are_listed_with_times_and_depth():
    traj = crossing_trajectory()
    check = _check_summary(traj, traj.contacts(vehicle.OBSTACLES))
    assert check["contact_free"] is False and check["n_contacts"] == 1
    (contact,) = check["contacts"]
    assert contact["obstacle_lower"] == [1.0, 0.0] and contact["obstacle_upper"] == [1.2, 9.0]
    assert (contact["entry_time_s"], contact["exit_time_s"]) == (0.5, 0.7)
    assert contact["depth"] == pytest.approx(0.1)
    assert check["max_depth"] == pytest.approx(0.1)
    assert "inside an obstacle between sampling instants 1 time" in check["note"]
    assert "guarantee covers the sampling instants only" in check["note"]


def test_losing_x0_is_reported_without_a_closed_loop(tmp_path):
    """At tau = 0.2 the vehicle's x0 loses both specifications (``symcontrol demo vehicle --tau 0.2``)."""
    result = run_vehicle_demo(VehicleDemoConfig(tau=0.2), out_dir=tmp_path)
    s = result.summary
    assert s["status"] == "unrealizable" and not s["x0_winning"] and not s["simulated_x0_winning"]
    assert "no controller from x0" in s["message"]
    assert s["closed_loop_status"] == "initial-state-losing" and s["steps_simulated"] == 0
    assert s["check_between_instants"]["contact_free"] is None
    assert s["value_at_x0"] is None and s["guarantee"].startswith("none")
    assert {"figure1_workspace.png", "figure2_inputs.png"} <= set(s["files"])


def test_theta_is_rejected_for_the_growth_bound_construction():
    with pytest.raises(SpecificationError, match="theta and epsilon belong to the paper"):
        VehicleDemoConfig(construction="growth-bound", theta=0.3)


def test_negative_step_counts_are_rejected_before_any_work():
    with pytest.raises(SpecificationError,
                       match=r"steps_after_arrival \(--steps-after-arrival\) must be an integer >= 0, got -5"):
        VehicleDemoConfig(steps_after_arrival=-5)
    with pytest.raises(SpecificationError, match=r"max_steps must be an integer >= 0, got 2.5"):
        VehicleDemoConfig(max_steps=2.5)


@pytest.mark.slow
def test_paper_demo_solves_reach_avoid_and_reports_reach_and_stay(tmp_path):
    """The paper's S_qD at eta = theta = epsilon = 0.05: reach-and-stay is unrealizable, reach-avoid wins."""
    result = run_vehicle_demo(VehicleDemoConfig(construction="paper"), out_dir=tmp_path)
    s = result.summary
    assert s["n_states"] == 5_050_125 and s["n_inputs"] == 49
    assert s["status"] == "unrealizable" and not s["x0_winning"]
    assert s["simulated_spec"] == "reach-avoid" and s["simulated_x0_winning"]
    assert "reach-avoid part was solved" in s["fallback_reason"]
    assert s["reached_target"] and s["collision_free"]
    assert result.trajectory.status == "target-reached"
    assert vehicle.TARGET.contains(result.trajectory.states[-1])
    # value_at_x0 is the worst case of the steps to W: the run takes no more.
    assert "sampling periods" in s["value_at_x0_meaning"]
    assert s["steps_simulated"] <= s["value_at_x0"]
    check_files(tmp_path, s)


def test_the_sequence_mission_demo_visits_a_then_b_then_w(tmp_path):
    """`--spec sequence`: visit A, then B, then W avoiding the obstacles, at eta = 0.2; the summary gives
    the automaton states, winning cells per automaton state and the first visit of each label, in order."""
    from symcontrol.app.demo import VehicleDemoConfig, run_vehicle_demo

    result = run_vehicle_demo(VehicleDemoConfig(spec="sequence"), tmp_path, figures=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["simulated_spec"] == "mission" and s["x0_winning"] and s["status"] == "realizable"
    assert s["automaton_states"] == ["visited 0", "visited 1", "visited 2", "visited 3"]
    assert set(s["n_winning_per_automaton_state"]) == set(s["automaton_states"])
    visits = s["first_visits"]
    assert visits["A"]["step"] < visits["B"]["step"] < visits["W"]["step"] == s["steps_simulated"]
    assert s["automaton_state_at_end"] == "visited 3" and s["collision_free"]
    assert result.trajectory.automaton_states[-1] == 3


def test_the_demo_applies_the_smooth_choice_by_default(tmp_path):
    """Figure 2's chattering steering is the least-value choice at work; the demo applies the admissible
    input closest to the previous one, which changes the inputs less, and still reaches and stays in W."""
    from symcontrol.app.demo import VehicleDemoConfig, run_vehicle_demo

    smooth = run_vehicle_demo(VehicleDemoConfig(audit_pairs=0, audit_runs=0), figures=False)
    fastest = run_vehicle_demo(VehicleDemoConfig(choose="least-value", audit_pairs=0, audit_runs=0), figures=False)
    assert smooth.summary["input_choice"] == "smooth" and fastest.summary["input_choice"] == "least-value"
    variation = [np.abs(np.diff(r.trajectory.inputs, axis=0)).sum() for r in (smooth, fastest)]
    assert variation[0] < 0.9 * variation[1]
    assert smooth.summary["reached_target"] and smooth.summary["steps_in_target_after_arrival"] == 100
