"""Chunks elsewhere: any concurrent.futures executor, and a Dask LocalCluster of 2 workers.

Ground truth: the same model built and solved in this process. The executor's model is the
same bit for bit; the Dask model's boxes, gathered, are the same bit for bit, and its results
equal the local frontier kernel's bit for bit (winning set, values, inputs, stay sets) and any
local kernel's winning sets and values.
"""

from __future__ import annotations

import multiprocessing
import pickle
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.space.region import Reading
from symcontrol.space.sets import as_region
import symcontrol.control.controller
import symcontrol.scale.dask
from symcontrol.app.problems import load_problem
from symcontrol.systems import vehicle

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

distributed = pytest.importorskip("distributed")

SPECS = {
    "reach-avoid": sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES),
    "safety": sc.Safety(obstacles=vehicle.OBSTACLES),
    "reach-and-stay": sc.ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES),
}
MISSION = sc.Mission(sc.sequence("A", "W"), {"A": sc.Box([1.0, 8.0], [2.0, 9.0], dims=(0, 1)), "W": vehicle.TARGET},
                     obstacles=vehicle.OBSTACLES)


def same(a, b, arrays=("winning", "value", "control", "stay")) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in arrays if hasattr(a, k))


@pytest.fixture(scope="module")
def client():
    with sc.distributed.local_cluster(2, memory_limit="2GB") as client:
        yield client


@pytest.fixture(scope="module")
def scots_args(vehicle_inputs):
    system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    return dict(system=system, growth_bound=vehicle.growth_bound(), domain=vehicle.SCOTS_DOMAIN, eta=0.2,
                inputs=vehicle_inputs, tau=0.3)


@pytest.fixture(scope="module")
def dask_model(client, vehicle_inputs):
    """The demo's exact-cover vehicle (closed-form flow, numpy path) with its boxes on the workers."""
    return sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2,
                                         inputs=vehicle_inputs, tau=0.3, executor=client)


@pytest.mark.slow
def test_a_process_pool_builds_the_same_model_from_a_problem_file():
    """The problem file's f is made from text (not importable): sent with cloudpickle, once per task."""
    problem = load_problem(EXAMPLES / "vehicle.toml")
    local = problem.build()
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        remote = problem.build(executor=pool)
    assert remote.post_storage == "memory"
    assert remote.post.dtype == local.post.dtype and np.array_equal(remote.post, local.post)
    assert (remote.n_enabled_pairs, remote.n_transitions) == (local.n_enabled_pairs, local.n_transitions)
    assert same(problem.synthesize(remote), problem.synthesize(local))


def test_a_chunk_executor_returns_the_chunks(client, exact_model, vehicle_inputs):
    """ChunkExecutor(client): the workers compute the chunks, which come back here (a local
    model); only a DaskExecutor keeps them there."""
    model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2,
                                          inputs=vehicle_inputs, tau=0.3,
                                          executor=sc.distributed.ChunkExecutor(client))
    assert model.post_storage == "memory" and type(model) is sc.SymbolicModel
    assert np.array_equal(model.post, exact_model.post) and model.n_transitions == exact_model.n_transitions


def test_a_raw_client_is_refused_with_both_choices(client, vehicle_inputs):
    """A raw dask Client meant "boxes on the workers" before 0.2; a plain pool would bring them
    back silently, so it is refused, naming DaskExecutor and ChunkExecutor."""
    assert isinstance(client, sc.distributed.DaskExecutor) and type(client.client).__name__ == "Client"
    with pytest.raises(sc.ArgumentTypeError, match=r"raw dask.distributed object.*DaskExecutor\(client\).*"
                                                   r"ChunkExecutor\(client\)"):
        sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2,
                                      inputs=vehicle_inputs, tau=0.3, executor=client.client)
    # the executor wraps the client: its attributes are the client's, and wrapping again unwraps
    assert client.scheduler_info()["workers"] and sc.distributed.DaskExecutor(client).client is client.client


def test_an_object_without_submit_is_not_an_executor(vehicle_inputs):
    with pytest.raises(sc.ArgumentTypeError, match=r"executor must have a submit\(fn, \*args\) method"):
        sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2,
                                      inputs=vehicle_inputs, tau=0.3, executor=object())


def test_the_boxes_stay_on_the_workers_one_range_each(dask_model, exact_model):
    assert dask_model.post_storage == "workers" and len(dask_model.chunks) == 2
    (b0, e0, w0, *_), (b1, e1, w1, *_) = dask_model.chunks
    assert (b0, e0 == b1, e1) == (0, True, exact_model.grid.n_cells) and w0 != w1
    held = [c[5] for c in dask_model.chunks]
    assert sum(held) == exact_model.post.nbytes and max(held) < exact_model.post.nbytes
    assert (dask_model.n_enabled_pairs, dask_model.n_transitions) == (exact_model.n_enabled_pairs,
                                                                      exact_model.n_transitions)
    assert np.array_equal(dask_model.reach_lower, exact_model.reach_lower)
    assert np.array_equal(dask_model.gather().post, exact_model.post)


def test_rows_are_fetched_by_state_and_whole_slices_refused(dask_model, exact_model):
    rng = np.random.default_rng(1)
    cells = rng.integers(0, exact_model.grid.n_cells, 500)
    inputs = rng.integers(0, exact_model.n_inputs, 500)
    assert np.array_equal(dask_model.post[cells, inputs], exact_model.post[cells, inputs])
    assert np.array_equal(dask_model.post[int(cells[0])], exact_model.post[int(cells[0])])
    assert np.array_equal(dask_model.post[int(cells[1]), :, 0, 0], exact_model.post[int(cells[1]), :, 0, 0])
    assert dask_model.successors(int(cells[2]), 3).tolist() == exact_model.successors(int(cells[2]), 3).tolist()
    # keys as numpy reads them: negative states, 2-D broadcasting, a state then slices
    for key in [(np.array([-1, -2, 5]),), (np.array([[3], [70000]]), np.array([[0, 4, 48]])),
                (np.int64(-7), slice(None), 1), (np.array([9, 9, 2]), slice(2, 5), 0, slice(None))]:
        assert np.array_equal(dask_model.post[key], exact_model.post[key]), key
    N = exact_model.grid.n_cells
    with pytest.raises(IndexError, match=f"state {N} is out of range for {N:,} cells"):
        dask_model.post[np.array([0, N])]
    with pytest.raises(IndexError, match="indexed by integer states first"):
        dask_model.post[np.ones(N, dtype=bool)]
    with pytest.raises(IndexError, match="indexed by integer states first"):
        dask_model.post[1.5]
    with pytest.raises(sc.ModelSizeError, match="stay on the workers"):
        dask_model.post[:, 0]
    with pytest.raises(sc.ModelSizeError, match=r"save model.gather\(\)"):
        dask_model.save("unused.scz")
    with pytest.raises(TypeError, match="cannot be pickled"):
        pickle.dumps(dask_model)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_rounds_on_the_workers_give_the_local_result_bit_for_bit(dask_model, exact_model, name):
    spec = SPECS[name]
    remote = sc.synthesize(dask_model, spec)
    assert remote.n_winning > 0 and remote.statistics["post_storage"] == "2 dask workers"
    assert remote.statistics["rounds_on_workers"] >= 1 and remote.statistics["bytes_sent"] > 0
    assert same(remote, sc.synthesize(exact_model, spec, solver="frontier"))
    assert same(remote, sc.synthesize(exact_model, spec), ("winning", "value", "stay"))


@pytest.mark.slow   # about 8 s on a local cluster
def test_a_mission_solves_on_the_workers(dask_model, exact_model):
    remote, local = sc.synthesize(dask_model, MISSION), sc.synthesize(exact_model, MISSION)
    assert remote.n_winning > 0
    assert all(np.array_equal(getattr(remote, k), getattr(local, k)) for k in ("winning", "value", "control"))


@pytest.mark.slow   # about 8 s on a local cluster
def test_the_compiled_path_on_the_workers_and_a_closed_loop(client, scots_args, scots_model):
    """The pointwise f (traced and compiled on each worker) with SCOTS's profile; the controller
    of the distributed result drives the real vehicle into the target."""
    remote_model = sc.SymbolicModel.growth_bound(**scots_args, profile=sc.SCOTS, avoid=vehicle.OBSTACLES,
                                                 executor=client)
    assert np.array_equal(remote_model.gather().post, scots_model.post)
    spec = sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    remote = sc.synthesize(remote_model, spec)
    assert same(remote, sc.synthesize(scots_model, spec, solver="frontier"))
    assert remote.n_winning == 48_018           # SCOTS v0.2's count for this problem
    trajectory = sc.simulate(scots_args["system"], sc.ConcreteController(remote), vehicle.X0, max_steps=2000)
    assert trajectory.status == "target-reached"


def test_counters_and_the_permissive_table_need_the_boxes_here(dask_model):
    with pytest.raises(sc.ArgumentTypeError, match="solver='counters' needs all post boxes in one process"):
        sc.synthesize(dask_model, SPECS["reach-avoid"], solver="counters")
    result = sc.synthesize(dask_model, SPECS["reach-avoid"])
    with pytest.raises(sc.ModelSizeError, match=r"synthesize on model.gather\(\)"):
        symcontrol.control.controller.permissive_table(result)


def test_sizes_and_storage_are_checked_before_building_on_dask(client, vehicle_inputs, monkeypatch):
    args = dict(system=vehicle.system(), growth_bound=vehicle.growth_bound(), domain=vehicle.SCOTS_DOMAIN, eta=0.2,
                inputs=vehicle_inputs, tau=0.3, executor=client)
    with pytest.raises(sc.ArgumentTypeError, match="storage='memory' does not apply with a DaskExecutor"):
        sc.SymbolicModel.growth_bound(**args, storage="memory")
    monkeypatch.setattr(symcontrol.scale.dask, "WORKER_SHARE", 1e-4)     # 200 kB of each 2 GB worker
    with pytest.raises(sc.ModelSizeError, match=r"worker tcp://.* would hold states 0\.\.[0-9,]+: about .* above "
                                                r"0% of its memory_limit of 1.9 GiB"):
        sc.SymbolicModel.growth_bound(**args)
    monkeypatch.undo()
    sc.set_memory_budget("1MB")
    try:
        with pytest.raises(sc.ModelSizeError, match="its post boxes on the workers, would need about"):
            sc.SymbolicModel.growth_bound(**args)
    finally:
        sc.set_memory_budget(None)


def test_a_recipe_carries_its_avoided_cells_as_compressed_bits(vehicle_inputs):
    from symcontrol.abstraction.plan import BuildRecipe

    grid = sc.Grid(vehicle.SCOTS_DOMAIN, 0.2)
    mask = as_region(vehicle.OBSTACLES).cells(grid, Reading.OUTER)
    recipe = BuildRecipe(None, grid, vehicle_inputs, None, mask, "error")
    copy = pickle.loads(pickle.dumps(recipe))
    assert np.array_equal(copy.avoid_mask, mask) and copy.token == recipe.token
    assert len(pickle.dumps(recipe)) - len(pickle.dumps(BuildRecipe(None, grid, vehicle_inputs, None, None,
                                                                     "error"))) < mask.size // 20


def test_a_distributed_model_is_not_read_from_a_file(exact_model, tmp_path):
    path = exact_model.save(tmp_path / "model.scm")
    with pytest.raises(sc.ArgumentTypeError, match=r"SymbolicModel.load\(path\) reads the model"):
        sc.distributed.DistributedModel.load(path)
    assert type(sc.SymbolicModel.load(path)) is sc.SymbolicModel
