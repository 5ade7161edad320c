"""The predecessor-counter kernels against explicit successor sets (the solver itself is checked
against brute force in test_synthesis.py)."""

from __future__ import annotations

import numpy as np
import pytest

import bruteforce as bf
from symcontrol.kernels import counters as ct
from symcontrol.kernels import fixpoint as fp
from symcontrol.kernels.threads import run_split
from test_synthesis import random_model, wide_model

MODELS = [("narrow", (40,), 3), ("narrow", (9, 8), 4), ("wide", (12, 11), 4), ("wide", (5, 6, 7), 5)]


def make(kind, shape, n_inputs, seed):
    rng = np.random.default_rng(seed)
    build = random_model if kind == "narrow" else wide_model
    return rng, build(rng, shape, n_inputs)


def arrays(model):
    return np.asarray(model.grid.strides, dtype=np.int64), np.asarray(model.grid.shape, dtype=np.int64)


@pytest.mark.parametrize("kind, shape, n_inputs", MODELS)
@pytest.mark.parametrize("seed", range(3))
def test_csr_rows_are_the_predecessor_pairs_in_order(kind, shape, n_inputs, seed):
    rng, model = make(kind, shape, n_inputs, seed)
    strides, _ = arrays(model)
    N, M = model.grid.n_cells, model.n_inputs
    listed = (rng.random(N) < 0.8).astype(np.uint8)
    flat_lo, flat_hi = int(model.reach_lower @ strides), int(model.reach_upper @ strides)
    expected = {t: [] for t in range(N)}
    for (s, j), cells in sorted(bf.explicit(model).items()):
        for t in cells:
            if listed[s] and listed[t]:
                expected[t].append(s * M + j)
    for min_items in (1, N + 1):       # split over the threads, and in one piece
        offsets = np.zeros(N + 1, dtype=np.int64)
        run_split(ct.csr_count, N, model.post, strides, listed, flat_lo, flat_hi, offsets, min_items=min_items)
        np.cumsum(offsets, out=offsets)
        entries = np.full(int(offsets[-1]), -1, dtype=np.int32)
        run_split(ct.csr_fill, N, model.post, strides, listed, flat_lo, flat_hi, offsets, entries,
                  min_items=min_items)
        rows = {t: entries[offsets[t]:offsets[t + 1]].tolist() for t in range(N)}
        assert rows == expected


@pytest.mark.parametrize("kind, shape, n_inputs", MODELS)
def test_counts_are_the_bad_cells_of_each_box(kind, shape, n_inputs):
    rng, model = make(kind, shape, n_inputs, 7)
    strides, grid_shape = arrays(model)
    N, M = model.grid.n_cells, model.n_inputs
    bad = (rng.random(N) < 0.3).astype(np.uint8)
    states = np.flatnonzero(rng.random(N) < 0.7).astype(np.int64)
    sat, sat_strides = fp.sat_serial(bad, strides, np.zeros_like(grid_shape), grid_shape, np.zeros_like(grid_shape), 256)
    counters = np.zeros(N * M, dtype=np.uint16)
    n_good = np.zeros(N, dtype=np.uint8)
    first = np.empty(states.size, dtype=np.int32)
    ct.count_bad(0, states.size, states, model.post, strides, np.zeros_like(strides), sat, sat_strides, 1000, counters, n_good, first)
    succ = bf.explicit(model)
    for q, s in enumerate(states):
        pairs = [j for j in range(M) if (s, j) in succ]
        bad_cells = {j: sum(int(bad[t]) for t in succ[(s, j)]) for j in pairs}
        assert {j: int(counters[s * M + j]) for j in pairs} == bad_cells
        good = [j for j in pairs if bad_cells[j] == 0]
        assert n_good[s] == len(good) and first[q] == (good[0] if good else -1)
    clipped = np.zeros(N * M, dtype=np.uint8)
    ct.count_bad(0, states.size, states, model.post, strides, np.zeros_like(strides), sat, sat_strides, 1, clipped, n_good, first)
    assert all(clipped[s * M + j] == min(counters[s * M + j], 1) for s in states for j in range(M) if (s, j) in succ)


@pytest.mark.parametrize("kind, shape, n_inputs", MODELS)
def test_largest_volume_is_the_largest_successor_set(kind, shape, n_inputs):
    _, model = make(kind, shape, n_inputs, 3)
    assert ct.largest_volume(model.post) == max(len(cells) for cells in bf.explicit(model).values())
