"""Control systems, S_tau and the integrators."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

import symcontrol as sc
from symcontrol.systems import vehicle


def scots_rk4_scalar(rhs, x, u, tau, nint):
    """SCOTS v0.2's runge_kutta_fixed4, transcribed line by line with Python floats."""
    x = list(x)
    n = len(x)
    h = tau / nint
    for _ in range(nint):
        k0 = rhs(x, u)
        tmp = [x[i] + h / 2 * k0[i] for i in range(n)]
        k1 = rhs(tmp, u)
        tmp = [x[i] + h / 2 * k1[i] for i in range(n)]
        k2 = rhs(tmp, u)
        tmp = [x[i] + h * k2[i] for i in range(n)]
        k3 = rhs(tmp, u)
        x = [x[i] + (h / 6) * (k0[i] + 2 * k1[i] + 2 * k2[i] + k3[i]) for i in range(n)]
    return x


def scots_vehicle_rhs(x, u):
    alpha = math.atan(math.tan(u[1]) / 2.0)
    return [u[0] * math.cos(alpha + x[2]) / math.cos(alpha),
            u[0] * math.sin(alpha + x[2]) / math.cos(alpha),
            u[0] * math.tan(u[1])]


def test_rk4_matches_scots_arithmetic():
    rng = np.random.default_rng(1)
    x = rng.uniform([0, 0, -3], [10, 10, 3], size=(50, 3))
    u = rng.uniform(-1, 1, size=(50, 2))
    ours = sc.RK4(10).flow(vehicle.system(), x, u, 0.3)
    ref = np.array([scots_rk4_scalar(scots_vehicle_rhs, xi, ui, 0.3, 10) for xi, ui in zip(x, u)])
    # numpy's vectorized sin/cos may differ from libm in the last bit; the arithmetic order is the same
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-13)


def test_rk4_converges_on_a_linear_system():
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    B = np.array([[0.0], [1.0]])
    system = sc.ControlSystem(sc.Vectorized(lambda x, u: x @ A.T + u @ B.T), 2, 1)
    x0 = np.array([[1.0, -0.5]])
    u = np.array([[0.7]])
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[:2, 2] = A, B[:, 0] * 0.7
    exact = (expm(aug * 0.5) @ np.array([1.0, -0.5, 1.0]))[:2]
    errors = [np.abs(sc.RK4(k).flow(system, x0, u, 0.5)[0] - exact).max() for k in (2, 4, 8)]
    assert errors[2] < 1e-6
    assert errors[0] / errors[1] > 12 and errors[1] / errors[2] > 12   # fourth order


def test_vehicle_closed_form_matches_accurate_integration():
    rng = np.random.default_rng(2)
    x = rng.uniform([0, 0, -3], [10, 10, 3], size=(40, 3))
    u = rng.uniform(-1, 1, size=(40, 2))
    u[:5, 1] = 0.0        # straight driving: tan(delta) = 0
    u[5:10, 0] = 0.0      # standing still
    system = vehicle.system()
    for t in (0.05, 0.3, 1.0):
        closed = vehicle.flow(x, u, t)
        accurate = sc.SolveIVP(rtol=1e-12, atol=1e-13).flow(system, x, u, t)
        np.testing.assert_allclose(closed, accurate, atol=1e-9)


def test_paper_closed_form_for_y_has_a_sign_error():
    """Section 5 prints y(t) = b/(cos a tan d)[cos(a + w t + th0) - cos(a + th0)] + y0; the sign is wrong."""
    x = np.array([[1.0, 2.0, 0.3]])
    u = np.array([[0.8, 0.6]])
    t = 0.3
    alpha = math.atan(0.5 * math.tan(0.6))
    w = 0.8 * math.tan(0.6)
    bracket = math.cos(alpha + w * t + 0.3) - math.cos(alpha + 0.3)
    as_printed = 2.0 + bracket / (math.cos(alpha) * math.tan(0.6))
    corrected = 2.0 - bracket / (math.cos(alpha) * math.tan(0.6))
    accurate = sc.SolveIVP(rtol=1e-12, atol=1e-13).flow(vehicle.system(), x, u, t)[0, 1]
    assert abs(corrected - accurate) < 1e-10
    assert abs(as_printed - accurate) > 1e-2
    assert abs(vehicle.flow(x, u, t)[0, 1] - accurate) < 1e-10


def test_stationary_input_is_exactly_stationary():
    x = np.array([[0.4, 0.4, 0.0], [9.2, 0.2, -3.4000000000000004]])
    u = np.array([[0.0, 0.9], [0.0, -0.6]])
    assert np.array_equal(vehicle.flow(x, u, 0.3), x)
    assert np.array_equal(sc.RK4(10).flow(vehicle.system(), x, u, 0.3), x)


@pytest.mark.parametrize("integrator", [sc.RK4(10), sc.ClosedForm()])
def test_increments_replay_the_integrator_bitwise(integrator):
    """Translation invariance: x_d + inc_0 + inc_1 + ... equals the full integration bit for bit."""
    system = vehicle.system()
    rng = np.random.default_rng(3)
    theta = rng.uniform(-3, 3, size=(30, 1))
    u = rng.uniform(-1, 1, size=(30, 2))
    rep = np.hstack([np.zeros((30, 2)), theta])
    final, inc = integrator.increments(system, rep, u, 0.3, (0, 1))
    shifted = rep.copy()
    shifted[:, :2] = rng.uniform(0, 10, size=(30, 2))
    full = integrator.flow(system, shifted, u, 0.3)
    replay = shifted[:, :2].copy()
    for k in range(inc.shape[1]):
        replay = replay + inc[:, k, :]
    assert np.array_equal(replay, full[:, :2])
    assert np.array_equal(final[:, 2], full[:, 2])


def test_false_invariance_claim_is_rejected():
    with pytest.raises(sc.BoundError, match="translation invariant in dimension 0"):
        sc.ControlSystem(sc.Vectorized(lambda x, u: np.sin(x) + u), 2, 2, translation_invariant=(0,))


def test_rhs_shape_is_checked():
    with pytest.raises(sc.InvalidSetError, match="must map x of shape"):
        sc.ControlSystem(sc.Vectorized(lambda x, u: x[:, :1]), 2, 1)


def test_sampled_system_post_is_the_flow_at_tau():
    S = vehicle.system().sampled(0.3)
    x = np.array([[1.0, 1.0, 0.5]])
    u = np.array([[0.9, -0.3]])
    assert np.array_equal(S.post(x, u), vehicle.flow(x, u, 0.3))
    with pytest.raises(sc.QuantizationError, match="tau must be a finite positive number"):
        vehicle.system().sampled(0.0)


@pytest.mark.parametrize("args, error, message", [
    ((3, 1, 1), sc.ArgumentTypeError, "rhs must be a function"),
    ((lambda x, u: x, "1", 1), sc.InvalidSetError, "state_dim must be an integer >= 1, got '1'"),
    ((lambda x, u: x, 1.5, 1), sc.InvalidSetError, "state_dim must be an integer >= 1, got 1.5"),
    ((lambda x, u: x, 1, 0), sc.InvalidSetError, "input_dim must be an integer >= 1, got 0"),
])
def test_control_system_arguments_are_checked(args, error, message):
    with pytest.raises(error, match=message):
        sc.ControlSystem(*args)
