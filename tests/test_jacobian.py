"""Automatic growth bounds against an accurate integrator, the vehicle's hand-written bound and
exact (mpmath) matrix exponentials."""

from __future__ import annotations

import math

import numpy as np
import pytest
from mpmath import mp

from symcontrol import Box, BoundError, GrowthBound, lattice_points
from symcontrol.dynamics.falsification import falsify_growth
from symcontrol.dynamics.jacobian import JacobianBound, LocalGrowthBound, metzler_exponential
from symcontrol.dynamics.growth import automatic_growth_bound
from symcontrol.systems import vehicle

TAU = 0.3
VEHICLE_R0 = np.full(3, 0.1)  # eta / 2 for eta = 0.2


def vehicle_f(x, u):
    a = math.atan(math.tan(u[1]) / 2)
    return (u[0] * math.cos(a + x[2]) / math.cos(a), u[0] * math.sin(a + x[2]) / math.cos(a), u[0] * math.tan(u[1]))


def moore_greitzer(x, u):
    """The Moore-Greitzer jet engine model, whose Jacobian depends on the state."""
    return (-x[1] - 1.5 * x[0] ** 2 - 0.5 * x[0] ** 3 + u[0], x[0] - u[1])


def moore_greitzer_vectorized(x, u):
    return np.stack([-x[:, 1] - 1.5 * x[:, 0] ** 2 - 0.5 * x[:, 0] ** 3 + u[:, 0], x[:, 0] - u[:, 1]], axis=1)


MG_DOMAIN = Box([-1.0, -1.0], [1.0, 1.0])
MG_INPUTS = lattice_points(Box([-0.5, -0.5], [0.5, 0.5]), 0.5)
MG_R0 = np.full(2, 0.025)
MG_TAU = 0.2


def _trajectories(f_vectorized, x: np.ndarray, u: np.ndarray, times: np.ndarray) -> np.ndarray:
    """States at ``times`` for each pair (DOP853, tight tolerances): shape ``(P, len(times), n)``."""
    from scipy.integrate import solve_ivp

    p, n = x.shape
    sol = solve_ivp(lambda _t, y: f_vectorized(y.reshape(p, n), u).ravel(), (0.0, times[-1]), x.ravel(),
                    method="DOP853", t_eval=times, rtol=1e-11, atol=1e-12)
    assert sol.success
    return sol.y.reshape(p, n, len(times)).transpose(0, 2, 1)


# -- the vehicle -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def vehicle_global(vehicle_inputs):
    return automatic_growth_bound(vehicle_f, 3, vehicle.SCOTS_DOMAIN)(VEHICLE_R0, vehicle_inputs, TAU)


def test_vehicle_global_bound_matches_the_hand_written_one(vehicle_inputs, vehicle_global):
    hand = vehicle.growth_bound()(VEHICLE_R0, vehicle_inputs, TAU)
    ratio = vehicle_global / hand
    # Over every heading the interval Jacobian finds SCOTS's |v0| / cos(alpha) = |v0| sqrt(tan^2/4 + 1):
    # the measured ratio is 1 in every component, up to the upward rounding.
    assert np.all(ratio >= 1.0 - 1e-12) and np.all(ratio <= 1.0 + 1e-9), ratio.max(axis=0)
    assert np.all(ratio <= 1.5)


def test_vehicle_global_bound_is_sound(vehicle_inputs):
    bound = automatic_growth_bound(vehicle_f, 3, vehicle.SCOTS_DOMAIN)
    report = falsify_growth(vehicle.rhs, bound, vehicle.SCOTS_DOMAIN, VEHICLE_R0, vehicle_inputs, TAU, n_samples=400)
    assert not report.violated, str(report)
    assert report.max_ratio > 0.9  # the bound is attained nearly: the search has teeth


def test_vehicle_local_bound_is_sound_and_tighter(vehicle_inputs, vehicle_global):
    local = automatic_growth_bound(vehicle_f, 3, vehicle.SCOTS_DOMAIN, local=True)
    report = falsify_growth(vehicle.rhs, local, vehicle.SCOTS_DOMAIN, VEHICLE_R0, vehicle_inputs, TAU, n_samples=400)
    assert not report.violated, str(report)
    radii = local(lattice_points(vehicle.SCOTS_DOMAIN, 0.2), VEHICLE_R0, vehicle_inputs, TAU)
    assert np.all(radii <= vehicle_global[None])
    # Headings where sin(alpha + theta) stays away from +-1 over the cell's enclosure gain.
    assert np.mean(radii[:, :, :2]) < 0.97 * np.mean(vehicle_global[:, :2])


def test_a_local_bound_depends_on_the_read_coordinates_only(vehicle_inputs):
    # The vehicle's f reads the heading only: cells that share it share a bound.
    centres = lattice_points(Box([0.0, 0.0, -3.4], [1.0, 0.6, 3.4]), 0.2)
    radii = LocalGrowthBound(vehicle_f, 3)(centres, VEHICLE_R0, vehicle_inputs, TAU)
    direct = JacobianBound(vehicle_f, 3).radii(centres - VEHICLE_R0, centres + VEHICLE_R0, VEHICLE_R0,
                                               vehicle_inputs, TAU)
    np.testing.assert_allclose(radii, direct, rtol=1e-13)


def test_too_small_vehicle_bound_is_caught(vehicle_inputs):
    c = 0.5 * vehicle.C_MAX  # half of SCOTS's constant
    wrong = GrowthBound.metzler(np.array([[0.0, 0.0, c], [0.0, 0.0, c], [0.0, 0.0, 0.0]]))
    report = falsify_growth(vehicle.rhs, wrong, vehicle.SCOTS_DOMAIN, VEHICLE_R0, vehicle_inputs, TAU, n_samples=200)
    assert report.violated and report.worst["component"] in (0, 1)


# -- a Jacobian that depends on the state ------------------------------------------------------

def test_moore_greitzer_bounds_are_sound():
    for local in (False, True):
        bound = automatic_growth_bound(moore_greitzer, 2, MG_DOMAIN, local=local)
        report = falsify_growth(moore_greitzer_vectorized, bound, MG_DOMAIN, MG_R0, MG_INPUTS, MG_TAU, n_samples=500)
        assert not report.violated, (local, str(report))
        assert report.n_unbounded == 0


def test_moore_greitzer_local_bound_is_tighter_than_global():
    global_radii = automatic_growth_bound(moore_greitzer, 2, MG_DOMAIN)(MG_R0, MG_INPUTS, MG_TAU)
    local = automatic_growth_bound(moore_greitzer, 2, MG_DOMAIN, local=True)
    radii = local(lattice_points(MG_DOMAIN, 0.05), MG_R0, MG_INPUTS, MG_TAU)
    assert np.all(np.isfinite(radii)) and np.all(radii <= global_radii[None])
    # Measured: global (0.180, 0.041), local mean (0.035, 0.031).
    mean = radii.mean(axis=(0, 1))
    assert mean[0] < 0.3 * global_radii[:, 0].mean() and mean[1] < 0.9 * global_radii[:, 1].mean()


def test_halved_jacobian_bound_is_caught():
    """The automatic per-cell L scaled by 0.5 claims too little growth."""
    bound = JacobianBound(moore_greitzer, 2)

    def halved(centres, r0, inputs, tau):
        _, _, L, ok = bound.enclosure_and_metzler(centres - r0, centres + r0, inputs, tau)
        assert ok.all()
        S, M, n, _ = L.shape
        return metzler_exponential(0.5 * L.reshape(S * M, n, n), r0, tau).reshape(S, M, n)

    report = falsify_growth(moore_greitzer_vectorized, halved, MG_DOMAIN, MG_R0, MG_INPUTS, MG_TAU, n_samples=200)
    assert report.violated, str(report)
    # The same matrices unscaled pass: the violation is the scaling's.
    def exact(centres, r0, inputs, tau):
        _, _, L, _ = bound.enclosure_and_metzler(centres - r0, centres + r0, inputs, tau)
        S, M, n, _ = L.shape
        return metzler_exponential(L.reshape(S * M, n, n), r0, tau).reshape(S, M, n)

    assert not falsify_growth(moore_greitzer_vectorized, exact, MG_DOMAIN, MG_R0, MG_INPUTS, MG_TAU,
                              n_samples=200).violated


def _decay(x, u):
    return (-x[0] + u[0], -2.0 * x[1] + x[0])


def _decay_vectorized(x, u):
    return np.stack([-x[:, 0] + u[:, 0], -2.0 * x[:, 1] + x[:, 0]], axis=1)


@pytest.mark.parametrize("case", ["moore_greitzer", "vehicle", "long_step"])
def test_a_priori_enclosures_hold_the_trajectories(case):
    rng = np.random.default_rng(3)
    if case == "moore_greitzer":
        f, fv, n, tau, inputs = moore_greitzer, moore_greitzer_vectorized, 2, MG_TAU, MG_INPUTS
        lower = rng.uniform(-1.0, 0.9, (12, 2))
        upper = lower + 10.0 ** rng.uniform(-3, -1, (12, 1))
    elif case == "vehicle":
        f, fv, n, tau, inputs = vehicle_f, vehicle.rhs, 3, TAU, lattice_points(vehicle.INPUT_SET, 0.9)
        lower = rng.uniform([0.0, 0.0, -3.5], [9.8, 9.8, 3.3], (12, 3))
        upper = lower + 0.2
    else:  # tau * |df/dx| >= 1: only enclosures over substeps exist
        f, fv, n, tau, inputs = _decay, _decay_vectorized, 2, 1.5, np.array([[0.0], [1.0]])
        lower = rng.uniform(-1.0, 0.9, (12, 2))
        upper = lower + 0.1
    b_lo, b_hi, _, ok = JacobianBound(f, n).enclosure_and_metzler(lower, upper, inputs, tau)
    assert ok.all()
    times = np.linspace(0.0, tau, 31)
    for j, u in enumerate(inputs):
        for s in range(len(lower)):
            points = np.concatenate([np.where(rng.random((2**n, n)) < 0.5, lower[s], upper[s]),
                                     rng.uniform(lower[s], upper[s], (6, n))])
            states = _trajectories(fv, points, np.repeat(u[None], len(points), axis=0), times)
            slack = 1e-9 * (1.0 + np.abs(states))
            assert np.all(states >= b_lo[s, j] - slack) and np.all(states <= b_hi[s, j] + slack), (case, s, j)


def test_long_steps_still_get_a_tight_bound():
    # x1' = -x1, x2' = -2 x2 + x1 over tau = 1.5: L = [[-1, 0], [1, -2]] exactly (the Jacobian is constant).
    r0 = np.array([0.1, 0.1])
    radii = LocalGrowthBound(_decay, 2)(np.array([[0.3, -0.2]]), r0, np.array([[0.0]]), 1.5)[0, 0]
    e1, e2 = math.exp(-1.5), math.exp(-3.0)
    exact = np.array([e1 * 0.1, (e1 - e2) * 0.1 + e2 * 0.1])
    assert np.all(radii >= exact) and np.all(radii <= exact * (1 + 1e-12))


def test_blow_up_gives_no_bound():
    def square(x, u):
        return (x[0] ** 2 + u[0],)

    local = LocalGrowthBound(square, 1)
    radii = local(np.array([[0.5], [20.0]]), [0.01], np.array([[0.0]]), 0.1)  # from 20, x blows up at t = 0.05
    assert np.isfinite(radii[0, 0, 0]) and np.isinf(radii[1, 0, 0])
    with pytest.raises(BoundError, match=r"no a-priori enclosure .* u=\[0\.0\]"):
        automatic_growth_bound(square, 1, Box([0.0], [20.0]))([0.01], np.array([[0.0]]), 0.1)
    report = falsify_growth(lambda x, u: x**2 + u, local, Box([0.0], [20.0]), [0.01], np.array([[0.0]]), 0.1,
                            n_samples=100)
    assert report.n_unbounded > 0 and not report.violated


def test_f_branching_on_the_state_is_refused_by_name():
    def saturated(x, u):
        return (x[1] if x[0] > 0 else -x[1], u[0])

    for local in (False, True):
        bound = automatic_growth_bound(saturated, 2, MG_DOMAIN, local=local)
        with pytest.raises(BoundError, match=r"cannot be traced at the input u=\[0\.5\].*GrowthBound") as info:
            if local:
                bound(np.zeros((1, 2)), MG_R0, np.array([[0.5]]), 0.1)
            else:
                bound(MG_R0, np.array([[0.5]]), 0.1)
        assert isinstance(info.value, ValueError)


# -- the matrix exponential ---------------------------------------------------------------------

def _metzler_cases():
    rng = np.random.default_rng(7)
    cases = [np.zeros((2, 2)), np.array([[0.0, 1.0], [0.0, 0.0]]), np.diag([-1000.0, 0.0]),
             np.array([[-1000.0, 1000.0], [0.0, -1000.0]]),
             np.array([[3.0, 50.0, 0.0], [0.0, -2.0, 7.0], [1.0, 0.0, 0.0]])]
    for n in (2, 3, 4):
        for scale in (0.1, 1.0, 10.0, 100.0):
            L = rng.normal(scale=scale, size=(n, n))
            off = ~np.eye(n, dtype=bool)
            L[off] = np.abs(L[off])
            cases.append(L)
    return cases


@pytest.mark.parametrize("index", range(len(_metzler_cases())))
def test_exponential_bound_is_an_upper_bound_and_tight(index):
    L = _metzler_cases()[index]
    n = L.shape[0]
    r0 = np.linspace(0.05, 0.1, n)
    upper = metzler_exponential(L[None], r0, TAU)[0]
    old = mp.dps
    mp.dps = 80
    try:
        exact = mp.expm(mp.matrix(L.tolist()) * mp.mpf(TAU)) * mp.matrix(r0.tolist())
        for i in range(n):
            assert upper[i] >= exact[i], (i, upper[i], exact[i])
            assert upper[i] <= exact[i] * (1 + mp.mpf(1e-10)) + mp.mpf(1e-290), (i, upper[i], exact[i])
    finally:
        mp.dps = old
