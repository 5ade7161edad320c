"""Fixed points against brute force, and the vehicle's specifications."""

from __future__ import annotations

import numpy as np
import pytest

import bruteforce as bf
import symcontrol as sc
from symcontrol.spec import Reach, ReachAndStay, ReachAvoid, Safety
from symcontrol.synthesis import synthesize
from symcontrol.systems import vehicle


def random_model(rng, shape, n_inputs, p_disabled=0.1):
    """Random boxes: displacement -1..1 and extent 1 or (rarely) 2 cells per axis."""
    grid = sc.Grid(sc.Box([0.0] * len(shape), [float(s - 1) for s in shape]), 1.0)
    n = len(shape)
    multi = grid.multi_index(np.arange(grid.n_cells))[:, None, :]
    lower = multi + rng.integers(-1, 2, size=(grid.n_cells, n_inputs, n))
    upper = lower + (rng.random((grid.n_cells, n_inputs, n)) < 0.5 / n)
    enabled = rng.random((grid.n_cells, n_inputs)) > p_disabled
    return sc.SymbolicModel.from_boxes(grid, np.zeros((n_inputs, 1)), lower, upper, enabled)


def cells_as_set(grid, cells):
    """Degenerate boxes at the chosen grid points (read with epsilon-close semantics)."""
    return sc.BoxUnion([sc.Box(grid.point(c), grid.point(c)) for c in cells])


def random_cells(rng, grid, fraction):
    count = max(1, int(fraction * grid.n_cells))
    return rng.choice(grid.n_cells, size=count, replace=False)


CASES = [((25,), 3), ((8, 9), 4), ((6, 5, 6), 5), ((4, 4, 3, 4), 6)]


@pytest.mark.parametrize("shape, n_inputs", CASES)
@pytest.mark.parametrize("seed", range(6))
def test_fixed_points_match_brute_force(shape, n_inputs, seed):
    rng = np.random.default_rng(seed)
    model = random_model(rng, shape, n_inputs)
    grid = model.grid
    succ = bf.explicit(model)
    states = set(range(grid.n_cells))
    target = random_cells(rng, grid, 0.12)
    obstacles = random_cells(rng, grid, 0.05)
    target = np.setdiff1d(target, obstacles[:1])
    safe = states - set(obstacles.tolist())
    T, O = cells_as_set(grid, target), cells_as_set(grid, obstacles)

    res = synthesize(model, Safety(obstacles=O), semantics="epsilon-close")
    expected = bf.safety(succ, states, model.n_inputs, safe)
    assert set(np.flatnonzero(res.winning).tolist()) == expected
    check_controller(model, res, succ)

    res = synthesize(model, ReachAvoid(T, obstacles=O), semantics="epsilon-close")
    win, value = bf.reach_avoid(succ, states, model.n_inputs, set(target.tolist()), safe)
    assert set(np.flatnonzero(res.winning).tolist()) == win
    assert {s: int(res.value[s]) for s in win} == value
    assert np.all(res.value[~res.winning] == -1)
    check_controller(model, res, succ)

    res = synthesize(model, ReachAndStay(T, obstacles=O), semantics="epsilon-close")
    expected = bf.reach_and_stay(succ, states, model.n_inputs, set(target.tolist()), safe)
    assert set(np.flatnonzero(res.winning).tolist()) == expected
    check_controller(model, res, succ)


def check_controller(model, res, succ):
    """The chosen inputs keep the guarantee: successors winning; value strictly down, or constant in a stay set."""
    for s in np.flatnonzero(res.winning):
        j = res.control[s]
        if j < 0:
            assert res.spec.kind in ("reach", "reach-avoid") and res.value[s] == 0
            continue
        post = np.fromiter(succ[(s, j)], dtype=np.int64)
        assert res.winning[post].all()
        if res.stay[s]:
            assert np.all(res.value[post] <= res.value[s])
            assert res.stay[post[res.value[post] == res.value[s]]].all()
        else:
            assert np.all(res.value[post] < res.value[s])


def test_reach_and_stay_is_the_nested_fixed_point_not_reach_an_invariant_set():
    """a=0 goes to {a, c}, c=1 goes to b, b=2 stays; T = {a, b}. The invariant part of T is {b} and
    its attractor {b, c}; but a wins <>[]T (either it stays at a, or it passes c and stays at b)."""
    grid = sc.Grid(sc.Box([0], [2]), 1.0)
    lower = np.array([[[0]], [[2]], [[2]]])
    upper = np.array([[[1]], [[2]], [[2]]])
    model = sc.SymbolicModel.from_boxes(grid, np.zeros((1, 1)), lower, upper)
    target = sc.BoxUnion([sc.Box([0], [0]), sc.Box([2], [2])])
    res = synthesize(model, ReachAndStay(target), semantics="epsilon-close")
    assert res.winning.tolist() == [True, True, True]
    invariant = synthesize(model, Safety(safe=target), semantics="epsilon-close")
    assert invariant.winning.tolist() == [False, False, True]


def test_scots_parity_winning_set_and_value(scots_model):
    """SCOTS v0.2: 48,018 winning states outside the 140 target cells; value 462 at the cell of (0.6, 0.6, 0)."""
    res = synthesize(scots_model, ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES), semantics="scots")
    assert res.statistics["n_target_cells"] == 140
    assert res.statistics["n_winning_outside_target"] == 48_018
    cell = scots_model.grid.containing_cells([0.6, 0.6, 0.0])
    assert cell.size == 1 and res.value[cell[0]] == 462
    summary = res.summary()
    assert summary["status"] == "realizable" and summary["spec"] == "reach-avoid" and summary["semantics"] == "scots"
    assert summary["n_winning"] == 48_018 + 140


def test_exact_cover_wins_at_least_as_much_and_can_stay(exact_model, scots_model):
    spec = ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    exact = synthesize(exact_model, spec)
    assert exact.realizable and exact.is_winning(vehicle.X0)
    reach = synthesize(exact_model, ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    assert reach.statistics["n_winning_outside_target"] >= 48_018
    # every target cell can stay put (v0 = 0 is exact), so reach-and-stay wins as much as reach-avoid
    assert np.array_equal(exact.winning, reach.winning)
    scots_stay = synthesize(scots_model, spec, semantics="scots")
    assert scots_stay.status == "unrealizable" and scots_stay.n_winning == 0


def test_paper_construction_at_eta_02_says_nothing_reaches_w():
    q = sc.Quantization(tau=0.3, eta=0.2, mu=0.3, theta=0.2, epsilon=0.2)
    model = sc.SymbolicModel.paper(vehicle.system(), vehicle.delta_fc_bound(), q, vehicle.PAPER_DOMAIN)
    res = synthesize(model, ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    assert res.status == "unrealizable"
    assert res.statistics["n_winning_outside_target"] == 0
    assert "steered into it" in res.message
    assert not res.is_winning(vehicle.X0)
    # every successor box holds at least 4 grid points per axis; W holds 3 in x and y (2 under guaranteed semantics)
    enabled = model.enabled_mask()
    widths = (model.post[:, :, 1, :].astype(int) - model.post[:, :, 0, :] + 1)[enabled]
    assert widths.min() >= 4
    stay = synthesize(model, ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    assert stay.status == "unrealizable" and "kept in the target" in stay.message


def test_reach_is_reach_avoid_without_obstacles():
    rng = np.random.default_rng(3)
    model = random_model(rng, (6, 6), 2)
    T = cells_as_set(model.grid, random_cells(rng, model.grid, 0.1))
    a = synthesize(model, Reach(T), semantics="epsilon-close")
    b = synthesize(model, ReachAvoid(T), semantics="epsilon-close")
    assert np.array_equal(a.value, b.value)


def test_empty_target_is_a_status_not_an_error():
    grid = sc.Grid(sc.Box([0, 0], [1, 1]), 0.5)
    multi = grid.multi_index(np.arange(9))[:, None, :]
    model = sc.SymbolicModel.from_boxes(grid, np.zeros((1, 1)), multi, multi)
    res = synthesize(model, ReachAvoid(sc.Box([0.1, 0.1], [0.2, 0.2])))
    assert res.status == "unrealizable" and "no abstract state counts as target" in res.message


def large_models():
    """Two models of a 3-D system on an L-shaped domain of 163,840 grid points (above the 2^17-cell
    threshold of the threaded kernels), with an avoided region: the paper's S_qD and the exact cover."""
    D = sc.BoxUnion([sc.Box([0, 0, 0], [15.75, 9.75, 7.75]), sc.Box([0, 9.75, 0], [7.75, 19.75, 7.75])])

    def velocity(u):       # z moves only when both inputs do: posts are asymmetric in z
        return np.stack([u[:, 0], u[:, 1], 0.8 * u[:, 0] * u[:, 1] + 0.2 * u[:, 0]], axis=1)

    system = sc.ControlSystem(sc.Vectorized(lambda x, u: velocity(u)), 3, 2, input_set=sc.Box([-1, -1], [1, 1]),
                              flow=lambda x, u, t: x + velocity(u) * t, translation_invariant=(0, 1, 2))
    avoid = sc.Box([3.0, 3.0], [4.0, 12.0], dims=(0, 1))
    q = sc.Quantization(tau=0.6, eta=0.25, mu=1.0, theta=0.25)
    paper = sc.SymbolicModel.paper(system, sc.DeltaFCBound.lipschitz(0.0), q, D, avoid=avoid)
    inputs = sc.lattice_points(sc.Box([-1, -1], [1, 1]), 1.0)
    cells = sc.SymbolicModel.growth_bound(system, sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1))),
                                          D, 0.25, inputs, 0.6, avoid=avoid)
    return {"paper": paper, "exact-cover": cells}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "exact-cover"])
def test_large_models_match_dense_brute_force(name):
    model = large_models()[name]
    assert model.grid.n_cells > 1 << 17
    game = bf.DenseGame(model)
    target = sc.Box([12.0, 0.5, 1.0], [14.5, 3.0, 7.0])
    obstacles = sc.BoxUnion([sc.Box([8, 2], [9, 9.7], dims=(0, 1)), sc.Box([1, 13], [6, 14], dims=(0, 1))])
    res = synthesize(model, ReachAvoid(target, obstacles=obstacles))
    controllable = res.cells.safe & model.active
    win, value = game.reach_avoid(res.cells.target & res.cells.safe, controllable)
    assert np.array_equal(res.winning, win) and np.array_equal(res.value, value)
    assert res.statistics["n_winning_outside_target"] > 2000
    stay = synthesize(model, ReachAndStay(target, obstacles=obstacles))
    if name == "paper":            # nothing can stay: the literal nested iteration ends at once
        assert np.array_equal(stay.winning, game.reach_and_stay(res.cells.target & res.cells.safe, controllable))
        assert stay.n_winning == 0
    else:                          # u = 0 keeps each cell to itself, so <>[]T wins exactly where reach does
        assert np.array_equal(stay.winning, res.winning) and stay.n_winning > 100_000
    safety = synthesize(model, Safety(obstacles=obstacles))
    assert np.array_equal(safety.winning, game.safety(controllable))
    assert not safety.winning[~model.active].any()
