"""The builder: the compiled path against the numpy path and against solve_ivp, and the model as a value."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.systems import vehicle

SMALL_D = sc.Box([0.0, 0.0, -1.5], [3.0, 2.0, 1.5])


def vehicle_models(inputs, **options):
    """The same model from the pointwise f (compiled path) and from the vectorized rhs (numpy path)."""
    compiled = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET, detect_invariance=False)
    numpy_path = sc.ControlSystem(sc.Vectorized(vehicle.rhs), 3, 2, input_set=vehicle.INPUT_SET)
    return [sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), SMALL_D, eta=0.2, inputs=inputs, tau=0.3, **options)
            for system in (compiled, numpy_path)]


@pytest.mark.parametrize("options", [
    {"profile": sc.SCOTS, "avoid": vehicle.OBSTACLES},
    {"integrator": sc.RK4(10)},                                   # exact cover with the step-doubling margin
    {"integrator": sc.RK4(4), "integration_margin": sc.AbsoluteMargin(0.01), "measurement_error": 0.02},
])
def test_compiled_path_gives_the_numpy_paths_bits(vehicle_inputs, options):
    compiled, reference = vehicle_models(vehicle_inputs, **options)
    assert compiled.provenance["build_path"] == "compiled (traced)"
    assert reference.provenance["build_path"] == "numpy"
    assert np.array_equal(compiled.post, reference.post)
    assert np.array_equal(compiled.active, reference.active)
    assert compiled.n_transitions == reference.n_transitions > 0


def switched(x, u):
    """Two modes chosen by the input, as a user writes them."""
    if u[0] < 0.5:
        return (-0.5 * x[0] + x[1], -x[1] + 0.3 * math.sin(x[0]))
    return (0.2 * x[0] - x[1] * x[1] * 0.1, 0.5 * x[0] - 0.25 * x[1])


def switched_numpy(x, u):
    mode = u[:, 0] < 0.5
    a = np.stack([-0.5 * x[:, 0] + x[:, 1], -x[:, 1] + 0.3 * np.sin(x[:, 0])], axis=1)
    b = np.stack([0.2 * x[:, 0] - x[:, 1] * x[:, 1] * 0.1, 0.5 * x[:, 0] - 0.25 * x[:, 1]], axis=1)
    return np.where(mode[:, None], a, b)


def state_branch(x, u):
    """A branch on the state cannot be traced: the function is compiled as written."""
    if x[0] > 0.0:
        return (-x[0] + u[0], -x[1])
    return (-2.0 * x[0] + u[0], -x[1] + 0.1 * x[0])


def state_branch_numpy(x, u):
    pos = x[:, 0] > 0.0
    a = np.stack([-x[:, 0] + u[:, 0], -x[:, 1]], axis=1)
    b = np.stack([-2.0 * x[:, 0] + u[:, 0], -x[:, 1] + 0.1 * x[:, 0]], axis=1)
    return np.where(pos[:, None], a, b)


GLOBAL_BOUND = sc.GrowthBound.metzler(np.array([[0.2, 1.0], [0.5, 0.0]]))


@pytest.mark.parametrize("f, f_numpy, path", [
    (switched, switched_numpy, "compiled (traced)"),
    (state_branch, state_branch_numpy, "compiled (direct)"),
])
def test_switched_and_untraceable_systems_match_the_numpy_path(f, f_numpy, path):
    inputs = np.array([[0.0], [1.0], [0.25]])
    D = sc.Box([-2.0, -2.0], [2.0, 2.0])
    models = [sc.SymbolicModel.growth_bound(sc.ControlSystem(rhs, 2, 1), GLOBAL_BOUND, D, eta=0.05, inputs=inputs, tau=0.2,
                                            integrator=sc.RK4(6))
              for rhs in (f, sc.Vectorized(f_numpy))]
    assert models[0].provenance["build_path"] == path
    assert np.array_equal(models[0].post, models[1].post)
    assert models[0].n_enabled_pairs > 0


def test_compiled_posts_contain_solve_ivp_successors(vehicle_inputs):
    """Exact cover, RK4 with the default margin: accurate trajectories from points of a cell end in its post."""
    system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    model = sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), SMALL_D, eta=0.2, inputs=vehicle_inputs, tau=0.3,
                                          integrator=sc.RK4(4))
    rng = np.random.default_rng(3)
    grid = model.grid
    enabled = np.argwhere(model.enabled_mask())
    picks = enabled[rng.integers(len(enabled), size=400)]
    x = grid.point(picks[:, 0]) + rng.uniform(-0.1, 0.1, size=(len(picks), 3))
    u = model.inputs[picks[:, 1]]
    truth = sc.SolveIVP(rtol=1e-11, atol=1e-12).flow(system, x, u, 0.3)
    for (s, j), x_next in zip(picks, truth):
        lo, hi = model.post_box(int(s), int(j))
        assert np.all(grid.first + (lo - 0.5) * grid.eta <= x_next + 1e-12)
        assert np.all(x_next <= grid.first + (hi + 0.5) * grid.eta + 1e-12)


def test_pointwise_growth_bound_is_compiled_into_the_kernel(vehicle_inputs):
    """SCOTS's radius_post written for one cell gives the same model as the per-input bound."""

    def radius_post(x_c, r0, u, tau):
        c = abs(u[0]) * math.sqrt(math.tan(u[1]) * math.tan(u[1]) / 4.0 + 1)
        return (r0[0] + c * r0[2] * tau, r0[1] + c * r0[2] * tau, r0[2])

    system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    local = sc.SymbolicModel.growth_bound(system, sc.PointwiseGrowthBound(radius_post), SMALL_D, eta=0.2,
                                          inputs=vehicle_inputs, tau=0.3, profile=sc.SCOTS)
    shared = sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), SMALL_D, eta=0.2, inputs=vehicle_inputs, tau=0.3,
                                           profile=sc.SCOTS)
    assert np.array_equal(local.post, shared.post)


def test_compiled_flow_matches_the_closed_form():
    def post(x, u, tau):
        return (x[0] + u[0] * tau, x[1] - u[0] * tau)

    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    inputs = np.array([[-1.0], [0.0], [0.5]])
    D = sc.Box([0.0, 0.0], [4.0, 4.0])
    system = sc.ControlSystem(lambda x, u: (u[0], -u[0]), 2, 1,
                              flow=lambda x, u, t: np.stack([x[:, 0] + u[:, 0] * t, x[:, 1] - u[:, 0] * t], 1))
    compiled = sc.SymbolicModel.growth_bound(system, same, D, eta=0.5, inputs=inputs, tau=1.0, integrator=sc.CompiledFlow(post))
    closed = sc.SymbolicModel.growth_bound(system, same, D, eta=0.5, inputs=inputs, tau=1.0)
    assert compiled.provenance["build_path"] == "compiled (flow)"
    assert np.array_equal(compiled.post, closed.post)


def test_metzler_bound_by_rk4_agrees_with_the_matrix_exponential():
    L = lambda u: np.array([[-0.3 * (1 + u[0]), 2.0], [0.1, 0.05]])      # noqa: E731
    w = np.array([0.01, 0.002])
    inputs = np.array([[0.0], [1.0]])
    r0 = np.array([0.1, 0.05])
    exact = sc.GrowthBound.metzler(L, w)(r0, inputs, 0.5)
    rk4 = sc.GrowthBound.metzler(L, w, substeps=50)(r0, inputs, 0.5)
    np.testing.assert_allclose(rk4, exact, rtol=1e-9)
    with pytest.raises(sc.BoundError, match="substeps must be an integer >= 1"):
        sc.GrowthBound.metzler(L, w, substeps=0)


def test_model_is_a_plain_value(scots_model):
    """No callables inside: it pickles, and what comes back is the same model."""
    def plain(value):
        if isinstance(value, dict):
            return all(isinstance(k, str) and plain(v) for k, v in value.items())
        if isinstance(value, (list, tuple)):
            return all(plain(v) for v in value)
        return value is None or isinstance(value, (str, int, float, bool, np.ndarray, np.generic))

    for name, value in vars(scots_model).items():
        if name == "grid":
            continue
        assert plain(value), name
    copy = pickle.loads(pickle.dumps(scots_model))
    assert np.array_equal(copy.post, scots_model.post) and copy.tau == 0.3
    assert copy.parameters["profile"] == "scots" and copy.provenance["build_path"] == "compiled (traced)"


def test_scots_profile_settings_are_checked(vehicle_inputs):
    system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    with pytest.raises(sc.InvalidSetError, match="sc.SCOTS\\(substeps=...\\)"):
        sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), SMALL_D, eta=0.2, inputs=vehicle_inputs, tau=0.3,
                                      profile=sc.SCOTS, integrator=sc.RK4(5))
    with pytest.raises(sc.InvalidSetError, match="integer number of RK4 substeps"):
        sc.SCOTS(substeps=0)
    with pytest.raises(sc.ArgumentTypeError, match="profile must be symcontrol.SCOTS"):
        sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), SMALL_D, eta=0.2, inputs=vehicle_inputs, tau=0.3,
                                      profile="scots")


def test_pointwise_growth_bound_gets_the_measurement_error_pad():
    """Exact cover with z: the post covers [xi - r - z, xi + r + z] whatever form the bound takes."""
    def same_pointwise(x_c, r0, u, tau):
        return (r0[0],)

    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=lambda x, u, t: x + u * t)
    inputs = np.array([[0.85]])
    D = sc.Box([-3.0], [3.0])
    models = [sc.SymbolicModel.growth_bound(system, gb, D, eta=1.0, inputs=inputs, tau=1.0, measurement_error=0.1,
                                            integrator=sc.RK4(1), integration_margin=sc.NoMargin())
              for gb in (sc.PointwiseGrowthBound(same_pointwise), sc.GrowthBound(lambda r0, u, t: r0[None, :]))]
    assert np.array_equal(models[0].post, models[1].post)
    centre = int(models[0].grid.flat_index(np.array([[3]]))[0])          # the cell at 0
    # xi = 0.85, r = 0.5 + 0.1 (cell and measurement error) + 0.1 (pad): [0.15, 1.55] -> cells 0, 1, 2
    assert models[0].grid.point(models[0].successors(centre, 0))[:, 0].tolist() == [0.0, 1.0, 2.0]


def test_negative_pointwise_radius_is_an_error():
    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1)
    with pytest.raises(sc.BoundError, match="negative or NaN radius at the cell centred at"):
        sc.SymbolicModel.growth_bound(system, sc.PointwiseGrowthBound(lambda x_c, r0, u, tau: (x_c[0],)),
                                      sc.Box([-1.0], [1.0]), eta=0.5, inputs=np.array([[0.0]]), tau=1.0, integrator=sc.RK4(1))


def test_fingerprints_follow_defaults_and_module_attributes():
    from symcontrol.kernels.generated import fingerprint

    fs = [lambda x, u, a=a: (-a * x[0],) for a in (1.0, 5.0)]
    assert fingerprint(fs[0]) != fingerprint(fs[1])
    systems = [sc.ControlSystem(f, 1, 1) for f in fs]
    assert systems[0].rhs(np.ones((1, 1)), np.zeros((1, 1)))[0, 0] == -1.0
    assert systems[1].rhs(np.ones((1, 1)), np.zeros((1, 1)))[0, 0] == -5.0


def test_system_arguments_of_the_compiled_path_are_checked():
    import functools

    with pytest.raises(sc.ArgumentTypeError, match="wrap other callables"):
        sc.ControlSystem(functools.partial(lambda x, u, a: (a,), a=1.0), 1, 1)
    system = sc.ControlSystem(lambda x, u: (x[0] + u[0],), 1, 1)
    with pytest.raises(sc.InvalidSetError, match="as many rows"):
        system.rhs(np.ones((3, 1)), np.ones((2, 1)))
    sqrt_system = sc.ControlSystem(lambda x, u: (math.sqrt(x[0]),), 1, 1)    # defined for x >= 0 only
    assert sqrt_system.rhs(np.array([[4.0]]), np.zeros((1, 1)))[0, 0] == 2.0
    with pytest.raises(sc.BoundError, match="StepDoublingMargin needs an RK4 integrator"):
        sc.SymbolicModel.growth_bound(system, sc.GrowthBound(lambda r0, u, t: r0[None, :]), sc.Box([0.0], [1.0]),
                                      eta=0.5, inputs=np.array([[0.0]]), tau=1.0, integrator=sc.CompiledFlow(lambda x, u, t: (x[0],)),
                                      integration_margin=sc.StepDoublingMargin())


def plain_helper(v):
    return [v * 2.0]          # a list: numba cannot type f as written


def uses_helper(x, u):
    return (plain_helper(x[0])[0] - x[0] + u[0],)


def test_an_f_numba_cannot_compile_still_evaluates():
    system = sc.ControlSystem(uses_helper, 1, 1)
    assert system.rhs(np.array([[1.0]]), np.array([[0.5]]))[0, 0] == 1.5


def test_avoid_takes_the_obstacles_of_a_specification(vehicle_inputs):
    from symcontrol.specs.spec import ReachAvoid

    spec = ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    by_spec, by_set = (sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), SMALL_D, eta=0.2, inputs=vehicle_inputs,
                                                     tau=0.3, profile=sc.SCOTS, avoid=avoid)
                       for avoid in (spec, vehicle.OBSTACLES))
    assert np.array_equal(by_spec.active, by_set.active) and not by_spec.active.all()
    assert np.array_equal(by_spec.post, by_set.post)


def test_local_automatic_growth_bound_through_both_paths():
    """A growth bound per cell reaches the compiled kernel and the numpy kernel alike, and is sound."""
    from symcontrol.systems import jet_engine as je

    domain = sc.Box([-0.5, -0.5], [0.5, 0.5])
    inputs = np.array([[-0.2], [0.0], [0.3]])
    compiled_system = sc.ControlSystem(je.f, 2, 1)
    local = sc.GrowthBound.automatic(compiled_system, domain, local=True)
    models = [sc.SymbolicModel.growth_bound(system, local, domain, eta=0.05, inputs=inputs, tau=0.2, integrator=sc.RK4(8))
              for system in (compiled_system, sc.ControlSystem(sc.Vectorized(je.rhs), 2, 1))]
    assert models[0].provenance["build_path"] == "compiled (traced)"
    assert np.array_equal(models[0].post, models[1].post) and models[0].n_enabled_pairs > 0
    global_model = sc.SymbolicModel.growth_bound(compiled_system, sc.GrowthBound.automatic(compiled_system, domain),
                                                 domain, eta=0.05, inputs=inputs, tau=0.2, integrator=sc.RK4(8))
    assert models[0].n_transitions < global_model.n_transitions          # tighter per cell
    model, grid = models[0], models[0].grid
    rng = np.random.default_rng(2)
    pairs = np.argwhere(model.enabled_mask())[rng.integers(model.n_enabled_pairs, size=300)]
    x = grid.point(pairs[:, 0]) + rng.uniform(-0.025, 0.025, size=(300, 2))
    truth = sc.SolveIVP(rtol=1e-11, atol=1e-12).flow(compiled_system, x, inputs[pairs[:, 1]], 0.2)
    for (s, j), x_next in zip(pairs, truth):
        lo, hi = model.post_box(int(s), int(j))
        assert np.all(grid.first + (lo - 0.5) * grid.eta <= x_next) and np.all(x_next <= grid.first + (hi + 0.5) * grid.eta)


@pytest.mark.slow
def test_detected_invariance_gives_the_declared_hints_model(vehicle_inputs):
    """The vehicle's f reads no x, y: the builder finds it and builds exactly the model the declared
    hint gives (integrating once per heading), and says so in the provenance."""
    detected = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    declared = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET, translation_invariant=(0, 1))
    everywhere = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET, detect_invariance=False)
    models = [sc.SymbolicModel.growth_bound(s, vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2, inputs=vehicle_inputs, tau=0.3)
              for s in (detected, declared, everywhere)]
    assert models[0].provenance["build_path"] == "numpy (translation invariant in [0, 1] detected)"
    assert models[2].provenance["build_path"] == "numpy"     # every cell, validated (Taylor)
    assert np.array_equal(models[0].post, models[1].post)
    # integrating every cell differs at most by rounding: the same cells almost everywhere
    same = np.all(models[0].post == models[2].post, axis=(2, 3)).mean()
    assert same > 0.999
