"""Issue 17: models proven end to end -- provenance, exact motions, tubes between instants, certify.

Ground truth: the math of x' = u (exact successors and exact paths, in fractions), dense
simulation with solve_ivp, and the independent certificate check (mpmath, no shared code).
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.app.problems import Problem
from symcontrol.core.errors import NotVerifiedError, SpecificationError
from symcontrol.dynamics import taylor
from symcontrol.specs.spec import Reach, ReachAvoid

VALUES = [-1.0, -0.5, 0.0, 0.5, 1.0]
MOVES = np.array(list(itertools.product(VALUES, VALUES)))
PLANE = sc.Box([0, 0], [10, 10])


def mover(name="mover"):
    return sc.ControlSystem(lambda x, u: (u[0], u[1]), 2, 2, input_set=sc.Box([-1, -1], [1, 1]), name=name)


def pendulum():
    return sc.ControlSystem(lambda x, u: (x[1], -9.81 * math.sin(x[0]) - 0.1 * x[1] + u[0]), 2, 1,
                            input_set=sc.Box([-2], [2]), name="pendulum")


# -- provenance ------------------------------------------------------------------------------------

def test_the_default_for_an_f_that_traces_is_validated_and_the_model_says_verified():
    system = pendulum()
    assert isinstance(system.default_integrator(), sc.Taylor)
    domain = sc.Box([-1, -1], [1, 1])
    model = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, domain), domain, eta=0.2,
                                          inputs=np.array([[-1.0], [0.0], [1.0]]), tau=0.1)
    assert model.provenance["verified"] is True and model.provenance["unverified"] == []
    assert model.summary()["verified"] is True


@pytest.mark.parametrize("case", ["rk4", "scots", "metzler-rk4"])
def test_an_estimate_makes_the_model_unverified_and_verified_true_refuses_it(case):
    system = mover()
    if case == "metzler-rk4":
        bound, kw, named = sc.GrowthBound.metzler(np.zeros((2, 2)), substeps=2), {}, "RK4"
    else:
        bound = sc.GrowthBound.automatic(system, PLANE)
        kw, named = ({"integrator": sc.RK4(10)}, "RK4") if case == "rk4" else ({"profile": sc.SCOTS}, "SCOTS")
    model = sc.SymbolicModel.growth_bound(system, bound, PLANE, eta=1.0, inputs=MOVES, tau=1.0, **kw)
    assert model.provenance["verified"] is False
    assert any(named in item for item in model.provenance["unverified"])
    with pytest.raises(NotVerifiedError, match=named):
        sc.SymbolicModel.growth_bound(system, bound, PLANE, eta=1.0, inputs=MOVES, tau=1.0, verified=True, **kw)


def test_a_non_guaranteed_reading_makes_the_result_unverified():
    system = mover()
    model = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, PLANE), PLANE, eta=1.0,
                                          inputs=MOVES, tau=1.0)
    target = sc.Box([8, 8], [9, 9])
    assert sc.synthesize(model, Reach(target)).summary()["verified"] is True
    close = sc.synthesize(model, Reach(target), semantics="epsilon-close").summary()
    assert close["verified"] is False and any("epsilon-close" in item for item in close["unverified"])


PROBLEM = """
[problem]
name = "mover"
verified = true
[states]
names = ["x", "y"]
lower = [0, 0]
upper = [10, 10]
eta = 0.5
[inputs]
names = ["a", "b"]
lower = [-1, -1]
upper = [1, 1]
mu = 0.5
[dynamics]
f = ["a", "b"]
tau = 1
[growth_bound]
kind = "metzler"
L = [[0, 0], [0, 0]]
{extra}
[regions]
goal = {{ lower = [8, 8], upper = [9, 9] }}
[specification]
kind = "reach"
target = "goal"
[simulation]
x0 = [1, 1]
"""


def test_a_problem_file_that_requires_verified_refuses_an_estimate_naming_the_keys():
    problem = Problem.from_text(PROBLEM.format(extra="radius_substeps = 1"))
    with pytest.raises(SpecificationError, match=r"\[problem\] verified = true.*radius_substeps"):
        problem.build()
    model = Problem.from_text(PROBLEM.format(extra="")).build()
    assert model.provenance["verified"] is True


# -- exactness where it is free ----------------------------------------------------------------------

def exact_successor_cells(grid, state, u, tau):
    """The cells, per dimension, whose closed box meets the exact successor box of the cell (fractions)."""
    k = grid.multi_index(np.array([state]))[0]
    out = []
    for d in range(2):
        eta = Fraction(float(grid.eta[d]))
        centre = Fraction(float(grid.first[d])) + int(k[d]) * eta
        lo = centre - eta / 2 + Fraction(float(u[d])) * Fraction(tau)
        hi = centre + eta / 2 + Fraction(float(u[d])) * Fraction(tau)
        first = Fraction(float(grid.first[d]))
        # closed cell i spans [first + (i - 1/2) eta, first + (i + 1/2) eta]; the fewest covering the box:
        low = math.floor((lo - first) / eta + Fraction(1, 2))
        high = math.ceil((hi - first) / eta - Fraction(1, 2))
        out.append((low, high))
    return out


def test_an_exact_motion_adds_no_cell_and_x_dot_u_reaches_the_target():
    system = mover()
    model = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, PLANE), PLANE, eta=0.5,
                                          inputs=MOVES, tau=1.0)
    rng = np.random.default_rng(3)
    for state in rng.choice(model.n_states, 60, replace=False):
        for j, u in enumerate(MOVES):
            expected = exact_successor_cells(model.grid, int(state), u, 1.0)
            box = model.post_box(int(state), j)
            inside = all(0 <= lo and hi < model.grid.shape[d] for d, (lo, hi) in enumerate(expected))
            if not inside:
                assert box is None
                continue
            assert [(int(a), int(b)) for a, b in zip(*box)] == expected
    result = sc.synthesize(model, Reach(sc.Box([8, 8], [9, 9])), x0=[1.0, 1.0])
    assert result.realizable
    # with RK4 (no proof that the motion is exact) the guard widens every post by a cell each side
    rk4 = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, PLANE), PLANE, eta=0.5,
                                        inputs=MOVES, tau=1.0, integrator=sc.RK4(10))
    assert not sc.synthesize(rk4, Reach(sc.Box([8, 8], [9, 9])), x0=[1.0, 1.0]).realizable


# -- tubes: guarantees between instants -------------------------------------------------------------

WALL = sc.Box([4.9, -1.0], [5.1, 8.0])      # thinner than a step: the states at the instants can jump it


def test_the_tube_controller_never_touches_a_wall_the_instant_controller_jumps():
    system = mover()
    model = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, PLANE), PLANE, eta=0.5,
                                          inputs=MOVES, tau=1.0, tubes=True)
    target = sc.Box([8, 1], [9, 2])
    runs = {}
    for between in (False, True):
        result = sc.synthesize(model, ReachAvoid(target, obstacles=WALL, between_instants=between), x0=[1.0, 1.0])
        assert result.realizable
        run = sc.simulate(system, sc.ConcreteController(result, choose="least-value"), [1.0, 1.0], target=target)
        runs[between] = (result, run)
    # dense check of the real paths (solve_ivp between instants) -- and the exact one: x + u t
    assert runs[False][1].contacts(WALL), "the instant-only controller should cut through the wall"
    result, run = runs[True]
    assert not run.contacts(WALL)
    for k in range(run.n_steps):
        x, u = run.states[k], run.inputs[k]
        path = x[None, :] + np.linspace(0, 1, 201)[:, None] * u[None, :]
        assert not WALL.contains(path).any()
        # and the tube of the pair used meets no wall cell: the argument itself
        state = int(result.model.grid.containing_cells(x)[0])
        j = int(np.flatnonzero((model.inputs == u).all(axis=1))[0])
        tubes = model.tubes
        rows = tubes.rows(result.model.grid.multi_index(np.array([state])))
        offsets = tubes.offsets[rows[0], j]
        k_multi = result.model.grid.multi_index(np.array([state]))[0]
        lo = result.model.grid.first + (k_multi + offsets[0] - 0.5) * result.model.grid.eta
        hi = result.model.grid.first + (k_multi + offsets[1] + 0.5) * result.model.grid.eta
        assert (path >= lo - 1e-12).all() and (path <= hi + 1e-12).all()
        assert hi[0] < 4.9 or lo[0] > 5.1 or lo[1] > 8.0


def test_between_instants_without_tubes_is_a_clear_error():
    system = mover()
    model = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, PLANE), PLANE, eta=1.0,
                                          inputs=MOVES, tau=1.0)
    with pytest.raises(SpecificationError, match="tubes=True"):
        sc.synthesize(model, ReachAvoid(sc.Box([8, 8], [9, 9]), obstacles=WALL, between_instants=True))


# -- the independent check catches a broken proof ---------------------------------------------------

def test_certify_catches_a_halved_remainder(monkeypatch):
    """x' = x + u on x > 0: the Lagrange remainder x(t*) h^p / p! is positive and its bound over the
    a-priori enclosure is tight, so halving it makes the enclosure miss the true successor."""
    from symcontrol.app.certify import certify

    system = sc.ControlSystem(lambda x, u: (x[0] + u[0],), 1, 1, input_set=sc.Box([0], [1]), name="growth")
    coarse = sc.Taylor(order=3, substeps=1, tolerance=1.0)     # the remainder is most of the enclosure
    build = dict(eta=0.25, inputs=np.array([[0.0]]), tau=0.25, integrator=coarse, nonfinite="unsafe")
    bound = sc.GrowthBound.metzler(np.ones((1, 1)))
    sound = sc.SymbolicModel.growth_bound(system, bound, sc.Box([1], [4]), **build)
    assert sound.n_enabled_pairs > 0
    assert not certify(sound, system, samples=20, seed=1).failures
    monkeypatch.setattr(taylor, "_REMAINDER_SCALE", 0.5)
    broken = sc.SymbolicModel.growth_bound(system, bound, sc.Box([1], [4]), **build)
    report = certify(broken, system, samples=20, seed=1)
    assert report.failures and report.pairs == sound.n_enabled_pairs


@pytest.mark.slow   # about 35 s of certification on one core: the largest quick test before
def test_a_cell_enclosure_cuts_posts_and_certify_finds_them_sound():
    from symcontrol.app.certify import certify

    system = pendulum()
    domain = sc.Box([-1.5, -2], [1.5, 2])
    build = dict(eta=0.25, inputs=np.array([[-2.0], [0.0], [2.0]]), tau=0.5)
    bound = sc.GrowthBound.automatic(system, domain)
    plain = sc.SymbolicModel.growth_bound(system, bound, domain, **build)
    cut = sc.SymbolicModel.growth_bound(system, bound, domain, cell_enclosure=True, **build)
    assert cut.parameters["cell_enclosure"] is True
    # never wider: every plain post holds its cut one; a pair whose growth-bound box left the grid
    # may fit once cut (so more pairs can be enabled)
    both = plain.enabled_mask()
    assert cut.enabled_mask()[both].all() and cut.enabled_mask().sum() >= both.sum()
    lower, upper = cut.post[both][:, 0], cut.post[both][:, 1]
    assert (lower >= plain.post[both][:, 0]).all() and (upper <= plain.post[both][:, 1]).all()
    assert ((upper - lower) < (plain.post[both][:, 1] - plain.post[both][:, 0])).any()
    assert not certify(cut, system, samples=60, seed=2).failures
    with pytest.raises(sc.InvalidSetError, match="Taylor"):
        sc.SymbolicModel.growth_bound(system, bound, domain, cell_enclosure=True, integrator=sc.RK4(10), **build)


def test_review_findings_stay_fixed():
    """Found by review: (1) with a measurement error the cell's radius is rounded to nearest, so the
    exact-face shortcut must not drop the guard; (2) products that underflow are not exact zeros."""
    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, input_set=sc.Box([-1], [1]))
    z = 0.25 + 2**-54
    model = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, sc.Box([0], [10])),
                                          sc.Box([0], [10]), eta=0.5, inputs=np.array([[0.0]]), tau=1.0,
                                          measurement_error=z)
    # measured in the cell of 5.0 grown by z, the real successor grown by z again: down to 5 - 1/4 - 2z
    lowest = Fraction(5) - Fraction(1, 4) - 2 * Fraction(z)
    lo, hi = model.post_box(10, 0)
    assert Fraction(float(model.grid.first[0])) + (int(lo[0]) - Fraction(1, 2)) * Fraction(0.5) <= lowest
    tiny = sc.ControlSystem(lambda x, u: (x[1] * x[2], 0.0 * x[0], 0.0 * x[0]), 3, 1)
    lo, hi = sc.Taylor().enclose(tiny, np.array([[1.0, 1e-200, 1e-200]]), np.array([[0.0]]), 1.0)
    assert Fraction(float(hi[0, 0])) >= 1 + Fraction(1e-200) ** 2 > Fraction(float(lo[0, 0]))


def test_tubes_travel_with_the_model_file(tmp_path):
    system = mover()
    model = sc.SymbolicModel.growth_bound(system, sc.GrowthBound.automatic(system, PLANE), PLANE, eta=0.5,
                                          inputs=MOVES, tau=1.0, tubes=True)
    model.save(tmp_path / "m.scz")
    loaded = sc.load(tmp_path / "m.scz")
    assert np.array_equal(loaded.tubes.offsets, model.tubes.offsets)
    spec = ReachAvoid(sc.Box([8, 1], [9, 2]), obstacles=WALL, between_instants=True)
    assert np.array_equal(sc.synthesize(loaded, spec).winning, sc.synthesize(model, spec).winning)


def test_a_problem_file_asks_for_tubes_and_cell_enclosures_by_key():
    text = PROBLEM.format(extra="cell_enclosure = true").replace('kind = "reach"', 'kind = "reach-avoid"').replace(
        'target = "goal"', 'target = "goal"\nobstacles = "wall"\nbetween_instants = true').replace(
        "[specification]", 'wall = { lower = [4.9, -1], upper = [5.1, 8] }\n[specification]')
    problem = Problem.from_text(text)
    assert problem.spec.between_instants and problem.cell_enclosure
    model = problem.build()
    assert model.tubes is not None and model.parameters["cell_enclosure"] is True
    result = problem.synthesize(model)
    assert result.realizable and result.model.parameters["n_pairs_disabled_by_tubes"] > 0
