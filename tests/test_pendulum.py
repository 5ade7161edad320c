"""The damped pendulum (:mod:`symcontrol.systems.pendulum`).

Ground truth is derived here, not read from the module: Khalil's pendulum equation written with
physical constants (a mass, a length, a friction coefficient and a torque at the pivot), its
energy balance along trajectories integrated by scipy's DOP853 at tight tolerances, and the
benchmark's quick problem (``benchmarks/verified.py --quick``, case ``pendulum``) loaded from the
script itself and solved on an RK4 model.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import symcontrol as sc
from symcontrol.systems import pendulum

# Khalil's constants, chosen apart from the module's normalized ones: g / l = 9.81, k / m = 0.1.
MASS, LENGTH, FRICTION, G = 0.5, 2.0, 0.05, 19.62
BENCHMARK = Path(__file__).resolve().parents[1] / "benchmarks" / "verified.py"


def khalil_rhs(states: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``m l theta'' = -m g sin(theta) - k l theta' + T / l`` (Khalil, Section 1.2.1, a torque ``T`` at
    the pivot), with ``u = T / (m l^2)`` the torque per unit inertia."""
    theta, omega = states[:, 0], states[:, 1]
    torque = np.asarray(u, dtype=float).reshape(-1) * MASS * LENGTH**2
    acceleration = (-MASS * G * np.sin(theta) - FRICTION * LENGTH * omega + torque / LENGTH) / (MASS * LENGTH)
    return np.stack([omega, acceleration], axis=1)


def random_pairs(rng, count=300):
    states = rng.uniform([-2 * math.pi, -8.0], [2 * math.pi, 8.0], size=(count, 2))
    return states, rng.uniform(-2.0, 2.0, size=(count, 1))


def test_f_is_khalils_pendulum_equation():
    states, u = random_pairs(np.random.default_rng(3))
    expected = khalil_rhs(states, u)
    pointwise = np.array([pendulum.f(x, v) for x, v in zip(states, u)])
    np.testing.assert_allclose(pointwise, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(pendulum.system().rhs(states, u), expected, rtol=1e-12, atol=1e-12)   # compiled
    np.testing.assert_allclose(pendulum.rhs(states, u), expected, rtol=1e-12, atol=1e-12)            # numpy


def test_f_is_periodic_in_the_angle_and_the_grid_tiles_the_turn():
    states, u = random_pairs(np.random.default_rng(4))
    for turns in (-2, 1, 3):
        shifted = states + [turns * 2 * math.pi, 0.0]
        np.testing.assert_allclose(pendulum.rhs(shifted, u), pendulum.rhs(states, u), rtol=0, atol=1e-12)
    grid = sc.Grid(pendulum.DOMAIN, pendulum.ETA, periodic=pendulum.PERIODIC)
    assert grid.shape == (256, 201) and grid.periodic == (0,)
    assert abs(grid.shape[0] * grid.eta[0] - 2 * math.pi) < 1e-12
    assert pendulum.TARGET.contains(np.array([[-math.pi + 0.2, 1.0], [math.pi - 0.2, -1.0]]), grid.period).all()
    assert not pendulum.TARGET.contains(np.array([[0.0, 0.0], [math.pi, 2.5]]), grid.period).any()


def test_energy_balance_along_accurate_trajectories():
    """``E = omega^2 / 2 + (g / l)(1 - cos(theta))`` changes by ``int (u omega - (k / m) omega^2) dt``."""
    rng = np.random.default_rng(5)
    states, u = random_pairs(rng, count=6)
    p = len(states)

    def augmented(_t, y):
        x = y[: 2 * p].reshape(p, 2)
        power = u[:, 0] * x[:, 1] - FRICTION / MASS * x[:, 1] ** 2
        return np.concatenate([khalil_rhs(x, u).ravel(), power])

    sol = solve_ivp(augmented, (0.0, 2.0), np.concatenate([states.ravel(), np.zeros(p)]), method="DOP853",
                    rtol=1e-11, atol=1e-12)
    assert sol.success
    final = sol.y[: 2 * p, -1].reshape(p, 2)

    def energy(x):
        return 0.5 * x[:, 1] ** 2 + G / LENGTH * (1 - np.cos(x[:, 0]))

    np.testing.assert_allclose(energy(final) - energy(states), sol.y[2 * p:, -1], atol=1e-8)
    module = solve_ivp(lambda _t, y: pendulum.rhs(y.reshape(p, 2), u).ravel(), (0.0, 2.0), states.ravel(),
                       method="DOP853", rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(module.y[:, -1].reshape(p, 2), final, atol=1e-8)


def test_growth_bound_holds_along_accurate_trajectories():
    """``|xi_x(tau) - xi_c(tau)| <= r(tau)`` for states ``x`` of cells ``[c - r0, c + r0]`` in the domain."""
    rng = np.random.default_rng(6)
    r0 = np.asarray(pendulum.ETA) / 2
    centres = rng.uniform([-math.pi, -6.5], [math.pi, 6.5], size=(10, 2))
    inputs = pendulum.INPUTS[rng.integers(len(pendulum.INPUTS), size=10)]
    bound = pendulum.growth_bound()(r0, inputs, pendulum.TAU)
    per_cell = 32
    x = np.repeat(centres, per_cell + 1, axis=0)
    x[np.arange(len(x)) % (per_cell + 1) != 0] += rng.uniform(-r0, r0, size=(10 * per_cell, 2))
    u = np.repeat(inputs, per_cell + 1, axis=0)
    p = len(x)
    sol = solve_ivp(lambda _t, y: khalil_rhs(y.reshape(p, 2), u).ravel(), (0.0, pendulum.TAU), x.ravel(),
                    method="DOP853", rtol=1e-11, atol=1e-13)
    final = sol.y[:, -1].reshape(10, per_cell + 1, 2)
    spread = np.abs(final - final[:, :1, :]).max(axis=1)
    assert np.all(spread <= bound + 1e-9)


def benchmark_case():
    spec = importlib.util.spec_from_file_location("verified_benchmark", BENCHMARK)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module            # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module.CASES["pendulum"](True)


def test_the_benchmarks_quick_swing_up_is_won_from_x0_with_rk4():
    """The case ``benchmarks/verified.py --quick`` solves, on the unverified RK4 model: x0 (the
    downward rest) wins the reach game, the closed loop reaches the upright band against an accurate
    integration of Khalil's equation, and staying in the band is out of reach."""
    case = benchmark_case()
    assert case.x0 == (0.0, 0.0) and case.tau == 0.5 and case.options == {"periodic": (0,)}
    model = sc.SymbolicModel.growth_bound(case.system, case.growth_bound, case.domain, eta=case.eta,
                                          inputs=case.inputs, tau=case.tau, integrator=sc.RK4(10), **case.options)
    result = sc.synthesize(model, case.spec)
    assert result.is_winning(case.x0)
    controller = sc.ConcreteController(result)
    state = np.array(case.x0, dtype=float)
    for step in range(result.value_at(case.x0)):
        u = np.asarray(controller(state), dtype=float).reshape(1, 1)
        sol = solve_ivp(lambda _t, y, u=u: khalil_rhs(y[None, :], u)[0], (0.0, case.tau), state, method="DOP853",
                        rtol=1e-11, atol=1e-12)
        state = np.array([math.remainder(sol.y[0, -1], 2 * math.pi), sol.y[1, -1]])   # the angle in the turn
        upright = math.pi - abs(state[0]) <= 0.3 and abs(state[1]) <= 2.0
        if upright:
            break
    assert upright, (step, state)
    assert sc.synthesize(model, sc.ReachAndStay(pendulum.TARGET)).n_winning == 0
