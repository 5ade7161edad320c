"""The cart-pole (:mod:`symcontrol.systems.cartpole`).

Ground truth is derived here, not read from the module: Florian's frictionless equations in their
mass-matrix form (a 2 x 2 linear solve per state), the energy and momentum the frictionless system
conserves, trajectories integrated by scipy's DOP853 at tight tolerances, and Barto, Sutton and
Anderson's failure conditions checked on closed-loop runs integrated by this file's own integrator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import symcontrol as sc
from symcontrol.systems import cartpole

# Barto, Sutton and Anderson's constants, written again here (the module's are what is under test).
CART_MASS, POLE_MASS, HALF_LENGTH, GRAVITY = 1.0, 0.1, 0.5, 9.8
TRACK, THETA_MAX = 2.4, math.radians(12.0)


def mass_matrix_rhs(states: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """``(x', v', theta', omega')`` per row, from Florian's frictionless equations in mass-matrix form::

        [[m_c + m_p, m_p l cos th], [m_p l cos th, 4/3 m_p l^2]] [x'', th'']
            = [F + m_p l om^2 sin th, m_p g l sin th]
    """
    states = np.atleast_2d(np.asarray(states, dtype=float))
    forces = np.broadcast_to(np.asarray(forces, dtype=float).reshape(-1), (states.shape[0],))
    v, theta, omega = states[:, 1], states[:, 2], states[:, 3]
    cos, sin = np.cos(theta), np.sin(theta)
    mass = np.empty((states.shape[0], 2, 2))
    mass[:, 0, 0] = CART_MASS + POLE_MASS
    mass[:, 0, 1] = mass[:, 1, 0] = POLE_MASS * HALF_LENGTH * cos
    mass[:, 1, 1] = 4.0 / 3.0 * POLE_MASS * HALF_LENGTH**2
    generalized = np.stack([forces + POLE_MASS * HALF_LENGTH * omega**2 * sin,
                            POLE_MASS * GRAVITY * HALF_LENGTH * sin], axis=1)
    acc = np.linalg.solve(mass, generalized[:, :, None])[:, :, 0]
    return np.stack([v, acc[:, 0], omega, acc[:, 1]], axis=1)


def accurate_flow(rhs, states: np.ndarray, forces: np.ndarray, t: float) -> np.ndarray:
    """The states after ``t`` under constant forces, all rows in one stacked DOP853 solve."""
    states = np.atleast_2d(np.asarray(states, dtype=float))
    p = states.shape[0]
    forces = np.broadcast_to(np.asarray(forces, dtype=float).reshape(-1), (p,))
    solution = solve_ivp(lambda _t, y: rhs(y.reshape(p, 4), forces).ravel(), (0.0, t), states.ravel(),
                         method="DOP853", rtol=1e-12, atol=1e-12)
    assert solution.success
    return solution.y[:, -1].reshape(p, 4)


def module_rhs(states: np.ndarray, forces: np.ndarray) -> np.ndarray:
    return np.array([cartpole.f(x, (u,)) for x, u in zip(states, forces)], dtype=float)


def energy(states: np.ndarray) -> np.ndarray:
    """Kinetic plus potential energy: the pole is a rod of length 2 l (inertia m_p l^2 / 3 about its centre)."""
    v, theta, omega = states[:, 1], states[:, 2], states[:, 3]
    kinetic = (0.5 * (CART_MASS + POLE_MASS) * v**2 + POLE_MASS * HALF_LENGTH * v * omega * np.cos(theta)
               + 0.5 * (4.0 / 3.0) * POLE_MASS * HALF_LENGTH**2 * omega**2)
    return kinetic + POLE_MASS * GRAVITY * HALF_LENGTH * np.cos(theta)


def momentum(states: np.ndarray) -> np.ndarray:
    """Horizontal momentum of cart and pole (the only horizontal external force is F)."""
    return (CART_MASS + POLE_MASS) * states[:, 1] + POLE_MASS * HALF_LENGTH * states[:, 3] * np.cos(states[:, 2])


def test_f_is_florians_frictionless_cart_pole_in_mass_matrix_form():
    rng = np.random.default_rng(1)
    states = rng.uniform([-3, -3, -math.pi, -5], [3, 3, math.pi, 5], size=(400, 4))
    forces = rng.uniform(-10, 10, size=400)
    expected = mass_matrix_rhs(states, forces)
    np.testing.assert_allclose(module_rhs(states, forces), expected, rtol=1e-12, atol=1e-12)
    # the compiled batch the abstraction integrates is the same function
    np.testing.assert_allclose(cartpole.system().rhs(states, forces[:, None]), expected, rtol=1e-12, atol=1e-12)


def test_f_conserves_energy_unforced_and_momentum_grows_by_the_impulse():
    rng = np.random.default_rng(2)
    states = rng.uniform([-1, -1, -0.5, -1], [1, 1, 0.5, 1], size=(6, 4))
    unforced = accurate_flow(module_rhs, states, np.zeros(6), 2.0)
    np.testing.assert_allclose(energy(unforced), energy(states), rtol=0, atol=1e-9)
    np.testing.assert_allclose(momentum(unforced), momentum(states), rtol=0, atol=1e-9)
    pushed = accurate_flow(module_rhs, states, np.full(6, 3.0), 0.5)
    np.testing.assert_allclose(momentum(pushed) - momentum(states), 3.0 * 0.5, rtol=0, atol=1e-9)


def test_module_constants_are_barto_sutton_and_andersons():
    assert (cartpole.CART_MASS, cartpole.POLE_MASS, cartpole.HALF_LENGTH, cartpole.GRAVITY) == (1.0, 0.1, 0.5, 9.8)
    assert cartpole.FORCE_MAX == 10.0 and cartpole.INPUTS.min() == -10.0 and cartpole.INPUTS.max() == 10.0
    inside = np.array([[2.4, 5.0, THETA_MAX, -5.0], [-2.4, 0.0, -THETA_MAX, 0.0]])
    outside = np.array([[2.41, 0.0, 0.0, 0.0], [0.0, 0.0, math.radians(12.1), 0.0]])
    assert cartpole.SAFE.contains(inside).all() and not cartpole.SAFE.contains(outside).any()
    grid = sc.Grid(cartpole.DOMAIN, cartpole.ETA)
    assert grid.n_cells * len(cartpole.INPUTS) >= 10**8       # the benchmark's size


def test_growth_bound_contains_accurately_integrated_trajectories_from_the_cells():
    r0 = np.asarray(cartpole.ETA) / 2
    radii = cartpole.growth_bound()(r0, cartpole.INPUTS, cartpole.TAU)
    assert radii.shape == (16, 4) and np.all(np.isfinite(radii)) and np.all(radii >= r0)
    rng = np.random.default_rng(3)
    lo, hi = np.array(cartpole.DOMAIN.lower), np.array(cartpole.DOMAIN.upper)
    centres = np.vstack([rng.uniform(lo, hi, size=(40, 4)), lo, hi, [lo[0], hi[1], lo[2], hi[3]]])
    choice = rng.integers(0, 16, size=len(centres))
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * 4, indexing="ij")).reshape(4, -1).T      # 16 corners
    offsets = np.vstack([np.zeros((1, 4)), corners, rng.uniform(-1, 1, size=(8, 4))]) * r0
    starts = (centres[:, None, :] + offsets[None]).reshape(-1, 4)
    forces = np.repeat(cartpole.INPUTS[choice, 0], len(offsets))
    ends = accurate_flow(mass_matrix_rhs, starts, forces, cartpole.TAU).reshape(len(centres), len(offsets), 4)
    spread = np.abs(ends - ends[:, :1])                     # from the centre's own trajectory
    assert np.all(spread <= radii[choice][:, None, :])
    # and not vacuous: the corners reach more than half the radius in every coordinate
    assert np.all(spread.max(axis=(0, 1)) > 0.5 * radii.max(axis=0))


def test_posts_of_a_coarse_model_contain_the_real_successors():
    """The whole post (RK4 nominal successor, its margin, the growth bound, the cover) on a coarse grid."""
    eta = [4 * e for e in cartpole.ETA]
    system = cartpole.system()
    model = sc.SymbolicModel.growth_bound(system, cartpole.growth_bound(), cartpole.DOMAIN, eta=eta,
                                          inputs=cartpole.INPUTS, tau=cartpole.TAU)
    assert model.n_enabled_pairs > 0
    result = sc.synthesize(model, sc.Safety(safe=cartpole.SAFE))
    report = sc.audit(result, system, n_pairs=3000, n_runs=0)
    assert report.n_pairs == 3000 and report.post_violations == 0, report.summary()


#: A coarse grid (33 x 31 x 31 x 31 states) on which the safety game is still won.
COARSE_ETA = (0.15, 2.0 / 15, math.radians(0.8), 2.0 / 15)


@pytest.fixture(scope="module")
def coarse():
    system = cartpole.system()
    model = sc.SymbolicModel.growth_bound(system, cartpole.growth_bound(), cartpole.DOMAIN, eta=COARSE_ETA,
                                          inputs=cartpole.INPUTS, tau=cartpole.TAU)
    return system, sc.synthesize(model, sc.Safety(safe=cartpole.SAFE))


def closed_loop(result, x0, steps: int) -> np.ndarray:
    """The controller's inputs applied to this file's own integration of Florian's equations."""
    controller = sc.ConcreteController(result)
    states = [np.asarray(x0, dtype=float)]
    for _ in range(steps):
        force = controller.decide(states[-1]).input[0]       # raises if the state is in no winning cell
        states.append(accurate_flow(mass_matrix_rhs, states[-1], [force], cartpole.TAU)[0])
    return np.array(states)


def barto_safe(states: np.ndarray) -> np.ndarray:
    return (np.abs(states[:, 0]) <= TRACK) & (np.abs(states[:, 2]) <= THETA_MAX)


@pytest.mark.slow
def test_coarse_safety_controller_balances_from_the_origin_and_from_x0(coarse):
    _, result = coarse
    assert result.status == sc.Status.REALIZABLE
    assert 0 < result.n_winning < result.model.n_states         # a controller, and a non-trivial one
    assert result.is_winning((0.0, 0.0, 0.0, 0.0)) and result.is_winning(cartpole.X0)
    # a state the pole cannot be saved from: 11 degrees and falling further at 2 rad/s. theta'' falls
    # as F grows, and even the largest push leaves the pole past 12 degrees at the next instant.
    hopeless = np.array([0.0, 0.0, math.radians(11.0), 2.0])
    assert accurate_flow(mass_matrix_rhs, hopeless, [10.0], cartpole.TAU)[0, 2] > THETA_MAX
    assert not result.is_winning(hopeless)
    for x0 in [(0.0, 0.0, 0.0, 0.0), cartpole.X0]:
        states = closed_loop(result, x0, 150)
        assert barto_safe(states).all()
        assert np.all(np.abs(states[:, [1, 3]]) <= 2.0 + np.array(COARSE_ETA)[[1, 3]] / 2)   # in the domain's cells


@pytest.mark.slow
def test_coarse_simulation_is_the_real_system_and_keeps_the_spec(coarse):
    system, result = coarse
    trajectory = sc.simulate(system, result, cartpole.X0, max_steps=100)
    assert trajectory.status == "max-steps" and trajectory.n_steps == 100
    assert barto_safe(trajectory.states).all() and trajectory.inside(cartpole.SAFE).all()
    replayed = accurate_flow(mass_matrix_rhs, trajectory.states[:-1], trajectory.inputs[:, 0], cartpole.TAU)
    np.testing.assert_allclose(trajectory.states[1:], replayed, rtol=0, atol=1e-7)


@pytest.mark.slow
def test_coarse_model_and_controller_pass_the_audit(coarse):
    system, result = coarse
    report = sc.audit(result, system, n_pairs=3000, n_runs=5, max_steps=100)
    assert report.post_violations == 0 and report.run_violations == 0, report.summary()
