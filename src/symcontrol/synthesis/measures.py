"""What :mod:`symcontrol.synthesis.explain` measures on a model: its post boxes, and how far a period moves.

The post boxes (:attr:`SymbolicModel.post <symcontrol.abstraction.model.SymbolicModel.post>`, offsets
from the state's own multi-index) say, per pair, whether the post holds its own cell
(:func:`covers_source`), how many cells of progress it makes for sure (:func:`sure_progress`: the
distance from the cell to the post's near face) and how wide it is (:func:`post_widths`).
:func:`scan_posts` gathers them over the active cells a chunk of states at a time; above
``pair_limit`` pairs, over a seeded uniform sample of cells.

How far a period moves is not in the posts: a box's centre lies within half a cell of the nominal
successor, and a box that holds its own cell says only that the move is short. Given the system,
:func:`best_moves` computes nominal successors ``xi = system.sampled(tau).post(x, u)`` at the grid
points and measures ``max_d |xi_d - x_d| / eta_d``, best over a cell's enabled inputs, and
:func:`clearing_tau` finds the tau at which that move reaches :data:`CLEARING_MOVE` cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PAIR_LIMIT", "MOTION_PAIRS", "CLEARING_MOVE", "PostScan", "post_rows", "covers_source", "sure_progress",
           "post_widths", "longest_runs", "scan_posts", "best_moves", "motion_cells", "clearing_tau", "round_up", "round_down"]

#: Pairs scanned in full for the model-wide figures; above, a seeded uniform sample of cells.
PAIR_LIMIT = 1 << 23
#: Pairs integrated (with a system) to measure the move per period.
MOTION_PAIRS = 4096
#: The least move, in cells, a suggested tau or eta aims at: a rigidly moved cell's post (2 cells) clears
#: its own cell past 1.5 cells and its neighbour too past 2.5, two cells of progress a period whichever
#: cell of the post the environment picks (one proved too little for a pendulum's swing-up). Wider posts
#: ask for more: the move should outrun the post's width (see :func:`clearing_tau`).
CLEARING_MOVE = 2.5


@dataclass(frozen=True)
class PostScan:
    """Figures of the active cells' post boxes (all of them, or a uniform sample of cells)."""

    n_cells: int                # active cells scanned
    sampled: bool
    n_pairs: int                # their pairs
    n_enabled: int
    n_self: int                 # enabled pairs whose post holds the cell itself
    n_cells_moving: int         # cells with an enabled input
    n_cells_self: int           # of those, cells whose every enabled post holds the cell
    width_median: tuple[int, ...]
    width_min: tuple[int, ...]        # the narrowest enabled post, per dimension (0 when none is enabled)
    wider_than_2: tuple[float, ...]   # share of enabled pairs wider than 2 cells, per dimension

    def note(self) -> str:
        """Where the figures come from, in words."""
        where = f"a uniform sample of {self.n_cells:,} active cells" if self.sampled else f"{self.n_cells:,} active cells"
        return f"over {where}, {self.n_enabled:,} enabled pairs"


def post_rows(model, states: np.ndarray):
    """``(lo, hi, enabled)`` of the pairs of ``states``: int32 offsets ``(k, M, n)`` and ``(k, M)``."""
    rows = np.asarray(model.post[states])
    rows = rows.astype(np.promote_types(rows.dtype, np.int16))      # room for hi - lo + 1
    lo, hi = rows[:, :, 0, :], rows[:, :, 1, :]
    return lo, hi, lo[..., 0] <= hi[..., 0]


def _turns(period_cells: np.ndarray) -> np.ndarray:
    return np.where(period_cells > 0, period_cells, 1)


def covers_source(lo: np.ndarray, hi: np.ndarray, period_cells: np.ndarray) -> np.ndarray:
    """Whether each box of offsets ``[lo, hi]`` (last axis the dimensions) contains the offset 0,
    read modulo ``period_cells`` where it is nonzero: the post holds its own cell."""
    return (sure_progress(lo, hi, period_cells) == 0)


def sure_progress(lo: np.ndarray, hi: np.ndarray, period_cells: np.ndarray) -> np.ndarray:
    """Cells of progress each box makes for sure: the largest, over the dimensions, distance from the
    offset 0 (a multiple of the turn, periodically) to the box; 0 when the box holds its own cell."""
    turns = _turns(period_cells)
    below = np.floor_divide(hi, turns) * turns               # the largest multiple of a turn <= hi
    around = np.minimum(lo - below, below + turns - hi)       # to the multiples below and above the box
    line = np.maximum(np.maximum(lo, -hi), 0)
    gap = np.where(period_cells > 0, np.where(below >= lo, 0, around), line)
    return gap.max(axis=-1)


def post_widths(lo: np.ndarray, hi: np.ndarray, period_cells: np.ndarray) -> np.ndarray:
    """Cells per dimension of each box (a periodic one at most a turn)."""
    width = hi - lo + 1
    return np.where(period_cells > 0, np.minimum(width, _turns(period_cells)), width)


def _median(histogram: np.ndarray) -> int:
    total = int(histogram.sum())
    return int(np.searchsorted(np.cumsum(histogram), (total + 1) // 2)) if total else 0


def _least(histogram: np.ndarray) -> int:
    some = np.flatnonzero(histogram)
    return int(some[0]) if some.size else 0


def longest_runs(mask: np.ndarray, period_cells: np.ndarray) -> tuple[int, ...]:
    """Per dimension, the most consecutive ``True`` cells of ``mask`` (an array over the grid's shape)
    along it; around the turn in a periodic dimension."""
    runs = []
    for d in range(mask.ndim):
        line = np.moveaxis(mask, d, 0)
        if period_cells[d]:
            line = np.concatenate([line, line], axis=0)
        run = np.zeros(line.shape[1:], dtype=np.int64)
        best = 0
        for layer in line:
            run = (run + 1) * layer
            best = max(best, int(run.max()) if run.size else 0)
        runs.append(min(best, mask.shape[d]))
    return tuple(runs)


def scan_posts(model, pair_limit: int = PAIR_LIMIT) -> PostScan:
    """The model-wide figures, a chunk of about 2^20 pairs at a time (vectorized over the chunk;
    medians from histograms, so nothing per pair is kept)."""
    grid, M = model.grid, model.n_inputs
    states = np.flatnonzero(model.active)
    sampled = states.size * M > pair_limit
    if sampled:
        states = np.sort(np.random.default_rng(0).choice(states, max(1, pair_limit // M), replace=False))
    period = np.asarray(grid.period_cells, dtype=np.int32)
    chunk = max(1, (1 << 20) // M)
    histograms = [np.zeros(1, dtype=np.int64) for _ in range(grid.ndim)]
    wide = np.zeros(grid.ndim, dtype=np.int64)
    n_enabled = n_self = n_moving = n_cells_self = 0
    for begin in range(0, states.size, chunk):
        lo, hi, enabled = post_rows(model, states[begin:begin + chunk])
        own = covers_source(lo, hi, period) & enabled
        n_enabled += int(enabled.sum())
        n_self += int(own.sum())
        moving = enabled.any(axis=1)
        n_moving += int(moving.sum())
        n_cells_self += int((moving & (own == enabled).all(axis=1)).sum())
        width = post_widths(lo, hi, period)[enabled]
        wide += (width > 2).sum(axis=0)
        for d in range(grid.ndim):
            counts = np.bincount(width[:, d])
            size = max(counts.size, histograms[d].size)
            histograms[d] = np.pad(histograms[d], (0, size - histograms[d].size)) + np.pad(counts, (0, size - counts.size))
    return PostScan(int(states.size), bool(sampled), int(states.size) * M, n_enabled, n_self, n_moving, n_cells_self,
                    tuple(_median(h) for h in histograms), tuple(_least(h) for h in histograms),
                    tuple(float(w) / max(1, n_enabled) for w in wide))


def best_moves(model, system, tau: float, cells: np.ndarray) -> np.ndarray:
    """Per cell, the largest move in cells ``max_d |xi_d - x_d| / eta_d`` over its enabled inputs, the
    nominal successor ``xi`` computed by ``system.sampled(tau)`` (its default integrator) at the grid
    point; NaN for a cell with no enabled input or no finite successor."""
    _, _, enabled = post_rows(model, cells)
    which, inputs = np.nonzero(enabled)
    best = np.full(cells.size, np.nan)
    if which.size == 0:
        return best
    x = model.grid.point(cells[which])
    xi = model.grid.nearest_turn(system.sampled(tau).post(x, model.inputs[inputs]), x)
    move = np.max(np.abs(xi - x) / model.grid.eta, axis=1)
    finite = np.isfinite(move)
    np.fmax.at(best, which[finite], move[finite])
    return best


def motion_cells(model) -> np.ndarray:
    """A seeded uniform sample of the active cells with an enabled input, about :data:`MOTION_PAIRS` pairs."""
    cells = np.flatnonzero(model.active)
    rng = np.random.default_rng(1)
    take = max(16, MOTION_PAIRS // model.n_inputs)
    if cells.size > 4 * take:
        cells = np.sort(rng.choice(cells, 4 * take, replace=False))
    _, _, enabled = post_rows(model, cells)
    cells = cells[enabled.any(axis=1)]
    return cells if cells.size <= take else np.sort(rng.choice(cells, take, replace=False))


def round_up(value: float) -> float:
    """``value`` rounded up to two significant digits."""
    step = 10.0 ** (math.floor(math.log10(value)) - 1)
    return float(f"{math.ceil(value / step - 1e-9) * step:.3g}")


def round_down(value: float) -> float:
    """``value`` rounded down to two significant digits."""
    step = 10.0 ** (math.floor(math.log10(value)) - 1)
    return float(f"{math.floor(value / step + 1e-9) * step:.3g}")


def _finite(reduce, values: np.ndarray) -> float:
    values = values[np.isfinite(values)]
    return float(reduce(values)) if values.size else math.nan


def clearing_tau(model, system, cells: np.ndarray, x0_cells: np.ndarray, aim: float = CLEARING_MOVE) -> dict:
    """The tau at which x0's best move and the median cell's reach ``aim`` cells a period.

    The move grows like tau for small tau (``xi - x = tau f + O(tau^2)``): scaled from the model's tau,
    rounded up to two digits, then measured there with ``system`` and scaled again from what was
    measured (at most three times). Returns the moves measured (``x0_move``, ``median_move`` at the
    model's tau, ``..._there`` at the suggestion), ``suggested_tau`` and ``eta_factor`` (the move in
    cells is exactly ``1/eta``: eta times this factor moves as far at the model's tau); without the
    last two when no input moves x0's cell."""
    def measure(tau: float) -> tuple[float, float]:
        median = _finite(np.median, best_moves(model, system, tau, cells)) if cells.size else math.inf
        return _finite(np.max, best_moves(model, system, tau, x0_cells)), median

    tau = float(model.tau)
    x0_move, median = measure(tau)
    out = {"tau": tau, "x0_move": x0_move, "median_move": median, "sample_cells": int(cells.size)}
    least = min(x0_move, median)
    if not least > 0:          # NaN or 0: no input moves x0's cell (or none of its successors is finite)
        return out
    candidate = tau * aim / least
    for attempt in range(4):
        candidate = round_up(candidate)
        there = measure(candidate)
        if min(there) >= aim or not min(there) > 0 or attempt == 3:
            break
        candidate *= aim / min(there)
    out.update(suggested_tau=candidate, x0_move_there=there[0], median_move_there=there[1],
               eta_factor=least / aim, aim=aim)
    return out
