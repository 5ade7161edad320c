"""Fixed points against brute force, and the vehicle's specifications."""

from __future__ import annotations

import numpy as np
import pytest

import bruteforce as bf
import symcontrol as sc
from symcontrol.synthesis import auto, counters
from symcontrol.core.errors import ArgumentTypeError
from symcontrol.specs.spec import Reach, ReachAndStay, ReachAvoid, Safety
from symcontrol.synthesis.kernel import SynthesisKernel
from symcontrol.synthesis.solve import synthesize
from symcontrol.systems import vehicle

#: Every way to run the fixed points: the two kernels, the counters with each way of finding
#: predecessors, AUTO as it decides, and AUTO handing over to counters after its first iteration.
SOLVERS = ["frontier", "counters-csr", "counters-scan", "auto", "auto-hand-over"]


@pytest.fixture
def solver(request, monkeypatch):
    """``(name, solver= argument)`` for a name of SOLVERS, with the module's cost rules bent to force it."""
    name = request.param
    if name == "counters-csr":
        monkeypatch.setitem(counters.COST, "scan_pair", 1e30)
    if name == "counters-scan":
        monkeypatch.setattr(counters, "CSR_BUDGET_BYTES", 0)
    if name == "auto-hand-over":
        monkeypatch.setattr(auto, "HAND_OVER_MARGIN", 0.0)
        monkeypatch.setattr(counters, "COST", dict.fromkeys(counters.COST, 0.0))
    kernel = SynthesisKernel.FRONTIER if name == "frontier" else (
        SynthesisKernel.AUTO if name.startswith("auto") else SynthesisKernel.COUNTERS)
    return name, kernel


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


def wide_model(rng, shape, n_inputs, p_disabled=0.2):
    """Boxes of every size up to the whole grid, anywhere, overlapping: a third local (as in
    random_model), a third spanning most of the grid, a third inside the region of low indices
    (so that boxes of all sizes can fit in a target there)."""
    grid = sc.Grid(sc.Box([0.0] * len(shape), [float(s - 1) for s in shape]), 1.0)
    n, top = len(shape), np.array(shape) - 1
    size = (grid.n_cells, n_inputs, n)
    multi = grid.multi_index(np.arange(grid.n_cells))[:, None, :]
    kind = rng.integers(0, 3, size=size[:2])[..., None]
    local_lower = np.clip(multi + rng.integers(-1, 2, size=size), 0, top)
    local_upper = np.minimum(local_lower + (rng.random(size) < 0.5 / n), top)
    wide_lower = rng.integers(0, np.maximum(top // 4, 1) + 1, size=size)
    wide_upper = top - rng.integers(0, np.maximum(top // 4, 1) + 1, size=size)
    low_upper = rng.integers(0, np.maximum(top // 2, 1) + 1, size=size)
    low_lower = rng.integers(0, low_upper + 1)
    lower = np.select([kind == 0, kind == 1], [local_lower, wide_lower], low_lower)
    upper = np.select([kind == 0, kind == 1], [local_upper, wide_upper], low_upper)
    enabled = rng.random(size[:2]) > p_disabled
    return sc.SymbolicModel.from_boxes(grid, np.zeros((n_inputs, 1)), lower, upper, enabled)


def check_against_brute_force(model, target, obstacles, solver):
    """Safety, reach-avoid and reach-and-stay on ``model`` against the textbook fixed points,
    solved as ``solver`` (a fixture value) says."""
    name, solver = solver
    grid = model.grid
    succ = bf.explicit(model)
    states = set(range(grid.n_cells))
    safe = states - set(obstacles.tolist())
    T, O = cells_as_set(grid, target), cells_as_set(grid, obstacles)
    results = []

    res = synthesize(model, Safety(obstacles=O), semantics="epsilon-close", solver=solver)
    expected = bf.safety(succ, states, model.n_inputs, safe)
    assert set(np.flatnonzero(res.winning).tolist()) == expected
    check_controller(model, res, succ)
    results.append(res)

    res = synthesize(model, ReachAvoid(T, obstacles=O), semantics="epsilon-close", solver=solver)
    win, value = bf.reach_avoid(succ, states, model.n_inputs, set(target.tolist()), safe)
    assert set(np.flatnonzero(res.winning).tolist()) == win
    assert {s: int(res.value[s]) for s in win} == value
    assert np.all(res.value[~res.winning] == -1)
    check_controller(model, res, succ)
    results.append(res)

    res = synthesize(model, ReachAndStay(T, obstacles=O), semantics="epsilon-close", solver=solver)
    expected = bf.reach_and_stay(succ, states, model.n_inputs, set(target.tolist()), safe)
    assert set(np.flatnonzero(res.winning).tolist()) == expected
    check_controller(model, res, succ)
    results.append(res)
    ran = [r.statistics["synthesis_kernel"] for r in results]
    if solver != SynthesisKernel.AUTO:
        assert ran == [solver.value] * 3
    if name.startswith("counters"):
        assert {r.statistics["predecessors"] for r in results} == {"csr" if name == "counters-csr" else "window-scan"}
    if name == "auto-hand-over":     # every fixed point that iterates more than once ends with counters
        assert all(k == "counters" for r, k in zip(results, ran) if r.statistics["iterations"] > 1)


CASES = [((25,), 3), ((8, 9), 4), ((6, 5, 6), 5), ((4, 4, 3, 4), 6)]


@pytest.mark.parametrize("solver", SOLVERS, indirect=True)
@pytest.mark.parametrize("shape, n_inputs", CASES)
@pytest.mark.parametrize("seed", range(6))
def test_fixed_points_match_brute_force(shape, n_inputs, seed, solver):
    rng = np.random.default_rng(seed)
    model = random_model(rng, shape, n_inputs)
    target = random_cells(rng, model.grid, 0.12)
    obstacles = random_cells(rng, model.grid, 0.05)
    check_against_brute_force(model, np.setdiff1d(target, obstacles[:1]), obstacles, solver)


WIDE_CASES = [((30,), 4), ((11, 12), 4), ((6, 7, 5), 5)]


@pytest.mark.parametrize("solver", SOLVERS, indirect=True)
@pytest.mark.parametrize("shape, n_inputs", WIDE_CASES)
@pytest.mark.parametrize("seed", range(4))
def test_wide_boxes_match_brute_force(shape, n_inputs, seed, solver):
    """Boxes up to the whole grid and disabled pairs; the target is the low-index region and some cells."""
    rng = np.random.default_rng(100 + seed)
    model = wide_model(rng, shape, n_inputs)
    grid = model.grid
    low = np.flatnonzero(np.all(grid.multi_index(np.arange(grid.n_cells)) <= (np.array(shape) - 1) // 2, axis=1))
    target = np.union1d(rng.choice(low, size=int(0.8 * low.size), replace=False), random_cells(rng, grid, 0.05))
    outside = np.setdiff1d(np.arange(grid.n_cells), target)
    obstacles = rng.choice(outside, size=max(1, int(0.04 * grid.n_cells)), replace=False)
    check_against_brute_force(model, target, obstacles, solver)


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


def chain_with_a_far_jump(length=2000, jump=500):
    """States 0..length-1; input 0 steps one cell left, input 1 (enabled only near the right end)
    jumps ``jump`` cells left: the model's reach window is ``jump`` wide, every box one cell."""
    grid = sc.Grid(sc.Box([0], [length - 1]), 1.0)
    x = np.arange(length)
    lower = np.stack([x - 1, x - jump], axis=1)[:, :, None]
    enabled = np.stack([x >= 1, x >= length - 10], axis=1)
    return sc.SymbolicModel.from_boxes(grid, np.zeros((2, 1)), lower, lower, enabled)


def test_counter_work_is_bounded_by_the_transitions_not_iterations_times_window():
    model = chain_with_a_far_jump()
    spec = Reach(sc.Box([0], [0]))
    frontier = synthesize(model, spec, semantics="epsilon-close", solver="frontier")
    counters = synthesize(model, spec, semantics="epsilon-close", solver=SynthesisKernel.COUNTERS)
    x = np.arange(model.grid.n_cells)
    steps = np.where(x >= x.size - 10, x - 499, x)       # the jump saves 499 steps where it is enabled
    assert np.array_equal(frontier.value, steps) and np.array_equal(counters.value, steps)
    n, pairs = model.grid.n_cells, model.grid.n_cells * model.n_inputs
    # counting (a table of the grid, each pair slot once), the CSR (twice per entry), the queue (once)
    assert counters.statistics["work"] <= 3 * model.n_transitions + n + pairs
    # each of the ~1500 iterations re-tests the states of a window 500 cells wide
    assert frontier.statistics["work"] > 1000 * 500
    auto = synthesize(model, spec, semantics="epsilon-close")
    assert auto.statistics["synthesis_kernel"] == "counters" and auto.statistics["predecessors"] == "csr"
    assert 0 < auto.statistics["frontier_iterations"] < 100
    assert np.array_equal(auto.value, frontier.value)


def test_solver_option_is_checked():
    model = chain_with_a_far_jump(20, 5)
    res = synthesize(model, Reach(sc.Box([0], [0])), semantics="epsilon-close", solver="frontier")
    assert res.statistics["synthesis_kernel"] == "frontier" and "predecessors" not in res.statistics
    with pytest.raises(ArgumentTypeError, match="solver must be a SynthesisKernel"):
        synthesize(model, Reach(sc.Box([0], [0])), solver="gauss-seidel")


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


@pytest.mark.parametrize("solver", [SynthesisKernel.AUTO, SynthesisKernel.COUNTERS])
def test_scots_parity_winning_set_and_value(scots_model, solver):
    """SCOTS v0.2: 48,018 winning states outside the 140 target cells; value 462 at the cell of (0.6, 0.6, 0)."""
    spec = ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    res = synthesize(scots_model, spec, solver=solver)          # the profile brings SCOTS's reading
    assert res.statistics["n_target_cells"] == 140
    assert res.n_winning == 48_018
    cell = scots_model.grid.containing_cells([0.6, 0.6, 0.0])
    assert cell.size == 1 and res.value[cell[0]] == 462
    if solver == SynthesisKernel.AUTO:    # small boxes, a 5-cell reach window: the frontier is the cheaper
        assert res.statistics["synthesis_kernel"] == "frontier"
    summary = res.summary()
    assert summary["status"] == "realizable" and summary["spec"] == "reach-avoid" and summary["semantics"] == "scots"
    assert summary["n_winning"] == 48_018 and summary["n_winning_in_target"] == 140


def test_exact_cover_wins_at_least_as_much_and_can_stay(exact_model, scots_model):
    spec = ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    exact = synthesize(exact_model, spec)
    assert exact.realizable and exact.is_winning(vehicle.X0)
    reach = synthesize(exact_model, ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    assert reach.n_winning >= 48_018
    # every target cell can stay put (v0 = 0 is exact), so reach-and-stay wins as much as reach-avoid
    assert np.array_equal(exact.winning, reach.winning)
    scots_stay = synthesize(scots_model, spec)
    assert scots_stay.status == "unrealizable" and scots_stay.n_winning == 0


def test_naming_scots_semantics_is_deprecated_and_reads_the_same(scots_model):
    spec = ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    with pytest.warns(DeprecationWarning, match="comes with profile=sc.SCOTS"):
        named = synthesize(scots_model, spec, semantics="scots")
    assert np.array_equal(named.winning, synthesize(scots_model, spec).winning) and named.n_winning == 48_018


def test_paper_construction_at_eta_02_says_nothing_reaches_w():
    q = sc.Quantization(tau=0.3, eta=0.2, mu=0.3, theta=0.2, epsilon=0.2)
    model = sc.SymbolicModel.paper(vehicle.system(), vehicle.delta_fc_bound(), q, vehicle.PAPER_DOMAIN)
    res = synthesize(model, ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    assert res.status == "unrealizable"
    assert res.n_winning == 0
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


AVOIDED = sc.Box([3.0, 3.0], [4.0, 12.0], dims=(0, 1))


def large_models():
    """Two models of a 3-D system on an L-shaped domain of 163,840 grid points (above the 2^17-cell
    threshold of the threaded kernels), with an avoided region: the paper's S_qD and the exact cover."""
    D = sc.BoxUnion([sc.Box([0, 0, 0], [15.75, 9.75, 7.75]), sc.Box([0, 9.75, 0], [7.75, 19.75, 7.75])])

    def velocity(u):       # z moves only when both inputs do: posts are asymmetric in z
        return np.stack([u[:, 0], u[:, 1], 0.8 * u[:, 0] * u[:, 1] + 0.2 * u[:, 0]], axis=1)

    system = sc.ControlSystem(sc.Vectorized(lambda x, u: velocity(u)), 3, 2, input_set=sc.Box([-1, -1], [1, 1]),
                              flow=lambda x, u, t: x + velocity(u) * t, translation_invariant=(0, 1, 2))
    avoid = AVOIDED
    q = sc.Quantization(tau=0.6, eta=0.25, mu=1.0, theta=0.25)
    paper = sc.SymbolicModel.paper(system, sc.DeltaFCBound.lipschitz(0.0), q, D, avoid=avoid)
    inputs = sc.lattice_points(sc.Box([-1, -1], [1, 1]), 1.0)
    cells = sc.SymbolicModel.growth_bound(system, sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1))),
                                          D, eta=0.25, inputs=inputs, tau=0.6, avoid=avoid)
    return {"paper": paper, "exact-cover": cells}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "exact-cover"])
def test_large_models_match_dense_brute_force(name):
    model = large_models()[name]
    assert model.grid.n_cells > 1 << 17
    game = bf.DenseGame(model)
    target = sc.Box([12.0, 0.5, 1.0], [14.5, 3.0, 7.0])
    # the specification owns the obstacles; the model skipped (avoid=) one of them
    obstacles = sc.BoxUnion([sc.Box([8, 2], [9, 9.7], dims=(0, 1)), sc.Box([1, 13], [6, 14], dims=(0, 1)), AVOIDED])
    res = synthesize(model, ReachAvoid(target, obstacles=obstacles))
    controllable = res.cells.safe & model.active
    win, value = game.reach_avoid(res.cells.target & res.cells.safe, controllable)
    stay_win = game.reach_and_stay(res.cells.target & res.cells.safe, controllable) if name == "paper" else win
    safe_win = game.safety(Safety(obstacles=obstacles).cells(model.grid).safe & model.active)
    for solver in (SynthesisKernel.AUTO, SynthesisKernel.COUNTERS):
        res = synthesize(model, ReachAvoid(target, obstacles=obstacles), solver=solver)
        assert np.array_equal(res.winning, win) and np.array_equal(res.value, value)
        assert res.n_winning > 2000
        stay = synthesize(model, ReachAndStay(target, obstacles=obstacles), solver=solver)
        # paper: nothing can stay, the literal nested iteration ends at once; exact cover: u = 0 keeps
        # each cell to itself, so <>[]T wins exactly where reach does
        assert np.array_equal(stay.winning, stay_win)
        assert stay.n_winning == 0 if name == "paper" else stay.n_winning > 100_000
        safety = synthesize(model, Safety(obstacles=obstacles), solver=solver)
        assert np.array_equal(safety.winning, safe_win)
        assert not safety.winning[~model.active].any()


def test_results_are_immutable_values():
    res = synthesize(line_model_for_status(), Reach(sc.Box([4], [4])), semantics="epsilon-close")
    for name in ("winning", "value", "control", "stay"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(res, name)[0] = 0
    with pytest.raises(AttributeError):
        res.status = sc.Status.UNREALIZABLE
    with pytest.raises(TypeError):
        res.statistics["n_winning"] = 10**6
    assert isinstance(res.status, sc.Status) and res.status is sc.Status.REALIZABLE
    assert res.summary()["status"] == "realizable"


def line_model_for_status():
    """States 0..4 on a line; input 0 moves right by one cell. State 0 has no input (it loses)."""
    grid = sc.Grid(sc.Box([0], [4]), 1.0)
    idx = np.arange(5)[:, None, None]
    lower, upper = idx + 1, idx + 1
    lower[0], upper[0] = 1, 0                        # disabled pair: state 0 cannot move
    return sc.SymbolicModel.from_boxes(grid, np.array([[1.0]]), lower, upper)


def test_counts_exclude_the_target_and_status_is_about_x0():
    """n_winning counts states steered into the target (the target wins trivially); with x0 the status
    says whether there is a controller from x0 -- unrealizable when x0 loses, though others win."""
    model = line_model_for_status()
    res = synthesize(model, Reach(sc.Box([4], [4])), semantics="epsilon-close")
    assert res.winning.tolist() == [False, True, True, True, True]
    assert res.n_winning == 3 and res.statistics["n_winning_in_target"] == 1
    assert res.status == sc.Status.REALIZABLE
    losing = synthesize(model, Reach(sc.Box([4], [4])), semantics="epsilon-close", x0=[0.2])
    assert losing.status == sc.Status.UNREALIZABLE and not losing.realizable
    assert "x0 = [0.2] is in a losing cell" in losing.message
    winning = synthesize(model, Reach(sc.Box([4], [4])), semantics="epsilon-close", x0=[1.0])
    assert winning.status == sc.Status.REALIZABLE and "value 3" in winning.message
    assert winning.value_at([1.0]) == 3 and losing.value_at([0.2]) is None
    outside = synthesize(model, Reach(sc.Box([4], [4])), semantics="epsilon-close", x0=[7.0])
    assert outside.status == sc.Status.UNREALIZABLE and "outside the grid" in outside.message
    with pytest.raises(sc.ArgumentTypeError, match="x0 must be a finite state of 1 numbers"):
        synthesize(model, Reach(sc.Box([4], [4])), x0=[1.0, 2.0])


def test_a_model_may_only_skip_cells_the_specification_forbids():
    """The obstacles belong to the specification: a model built with avoid=O cannot be solved against a
    specification that allows O's cells, which would be silently treated as obstacles."""
    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=lambda x, u, t: x + u * t)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    inputs = np.array([[-1.0], [0.0], [1.0]])
    obstacle = sc.Box([2.0], [2.0])
    model = sc.SymbolicModel.growth_bound(system, same, sc.Box([0], [6]), eta=1.0, inputs=inputs, tau=1.5, avoid=obstacle)
    with pytest.raises(sc.SpecificationError, match=r"skips 1 cells .* e.g. the cell at \[2.0\]"):
        synthesize(model, ReachAvoid(sc.Box([4.5], [6.5])))
    res = synthesize(model, ReachAvoid(sc.Box([4.5], [6.5]), obstacles=obstacle))
    assert res.winning.tolist() == [False, False, False, True, True, True, True]
    spec = ReachAvoid(sc.Box([4.5], [6.5]), obstacles=obstacle)
    same_model = sc.SymbolicModel.growth_bound(system, same, sc.Box([0], [6]), eta=1.0, inputs=inputs, tau=1.5, avoid=spec)
    assert np.array_equal(synthesize(same_model, spec).winning, res.winning)
