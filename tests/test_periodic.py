"""Periodic dimensions: grids, sets, post boxes and fixed points that wrap around.

Ground truth is the unwrapped picture: a non-periodic grid of the same lattice over several
turns (the "doubled grid"), folded modulo the turn, and explicit successor sets enumerated
with modular arithmetic here, independent of the kernels.
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest

import bruteforce as bf
import symcontrol as sc
from symcontrol.space.region import Reading
from symcontrol.space.sets import as_region
from symcontrol.core.errors import DynamicsError, InvalidSetError
from symcontrol.space.region import Truth
from symcontrol.space.regions import Inequality
from symcontrol.specs.spec import ReachAndStay, ReachAvoid, Safety
from symcontrol.synthesis.kernel import SynthesisKernel
from symcontrol.systems import vehicle
from test_missions import brute_buchi, possible_moves, random_regions
from test_synthesis import SOLVERS, cells_as_set, random_cells, solver  # noqa: F401 (fixture)

PI = math.pi


def test_the_spacing_is_refined_to_tile_the_turn():
    grid = sc.Grid(sc.Box([0.0, -PI], [1.0, PI]), 0.2, periodic=[1])
    assert grid.shape == (6, 32)                         # ceil(2 pi / 0.2) = ceil(31.4) = 32
    assert grid.eta[1] <= 0.2 and grid.eta[0] == 0.2
    assert abs(32 * grid.eta[1] - 2 * PI) < 1e-14
    assert grid.first[1] == -PI and grid.periodic == (1,) and grid.period_cells.tolist() == [0, 32]
    exact = sc.Grid(sc.Box([0.0], [1.0]), 0.25, periodic=(0,))
    assert exact.shape == (4,) and exact.axis(0).tolist() == [0.0, 0.25, 0.5, 0.75] and exact.seam[0] == 0.0


def folded_reference(grid: sc.Grid, turns: int = 3) -> tuple[sc.Grid, int]:
    """A non-periodic grid of the same lattice over ``turns`` turns starting a turn below, and the
    lattice index of the periodic grid's first point (to fold its indices modulo the turn)."""
    lo, hi = grid.domain.bounding_box(grid.ndim)
    lo_u, hi_u = lo.copy(), hi.copy()
    for d in grid.periodic:
        lo_u[d] = lo[d] - grid.period[d]
        hi_u[d] = lo[d] + (turns - 1) * grid.period[d]
    return sc.Grid(sc.Box(lo_u, hi_u), grid.eta.copy()), grid.first_index


def fold(grid: sc.Grid, wide: sc.Grid, flat_wide: np.ndarray) -> set[int]:
    """Cells of the wide grid (flat) as cells of the periodic grid: lattice indices modulo the turn."""
    k = wide.first_index + wide.multi_index(flat_wide)
    multi = k - grid.first_index
    for d in grid.periodic:
        multi[:, d] %= grid.shape[d]
    inside = np.all((multi >= 0) & (multi < np.asarray(grid.shape)), axis=1)
    return set(grid.flat_index(multi[inside]).tolist())


@pytest.mark.parametrize("eta", [0.21, 0.25, 2 * PI / 32])
def test_containing_cells_wraps_as_the_unwrapped_grid_says(eta):
    grid = sc.Grid(sc.Box([-PI], [PI]), eta, periodic=[0])
    wide, _ = folded_reference(grid)
    rng = np.random.default_rng(1)
    points = list(rng.uniform(-PI, PI, 1500))
    # faces of cells away from the seam, and one float either side of them
    faces = (grid.first_index[0] + np.arange(1, grid.shape[0] - 1) - 0.5) * grid.eta[0]
    points += [v for f in faces for v in (f, np.nextafter(f, -np.inf), np.nextafter(f, np.inf))]
    for x in points:
        expected = fold(grid, wide, wide.containing_cells([x]))
        assert set(grid.containing_cells([x]).tolist()) == expected, x
        # a turn away is the same state (x + 2 pi rounds, so only where it is not near a face)
        distance = min(abs(x - f) for f in faces) if len(faces) else 1.0
        if distance > 1e-12:
            for m in (-3, 1, 7):
                assert set(grid.containing_cells([x + m * 2 * PI]).tolist()) == expected


def test_the_seam_is_exact_and_its_sliver_has_both_neighbours():
    grid = sc.Grid(sc.Box([0.0], [1.0]), 0.25, periodic=[0])   # cells of 0.25 tile [0, 1) exactly
    cells = lambda x: grid.containing_cells([x]).tolist()      # noqa: E731
    assert cells(0.99) == [0] and cells(-0.01) == [0]
    assert cells(0.875) == [0, 3]                               # the face between the last and first
    assert cells(np.nextafter(0.875, 0.0)) == [3] and cells(np.nextafter(0.875, 1.0)) == [0]
    assert cells(5.3) == [1] and cells(-0.3) == [3]
    # a turn that n eta misses by a few ulps: a point in the gap belongs to both neighbours
    odd = sc.Grid(sc.Box([0.0], [1.0]), 0.1, periodic=[0])    # 10 cells of float 0.1
    gap = Fraction(1) - 10 * Fraction(odd.eta[0])
    assert odd.seam[0] == abs(float(gap)) and odd.seam[0] < 1e-15
    if gap > 0:  # points in (9.5 eta, 1 - 0.5 eta) lie in no lattice cell
        inside_gap = float((Fraction(19, 2) * Fraction(odd.eta[0]) + (1 - Fraction(1, 2) * Fraction(odd.eta[0]))) / 2)
        assert odd.containing_cells([inside_gap]).tolist() == [0, 9]


@pytest.mark.parametrize("relation", ["inside", "touching", "centre"])
def test_set_masks_wrap_as_the_unwrapped_grid_says(relation):
    grid = sc.Grid(sc.Box([0.0, -PI], [2.0, PI]), 0.25, periodic=[1])
    wide, _ = folded_reference(grid)
    rng = np.random.default_rng(2)
    for _ in range(60):
        a = rng.uniform(-2 * PI, 2 * PI)
        width = rng.choice([0.1, 0.7, 2.0, 5.0])
        box = sc.Box([rng.uniform(0, 1.0), a], [rng.uniform(1.0, 2.0), a + width])
        got = set(np.flatnonzero(as_region(box).cells(grid, Reading(relation))).tolist())
        copies = sc.BoxUnion([sc.Box([box.lower[0], a + m * 2 * PI], [box.upper[0], a + width + m * 2 * PI])
                              for m in range(-3, 4)])
        expected = fold(grid, wide, np.flatnonzero(as_region(copies).cells(wide, Reading(relation))))
        assert got == expected, (box, relation)
    everything = as_region(sc.Box([-1.0, 0.0], [3.0, 2 * PI])).cells(grid, Reading.INNER)
    assert everything.all()      # a set a turn wide holds every cell of the turn


def test_inequality_regions_read_the_seam_from_both_ends():
    """g = theta - 3 (theta <= 3) in the turn [-pi, pi): the first cell, [-pi - eta/2, -pi + eta/2],
    holds headings just below pi too (outside), so it is undecided, not inside."""
    grid = sc.Grid(sc.Box([-PI], [PI]), 0.2, periodic=[0])
    truth = Inequality(lambda x: x[0] - 3.0, 1).cell_truth(grid)
    assert truth[0] == Truth.BORDER
    assert np.all(truth[1:28] == 1)          # cell 27 reaches -pi + 27.5 eta = 2.26 < 3
    below = Inequality(lambda x: -x[0] - 3.0, 1).cell_truth(grid)   # theta >= -3
    assert below[grid.shape[0] - 1] == 1 and below[0] == Truth.BORDER


def wrapped_model(rng, shape, periodic, n_inputs, p_disabled=0.1, p_whole=0.05):
    """Random boxes on a grid whose ``periodic`` axes are turns of ``shape[d]`` cells: displacements
    -2..2, widths 1..3, sometimes a turn wide or more; and the successor sets enumerated here."""
    n = len(shape)
    upper_bounds = [float(s) if d in periodic else float(s - 1) for d, s in enumerate(shape)]
    grid = sc.Grid(sc.Box([0.0] * n, upper_bounds), 1.0, periodic=periodic)
    assert grid.shape == tuple(shape)
    multi = grid.multi_index(np.arange(grid.n_cells))[:, None, :]
    size = (grid.n_cells, n_inputs, n)
    lower = multi + rng.integers(-2, 3, size=size)
    upper = lower + rng.integers(0, 3, size=size)
    whole = rng.random(size) < p_whole
    upper = np.where(whole, lower + np.asarray(shape) + rng.integers(0, 2, size=size), upper)
    enabled = rng.random(size[:2]) > p_disabled
    model = sc.SymbolicModel.from_boxes(grid, np.zeros((n_inputs, 1)), lower, upper, enabled)
    succ = {}
    for s in range(grid.n_cells):
        for j in range(n_inputs):
            axes = []
            for d in range(n):
                values = np.arange(lower[s, j, d], upper[s, j, d] + 1)
                if d in periodic:
                    values = np.unique(values % shape[d])
                elif values.min() < 0 or values.max() >= shape[d]:
                    values = None
                if values is None:
                    break
                axes.append(values)
            if len(axes) == n and enabled[s, j]:
                succ[(s, j)] = frozenset(int(np.ravel_multi_index(c, shape)) for c in itertools.product(*axes))
    return model, succ


CASES = [((12,), (0,), 3), ((7, 8), (1,), 4), ((6, 5), (0, 1), 4), ((5, 4, 6), (0, 2), 5)]


@pytest.mark.parametrize("solver", [s for s in SOLVERS if s != "counters-csr"], indirect=True)
@pytest.mark.parametrize("shape, periodic, n_inputs", CASES)
@pytest.mark.parametrize("seed", range(4))
def test_fixed_points_on_wrapped_boxes_match_brute_force(shape, periodic, n_inputs, seed, solver):
    rng = np.random.default_rng(seed)
    model, succ = wrapped_model(rng, shape, periodic, n_inputs)
    assert {k: frozenset(model.successors(*k).tolist()) for k in succ} == succ
    assert sum(len(v) for v in succ.values()) == model.n_transitions
    grid = model.grid
    states = set(range(grid.n_cells))
    obstacles = random_cells(rng, grid, 0.05)
    target = np.setdiff1d(random_cells(rng, grid, 0.12), obstacles)
    if target.size == 0:
        target = np.setdiff1d(np.arange(grid.n_cells), obstacles)[:1]
    safe = states - set(obstacles.tolist())
    T, O = cells_as_set(grid, target), cells_as_set(grid, obstacles)
    kernel = solver[1]
    res = sc.synthesize(model, Safety(obstacles=O), semantics="epsilon-close", solver=kernel)
    assert set(np.flatnonzero(res.winning).tolist()) == bf.safety(succ, states, model.n_inputs, safe)
    res = sc.synthesize(model, ReachAvoid(T, obstacles=O), semantics="epsilon-close", solver=kernel)
    win, value = bf.reach_avoid(succ, states, model.n_inputs, set(target.tolist()), safe)
    assert set(np.flatnonzero(res.winning).tolist()) == win
    assert {s: int(res.value[s]) for s in win} == value
    for s in win - set(target.tolist()):     # the controller's input keeps its promise
        assert succ[(s, int(res.control[s]))] <= win
    res = sc.synthesize(model, ReachAndStay(T, obstacles=O), semantics="epsilon-close", solver=kernel)
    assert set(np.flatnonzero(res.winning).tolist()) == bf.reach_and_stay(succ, states, model.n_inputs,
                                                                          set(target.tolist()), safe)


def moving_model(rng, shape, periodic, spread=0.3):
    """test_missions' moves (input j moves by MOVES[j], sometimes a cell wider) on a grid whose
    ``periodic`` axes wrap: a move off the edge of a turn comes back on the other side."""
    from test_missions import MOVES

    upper_bounds = [float(s) if d in periodic else float(s - 1) for d, s in enumerate(shape)]
    grid = sc.Grid(sc.Box([0.0, 0.0], upper_bounds), 1.0, periodic=periodic)
    multi = grid.multi_index(np.arange(grid.n_cells))[:, None, :]
    lower = np.broadcast_to(multi + MOVES[None, :, :], (grid.n_cells, len(MOVES), 2)).copy()
    upper = lower.copy()
    grow = rng.random(lower.shape[:2]) < spread
    axis = rng.integers(0, 2, size=lower.shape[:2])
    down = rng.random(lower.shape[:2]) < 0.5
    for d in range(2):
        lower[..., d] -= grow & down & (axis == d)
        upper[..., d] += grow & ~down & (axis == d)
    enabled = rng.random(lower.shape[:2]) > 0.1
    return sc.SymbolicModel.from_boxes(grid, np.arange(len(MOVES), dtype=float)[:, None], lower, upper, enabled)


def test_buchi_products_on_a_periodic_grid_match_brute_force():
    from symcontrol.specs.automata import patrol
    from symcontrol.specs.mission import Mission

    checked = 0
    for seed in range(12):
        rng = np.random.default_rng(300 + seed)
        model = moving_model(rng, (6, 5), periodic=(0,))
        regions = random_regions(rng, (6, 5))
        automaton = patrol("A", "B", avoid="O")
        res = sc.synthesize(model, Mission(automaton, regions), semantics="guaranteed")
        safe, controllable = res.cells.safe, res.cells.safe & model.active
        assert np.array_equal(res.winning, brute_buchi(model, automaton, res.truth, safe, controllable)), seed
        for s, x in zip(*np.nonzero(res.winning)):
            for y in model.successors(x, res.control[s, x]):
                assert all(res.winning[t, y] for t in possible_moves(automaton, res.truth, s, y))
        checked += bool(res.winning.any())
    assert checked >= 3


@pytest.fixture(scope="module")
def periodic_vehicle(vehicle_inputs):
    """The vehicle on the paper's D = [0, 10]^2 x [-pi, pi] with the heading periodic (exact cover)."""
    return sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.PAPER_DOMAIN, eta=0.2,
                                         inputs=vehicle_inputs, tau=0.3, periodic=[2])


@pytest.mark.slow
def test_post_boxes_are_the_unwrapped_ones_read_modulo_the_turn(periodic_vehicle, vehicle_inputs):
    """Against the vehicle on two turns of heading, not periodic, on the same lattice: a box that fits
    there is the periodic model's box (same offsets), up to the rounding margin of the larger grid."""
    grid = periodic_vehicle.grid
    lo, hi = grid.domain.bounding_box(3)
    wide_domain = sc.Box([lo[0], lo[1], -2 * PI - grid.eta[2]], [hi[0], hi[1], 2 * PI])
    wide = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), wide_domain,
                                         eta=grid.eta.copy(), inputs=vehicle_inputs, tau=0.3)
    shift = grid.first_index[2] - wide.grid.first_index[2]
    multi = grid.multi_index(np.arange(grid.n_cells))
    wide_multi = multi.copy()
    wide_multi[:, 2] += shift
    rows = wide.grid.flat_index(wide_multi)
    ours, theirs = periodic_vehicle.post.astype(np.int64), wide.post[rows].astype(np.int64)
    enabled = wide.enabled_mask()[rows]
    assert np.array_equal(periodic_vehicle.enabled_mask()[enabled], np.ones(int(enabled.sum()), dtype=bool))
    same = np.all(ours[enabled] == theirs[enabled], axis=(1, 2))
    # where they differ, ours is larger (a larger rounding margin: the seam), never smaller
    diff_ours, diff_theirs = ours[enabled][~same], theirs[enabled][~same]
    assert np.all(diff_ours[:, 0] <= diff_theirs[:, 0]) and np.all(diff_ours[:, 1] >= diff_theirs[:, 1])
    assert same.mean() > 0.999


def test_the_periodic_vehicle_wins_the_papers_specification_from_x0(periodic_vehicle):
    """Issue 8: on [-pi, pi] without wrapping, x0 = (0.4, 0.4, 0) loses; with the heading periodic it wins,
    and the closed loop (headings kept in their turn) reaches W and stays."""
    spec = ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    res = sc.synthesize(periodic_vehicle, spec, x0=vehicle.X0)
    assert res.realizable and res.value_at(vehicle.X0) is not None
    traj = sc.simulate(vehicle.system(), sc.ConcreteController(res), vehicle.X0, target=vehicle.TARGET,
                       steps_after_arrival=10, max_steps=2000)
    assert traj.status == "stayed-after-arrival"
    assert np.all(traj.states[:, 2] >= -PI) and np.all(traj.states[:, 2] < PI)
    assert not traj.collides(vehicle.OBSTACLES)


def test_audit_finds_no_unsound_post_across_the_seam(periodic_vehicle):
    """Sampled states of the cells at the seam, integrated exactly: successors lie in the post boxes
    read modulo the turn."""
    grid = periodic_vehicle.grid
    multi = grid.multi_index(np.arange(grid.n_cells))
    seam = np.flatnonzero((multi[:, 2] == 0) | (multi[:, 2] == grid.shape[2] - 1))
    rng = np.random.default_rng(4)
    cells = rng.choice(seam, 4000)
    inputs = rng.integers(0, periodic_vehicle.n_inputs, cells.size)
    keep = periodic_vehicle.enabled_mask()[cells, inputs]
    cells, inputs = cells[keep], inputs[keep]
    lattice = grid.first_index + grid.multi_index(cells)
    x = (lattice + rng.uniform(-0.5, 0.5, lattice.shape)) * grid.eta
    x[:, 2] += rng.integers(-2, 3, cells.size) * 2 * PI        # the same states, turns away
    successors = vehicle.flow(x, periodic_vehicle.inputs[inputs], 0.3)
    wrapped_heading = 0
    for p in range(cells.size):
        holding = set(grid.containing_cells(successors[p]).tolist())
        allowed = set(periodic_vehicle.successors(int(cells[p]), int(inputs[p])).tolist())
        assert holding & allowed, (x[p], successors[p])
        box = periodic_vehicle.post_box(int(cells[p]), int(inputs[p]))
        wrapped_heading += bool(box[0][2] < 0 or box[1][2] >= grid.shape[2])
    assert wrapped_heading > 100      # the seam was crossed, not avoided


def test_a_non_periodic_f_declared_periodic_is_refused():
    system = sc.ControlSystem(lambda x, u: (x[0] * u[0],), 1, 1, input_set=sc.Box([-1], [1]))
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0 * 3, (len(u), 1)))
    with pytest.raises(DynamicsError, match="declared periodic"):
        sc.SymbolicModel.growth_bound(system, same, sc.Box([0.0], [1.0]), eta=0.1, inputs=np.array([[0.5]]), tau=0.5,
                                      periodic=[0])


@pytest.mark.parametrize("periodic, message", [
    ([3], "not a dimension"), ([1, 1], "distinct"), (["x"], "sequence of dimension indices"),
])
def test_bad_periodic_dimensions_are_named(periodic, message):
    with pytest.raises(InvalidSetError, match=message):
        sc.Grid(vehicle.PAPER_DOMAIN, 0.2, periodic=periodic)


def test_periodic_dimensions_refuse_what_they_cannot_mean():
    with pytest.raises(InvalidSetError, match="SCOTS v0.2 has no periodic"):
        sc.Grid(vehicle.PAPER_DOMAIN, 0.2, scots_rounding=True, periodic=[2])
    union = sc.BoxUnion([sc.Box([0, -PI], [1, PI]), sc.Box([1, 0], [2, PI])])
    with pytest.raises(InvalidSetError, match="same turn"):
        sc.Grid(union, 0.2, periodic=[1])
    fine = sc.Grid(sc.BoxUnion([sc.Box([0, -PI], [1, PI]), sc.Box([2, -PI], [3, PI])]), 0.25, periodic=[1])
    assert fine.domain_mask is not None and fine.shape[1] == 26


def test_kernels_agree_on_the_periodic_vehicle(periodic_vehicle):
    spec = ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    results = [sc.synthesize(periodic_vehicle, spec, solver=k)
               for k in (SynthesisKernel.FRONTIER, SynthesisKernel.COUNTERS)]
    assert np.array_equal(results[0].winning, results[1].winning)
    assert np.array_equal(results[0].value, results[1].value)
    assert results[0].n_winning > 50_000


@pytest.mark.parametrize("periodic", [(), (1,), (0, 1)])
def test_locate_is_containing_cells_vectorized(periodic):
    """One cell where containing_cells finds one, -1 where it finds none, -2 (left to it) near faces."""
    grid = sc.Grid(sc.BoxUnion([sc.Box([0.0, -PI], [1.0, PI]), sc.Box([1.0, -PI], [2.2, PI])]) if periodic != (0, 1)
                   else sc.Box([0.0, -PI], [2.2, PI]), [0.21, 0.2], periodic=periodic)
    rng = np.random.default_rng(3)
    points = rng.uniform([-0.5, -8.0], [2.7, 8.0], size=(4000, 2))
    faces = (np.round(points[:500] / grid.eta) + 0.5) * grid.eta
    points[:500] = faces
    located = grid.locate(points)
    for x, cell in zip(points, located):
        exact = grid.containing_cells(x).tolist()
        if cell == -2:
            continue
        assert exact == ([] if cell == -1 else [cell]), (x, cell, exact)
    assert (located == -2).sum() >= 400 and (located >= 0).sum() > 800


def test_unions_across_the_seam_are_inside_only_where_they_cover(vehicle_inputs):
    """A target of two boxes bridging the seam: a cell is inside only if the union covers it modulo
    the turn (the folded three-turn grid decides, with the boxes' copies)."""
    grid = sc.Grid(sc.Box([0.0, -PI], [2.0, PI]), 0.25, periodic=[1])
    wide, _ = folded_reference(grid)
    eta = grid.eta[1]
    short = sc.BoxUnion([sc.Box([-1, -PI], [3, -PI + eta]), sc.Box([-1, PI - eta], [3, PI - 0.01])])
    full = sc.BoxUnion([sc.Box([-1, -PI], [3, -PI + eta]), sc.Box([-1, PI - eta], [3, PI])])
    first_heading = grid.multi_index(np.arange(grid.n_cells))[:, 1] == 0
    assert not as_region(short).cells(grid, Reading.INNER).reshape(-1)[first_heading].any()
    assert as_region(full).cells(grid, Reading.INNER).reshape(-1)[first_heading].all()
    rng = np.random.default_rng(8)
    for _ in range(40):
        boxes = []
        for _ in range(rng.integers(2, 4)):
            a = PI + rng.uniform(-1.0, 0.3) + rng.integers(-1, 2) * 2 * PI
            boxes.append(sc.Box([-1.0, a], [3.0, a + rng.uniform(0.1, 0.9)]))
        union = sc.BoxUnion(boxes)
        copies = sc.BoxUnion([sc.Box([b.lower[0], b.lower[1] + m * 2 * PI], [b.upper[0], b.upper[1] + m * 2 * PI])
                              for b in boxes for m in range(-3, 4)])
        expected = fold(grid, wide, np.flatnonzero(as_region(copies).cells(wide, Reading.INNER)))
        assert set(np.flatnonzero(as_region(union).cells(grid, Reading.INNER)).tolist()) == expected


def test_inequalities_across_two_seams_are_read_from_every_corner():
    """g = 5 - (t1 + t2) on a torus: a cell's truth must agree with g sampled in the cell, read in
    the turn, whichever seams it crosses."""
    grid = sc.Grid(sc.Box([-PI, -PI], [PI, PI]), 0.4, periodic=[0, 1])
    truth = Inequality(lambda x: 5.0 - (x[0] + x[1]), 2).cell_truth(grid)
    rng = np.random.default_rng(9)
    lattice = grid.first_index + grid.multi_index(np.arange(grid.n_cells))
    for _ in range(20):
        points = (lattice + rng.uniform(-0.5, 0.5, lattice.shape)) * grid.eta
        inside = 5.0 - grid.wrap(points).sum(axis=1) <= 0
        assert not np.any((truth == 1) & ~inside) and not np.any((truth == 0) & inside)
    assert truth[0] == Truth.BORDER                   # the corner cell holds (pi, pi)-ish and (-pi, -pi)-ish points


def test_labels_and_sets_are_read_modulo_the_turn_at_run_time():
    """A 1-D angle x' = u: a target written past +pi is reached and recorded, an audit of a safe set
    written as [0, 2 pi] finds no false violation, and a mission reads its label as the cells do."""

    system = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t, input_set=sc.Box([-1], [1]))
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    model = sc.SymbolicModel.growth_bound(system, same, sc.Box([-PI], [PI]), eta=0.2, inputs=np.array([[-1.0], [0.0], [1.0]]),
                                          tau=0.25, periodic=[0])
    target = sc.Box([3.0], [3.6])                        # [3, pi] and [-pi, -2.68]
    result = sc.synthesize(model, sc.ReachAndStay(target), x0=[-1.0])
    traj = sc.simulate(system, result, [-1.0], target=target, steps_after_arrival=5)
    assert traj.status == "stayed-after-arrival" and traj.arrival_index is not None
    assert traj.inside(target)[traj.arrival_index:].all()
    assert sc.audit(result, system, n_pairs=500, n_runs=10).run_violations == 0
    safe = sc.synthesize(model, sc.Safety(safe=sc.Box([0.0], [2 * PI])))
    assert sc.audit(safe, system, n_pairs=0, n_runs=10, max_steps=50).run_violations == 0
    assert sc.Box([2.5], [4.0]).contains(np.array([[-2.3]]), model.grid.period).tolist() == [True]


def test_the_papers_construction_on_a_periodic_heading(vehicle_inputs):
    """S_qD with the heading periodic: the heading's spacing is refined below eta, the radius keeps eta,
    and sampled posts are sound."""
    q = sc.Quantization(tau=0.3, eta=0.2, mu=0.3, theta=0.2)
    model = sc.SymbolicModel.paper(vehicle.system(), vehicle.delta_fc_bound(), q, vehicle.PAPER_DOMAIN,
                                   periodic=[2])
    assert model.grid.eta[2] < 0.2 and model.parameters["eta"] == 0.2
    result = sc.synthesize(model, sc.Safety())
    assert sc.audit(result, vehicle.system(), n_pairs=3000, n_runs=0).post_violations == 0


def test_periodicity_checks_accept_nan_in_the_same_places_and_scots_cover_is_refused():
    system = sc.ControlSystem(sc.Vectorized(lambda x, u: u * np.sqrt(np.cos(x))), 1, 1, input_set=sc.Box([-1], [1]))
    same = sc.GrowthBound(lambda r0, u, t: np.tile(2 * r0, (len(u), 1)))
    model = sc.SymbolicModel.growth_bound(system, same, sc.Box([-PI], [PI]), eta=0.2, inputs=np.array([[0.5]]), tau=0.1,
                                          periodic=[0], nonfinite="unsafe")
    assert model.parameters["n_nonfinite_pairs"] > 0
    from symcontrol.abstraction.constructions import Cover, GrowthBoundConstruction

    grid = sc.Grid(sc.Box([-PI], [PI]), 0.2, periodic=[0])
    with pytest.raises(InvalidSetError, match="does not wrap"):
        sc.SymbolicModel.build(system.sampled(0.1), grid, np.array([[0.5]]), GrowthBoundConstruction(same, Cover.SCOTS),
                               nonfinite="unsafe")


def test_boxes_given_turns_away_keep_their_cells():
    grid = sc.Grid(sc.Box([0.0], [5.0]), 1.0, periodic=[0])
    multi = grid.multi_index(np.arange(5))[:, None, :]
    lower = multi + 2**32 + 1
    model = sc.SymbolicModel.from_boxes(grid, np.zeros((1, 1)), lower, lower + 1)
    for s in range(5):
        assert sorted(model.successors(s, 0).tolist()) == sorted({(s + 2**32 + 1) % 5, (s + 2**32 + 2) % 5})
