"""Growth bounds: the linear (Metzler) form against the matrix exponential, the bridge from
delta-FC bounds, the vehicle's bound against accurate trajectories, and integration margins."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm

import symcontrol as sc
from symcontrol.dynamics.margins import default_margin
from symcontrol.systems import vehicle


def test_metzler_growth_bound_matches_matrix_exponential():
    L = np.array([[-1.0, 0.5, 0.0], [0.2, -0.3, 1.0], [0.0, 0.0, 0.1]])
    w = np.array([0.01, 0.0, 0.02])
    r0 = np.array([0.1, 0.05, 0.2])
    tau = 0.7
    got = sc.GrowthBound.metzler(L, w)(r0, np.zeros((2, 1)), tau)
    integral = np.array([quad(lambda s, i=i: (expm(L * s) @ w)[i], 0, tau, epsabs=1e-14)[0] for i in range(3)])
    expected = expm(L * tau) @ r0 + integral
    np.testing.assert_allclose(got, np.tile(expected, (2, 1)), rtol=1e-10)


def test_metzler_growth_bound_depends_on_input():
    gb = sc.GrowthBound.metzler(lambda u: np.array([[0.0, abs(u[0])], [0.0, 0.0]]))
    r = gb(np.array([0.1, 0.1]), np.array([[0.0], [2.0]]), 1.0)
    np.testing.assert_allclose(r, [[0.1, 0.1], [0.3, 0.1]])


def test_non_metzler_matrix_is_rejected():
    with pytest.raises(sc.BoundError, match="Metzler"):
        sc.GrowthBound.metzler(np.array([[0.0, -1.0], [0.0, 0.0]]))(np.ones(2), np.zeros((1, 1)), 1.0)


def test_bridge_from_delta_fc_bound():
    gb = sc.GrowthBound.from_delta_fc(vehicle.delta_fc_bound())
    r = gb(np.array([0.1, 0.1, 0.1]), np.zeros((3, 2)), 0.3)
    np.testing.assert_allclose(r, (1 + vehicle.C_MAX * 0.3) * 0.1)
    with_gamma = sc.GrowthBound.from_delta_fc(sc.DeltaFCBound.lipschitz(1.0, 2.0), mu=0.3)
    np.testing.assert_allclose(with_gamma(np.array([0.1]), np.zeros((1, 1)), 0.5),
                               [[np.exp(0.5) * 0.1 + 2.0 * np.expm1(0.5) * 0.3]])


def test_vehicle_growth_bound_contains_accurate_trajectories():
    """Every state of the cell ends, under u, in [xi(centre) - r(u), xi(centre) + r(u)]."""
    rng = np.random.default_rng(4)
    inputs = sc.lattice_points(vehicle.INPUT_SET, 0.3)
    r0 = np.array([0.1, 0.1, 0.1])
    radius = vehicle.growth_bound()(r0, inputs, 0.3)
    system = vehicle.system()
    accurate = sc.SolveIVP(rtol=1e-12, atol=1e-13)
    corners = np.array(list(itertools.product((-1, 1), repeat=3)), dtype=float)
    for _ in range(4):
        centre = rng.uniform([1, 1, -3], [9, 9, 3])
        offsets = np.vstack([corners, rng.uniform(-1, 1, size=(24, 3))]) * r0
        for j in range(0, len(inputs), 3):
            u = np.tile(inputs[j], (len(offsets), 1))
            succ = accurate.flow(system, centre + offsets, u, 0.3)
            nominal = vehicle.flow(centre[None], inputs[j][None], 0.3)[0]
            assert np.all(np.abs(succ - nominal) <= radius[j] + 1e-10)


def test_step_doubling_margin_covers_rk4_error():
    system = vehicle.system()
    S = system.sampled(0.3, integrator=sc.RK4(2))
    rng = np.random.default_rng(5)
    x = rng.uniform([0, 0, -3], [10, 10, 3], size=(200, 3))
    u = rng.uniform(-1, 1, size=(200, 2))
    u[:20, 0] = 0.0
    xi = S.post(x, u)
    margin = sc.StepDoublingMargin()(S, x, u, xi)
    error = np.abs(xi - vehicle.flow(x, u, 0.3))
    # the margin estimates truncation error; rounding (1e-15 here) is left to the cover's guard of 1e-9 cells
    assert np.all(error <= margin + 1e-13)
    assert error.max() > 1e-8          # RK4 with 2 substeps is visibly inexact
    assert np.all(margin[:20] == 0)    # standing still is integrated exactly, so no margin


def test_default_margins():
    system = vehicle.system()
    assert isinstance(default_margin(system.sampled(0.3)), sc.NoMargin)
    assert isinstance(default_margin(system.sampled(0.3, integrator=sc.RK4(5))), sc.StepDoublingMargin)
    assert isinstance(default_margin(system.sampled(0.3, integrator=sc.SolveIVP())), sc.ToleranceMargin)
