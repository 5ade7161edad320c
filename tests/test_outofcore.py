"""Post boxes out of core: written to disk as built, memory-mapped a chunk at a time by the solvers.

Ground truth: the same model built in memory (its post boxes, bit for bit) and solved in
memory by the frontier kernel (winning set, values and inputs, bit for bit); the winning
sets and values of any in-memory kernel are the same.
"""

from __future__ import annotations

import gc
import json
import subprocess
import sys

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.abstraction import poststore
from symcontrol.abstraction.poststore import PostChunks, PostWriter
from symcontrol.core.mapped import on_disk
from symcontrol.systems import vehicle

SPECS = {
    "reach-avoid": sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES),
    "safety": sc.Safety(obstacles=vehicle.OBSTACLES),
    "reach-and-stay": sc.ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES),
}


@pytest.fixture
def budget():
    yield sc.set_memory_budget
    sc.set_memory_budget(None)


@pytest.fixture(scope="module")
def disk_model(tmp_path_factory, vehicle_inputs):
    folder = tmp_path_factory.mktemp("posts")
    return sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2,
                                         inputs=vehicle_inputs, tau=0.3, storage=folder)


def same_result(a, b, arrays=("winning", "value", "control", "stay")) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in arrays)


def test_a_model_on_disk_is_the_same_model(disk_model, exact_model):
    assert on_disk(disk_model.post) and not on_disk(exact_model.post)
    assert str(disk_model.post.filename).endswith(".npy") and disk_model.post.dtype == exact_model.post.dtype
    assert np.array_equal(np.asarray(disk_model.post), exact_model.post)
    assert (disk_model.n_enabled_pairs, disk_model.n_transitions) == (exact_model.n_enabled_pairs,
                                                                      exact_model.n_transitions)
    assert np.array_equal(disk_model.reach_lower, exact_model.reach_lower)
    assert np.array_equal(disk_model.reach_upper, exact_model.reach_upper)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_solving_out_of_core_chunk_by_chunk_gives_the_in_memory_result(disk_model, exact_model, monkeypatch, name):
    # 64 KiB chunks: the vehicle's 4.4 MB of boxes are read in about 70 mappings per pass
    monkeypatch.setattr(poststore, "CHUNK_BYTES", 1 << 16)
    spec = SPECS[name]
    on = sc.synthesize(disk_model, spec)
    assert on.statistics["post_storage"] == "disk" and on.statistics["synthesis_kernel"] == "frontier"
    assert on.n_winning > 0
    assert same_result(on, sc.synthesize(exact_model, spec, solver="frontier"))
    auto = sc.synthesize(exact_model, spec)
    assert same_result(on, auto, ("winning", "value", "stay"))


def test_missions_solve_out_of_core(disk_model, exact_model, monkeypatch):
    monkeypatch.setattr(poststore, "CHUNK_BYTES", 1 << 16)
    mission = sc.Mission(sc.sequence("A", "W"), {"A": sc.Box([1.0, 8.0], [2.0, 9.0], dims=(0, 1)),
                                                 "W": vehicle.TARGET}, obstacles=vehicle.OBSTACLES)
    on, off = sc.synthesize(disk_model, mission), sc.synthesize(exact_model, mission)
    assert on.n_winning > 0 and on.statistics["post_storage"] == "disk"
    assert same_result(on, off, ("winning", "value", "control"))


def test_chunks_map_at_most_their_size_and_cover_the_candidates(disk_model):
    chunks = PostChunks(disk_model.post, chunk_bytes=100_000)
    states = np.sort(np.random.default_rng(0).choice(disk_model.grid.n_cells, 5000, replace=False))
    seen = []
    for q0, q1, base, rows in chunks.split(states):
        assert rows.nbytes <= 100_000 and isinstance(rows, np.memmap)
        assert np.array_equal(rows[states[q0:q1] - base], np.asarray(disk_model.post[states[q0:q1]]))
        seen.append((q0, q1))
    assert seen[0][0] == 0 and seen[-1][1] == states.size and len(seen) > 10
    assert all(a[1] == b[0] for a, b in zip(seen, seen[1:]))


def test_offsets_that_need_wider_integers_are_widened_on_disk(tmp_path):
    """A jump of 300 cells does not fit int8: the file is rewritten as int16, the same as in memory."""
    line = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=lambda x, u, t: x + u * t)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    args = dict(system=line, growth_bound=same, domain=sc.Box([0], [1000]), eta=1.0,
                inputs=np.array([[-300.0], [0.0], [300.0]]), tau=1.0)
    memory = sc.SymbolicModel.growth_bound(**args)
    disk = sc.SymbolicModel.growth_bound(**args, storage=tmp_path)
    assert memory.post.dtype == np.int16 and disk.post.dtype == np.int16 and on_disk(disk.post)
    assert np.array_equal(np.asarray(disk.post), memory.post)
    assert len(list(tmp_path.iterdir())) == 1          # the int8 file was replaced, not kept


def test_writer_takes_chunks_in_any_order_and_widens(tmp_path):
    rows = np.arange(10 * 2 * 2 * 1).reshape(10, 2, 2, 1) - 20
    writer = PostWriter(tmp_path, rows.shape, np.int8, temporary=False)
    writer.write(6, rows[6:])
    writer.write(0, rows[:6])
    writer.widen(np.int16)
    writer.write(3, rows[3:4] * 100)
    post = writer.finish()
    expected = rows.copy()
    expected[3] *= 100
    assert post.dtype == np.int16 and np.array_equal(post, expected)
    assert np.array_equal(np.load(post.filename), expected)      # a standard .npy file


def test_a_failed_build_leaves_no_file(tmp_path):
    def f(x, u):
        return (float("nan") if x[0] > 5 else u[0],)

    system = sc.ControlSystem(f, 1, 1)
    with pytest.raises(sc.DynamicsError):
        sc.SymbolicModel.growth_bound(system, sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1))),
                                      sc.Box([0], [10]), eta=0.5, inputs=np.array([[0.0], [1.0]]), tau=0.5, storage=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_a_model_over_budget_goes_to_a_temporary_file_deleted_with_it(budget, tmp_path, monkeypatch, vehicle_inputs):
    monkeypatch.setenv("SYMCONTROL_SCRATCH", str(tmp_path))
    budget("20MB")      # the vehicle needs about 60 MB in memory, about 6.9 MB with its boxes on disk
    model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2,
                                          inputs=vehicle_inputs, tau=0.3)
    assert on_disk(model.post) and [p.parent for p in tmp_path.iterdir()] == [tmp_path]
    result = sc.synthesize(model, SPECS["reach-avoid"])
    assert result.statistics["post_storage"] == "disk"
    del model, result
    gc.collect()
    assert list(tmp_path.iterdir()) == []


def test_storage_arguments_are_checked(tmp_path, vehicle_inputs):
    args = dict(eta=0.2, inputs=vehicle_inputs, tau=0.3)
    system, bound, domain = vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN
    with pytest.raises(sc.ArgumentTypeError, match="is not an existing directory"):
        sc.SymbolicModel.growth_bound(system, bound, domain, **args, storage=tmp_path / "missing")
    with pytest.raises(sc.ArgumentTypeError, match="storage must be None, 'memory' or a directory, got 42"):
        sc.SymbolicModel.growth_bound(system, bound, domain, **args, storage=42)


def test_chunks_come_from_the_arrays_own_mapping_not_the_file_name(exact_model, tmp_path, monkeypatch):
    """A file replaced after loading (os.replace: the mapping keeps the old inode) and a view of a
    mapping (its ``offset`` attribute is the parent's) are still read as the data they map."""
    monkeypatch.setattr(poststore, "CHUNK_BYTES", 1 << 16)
    spec = SPECS["safety"]
    path = tmp_path / "model.scz"
    exact_model.save(path)
    loaded = sc.SymbolicModel.load(path, mmap=True)
    other = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2,
                                          inputs=exact_model.inputs, tau=0.6)     # same shape, other boxes
    other.save(path)
    expected = sc.synthesize(exact_model, spec, solver="frontier")
    assert same_result(sc.synthesize(loaded, spec), expected)
    resaved = tmp_path / "again.scz"
    loaded.save(resaved)
    assert np.array_equal(sc.SymbolicModel.load(resaved).post, exact_model.post)
    # a view 1,000 rows into a bigger mapped file
    padded = np.concatenate([np.zeros((1000,) + exact_model.post.shape[1:], exact_model.post.dtype),
                             exact_model.post])
    np.save(tmp_path / "padded.npy", padded)
    view = np.load(tmp_path / "padded.npy", mmap_mode="r")[1000:]
    assert on_disk(view) and view.offset == 128            # the parent's offset, not the view's
    viewed = sc.SymbolicModel(exact_model.grid, exact_model.inputs, view, exact_model.active, tau=0.3)
    assert same_result(sc.synthesize(viewed, spec), expected)
    assert np.array_equal(PostChunks(view).read(2000, 2001)[0], exact_model.post[2000])


def test_a_saved_model_loaded_with_mmap_is_solved_out_of_core(exact_model, tmp_path):
    path = tmp_path / "model.scz"
    exact_model.save(path)
    loaded = sc.SymbolicModel.load(path, mmap=True)
    assert on_disk(loaded.post)
    on = sc.synthesize(loaded, SPECS["reach-avoid"])
    assert on.statistics["post_storage"] == "disk"
    assert same_result(on, sc.synthesize(exact_model, SPECS["reach-avoid"], solver="frontier"))


PEAK_SCRIPT = r"""
import json, sys
import numpy as np
import symcontrol as sc
plane = sc.ControlSystem(lambda x, u: (u[0], u[1]), 2, 2, flow=lambda x, u, t: x + u * t)
same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
inputs = sc.lattice_points(sc.Box([-1, -1], [1, 1]), 0.25)          # 81 inputs
spec = sc.Reach(sc.Box([4.5, 4.5], [5.5, 5.5]))
def run(eta, storage):
    model = sc.SymbolicModel.growth_bound(plane, same, sc.Box([0, 0], [10, 10]), eta, inputs, 0.3, storage=storage)
    result = sc.synthesize(model, spec)
    return model.post.nbytes, result.n_winning
def status(key):
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) * 1024 for line in fh if line.startswith(key + ":"))
if sys.argv[1] != "memory":
    sc.set_memory_budget("100MB")           # the build's chunks and the mapped chunks: a sixteenth each
run(0.5, sys.argv[1])                       # compiles and warms up on a tiny model
with open("/proc/self/clear_refs", "w") as fh:
    fh.write("5")                           # resets the peak (VmHWM) to the resident size now
before = status("VmRSS")
nbytes, n_winning = run(0.02, sys.argv[1])  # 251,001 cells x 81 inputs: 81 MB of boxes
print(json.dumps({"post_bytes": nbytes, "growth": status("VmHWM") - before, "n_winning": n_winning}))
"""


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the peak from /proc (Linux)")
def test_out_of_core_peak_memory_grows_by_far_less_than_the_boxes(tmp_path):
    """Measured in fresh processes: with the boxes on disk under a 100 MB budget the peak grows by at
    most half of their size (per-cell arrays and one chunk); in memory it grows by at least their size."""
    def measure(storage: str) -> dict:
        out = subprocess.run([sys.executable, "-c", PEAK_SCRIPT, storage], capture_output=True, text=True,
                             check=True, timeout=600)
        return json.loads(out.stdout.strip().splitlines()[-1])

    disk, memory = measure(str(tmp_path)), measure("memory")
    assert disk["n_winning"] == memory["n_winning"] > 0
    assert memory["growth"] >= memory["post_bytes"]
    assert disk["growth"] <= 0.5 * disk["post_bytes"]
