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
    model = sc.SymbolicModel.growth_bound(vehicle.system(), half, vehicle.SCOTS_DOMAIN, eta=0.2, inputs=vehicle_inputs, tau=0.3)
    result = sc.synthesize(model, sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    report = sc.audit(result, vehicle.system(), n_pairs=3000, n_runs=0)
    assert report.post_violations > 0 and report.worst_post_margin > 0
    bad = report.reproducers[0]
    again = vehicle.flow(np.array([bad["state"]]), np.array([bad["input"]]), 0.3)[0]
    assert np.allclose(again, bad["successor"])
    assert np.any(again < np.array(bad["box_low"])) or np.any(again > np.array(bad["box_high"]))
    scope = {"np": np, "sc": sc, "system": vehicle.system()}
    exec(bad["snippet"], scope)                      # the reproducer runs as printed
    assert np.array_equal(scope["successor"], again)


@pytest.mark.slow
def test_missions_are_audited_with_their_memory(vehicle_inputs):
    """A patrol on the periodic vehicle: runs keep visiting accepting automaton states as promised; the
    same mission on a model with a halved growth bound shows unsound posts."""
    model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.PAPER_DOMAIN, eta=0.2,
                                          inputs=vehicle_inputs, tau=0.3, periodic=[2])
    labels = {"A": sc.Box([1.4, 5.0], [2.0, 5.6], dims=(0, 1)), "W": vehicle.TARGET}
    mission = sc.Mission(sc.patrol("A", "W"), labels, obstacles=vehicle.OBSTACLES)
    result = sc.synthesize(model, mission, x0=vehicle.X0)
    report = sc.audit(result, vehicle.system(), n_pairs=2000, n_runs=3)
    assert report.post_violations == 0 and report.run_violations == 0 and report.n_runs == 3
    bound = vehicle.growth_bound()
    half = sc.GrowthBound(lambda r0, u, t: 0.5 * bound(r0, u, t), description="halved")
    unsound = sc.SymbolicModel.growth_bound(vehicle.system(), half, vehicle.PAPER_DOMAIN, eta=0.2, inputs=vehicle_inputs, tau=0.3,
                                            periodic=[2])
    report = sc.audit(sc.synthesize(unsound, mission), vehicle.system(), n_pairs=2000, n_runs=0)
    assert report.post_violations > 0


def test_audit_checks_its_arguments(exact_model):
    result = sc.synthesize(exact_model, sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    with pytest.raises(sc.ArgumentTypeError, match="n_pairs must be an integer >= 0"):
        sc.audit(result, vehicle.system(), n_pairs=-1)
    with pytest.raises(sc.ArgumentTypeError, match="needs a SynthesisResult"):
        sc.audit(exact_model, vehicle.system())


def test_sc_audit_stays_the_function_once_its_module_is_imported():
    import symcontrol.control.auditing  # noqa: F401 -- a submodule named like the function would shadow it

    assert callable(sc.audit) and sc.audit.__name__ == "audit"
