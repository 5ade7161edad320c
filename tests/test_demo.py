"""The vehicle demo end to end: the closed loop meets the specification and the files are written."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from symcontrol.demo import VehicleDemoConfig, run_vehicle_demo
from symcontrol.errors import SpecificationError
from symcontrol.systems import vehicle

SUMMARY_KEYS = {
    "n_states", "n_inputs", "n_enabled_pairs", "n_transitions", "abstraction_seconds", "synthesis_seconds",
    "peak_memory_mb", "status", "x0_winning", "reached_target", "collision_free", "steps_in_target_after_arrival",
}


def check_files(out, summary):
    assert SUMMARY_KEYS <= set(json.loads((out / "summary.json").read_text()))
    for stem in ("figure1_workspace", "figure2_inputs", "winning_set"):
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert "<svg" in (out / f"{stem}.svg").read_text()[:2000]
    rows = list(csv.reader(open(out / "trajectory.csv")))
    assert rows[0] == ["t", "x", "y", "theta", "v0", "delta"]
    assert len(rows) == summary["steps_simulated"] + 2
    times = np.array([float(r[0]) for r in rows[1:]])
    np.testing.assert_allclose(np.diff(times), 0.3)


def test_default_demo_meets_the_full_specification(tmp_path):
    result = run_vehicle_demo(out_dir=tmp_path)
    s = result.summary
    assert s["construction"] == "growth-bound" and s["spec"] == "reach-and-stay"
    assert s["status"] == "realizable" and s["x0_winning"] and s["fallback_reason"] is None
    assert s["reached_target"] and s["collision_free"]
    assert s["steps_after_arrival"] == 100 and s["steps_in_target_after_arrival"] == 100
    traj = result.trajectory
    assert not vehicle.OBSTACLES.contains(traj.states).any()
    assert vehicle.TARGET.contains(traj.states[traj.arrival_index:]).all()
    check_files(tmp_path, s)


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
    check_files(tmp_path, s)


def test_theta_is_rejected_for_the_growth_bound_construction():
    with pytest.raises(SpecificationError, match="theta and epsilon belong to the paper"):
        VehicleDemoConfig(construction="growth-bound", theta=0.3)
