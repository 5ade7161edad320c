"""The example systems: f against formulas written apart from it, growth bounds against an accurate integrator."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import symcontrol as sc
from symcontrol.systems import double_integrator, jet_engine, switched_foci

MODULES = [switched_foci, double_integrator, jet_engine]


def switched_reference(x, u):
    """x' = A_p x with the matrices of Liberzon and Morse (1999), as written there."""
    A1 = np.array([[-0.1, 1.0], [-2.0, -0.1]])
    A2 = np.array([[-0.1, 2.0], [-1.0, -0.1]])
    return np.array([(A1 if p == 1 else A2) @ xi for xi, p in zip(x, u[:, 0].round().astype(int))])


def double_integrator_reference(x, u):
    """x' = A x + B u with A = [[0, I], [0, 0]], B = [[0], [I]]."""
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [np.zeros((2, 2)), np.zeros((2, 2))]])
    B = np.vstack([np.zeros((2, 2)), np.eye(2)])
    return x @ A.T + u @ B.T


def jet_engine_reference(x, u, psi_c0=0.3):
    """Krstic, Kanellakopoulos and Kokotovic's Moore-Greitzer model with R = 0, in the original
    coordinates Phi = phi + 1, Psi = psi + psi_c0 + 2, Phi_T = u + 1 (any psi_c0 gives the same)."""
    Phi, Psi, Phi_T = x[:, 0] + 1.0, x[:, 1] + psi_c0 + 2.0, u[:, 0] + 1.0
    psi_compressor = psi_c0 + 1.0 + 1.5 * Phi - 0.5 * Phi**3
    return np.stack([-Psi + psi_compressor, (Phi - Phi_T) / jet_engine.BETA**2], axis=1)


def random_pairs(module, rng, count=200):
    system = module.system()
    x = rng.uniform(-3.0, 3.0, size=(count, system.state_dim))
    if module is switched_foci:
        u = rng.choice([1.0, 2.0], size=(count, 1))
    else:
        u = system.sample_inputs(count, rng)
    return system, x, u


@pytest.mark.parametrize("module, reference", [(switched_foci, switched_reference),
                                               (double_integrator, double_integrator_reference),
                                               (jet_engine, jet_engine_reference)])
def test_f_matches_the_published_formula(module, reference):
    system, x, u = random_pairs(module, np.random.default_rng(7))
    expected = reference(x, u)
    pointwise = np.array([module.f(xi, ui) for xi, ui in zip(x, u)])
    np.testing.assert_allclose(pointwise, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(system.rhs(x, u), expected, rtol=1e-12, atol=1e-12)   # compiled
    np.testing.assert_allclose(module.rhs(x, u), expected, rtol=1e-12, atol=1e-12)   # the audit's numpy


@pytest.mark.parametrize("module, r0, tau", [(switched_foci, 0.05, 1.5), (double_integrator, 0.1, 0.5),
                                             (jet_engine, 0.05, 0.2)])
def test_growth_bound_holds_along_accurate_trajectories(module, r0, tau):
    """|xi_x(tau) - xi_c(tau)| <= r(tau) componentwise for states x of the cell [c - r0, c + r0]."""
    rng = np.random.default_rng(11)
    system, centres, inputs = random_pairs(module, rng, count=12)
    centres *= 0.3   # keep the jet engine's cubic tame over tau
    n = system.state_dim
    radius0 = np.full(n, r0)
    bound = module.growth_bound()(radius0, inputs, tau)
    per_cell = 64
    x = np.repeat(centres, per_cell + 1, axis=0)
    x[np.arange(x.shape[0]) % (per_cell + 1) != 0] += rng.uniform(-r0, r0, size=(12 * per_cell, n))
    u = np.repeat(inputs, per_cell + 1, axis=0)
    P = x.shape[0]
    sol = solve_ivp(lambda _t, y: module.rhs(y.reshape(P, n), u).ravel(), (0.0, tau), x.ravel(),
                    method="DOP853", rtol=1e-11, atol=1e-13)
    final = sol.y[:, -1].reshape(12, per_cell + 1, n)
    spread = np.abs(final - final[:, :1, :]).max(axis=1)
    assert np.all(spread <= bound + 1e-9)


def test_switched_boxes_span_more_than_100_cells_at_tau_3_7():
    """The benchmark's point: e^{L_p tau} of the componentwise bound is about 130 at tau = 3.7."""
    eta = 0.0125
    radius = switched_foci.growth_bound()(np.full(2, eta / 2), switched_foci.MODES, 3.7)
    assert np.all(2 * radius / eta > 100)


def test_jet_engine_metzler_bound_dominates_the_jacobian():
    phi = np.linspace(-10.0, 10.0, 20001)
    assert np.max(-3.0 * phi - 1.5 * phi**2) <= jet_engine.L[0, 0]


def test_jet_engine_equilibrium_cell_is_its_own_successor():
    """For u = 0 the origin is an equilibrium, so its cell's successors include it."""
    inputs = sc.lattice_points(jet_engine.INPUT_SET, 0.5)
    model = sc.SymbolicModel.growth_bound(jet_engine.system(), jet_engine.growth_bound(),
                                          sc.Box([-0.5, -0.5], [0.5, 0.5]), eta=0.05, inputs=inputs, tau=0.2)
    origin = int(model.grid.containing_cells([0.0, 0.0])[0])
    zero = int(np.flatnonzero(inputs[:, 0] == 0.0)[0])
    assert origin in model.successors(origin, zero)
