"""Symbolic models: posts against their definitions and against accurate trajectories."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.systems import vehicle

SMALL_D = sc.Box([0.0, 0.0, -1.0], [2.0, 2.0, 1.0])
ACCURATE = sc.SolveIVP(rtol=1e-12, atol=1e-13)


@pytest.fixture(scope="module")
def small_paper_model():
    q = sc.Quantization(tau=0.3, eta=0.2, mu=0.3, theta=0.2, epsilon=0.2)
    return sc.SymbolicModel.paper(vehicle.system(), vehicle.delta_fc_bound(), q, SMALL_D)


def brute_force_paper_post(model, s, j):
    """Section 4: all lattice points x' with |xi - x'| <= beta(theta,tau) + eta; None when one is outside D."""
    grid = model.grid
    x = grid.point(s)
    u = model.inputs[j]
    xi = vehicle.flow(x[None], u[None], 0.3)[0]
    R = model.parameters["radius"]
    eta = grid.eta[0]
    ks = [np.arange(np.floor((xi[d] - R) / eta) - 2, np.ceil((xi[d] + R) / eta) + 3) for d in range(3)]
    points = np.array(list(itertools.product(*ks))) * eta
    close = points[np.abs(points - xi).max(axis=1) <= R + 1e-9 * eta]
    if not np.all((close >= np.array(SMALL_D.lower) - 1e-9) & (close <= np.array(SMALL_D.upper) + 1e-9)):
        return None
    return {tuple(np.round(p, 9)) for p in close}


def test_paper_posts_match_the_definition(small_paper_model):
    model = small_paper_model
    rng = np.random.default_rng(10)
    checked_enabled = checked_disabled = 0
    for s in rng.integers(model.grid.n_cells, size=250):
        for j in rng.integers(model.n_inputs, size=4):
            expected = brute_force_paper_post(model, s, j)
            got = model.successors(s, j)
            if expected is None:
                assert got.size == 0
                checked_disabled += 1
            else:
                assert {tuple(np.round(p, 9)) for p in model.grid.point(got)} == expected
                checked_enabled += 1
    assert checked_enabled > 100 and checked_disabled > 100


CORNERS = np.array(list(itertools.product((-1, 1), repeat=3)), dtype=float)


def around(centre, radius, rng, n_random=8):
    """The corners of the box of ``radius`` around ``centre`` and random points inside it."""
    return centre + radius * np.vstack([CORNERS, rng.uniform(-1, 1, size=(n_random, 3))])


def test_paper_posts_contain_what_theorem_4_1_needs(small_paper_model):
    """For |x - x_q| <= epsilon, every grid point within eta of xi_{x,u}(tau) is a successor of (x_q, u)."""
    model = small_paper_model
    grid = model.grid
    eps = model.parameters["epsilon"]
    rng = np.random.default_rng(11)
    system = vehicle.system()
    tested = 0
    for s in rng.integers(grid.n_cells, size=60):
        for j in model.enabled_inputs(s)[::5]:
            concrete = around(grid.point(s), eps, rng)
            succ = ACCURATE.flow(system, concrete, np.tile(model.inputs[j], (len(concrete), 1)), 0.3)
            lo, hi = model.post_box(s, j)
            for xp in succ:
                near = (xp - grid.first) / grid.eta
                lo_needed = np.ceil(near - 1 - 1e-12)
                hi_needed = np.floor(near + 1 + 1e-12)
                assert np.all(lo <= lo_needed) and np.all(hi_needed <= hi)
                tested += 1
    assert tested > 500


def covering_cells_contain(model, s, j, points):
    """Every point lies in the union of the closed cells of the post box of (s, j)."""
    lo, hi = model.post_box(s, j)
    grid = model.grid
    lower_face = grid.first + (lo - 0.5) * grid.eta
    upper_face = grid.first + (hi + 0.5) * grid.eta
    return np.all((points >= lower_face - 1e-12) & (points <= upper_face + 1e-12))


@pytest.mark.parametrize("integrator", [None, sc.RK4(4)], ids=["closed-form", "rk4+margin"])
def test_growth_bound_posts_contain_accurate_successors(vehicle_inputs, integrator):
    model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), SMALL_D, eta=0.2,
                                          inputs=vehicle_inputs, tau=0.3, integrator=integrator)
    grid = model.grid
    rng = np.random.default_rng(12)
    system = vehicle.system()
    tested = 0
    for s in rng.integers(grid.n_cells, size=80):
        for j in model.enabled_inputs(s)[::4]:
            concrete = around(grid.point(s), grid.eta / 2, rng)
            succ = ACCURATE.flow(system, concrete, np.tile(model.inputs[j], (len(concrete), 1)), 0.3)
            assert covering_cells_contain(model, s, j, succ)
            tested += len(succ)
    assert tested > 3000


def test_default_vehicle_abstraction_contains_accurate_successors(exact_model):
    """The demo's model (exact cover, closed form) over the whole domain."""
    model = exact_model
    rng = np.random.default_rng(13)
    system = vehicle.system()
    states = rng.integers(model.grid.n_cells, size=400)
    for s in states:
        enabled = model.enabled_inputs(s)
        if enabled.size == 0:
            continue
        j = rng.choice(enabled)
        concrete = around(model.grid.point(s), model.grid.eta / 2, rng, n_random=4)
        succ = ACCURATE.flow(system, concrete, np.tile(model.inputs[j], (len(concrete), 1)), 0.3)
        assert covering_cells_contain(model, s, j, succ)


def test_stationary_posts_are_exact_with_the_exact_cover(exact_model):
    stationary = np.flatnonzero(exact_model.inputs[:, 0] == 0.0)
    assert len(stationary) == 7
    post = exact_model.post[:, stationary]
    assert np.all(post == 0)          # lower and upper offsets 0: the cell itself, for every state


def test_stationary_posts_are_padded_with_the_scots_cover(scots_model):
    stationary = np.flatnonzero(scots_model.inputs[:, 0] == 0.0)
    interior = scots_model.grid.flat_index([20, 20, 17])
    for j in stationary:
        lo, hi = scots_model.post_box(interior, j)
        assert np.array_equal(hi - lo, [2, 2, 2])      # 27 cells instead of 1


def test_scots_profile_reproduces_scots_counts(scots_model):
    """SCOTS v0.2 on the vehicle: 91,035 states, 49 inputs, 35,772,302 transitions."""
    assert scots_model.n_states == 91_035
    assert scots_model.n_inputs == 49
    assert scots_model.n_transitions == 35_772_302
    assert scots_model.post.dtype == np.int8
    assert scots_model.nbytes * 5 <= 35_772_302 * 7.2      # SCOTS stores about 7.2 bytes per transition
    summary = scots_model.summary()
    assert summary["construction"] == "growth-bound" and summary["n_transitions"] == 35_772_302
    assert summary["stored_abstraction_mb"] == pytest.approx(91_035 * 49 * 6 / 2**20, rel=0.01)


@pytest.mark.parametrize("integrator", [sc.RK4(10), sc.ClosedForm()])
def test_translation_invariance_gives_the_same_model(vehicle_inputs, integrator):
    plain = sc.ControlSystem(sc.Vectorized(vehicle.rhs), 3, 2, input_set=vehicle.INPUT_SET, flow=vehicle.flow)
    model_plain = sc.SymbolicModel.growth_bound(plain, vehicle.growth_bound(), SMALL_D, eta=0.2, inputs=vehicle_inputs, tau=0.3,
                                                integrator=integrator, integration_margin=sc.NoMargin())
    model_inv = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), SMALL_D, eta=0.2,
                                              inputs=vehicle_inputs, tau=0.3, integrator=integrator,
                                              integration_margin=sc.NoMargin())
    assert np.array_equal(model_plain.post, model_inv.post)
    assert model_plain.n_transitions == model_inv.n_transitions


def test_union_domain_enables_only_posts_inside_d():
    """x' = u on an L-shaped D: a pair is enabled iff every lattice point within
    beta(theta,tau) + eta = 0.5 of xi lies in D (Section 4), and then those are its successors."""
    D = sc.BoxUnion([sc.Box([0, 0], [2, 1]), sc.Box([0, 1], [1, 2])])
    system = sc.ControlSystem(lambda x, u: u, 2, 2, input_set=sc.Box([-1, -1], [1, 1]),
                              flow=lambda x, u, t: x + u * t)
    q = sc.Quantization(tau=0.5, eta=0.25, mu=1.0)
    model = sc.SymbolicModel.paper(system, sc.DeltaFCBound.lipschitz(0.0), q, D)
    grid = model.grid
    lattice = np.array(list(itertools.product(np.arange(-8, 17), repeat=2))) * 0.25
    enabled = 0
    for s in np.flatnonzero(grid.domain_mask.ravel()):
        for j in range(model.n_inputs):
            xi = grid.point(s) + model.inputs[j] * 0.5
            close = lattice[np.abs(lattice - xi).max(axis=1) <= 0.5 + 1e-12]
            got = model.successors(s, j)
            if D.contains(close).all():
                enabled += 1
                assert {tuple(p) for p in grid.point(got)} == {tuple(p) for p in close}
            else:
                assert got.size == 0
    assert enabled > 20
    outside = np.flatnonzero(~grid.domain_mask.ravel())
    assert all(model.enabled_inputs(s).size == 0 for s in outside)


def test_from_boxes_round_trip():
    grid = sc.Grid(sc.Box([0, 0], [2, 2]), 1.0)
    multi = grid.multi_index(np.arange(9))[:, None, :]
    model = sc.SymbolicModel.from_boxes(grid, np.zeros((2, 1)), np.concatenate([multi, multi - 1], axis=1),
                                        np.concatenate([multi, multi + 1], axis=1))
    assert model.successors(4, 0).tolist() == [4]
    assert sorted(model.successors(4, 1).tolist()) == list(range(9))
    assert model.successors(0, 1).size == 0          # would leave the grid
    assert model.n_enabled_pairs == 9 + 1
    assert model.n_transitions == 9 + 9


def scots_box(xi, r, z, first, last, eta):
    """SCOTS v0.2 Abstraction::compute_gb for one pair, transcribed with Python floats; None if out of domain."""
    lo, hi = [], []
    for k in range(len(xi)):
        left = xi[k] - r[k] - z[k]
        right = xi[k] + r[k] + z[k]
        if left <= first[k] - eta[k] / 2.0 or right >= last[k] + eta[k] / 2.0:
            return None
        lo.append(int((left - first[k] + eta[k] / 2.0) / eta[k]))
        hi.append(int((right - first[k] + eta[k] / 2.0) / eta[k]))
    return np.array(lo), np.array(hi)


def fewest_cells(lower, upper, grid):
    """The fewest closed cells covering [lower, upper]. A face within 1e-9 cells of a cell face counts as on
    it (the exact ties of stationary inputs and straight driving, blurred by absolute coordinates)."""
    c = (np.asarray(lower) - grid.first) / grid.eta + 0.5
    d = (np.asarray(upper) - grid.first) / grid.eta - 0.5
    c = np.where(np.abs(c - np.round(c)) < 1e-9, np.round(c), c)
    d = np.where(np.abs(d - np.round(d)) < 1e-9, np.round(d), d)
    return np.floor(c).astype(int), np.ceil(d).astype(int)


@pytest.mark.slow
def test_scots_cover_matches_a_transcription_of_scots(scots_model):
    model = scots_model
    grid = model.grid
    rng = np.random.default_rng(21)
    z = grid.eta / 1e10
    radius = vehicle.growth_bound()(grid.eta / 2 + z, model.inputs, 0.3)
    checked = 0
    for s in rng.integers(grid.n_cells, size=300):
        if not model.active[s]:
            assert model.enabled_inputs(s).size == 0
            continue
        for j in rng.integers(model.n_inputs, size=5):
            xi = sc.RK4(10).flow(vehicle.system(), grid.point(s)[None], model.inputs[j][None], 0.3)[0]
            expected = scots_box(xi, radius[j], z, grid.first, grid.last, grid.eta)
            got = model.post_box(s, j)
            if expected is None:
                assert got is None
            else:
                assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1])
                checked += 1
    assert checked > 500


@pytest.mark.parametrize("measurement_error", [0.0, 0.013])
def test_exact_cover_is_the_fewest_cells(vehicle_inputs, measurement_error):
    """Cells covering [xi - r(eta/2 + z) - z, xi + r(eta/2 + z) + z]; a stationary input with z > 0 needs the
    neighbours too (the measured state may be off by z)."""
    model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), SMALL_D, eta=0.2, inputs=vehicle_inputs,
                                          tau=0.3, measurement_error=measurement_error)
    grid = model.grid
    z = np.full(3, measurement_error)
    radius = vehicle.growth_bound()(grid.eta / 2 + z, model.inputs, 0.3) + z
    rng = np.random.default_rng(22)
    for s in rng.integers(grid.n_cells, size=200):
        for j in model.enabled_inputs(s)[::3]:
            xi = vehicle.flow(grid.point(s)[None], model.inputs[j][None], 0.3)[0]
            lo, hi = fewest_cells(xi - radius[j], xi + radius[j], grid)
            got = model.post_box(s, j)
            assert np.array_equal(got[0], lo) and np.array_equal(got[1], hi)
    stationary = np.flatnonzero(model.inputs[:, 0] == 0)[0]
    interior = grid.flat_index([5, 5, 5])
    lo, hi = model.post_box(interior, stationary)
    assert np.array_equal(hi - lo, [0, 0, 0] if measurement_error == 0 else [2, 2, 2])
