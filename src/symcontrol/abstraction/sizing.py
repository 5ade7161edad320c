"""What a model will cost, decided before anything is allocated: memory, disk and chunk sizes.

A model's post boxes take ``2 n`` bytes per (state, input) pair in the narrowest storage
(:mod:`symcontrol.abstraction.offsets`), its per-cell arrays about 48 bytes per cell, and the
build's chunks their scratch. :func:`storage_for` compares the estimate with the memory budget
(:mod:`symcontrol.core.resources`): in memory when it fits, else the post boxes on disk
(:mod:`symcontrol.abstraction.poststore`) with chunks small enough for the budget, else a
:class:`~symcontrol.core.errors.ModelSizeError` naming the estimate, the budget and an ``eta`` that
would fit.
"""

from __future__ import annotations

from symcontrol.abstraction.poststore import resolve_storage
from symcontrol.core.resources import check_memory, memory_budget
from symcontrol.space.grid import Grid
from symcontrol.space.sets import lattice_range

__all__ = ["model_bytes", "chunk_bytes", "storage_for", "check_cells_fit", "check_model_size"]


def model_bytes(grid: Grid, n_inputs: int) -> int:
    """Estimated peak bytes of building and solving a model on ``grid``: one byte per box corner
    coordinate (the narrowest storage; a model whose offsets need wider integers is checked again
    before it widens), a byte per pair for the counter solver, the chunk's scratch and float
    arrays, and about 48 bytes of per-cell arrays."""
    return _model_bytes(grid.n_cells, grid.ndim, n_inputs)


def chunk_bytes(n: int, chunk_pairs: int) -> int:
    # per chunk pair: the int32 scratch box and about six float64 arrays of n values (states,
    # successors, increments, margins) on the numpy path
    return chunk_pairs * (2 * n * 4 + 6 * n * 8)


def _default_chunk_pairs(n_cells: int, M: int) -> int:
    return min(n_cells, max(1, (1 << 20) // M)) * M


def _model_bytes(n_cells: int, n: int, n_inputs: int) -> int:
    M = max(1, n_inputs)
    # posts (1 byte per corner coordinate), counters of the counter solver (1 byte per pair at least)
    return n_cells * M * (2 * n + 1) + chunk_bytes(n, _default_chunk_pairs(n_cells, M)) + 48 * n_cells


def _out_of_core_bytes(n_cells: int, n: int, n_inputs: int, budget: int) -> int:
    """Peak bytes with the post boxes on disk: per-cell arrays, plus the build's chunk and one
    mapped chunk of post boxes (the frontier solver; counters are not used out of core), each
    at most a sixteenth of the budget."""
    return 48 * n_cells + budget // 8


def storage_for(grid: Grid, n_inputs: int, storage, chunk_pairs: int = 1 << 20):
    """Where a model's post boxes go (:func:`symcontrol.abstraction.poststore.resolve_storage`) and the
    build's chunk size (smaller out of core, so the chunk takes at most a sixteenth of the
    budget): ``(directory or None, chunk_pairs)``.

    Raises :class:`~symcontrol.core.errors.ModelSizeError` (naming the estimate, the budget and an
    eta that would fit) when the model fits neither in memory nor, with its post boxes on
    disk, in the budget; ``storage="memory"`` never goes to disk.
    """
    n, M, N = grid.ndim, max(1, n_inputs), grid.n_cells
    budget = memory_budget()
    if storage == "memory" or (storage is None and _model_bytes(N, n, M) <= budget):
        check_model_size(grid, M)
        return None, chunk_pairs
    check_cells_fit(grid, M, f"a model of {N:,} cells x {M:,} inputs, even with its post boxes on disk,")
    chunk_pairs = max(M, min(chunk_pairs, budget // (16 * chunk_bytes(n, 1))))
    directory = resolve_storage(storage, post_bytes=N * M * 2 * n, describe=f"a model of {N:,} cells x {M:,} inputs")
    return directory, chunk_pairs


def check_cells_fit(grid: Grid, n_inputs: int, what: str) -> None:
    """Refuse a model whose per-cell arrays (and one chunk of its post boxes) exceed the budget in
    this process (the post boxes on disk or on workers), naming an eta that fits."""
    n, M, budget = grid.ndim, max(1, n_inputs), memory_budget()
    lo, hi = grid.domain.bounding_box(n)

    def at(spacing: list[float]) -> float:
        cells = 1
        for d, eta in enumerate(spacing):
            k_lo, k_hi = lattice_range(lo[d], hi[d], eta)
            cells *= max(1, k_hi - k_lo + 1)
        return _out_of_core_bytes(cells, n, M, budget)

    check_memory(what, _out_of_core_bytes(grid.n_cells, n, M, budget), spacing_name="eta",
                 spacing=grid.eta.tolist(), estimate=at)


def check_model_size(grid: Grid, n_inputs: int, *, widened_bytes: int = 0) -> None:
    """Refuse, before allocating, a model whose estimate exceeds the memory budget (:mod:`symcontrol.core.resources`).

    ``widened_bytes`` > 0: the build found offsets that need integers of that size and is about
    to copy its storage into them (held beside the rest while it is made).
    """
    lo, hi = grid.domain.bounding_box(grid.ndim)
    n = grid.ndim

    def at(spacing: list[float]) -> float:
        cells = 1
        for d, eta in enumerate(spacing):
            k_lo, k_hi = lattice_range(lo[d], hi[d], eta)
            cells *= max(1, k_hi - k_lo + 1)
        return _model_bytes(cells, n, n_inputs) + cells * n_inputs * 2 * n * widened_bytes

    what = f"a model of {grid.n_cells:,} cells x {n_inputs:,} inputs"
    if widened_bytes:
        what += f" whose offsets need {widened_bytes}-byte integers"
    nbytes = model_bytes(grid, n_inputs) + grid.n_cells * n_inputs * 2 * n * widened_bytes
    check_memory(what, nbytes, spacing_name="eta", spacing=grid.eta.tolist(), estimate=at)
