"""sc.audit: posts and closed loops against the true dynamics; an unsound model must be caught."""

from __future__ import annotations

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.systems import vehicle


def test_the_demo_model_audits_clean(exact_model):
    result = sc.synthesize(exact_model, sc.ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    report = sc.audit(result, vehicle.system(), n_pairs=5000, n_runs=8, seed=1)
    assert report.n_pairs == 5000 and report.post_violations == 0 and report.worst_post_margin == 0.0
    assert report.n_runs == 8 and report.run_violations == 0 and report.reproducers == ()


def test_a_halved_growth_bound_is_caught(vehicle_inputs):
    """Half the vehicle's growth bound is unsound: real successors leave their post boxes, and the
    reproducer's successor (integrated again here) really lies outside the box it reports."""
    bound = vehicle.growth_bound()
    half = sc.GrowthBound(lambda r0, u, t: 0.5 * bound(r0, u, t), description="halved")
    model = sc.SymbolicModel.growth_bound(vehicle.system(), half, vehicle.SCOTS_DOMAIN, 0.2, vehicle_inputs, 0.3)
    result = sc.synthesize(model, sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    report = sc.audit(result, vehicle.system(), n_pairs=3000, n_runs=0)
    assert report.post_violations > 0 and report.worst_post_margin > 0
    bad = report.reproducers[0]
    again = vehicle.flow(np.array([bad["state"]]), np.array([bad["input"]]), 0.3)[0]
    assert np.allclose(again, bad["successor"])
    assert np.any(again < np.array(bad["box_low"])) or np.any(again > np.array(bad["box_high"]))


def test_audit_checks_its_arguments(exact_model):
    result = sc.synthesize(exact_model, sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    with pytest.raises(sc.ArgumentTypeError, match="n_pairs must be an integer >= 0"):
        sc.audit(result, vehicle.system(), n_pairs=-1)
    with pytest.raises(sc.ArgumentTypeError, match="needs a SynthesisResult"):
        sc.audit(exact_model, vehicle.system())


def test_sc_audit_stays_the_function_once_its_module_is_imported():
    import symcontrol.auditing  # noqa: F401 -- a submodule named like the function would shadow it

    assert callable(sc.audit) and sc.audit.__name__ == "audit"
