"""The compiled building blocks against direct numpy computations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from symcontrol.kernels import fixpoint as fp
from symcontrol.kernels import posts
from symcontrol.kernels.threads import run_split
from symcontrol.abstraction.boxtests import BoxTester
from symcontrol.synthesis.frontier import FrontierSolver


def strides_of(shape):
    return np.array([int(np.prod(shape[d + 1:])) for d in range(len(shape))], dtype=np.int64)


@pytest.mark.parametrize("shape", [(7,), (5, 9), (4, 6, 5), (3, 4, 2, 5)])
def test_region_sat_counts_boxes(shape):
    rng = np.random.default_rng(len(shape))
    shape = np.array(shape, dtype=np.int64)
    bad = (rng.random(int(np.prod(shape))) < 0.3).astype(np.uint8)
    origin = np.maximum(shape // 4, 0)
    ext = shape - origin
    sat, sat_strides = fp.sat_serial(bad, strides_of(shape), origin, ext, np.zeros_like(ext), 256)
    dense = bad.reshape(shape)
    for _ in range(40):
        lo = np.array([rng.integers(0, e) for e in ext])
        hi = np.array([rng.integers(a, e) for a, e in zip(lo, ext)])
        window = tuple(slice(o + a, o + b + 1) for o, a, b in zip(origin, lo, hi))
        assert posts._box_count(sat, sat_strides, lo, hi, len(shape)) == dense[window].sum()


def test_whole_grid_sat_matches_cumulative_sums():
    rng = np.random.default_rng(0)
    shape = np.array([6, 5, 7], dtype=np.int64)
    mask = (rng.random(int(np.prod(shape))) < 0.5).astype(np.uint8)
    sat, _ = fp.sat_serial(mask, strides_of(shape), np.zeros(3, dtype=np.int64), shape, np.zeros(3, dtype=np.int64), 256)
    expected = np.zeros(tuple(shape + 1), dtype=np.int64)
    expected[1:, 1:, 1:] = mask.reshape(shape).cumsum(0).cumsum(1).cumsum(2)
    assert np.array_equal(sat.reshape(tuple(shape + 1)), expected)


@pytest.mark.parametrize("reach", [(-1, 2), (0, 0), (1, 1), (-3, -1)])
def test_candidates_are_the_exact_dilation(reach):
    """States s with a frontier cell in s + [lo, hi] (per axis), by brute force."""
    rng = np.random.default_rng(abs(reach[0]) + 7)
    shape = np.array([6, 7, 5], dtype=np.int64)
    n_cells = int(np.prod(shape))
    strides = strides_of(shape)
    frontier = np.sort(rng.choice(n_cells, size=6, replace=False)).astype(np.int64)
    flag = (rng.random(n_cells) < 0.7).astype(np.uint8)
    lo = np.full(3, reach[0], dtype=np.int64)
    hi = np.full(3, reach[1], dtype=np.int64)
    origin, ext = fp.region_bounds(frontier, strides, shape, np.minimum(-hi, 0), np.maximum(-lo, 0), np.zeros_like(lo), False)
    got = fp.candidates_serial(frontier, strides, origin, ext, lo, hi, np.zeros_like(lo), flag, 256)
    fronts = {tuple(np.unravel_index(f, tuple(shape))) for f in frontier}
    expected = []
    for s in range(n_cells):
        m = np.unravel_index(s, tuple(shape))
        window = itertools.product(*[range(m[d] + lo[d], m[d] + hi[d] + 1) for d in range(3)])
        if flag[s] and any(w in fronts for w in window):
            expected.append(s)
    assert got.tolist() == expected


@pytest.mark.parametrize("period", [(0, 0, 0), (0, 70, 0), (60, 0, 40)])
def test_threaded_and_single_thread_candidates_agree(period):
    """The threaded sweeps give the same candidates and tables as the fused single-thread kernels
    (periodic axes included)."""

    rng = np.random.default_rng(5)
    shape = np.array([60, 70, 40], dtype=np.int64)
    n_cells = int(np.prod(shape))
    solver = FrontierSolver.__new__(FrontierSolver)
    solver.strides, solver.grid_shape, solver.n = strides_of(shape), shape, 3
    solver.period = np.array(period, dtype=np.int64)
    solver.reach_lo = np.array([-3, -2, -4], dtype=np.int64)
    solver.reach_hi = np.array([2, 3, 1], dtype=np.int64)
    solver.tester = BoxTester(solver.strides, shape, solver.period, solver.reach_lo, solver.reach_hi)
    frontier = np.sort(rng.choice(n_cells, size=3000, replace=False)).astype(np.int64)
    flag = (rng.random(n_cells) < 0.8).astype(np.uint8)
    big = solver._candidates(frontier, flag)          # 168,000 cells: above the threshold, threaded
    origin, ext = fp.region_bounds(frontier, solver.strides, shape, np.minimum(-solver.reach_hi, 0),
                                   np.maximum(-solver.reach_lo, 0), solver.period, False)
    small = fp.candidates_serial(frontier, solver.strides, origin, ext, solver.reach_lo, solver.reach_hi,
                                 solver.period, flag, 256)
    assert np.array_equal(big, small)
    bad = (rng.random(n_cells) < 0.2).astype(np.uint8)
    sat_threaded, strides_t = solver.tester.sat(bad, origin, ext)
    sat_single, strides_s = fp.sat_serial(bad, solver.strides, origin, ext, solver.period, 256)
    assert np.array_equal(sat_threaded, sat_single) and np.array_equal(strides_t, strides_s)


def test_run_split_covers_the_range_once():
    seen = np.zeros(10_000, dtype=np.int64)

    def kernel(begin, end, out):
        out[begin:end] += 1

    run_split(kernel, len(seen), seen, min_items=1)
    assert np.all(seen == 1)


def _split_sum(_):
    seen = np.zeros(10_000, dtype=np.int64)

    def kernel(begin, end, out):
        out[begin:end] += 1

    run_split(kernel, len(seen), seen, min_items=1)
    return int(seen.sum())


def test_thread_pool_survives_a_fork():
    """A child forked after the pool started must not wait for the parent's worker threads."""
    import multiprocessing

    assert _split_sum(0) == 10_000            # start the pool in this process
    with multiprocessing.get_context("fork").Pool(2) as pool:
        assert pool.map_async(_split_sum, range(2)).get(timeout=60) == [10_000, 10_000]


@pytest.mark.slow
def test_the_same_f_in_two_modules_does_not_share_a_cached_kernel(tmp_path):
    """numba's cache of a generated kernel refers to the module that defined f; a process that loads
    an identical f from another module must not pick that entry up ("No module named ...")."""
    import subprocess
    import sys

    body = ("def post(x, u, tau):\n    return (x[0] + u[0] * tau,)\n")
    run = ("import numpy as np, symcontrol as sc\nfrom {mod} import post\n"
           "s = sc.ControlSystem(lambda x, u: (u[0],), 1, 1)\n"
           "m = sc.SymbolicModel.growth_bound(s, sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1))),"
           " sc.Box([0], [4]), 0.5, np.array([[1.0]]), 0.3, integrator=sc.CompiledFlow(post))\n"
           "print(m.n_transitions)\n")
    env = {**__import__("os").environ, "SYMCONTROL_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": str(tmp_path)}
    outputs = []
    for mod in ("first_module", "second_module"):
        (tmp_path / f"{mod}.py").write_text(body)
        (tmp_path / f"run_{mod}.py").write_text(run.format(mod=mod))
    for mod in ("first_module", "second_module"):
        (tmp_path / "first_module.py").unlink() if mod == "second_module" else None
        done = subprocess.run([sys.executable, str(tmp_path / f"run_{mod}.py")], capture_output=True, text=True,
                              env=env, cwd=tmp_path, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        outputs.append(done.stdout.strip())
    assert outputs[0] == outputs[1] and int(outputs[0]) > 0
