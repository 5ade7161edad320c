"""delta-FC bounds (Definition 2.2): closed-form cases, Theorem 2.5, and the falsifier."""

from __future__ import annotations

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.systems import vehicle

TIMES = np.array([0.0, 0.1, 0.3, 1.0, 2.5])


def test_linear_bound_diagonal_stable():
    """A = diag(-1, -2), B = I: ||e^{At}|| = e^{-t}, int_0^t ||e^{As}|| ds = 1 - e^{-t}."""
    b = sc.DeltaFCBound.linear(np.diag([-1.0, -2.0]), np.eye(2))
    np.testing.assert_allclose(b.beta(0.7, TIMES), 0.7 * np.exp(-TIMES), rtol=1e-12)
    np.testing.assert_allclose(b.gamma(0.3, TIMES), 0.3 * (1 - np.exp(-TIMES)), rtol=1e-9, atol=1e-15)


def test_linear_bound_double_integrator():
    """A = [[0,1],[0,0]], B = [0,1]^T: ||e^{At}|| = 1 + t; ||e^{As}B|| = max(s, 1)."""
    b = sc.DeltaFCBound.linear(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0]))
    np.testing.assert_allclose(b.beta(1.0, TIMES), 1 + TIMES, rtol=1e-12)
    integral = np.where(TIMES <= 1, TIMES, 1 + (TIMES**2 - 1) / 2)
    np.testing.assert_allclose(b.gamma(1.0, TIMES), integral, rtol=1e-9, atol=1e-14)
    assert np.all(b.gamma(1.0, TIMES) >= integral)   # the quadrature error is added, never subtracted


def scalar_lyapunov_case(a):
    """x' = a x + u with V = (x - x')^2: dV <= (2a + 1) V + |u - u'|^2 by Young's inequality."""
    kappa = 2 * a + 1
    beta = lambda r, t: np.sqrt(2 * np.exp(kappa * t)) * r
    factor = (lambda t: 2 * t) if kappa == 0 else (lambda t: 2 * np.expm1(kappa * t) / kappa)
    gamma = lambda r, t: np.sqrt(factor(t)) * r
    return kappa, beta, gamma


@pytest.mark.parametrize("a", [-2.0, -0.5, 0.4])
def test_lyapunov_bound_closed_form(a):
    kappa, beta, gamma = scalar_lyapunov_case(a)
    given = sc.DeltaFCBound.from_lyapunov(np.square, np.square, np.square, kappa, alpha_lower_inverse=np.sqrt)
    inverted = sc.DeltaFCBound.from_lyapunov(np.square, np.square, np.square, kappa)
    r = np.array([0.01, 0.5, 3.0])[:, None]
    for b in (given, inverted):
        np.testing.assert_allclose(b.beta(r, TIMES), beta(r, TIMES), rtol=1e-9)
        np.testing.assert_allclose(b.gamma(r, TIMES), gamma(r, TIMES), rtol=1e-9, atol=1e-15)
    # the numerical inverse rounds up: never below the true beta
    assert np.all(inverted.beta(r, TIMES) >= beta(r, TIMES) * (1 - 1e-15))


def test_lyapunov_bound_with_kappa_zero():
    b = sc.DeltaFCBound.from_lyapunov(np.square, np.square, np.square, 0.0, alpha_lower_inverse=np.sqrt)
    np.testing.assert_allclose(b.gamma(1.0, TIMES), np.sqrt(2 * TIMES), rtol=1e-12)


def test_lyapunov_bound_holds_for_its_system():
    a = -0.5
    kappa, _, _ = scalar_lyapunov_case(a)
    system = sc.ControlSystem(lambda x, u: a * x + u, 1, 1, input_set=sc.Box([-1], [1]),
                              flow=lambda x, u, t: x * np.exp(a * t) + u * np.expm1(a * t) / a)
    bound = sc.DeltaFCBound.from_lyapunov(np.square, np.square, np.square, kappa)
    report = sc.falsify(system, bound, sc.Box([-3], [3]), 1.0, n_samples=4000, n_refine=3)
    assert not report.violated


def test_lipschitz_bound_formulas():
    b = sc.DeltaFCBound.lipschitz(2.0, 0.5)
    np.testing.assert_allclose(b.beta(1.0, TIMES), np.exp(2 * TIMES))
    np.testing.assert_allclose(b.gamma(1.0, TIMES), 0.5 * np.expm1(2 * TIMES) / 2)
    with pytest.raises(sc.BoundError, match="no gamma"):
        sc.DeltaFCBound.lipschitz(1.0).gamma(1.0, 1.0)


def test_falsifier_finds_the_papers_rounded_constant():
    """beta = (1 + 1.267 t) r is slightly optimistic over U = [-1,1]^2: the true constant is
    sqrt(1 + tan(1)^2/4) = 1.26743... (violations near t = 0.03, about 1e-5 relative)."""
    report = sc.falsify(vehicle.system(), vehicle.paper_delta_fc_bound(), vehicle.PAPER_DOMAIN, 0.3, seed=0)
    assert report.violated
    assert 1.0 < report.max_ratio < 1.0001
    assert abs(report.worst["u"][0]) > 0.99 and abs(report.worst["u"][1]) > 0.99   # at the corners of U
    assert vehicle.C_MAX == pytest.approx(np.sqrt(1 + np.tan(1.0) ** 2 / 4), rel=1e-15)
    assert vehicle.C_MAX > 1.267


def test_falsifier_accepts_the_sound_constant_and_the_quantized_inputs():
    system = vehicle.system()
    assert not sc.falsify(system, vehicle.delta_fc_bound(), vehicle.PAPER_DOMAIN, 0.3, seed=0).violated
    finite = sc.lattice_points(vehicle.INPUT_SET, 0.3)
    report = sc.falsify(system, vehicle.paper_delta_fc_bound(), vehicle.PAPER_DOMAIN, 0.3, inputs=finite, seed=0)
    assert not report.violated


def test_falsifier_rejects_a_wrong_bound():
    wrong = sc.DeltaFCBound(lambda r, t: r * (1 + 0 * t), None, description="beta = r")
    report = sc.falsify(vehicle.system(), wrong, vehicle.PAPER_DOMAIN, 0.3, n_samples=2000, seed=1)
    assert report.violated and report.max_ratio > 1.3
    w = report.worst
    # the witness is real: recompute it independently
    a = vehicle.flow(np.array([w["x"]]), np.array([w["u"]]), w["t"])
    b = vehicle.flow(np.array([w["x_prime"]]), np.array([w["u_prime"]]), w["t"])
    assert np.abs(a - b).max() > w["r_state"]


def test_falsifier_samples_every_box_of_a_union_region():
    """A bound that only fails on the second box of the region is still falsified."""
    system = sc.ControlSystem(sc.Vectorized(lambda x, u: np.where(x > 5, 3 * x, 0 * x) + u), 1, 1, input_set=sc.Box([-1], [1]))
    bound = sc.DeltaFCBound(lambda r, t: r * (1 + 0 * t), None)
    report = sc.falsify(system, bound, sc.BoxUnion([sc.Box([-1], [1]), sc.Box([6], [8])]), 1.0,
                        n_samples=1000, n_refine=2, seed=0)
    assert report.violated and 6 <= report.worst["x"][0] <= 8


def test_falsifier_stays_inside_a_union_input_set():
    """U is L-shaped: (1, 1) is a vertex of its bounding box but not in U, and the bound holds on U."""
    U = sc.BoxUnion([sc.Box([0, 0], [1, 0.1]), sc.Box([0, 0], [0.1, 1])])
    system = sc.ControlSystem(sc.Vectorized(lambda x, u: (10 * u[:, 0] * u[:, 1])[:, None] * x), 1, 2, input_set=U,
                              flow=lambda x, u, t: x * np.exp(10 * u[:, 0] * u[:, 1] * t)[:, None])
    bound = sc.DeltaFCBound(lambda r, t: np.exp(1.0 * t) * r, None)     # growth rate 10 u0 u1 <= 1 on U
    report = sc.falsify(system, bound, sc.Box([-1], [1]), 1.0, n_samples=3000, seed=0)
    assert not report.violated
    assert U.contains(np.array(report.worst["u"]))


def test_falsifier_samples_thin_boxes_of_a_union():
    system = sc.ControlSystem(sc.Vectorized(lambda x, u: np.where(x > 5, 3 * x, 0 * x) + u), 1, 1, input_set=sc.Box([-1], [1]))
    bound = sc.DeltaFCBound(lambda r, t: r * (1 + 0 * t), None)
    for thin in (sc.Box([6], [6.0001]), sc.Box([6], [6])):
        report = sc.falsify(system, bound, sc.BoxUnion([sc.Box([0], [4]), thin]), 1.0,
                            n_samples=1000, n_refine=2, seed=0)
        assert report.violated and report.worst["x"][0] >= 6
