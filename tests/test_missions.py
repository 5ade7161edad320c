"""Missions on product models against explicit-set fixed points (brute force, independent of the kernels)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.specs.automata import Acceptance, Automaton, patrol, sequence
from symcontrol.specs.mission import Mission


MOVES = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [0, 0]])


def random_model(rng, shape=(5, 4), spread=0.3):
    """A small 2-D grid where input j moves by MOVES[j]; with probability ``spread`` the box grows by a
    cell in a random direction (the environment's choice), and some pairs are disabled."""
    grid = sc.Grid(sc.Box([0, 0], [shape[0] - 1, shape[1] - 1]), 1.0)
    multi = grid.multi_index(np.arange(grid.n_cells))
    n_inputs = len(MOVES)
    lower = np.empty((grid.n_cells, n_inputs, 2), dtype=np.int64)
    upper = np.empty_like(lower)
    top = np.array(shape) - 1
    for s in range(grid.n_cells):
        for j in range(n_inputs):
            lo = multi[s] + MOVES[j]
            hi = lo.copy()
            if rng.random() < spread:
                d = rng.integers(0, 2)
                if rng.random() < 0.5:
                    hi[d] += 1
                else:
                    lo[d] -= 1
            if np.any(lo < 0) or np.any(hi > top) or rng.random() < 0.1:
                lo, hi = np.array([1, 0]), np.array([0, 0])   # disabled
            lower[s, j], upper[s, j] = lo, hi
    inputs = np.arange(n_inputs, dtype=float)[:, None]
    return sc.SymbolicModel.from_boxes(grid, inputs, lower, upper)


def random_regions(rng, shape):
    """Boxes A and B (faces off the cell faces, so some cells are across them) and an obstacle O."""
    out = {}
    for name in ("A", "B"):
        lo = np.array([rng.uniform(-0.5, shape[0] - 2), rng.uniform(-0.5, shape[1] - 2)]).round(1)
        out[name] = sc.Box(lo, lo + rng.uniform(1.2, 2.6, size=2).round(1))
    corner = np.array([rng.uniform(1, 3), rng.uniform(1, 2)]).round(1)
    out["O"] = sc.Box(corner, corner + 0.3)
    return out


def possible_moves(automaton, truth, state, cell):
    """Automaton successors of ``state`` at ``cell``: every valuation consistent with the three-valued
    cell truth, evaluated two-valued (independent of the Kleene evaluation in the kernels)."""
    names = list(automaton.labels)
    options = []
    for name in names:
        t = int(truth[name][cell])
        options.append([True] if t == 1 else [False] if t == 0 else [False, True])
    moves = set()
    for values in itertools.product(*options):
        moves.add(automaton.step(state, [n for n, v in zip(names, values) if v]))
    return moves


def brute_cpre(model, automaton, truth, safe, controllable, Z):
    """Product states with an input whose every successor (cell and automaton move) lies in Z."""
    grid = model.grid
    Q, N = automaton.n_states, grid.n_cells
    out = np.zeros((Q, N), dtype=bool)
    for s in range(Q):
        for x in range(N):
            if not controllable[x]:
                continue
            for j in range(model.n_inputs):
                succ = model.successors(x, j)
                if succ.size == 0:
                    continue
                if all(safe[y] and all(Z[t, y] for t in possible_moves(automaton, truth, s, y)) for y in succ):
                    out[s, x] = True
                    break
    return out


def brute_reach(model, automaton, truth, safe, controllable, target):
    W = target.copy()
    while True:
        new = W | brute_cpre(model, automaton, truth, safe, controllable, W)
        if np.array_equal(new, W):
            return W
        W = new


def brute_buchi(model, automaton, truth, safe, controllable):
    F = np.repeat(automaton.accepting_mask[:, None], model.grid.n_cells, axis=1)
    Y = np.repeat((safe & controllable)[None, :], automaton.n_states, axis=0)
    while True:
        T = F & brute_cpre(model, automaton, truth, safe, controllable, Y)
        X = brute_reach(model, automaton, truth, safe, controllable, T)
        if np.array_equal(X, Y):
            return X
        Y = X


def nontrivial(res, automaton, safe):
    """Some live product state (not accepting, not the rejecting sink) wins and some safe one loses."""
    live = ~automaton.accepting_mask & np.array([q != "reject" for q in automaton.states])
    return bool((res.winning[live]).any() and (~res.winning[live][:, safe]).any())


@pytest.mark.parametrize("semantics", ["guaranteed", "epsilon-close"])
def test_cosafe_products_match_brute_force(semantics):
    checked = 0
    for seed in range(60):
        rng = np.random.default_rng(seed)
        model = random_model(rng, shape=(6, 5))
        regions = random_regions(rng, (6, 5))
        automaton = sequence("A", "B") if seed % 2 else sequence("B", "A", avoid="O")
        mission = Mission(automaton, regions, obstacles=regions["O"] if seed % 3 == 0 else None)
        res = sc.synthesize(model, mission, semantics=semantics)
        safe, controllable = res.cells.safe, res.cells.safe & model.active
        target = np.repeat(automaton.accepting_mask[:, None], model.grid.n_cells, axis=1) & safe[None, :]
        expected = brute_reach(model, automaton, res.truth, safe, controllable, target)
        assert np.array_equal(res.winning, expected), seed
        # values decrease strictly along every product transition of the chosen inputs
        for s, x in zip(*np.nonzero(res.winning & (res.value > 0))):
            j = res.control[s, x]
            for y in model.successors(x, j):
                for t in possible_moves(automaton, res.truth, s, y):
                    assert res.winning[t, y] and res.value[t, y] < res.value[s, x]
        checked += nontrivial(res, automaton, safe)
    assert checked >= 10          # enough instances where the fixed point had something to decide


@pytest.mark.slow
def test_buchi_products_match_brute_force():
    checked = 0
    for seed in range(40):
        rng = np.random.default_rng(100 + seed)
        model = random_model(rng, shape=(6, 5))
        regions = random_regions(rng, (6, 5))
        automaton = patrol("A", "B") if seed % 2 else patrol("A", "B", avoid="O")
        res = sc.synthesize(model, Mission(automaton, regions), semantics="guaranteed")
        safe, controllable = res.cells.safe, res.cells.safe & model.active
        expected = brute_buchi(model, automaton, res.truth, safe, controllable)
        assert np.array_equal(res.winning, expected), seed
        # every winning product state's input keeps the run in the winning set
        for s, x in zip(*np.nonzero(res.winning)):
            j = res.control[s, x]
            assert j >= 0
            for y in model.successors(x, j):
                assert all(res.winning[t, y] for t in possible_moves(automaton, res.truth, s, y))
        checked += nontrivial(res, automaton, safe)
    assert checked >= 5


def test_random_automata_match_brute_force():
    """Random complete deterministic automata over two labels (guards are full valuations)."""
    rng = np.random.default_rng(7)
    for trial in range(4):
        model = random_model(rng)
        regions = random_regions(rng, (5, 4))
        states = ["q0", "q1", "q2"]
        edges = []
        for q in states:
            for a, b in itertools.product([True, False], repeat=2):
                guard = f"{'' if a else '!'}A & {'' if b else '!'}B"
                edges.append((q, guard, states[rng.integers(0, 3)]))
        for acceptance in (Acceptance.FINITE, Acceptance.BUCHI):
            automaton = Automaton(states, "q0", edges, ["q2"], acceptance)
            res = sc.synthesize(model, Mission(automaton, regions))
            safe, controllable = res.cells.safe, res.cells.safe & model.active
            if acceptance == Acceptance.FINITE:
                target = np.repeat(automaton.accepting_mask[:, None], model.grid.n_cells, axis=1) & safe[None, :]
                expected = brute_reach(model, automaton, res.truth, safe, controllable, target)
            else:
                expected = brute_buchi(model, automaton, res.truth, safe, controllable)
            assert np.array_equal(res.winning, expected), (trial, acceptance)


def line_model():
    """States 0..6 on a line; input 0 moves left, input 1 right (disabled at the ends)."""
    grid = sc.Grid(sc.Box([0], [6]), 1.0)
    idx = np.arange(7)[:, None, None]
    lower = np.concatenate([idx - 1, idx + 1], axis=1)
    upper = lower.copy()
    lower[0, 0], upper[0, 0], lower[6, 1], upper[6, 1] = 1, 0, 1, 0
    return sc.SymbolicModel.from_boxes(grid, np.array([[-1.0], [1.0]]), lower, upper)


def test_the_mission_controller_carries_the_automaton_state():
    """Visit A (cell 6) then B (cell 0) from x0 = 3: right three times, then left six times."""
    mission = Mission(sequence("A", "B"), {"A": sc.Box([5.5], [6.5]), "B": sc.Box([-0.5], [0.5])})
    res = sc.synthesize(line_model(), mission, x0=[3.0], semantics="epsilon-close")
    ctrl = sc.ConcreteController(res)
    x, visited, inputs = 3.0, [], []
    for _ in range(20):
        decision = ctrl.decide([x])
        visited.append(decision.automaton_state)
        if decision.target_reached:
            break
        inputs.append(float(decision.input[0]))
        x += decision.input[0]
    assert inputs == [1.0] * 3 + [-1.0] * 6 and x == 0.0
    assert visited[0] == 0 and visited[3] == 1 and visited[-1] == 2
    ctrl.reset()
    assert ctrl.decide([3.0]).automaton_state == 0


def test_inequality_labels_are_decided_soundly():
    """A label given by g(x) <= 0 is true in cells where the interval enclosure says so, and the
    point labels of every sampled state agree with the cell's truth where the truth is known."""
    grid = sc.Grid(sc.Box([0, 0], [4, 4]), 0.5)
    region = sc.Inequality(lambda x: (x[0] - 2.0) ** 2 + (x[1] - 2.0) ** 2 - 1.0, 2)
    truth = region.cell_truth(grid)
    rng = np.random.default_rng(0)
    for cell in range(grid.n_cells):
        points = grid.point(cell) + rng.uniform(-0.25, 0.25, size=(50, 2))
        inside = ((points - 2.0) ** 2).sum(axis=1) <= 1.0
        if truth[cell] == 1:
            assert inside.all()
        elif truth[cell] == 0:
            assert not inside.any()
    assert (truth == 1).sum() > 0 and (truth == 0).sum() > 0 and (truth == 2).sum() > 0


def test_missions_check_their_parts():
    with pytest.raises(sc.SpecificationError, match="does not define"):
        Mission(sequence("A", "B"), {"A": sc.Box([0], [1])})
    with pytest.raises(sc.SpecificationError, match="needs an Automaton"):
        Mission("visit A", {"A": sc.Box([0], [1])})
    with pytest.raises(sc.SpecificationError, match="label 'A' must be a region"):
        Mission(sequence("A"), {"A": "the kitchen"})


def test_a_sequence_mission_on_the_vehicle_closes_the_loop(exact_model):
    """Visit A, then B, then W, avoiding the obstacles: the real vehicle (closed-form flow) under the
    mission controller visits the labels in that order at sampling instants and never touches an
    obstacle there; the automaton state it carries only moves forward."""
    from symcontrol.systems import vehicle

    A = sc.Box([1.4, 5.0], [2.0, 5.6], dims=(0, 1))
    B = sc.Box([6.2, 8.0], [6.8, 8.6], dims=(0, 1))
    mission = Mission(sequence("A", "B", "W"), {"A": A, "B": B, "W": vehicle.TARGET}, obstacles=vehicle.OBSTACLES)
    res = sc.synthesize(exact_model, mission, x0=vehicle.X0)
    assert res.realizable
    per_state = res.statistics["n_winning_per_automaton_state"]
    assert per_state["visited 0"] < per_state["visited 1"] < per_state["visited 2"]   # less left to do
    traj = sc.simulate(vehicle.system(), res, vehicle.X0, max_steps=1000)
    assert traj.status == "target-reached"
    first = {name: int(np.flatnonzero(sc.BoxUnion([r]).contains(traj.states))[0]) for name, r in
             (("A", A), ("B", B), ("W", vehicle.TARGET))}
    assert first["A"] < first["B"] < first["W"] == traj.n_steps
    assert not traj.collides(vehicle.OBSTACLES)
    assert np.all(np.diff(traj.automaton_states) >= 0) and traj.automaton_states[-1] == 3


def test_a_formula_mission_wins_where_the_pattern_does():
    """F(A & F B) as text, translated by progression, gives the same values from every start as the
    sequence pattern (both are the minimal automaton of the same language)."""
    regions = {"A": sc.Box([5.5], [6.5]), "B": sc.Box([-0.5], [0.5])}
    model = line_model()
    pattern = sc.synthesize(model, Mission(sequence("A", "B"), regions), semantics="epsilon-close")
    formula = sc.synthesize(model, Mission(sc.ltlf_automaton("F (A & F B)"), regions), semantics="epsilon-close")
    for x in range(7):
        assert pattern.value_at([float(x)]) == formula.value_at([float(x)])


@pytest.mark.parametrize("pattern", ["sequence", "patrol"])
def test_any_admissible_choice_keeps_the_missions_promise(pattern):
    """A mission controller choosing at random among its admissible inputs, against an environment
    choosing successor cells at random: a sequence is accepted within value(x0) steps, a patrol
    visits an accepting automaton state at least every (largest value + 1) steps."""
    rng = np.random.default_rng(7)
    runs = 0
    for seed in range(30):
        model = random_model(np.random.default_rng(400 + seed), shape=(6, 5))
        regions = random_regions(np.random.default_rng(500 + seed), (6, 5))
        automaton = sequence("A", "B") if pattern == "sequence" else patrol("A", "B")
        res = sc.synthesize(model, Mission(automaton, regions), semantics="guaranteed")
        starts = [c for c in range(model.grid.n_cells)
                  if res.is_winning(model.grid.point(c)) and res.value_at(model.grid.point(c)) > 0]
        if not starts:
            continue
        sizes = []
        ctrl = sc.ConcreteController(res, choose=lambda x, inputs: (sizes.append(len(inputs)),
                                                                  rng.integers(len(inputs)))[1])
        bound = int(res.value[res.winning].max()) + 1
        for start in rng.choice(starts, size=min(5, len(starts)), replace=False):
            ctrl.reset()
            x = model.grid.point(int(start))
            promised = res.value_at(x)
            since_accepting = 0
            for step in range(60):
                decision = ctrl.decide(x)
                if automaton.accepting_mask[decision.automaton_state]:
                    since_accepting = 0
                    if pattern == "sequence":
                        assert decision.target_reached and step <= promised
                        break
                assert since_accepting <= bound
                since_accepting += 1
                successors = model.successors(decision.abstract_state, decision.input_index)
                x = model.grid.point(int(rng.choice(successors)))
            else:
                assert pattern == "patrol"
            runs += 1
        assert max(sizes, default=1) >= 1
    assert runs >= 10
