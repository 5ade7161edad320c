"""Symbolic models S_qD (Section 4) and cell abstractions with growth bounds.

A :class:`SymbolicModel` is a finite system whose states are the points (or
cells) of a :class:`~symcontrol.grid.Grid` and whose inputs are a finite list of
input values. The successors of every pair (state, input) form a box of grid
indices, so the model stores, per pair, the box's two corners as small integer
offsets from the state's own index -- never a list of successors. A pair whose
box would leave the domain D is disabled (it has no successors).

Two constructions fill the boxes:

:class:`PaperConstruction`
    the paper's ``S_qD``: ``x -> x'`` iff ``|xi_{x,u}(tau) - x'| <= beta(theta, tau)
    + gamma(mu, tau) + eta`` and every such ``x'`` lies in ``[D]_eta``.
:class:`GrowthBoundConstruction`
    the cells of side eta around the grid points; the successors of a cell are
    the cells covering ``[xi - r(u), xi + r(u)]`` for a growth bound ``r``
    (Remark 4.3 allows any over-approximation of ``Post_u(B_epsilon(x_q))``).
    ``cover="exact"`` uses the fewest closed cells (a stationary input keeps a
    cell to itself); ``cover="scots"`` reproduces SCOTS v0.2 exactly.

The model is computed in chunks of the state space. A system declared
translation invariant in some coordinates is integrated once per value of
the remaining coordinates; see :mod:`symcontrol.system`.

Examples
--------
>>> import numpy as np
>>> from symcontrol import Box, ControlSystem, DeltaFCBound, Quantization, SymbolicModel
>>> sys = ControlSystem(lambda x, u: u, 1, 1, input_set=Box([-1], [1]))
>>> model = SymbolicModel.paper(sys, DeltaFCBound.lipschitz(0.0), Quantization(tau=0.5, eta=0.25, mu=0.5),
...                             Box([0], [2]))
>>> model.n_states, model.n_inputs
(9, 5)
>>> model.successors(4, 2).tolist()     # x = 1.0, u = 0: within 0.25 + 0.25 of 1.0
[2, 3, 4, 5, 6]
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .bounds import DeltaFCBound
from .construction import Construction, Cover, GrowthBoundConstruction, PaperConstruction, as_cover, covering
from .errors import InvalidSetError, ModelSizeError
from .grid import CellRelation, Grid
from .growth import GrowthBound, IntegrationMargin
from .kernels import fixpoint as _fp
from .kernels import posts as _posts
from .kernels.threads import run_split
from .quantization import Quantization
from .sets import SetLike, lattice_points
from .system import ControlSystem, Integrator, SampledSystem

__all__ = [
    "PaperConstruction",
    "GrowthBoundConstruction",
    "SymbolicModel",
    "build_symbolic_model",
]

log = logging.getLogger(__name__)

Progress = Callable[[str, float, float], None]

_OFFSET_DTYPES = (np.int8, np.int16, np.int32)


class SymbolicModel:
    """A finite symbolic model with box-shaped posts.

    Parameters
    ----------
    grid
        Abstract states: the grid points in D (and their cells).
    inputs
        Abstract inputs, shape ``(M, m)``.
    post
        Integer array ``(n_cells, M, 2, n)``: per pair the lower and upper corner of
        the successor box as offsets from the state's multi-index; a pair is
        disabled when ``post[s, j, 0, 0] > post[s, j, 1, 0]``.
    active
        Boolean array over the cells: states that have outgoing transitions (in D
        and not avoided).
    statistics
        ``(n_enabled_pairs, n_transitions, reach_lower, reach_upper)`` when already
        known; computed from ``post`` otherwise.
    """

    def __init__(
        self,
        grid: Grid,
        inputs: np.ndarray,
        post: np.ndarray,
        active: np.ndarray,
        *,
        construction: Construction | None = None,
        sampled: SampledSystem | None = None,
        statistics: tuple | None = None,
        seconds: float = 0.0,
    ) -> None:
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        expected = (grid.n_cells, inputs.shape[0], 2, grid.ndim)
        if post.shape != expected:
            raise InvalidSetError(f"post must have shape {expected}, got {post.shape}")
        self.grid = grid
        self.inputs = inputs
        self.post = post
        self.active = np.asarray(active, dtype=bool).reshape(-1)
        self.construction = construction
        self.sampled = sampled
        if statistics is None:
            statistics = _posts.post_statistics(post)
        n_enabled, n_transitions, lower, upper = statistics
        self._n_enabled = int(n_enabled)
        self._n_transitions = int(n_transitions)
        self.reach_lower = np.asarray(lower, dtype=np.int64)
        self.reach_upper = np.asarray(upper, dtype=np.int64)
        self.seconds = seconds

    @property
    def measurement_error(self) -> np.ndarray | None:
        """Bound on the state measurement error the construction assumed (per dimension), if any."""
        if isinstance(self.construction, GrowthBoundConstruction):
            return self.construction.measurement(self.grid.eta)
        return None

    # -- sizes -------------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        """``|X_qD|``: grid points in D."""
        return self.grid.n_states

    @property
    def n_inputs(self) -> int:
        return self.inputs.shape[0]

    @property
    def n_enabled_pairs(self) -> int:
        """Pairs (state, input) with successors."""
        return self._n_enabled

    @property
    def n_transitions(self) -> int:
        """Number of triples ``(x, u, x')`` -- counted, never stored."""
        return self._n_transitions

    @property
    def nbytes(self) -> int:
        """Bytes of the stored abstraction (post boxes and the active mask)."""
        return int(self.post.nbytes + self.active.nbytes)

    # -- queries -------------------------------------------------------------------------------
    def enabled_mask(self) -> np.ndarray:
        """Boolean ``(n_cells, M)``: which pairs have successors."""
        return self.post[:, :, 0, 0] <= self.post[:, :, 1, 0]

    def post_box(self, state: int, input_index: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Lower and upper multi-index of the successor box, or ``None`` if disabled."""
        box = self.post[state, input_index].astype(np.int64)
        if box[0, 0] > box[1, 0]:
            return None
        multi = self.grid.multi_index(state)
        return multi + box[0], multi + box[1]

    def successors(self, state: int, input_index: int) -> np.ndarray:
        """Flat indices of ``Post_u(x)`` (empty if the pair is disabled)."""
        box = self.post_box(state, input_index)
        if box is None:
            return np.empty(0, dtype=np.int64)
        lo, hi = box
        axes = [np.arange(a, b + 1) for a, b in zip(lo, hi)]
        mesh = np.meshgrid(*axes, indexing="ij")
        return self.grid.flat_index(np.stack([m.ravel() for m in mesh], axis=1))

    def enabled_inputs(self, state: int) -> np.ndarray:
        """Input indices with successors at ``state`` (``U(x)`` of Section 3)."""
        return np.flatnonzero(self.post[state, :, 0, 0] <= self.post[state, :, 1, 0])

    def summary(self) -> dict:
        """Sizes and build time, as plain numbers (for reports and JSON)."""
        return {
            "construction": None if self.construction is None else self.construction.name,
            "n_states": self.n_states,
            "n_inputs": self.n_inputs,
            "n_enabled_pairs": self.n_enabled_pairs,
            "n_transitions": self.n_transitions,
            "stored_abstraction_mb": self.nbytes / 2**20,
            "abstraction_seconds": self.seconds,
        }

    def __repr__(self) -> str:
        return (
            f"SymbolicModel(n_states={self.n_states}, n_inputs={self.n_inputs}, "
            f"n_enabled_pairs={self.n_enabled_pairs}, n_transitions={self.n_transitions})"
        )

    # -- factories -------------------------------------------------------------------------------
    @classmethod
    def from_boxes(cls, grid: Grid, inputs: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   enabled: np.ndarray | None = None) -> "SymbolicModel":
        """A model from explicit successor boxes (absolute multi-indices, shape ``(n_cells, M, n)``).

        Useful for any user-made over-approximation (Remark 4.3) and for tests.
        """
        lower = np.asarray(lower, dtype=np.int64)
        upper = np.asarray(upper, dtype=np.int64)
        n_cells, M = grid.n_cells, np.atleast_2d(inputs).shape[0]
        multi = grid.multi_index(np.arange(n_cells))[:, None, :]
        if enabled is None:
            enabled = np.ones((n_cells, M), dtype=bool)
        enabled = enabled & np.all(lower <= upper, axis=2)
        enabled &= np.all((lower >= 0) & (upper < np.asarray(grid.shape)), axis=2)
        post = np.zeros((n_cells, M, 2, grid.ndim), dtype=np.int32)
        post[:, :, 0, :] = lower - multi
        post[:, :, 1, :] = upper - multi
        post[~enabled] = 0
        post[~enabled, 0, 0] = 1
        active = np.ones(n_cells, dtype=bool) if grid.domain_mask is None else grid.domain_mask.ravel()
        post[~active] = 0
        post[~active, :, 0, 0] = 1
        return cls(grid, inputs, _narrow(post), active)

    @classmethod
    def paper(
        cls,
        system: ControlSystem,
        bound: DeltaFCBound,
        quantization: Quantization,
        domain: SetLike,
        *,
        input_set: SetLike | None = None,
        finite_inputs: bool = True,
        integrator: Integrator | None = None,
        integration_margin: IntegrationMargin | None = None,
        avoid: SetLike | None = None,
        avoid_relation: CellRelation = "touching",
        progress: Progress | None = None,
    ) -> "SymbolicModel":
        """The paper's S_qD: states ``[D]_eta``, inputs ``[U]_mu``, radius
        ``beta(theta, tau) + gamma(mu, tau) + eta`` (Section 4, Theorem 4.1).

        Parameters
        ----------
        avoid
            Optional set whose cells get no outgoing transitions (``avoid_relation``
            picks which cells: ``touching`` by default, as for guaranteed obstacles).

        Examples
        --------
        >>> from symcontrol import Box, ControlSystem, DeltaFCBound, Quantization
        >>> sys = ControlSystem(lambda x, u: -x + u, 1, 1, input_set=Box([-1], [1]),
        ...                     flow=lambda x, u, t: u + (x - u) * np.exp(-t))
        >>> bound = DeltaFCBound.linear([[-1.0]], [[1.0]])                      # Section 2.3
        >>> q = Quantization(tau=0.5, eta=0.1, mu=0.5, theta=0.1)
        >>> model = SymbolicModel.paper(sys, bound, q, Box([-1], [1]))
        >>> model.n_states, model.n_inputs, round(model.construction.radius(), 6)   # beta(theta,tau)+eta
        (21, 5, 0.160653)
        """
        U = input_set if input_set is not None else system.input_set
        if U is None:
            raise InvalidSetError("the paper's construction needs the input set U (input_set=...)")
        quantization.validate(domain=domain, input_set=U)
        grid = Grid(domain, quantization.eta)
        inputs = lattice_points(U, quantization.mu, ndim=system.input_dim)
        sampled = system.sampled(quantization.tau, integrator=integrator)
        construction = PaperConstruction(bound, quantization, finite_inputs, integration_margin)
        avoid_mask = None if avoid is None else grid.cell_mask(avoid, avoid_relation)
        return build_symbolic_model(sampled, grid, inputs, construction, avoid_mask=avoid_mask, progress=progress)

    @classmethod
    def growth_bound(
        cls,
        system: ControlSystem,
        growth_bound: GrowthBound,
        domain: SetLike,
        eta: float | Sequence[float],
        inputs: np.ndarray,
        tau: float,
        *,
        cover: Cover | str = Cover.EXACT,
        measurement_error: float | Sequence[float] | None = None,
        integration_margin: IntegrationMargin | None = None,
        integrator: Integrator | None = None,
        avoid: SetLike | None = None,
        avoid_relation: CellRelation | None = None,
        progress: Progress | None = None,
    ) -> "SymbolicModel":
        """Cell abstraction on the grid of spacing ``eta`` over ``domain`` with a growth bound.

        ``cover="scots"`` also rounds the grid as SCOTS does and, by default, avoids
        the cells whose centre lies in ``avoid`` grown by ``eta/2 + 1e-10``.

        Examples
        --------
        >>> from symcontrol import Box, ControlSystem, GrowthBound
        >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
        >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
        >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [4]), 1.0, np.array([[0.0], [0.5]]), 1.0)
        >>> model.successors(1, 0).tolist(), model.successors(1, 1).tolist()   # stay exactly; half a cell
        ([1], [1, 2])
        """
        cover = as_cover(cover)
        grid = Grid(domain, eta, scots_rounding=(cover == Cover.SCOTS))
        sampled = system.sampled(tau, integrator=integrator)
        construction = GrowthBoundConstruction(growth_bound, cover, measurement_error, integration_margin)
        relation = avoid_relation or ("scots-touching" if cover == Cover.SCOTS else "touching")
        avoid_mask = None if avoid is None else grid.cell_mask(avoid, relation)
        return build_symbolic_model(sampled, grid, inputs, construction, avoid_mask=avoid_mask, progress=progress)


def _narrow(post: np.ndarray) -> np.ndarray:
    """Smallest signed integer type holding every offset."""
    lo, hi = (int(post.min()), int(post.max())) if post.size else (0, 0)
    for dtype in _OFFSET_DTYPES:
        info = np.iinfo(dtype)
        if info.min <= lo and hi <= info.max:
            return post.astype(dtype, copy=False)
    raise ModelSizeError(f"post-box offsets {lo}..{hi} do not fit 32-bit integers")


def _offset_bound(
    final: np.ndarray, inc: np.ndarray, x_ref: np.ndarray, inv_pos: np.ndarray, radius: np.ndarray,
    margin: np.ndarray, z: np.ndarray, eta: np.ndarray,
) -> int:
    """An upper bound on the absolute post-box offsets of a chunk, in grid steps."""
    disp = np.abs(final - x_ref[:, None, :])
    if inc.shape[2]:
        for d in np.flatnonzero(inv_pos >= 0):
            disp[:, :, d] = np.abs(inc[:, :, :, inv_pos[d]].sum(axis=2))
    reach = disp + radius[None] + margin + z
    finite = np.isfinite(reach)
    if not finite.any():
        return 1
    steps = np.max(np.where(finite, reach, 0.0) / eta)
    return int(np.ceil(min(steps, 2.0**62))) + 3


def _fitting_dtype(lo: int, hi: int, current: np.dtype) -> np.dtype:
    for dtype in _OFFSET_DTYPES:
        info = np.iinfo(dtype)
        if info.min <= lo and hi <= info.max and np.dtype(dtype).itemsize >= np.dtype(current).itemsize:
            return np.dtype(dtype)
    raise ModelSizeError(f"post-box offsets {lo}..{hi} do not fit 32-bit integers")


def build_symbolic_model(
    sampled: SampledSystem,
    grid: Grid,
    inputs: np.ndarray,
    construction: Construction,
    *,
    avoid_mask: np.ndarray | None = None,
    progress: Progress | None = None,
    chunk_pairs: int = 1 << 20,
) -> SymbolicModel:
    """Compute a :class:`SymbolicModel` chunk by chunk.

    Parameters
    ----------
    sampled
        ``S_tau``: the system, the sampling time and the integrator of the nominal
        successors ``xi_{x,u}(tau)``.
    grid, inputs
        Abstract states and inputs.
    construction
        :class:`PaperConstruction` or :class:`GrowthBoundConstruction`.
    avoid_mask
        Boolean array over the grid: states given no outgoing transitions.
    progress
        Called as ``progress("abstraction", done, total)`` after each chunk.
    chunk_pairs
        Approximate number of (state, input) pairs per chunk.
    """
    start = time.perf_counter()
    system = sampled.system
    inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
    n, M = grid.ndim, inputs.shape[0]
    if system.state_dim != n or inputs.shape[1] != system.input_dim:
        raise InvalidSetError(
            f"grid dimension {n} / input dimension {inputs.shape[1]} do not match {system!r}"
        )
    if M == 0:
        raise InvalidSetError("the input grid is empty")
    N = grid.n_cells
    rule, radius, z = covering(construction, grid, inputs, sampled)
    margin_fn = construction.margin_for(sampled)
    active = _active_states(grid, avoid_mask)
    active_u8 = active.astype(np.uint8)
    domain_sat, domain_sat_strides = _outside_domain_table(grid)
    inv_pos = np.full(n, -1, dtype=np.int64)
    for k, d in enumerate(system.translation_invariant):
        inv_pos[d] = k
    reduced = None
    if system.translation_invariant:
        reduced = _ReducedFlows.compute(sampled, grid, inputs, list(system.translation_invariant), margin_fn)

    post = np.empty((N, M, 2, n), dtype=np.int8)
    tally = _Tally(n)
    first = np.ascontiguousarray(grid.first, dtype=float)
    eta = np.ascontiguousarray(grid.eta, dtype=float)
    shape = np.asarray(grid.shape, dtype=np.int64)
    chunk_states = max(1, chunk_pairs // M)
    for begin in range(0, N, chunk_states):
        end = min(N, begin + chunk_states)
        multi = np.ascontiguousarray(grid.multi_index(np.arange(begin, end, dtype=np.int64)))
        if reduced is not None:
            final, inc, margin, x_ref = reduced.final, reduced.inc, reduced.margin, reduced.x_rep
            rep_row = reduced.rows(multi)
        else:
            final, inc, margin = _chunk_flows(sampled, grid, inputs, multi, margin_fn)
            x_ref = grid.points_of_multi(multi)
            rep_row = np.arange(end - begin, dtype=np.int64)
        # Offsets are written straight into the compact storage: widen it first if they may not fit.
        # Enabled boxes lie in the grid, so no offset exceeds its largest extent.
        bound = min(_offset_bound(final, inc, x_ref, inv_pos, radius, margin, z, eta), max(grid.shape))
        needed = _fitting_dtype(-bound, bound, post.dtype)
        if needed != post.dtype:
            log.info("widening post-box storage from %s to %s", post.dtype, needed)
            post = post.astype(needed)
        stats = np.empty((end - begin, 2 + 2 * n), dtype=np.int64)
        run_split(
            _posts.compute_post_boxes, end - begin,
            multi, rep_row, active_u8[begin:end], final, inc, inv_pos, radius, margin,
            0 if margin.shape[0] == 1 else 1,
            first, eta, shape, rule, z, domain_sat, domain_sat_strides, post[begin:end], stats,
            min_items=256,
        )
        tally.add(stats, post.dtype, bound)
        if progress is not None:
            progress("abstraction", end, N)
    seconds = time.perf_counter() - start
    model = SymbolicModel(grid, inputs, post, active, construction=construction, sampled=sampled,
                          statistics=tally.result(), seconds=seconds)
    log.info("built %r in %.2f s", model, seconds)
    return model


def _active_states(grid: Grid, avoid_mask: np.ndarray | None) -> np.ndarray:
    """States with outgoing transitions: in D and not avoided (flat boolean array)."""
    active = np.ones(grid.n_cells, dtype=bool) if grid.domain_mask is None else grid.domain_mask.reshape(-1).copy()
    if avoid_mask is not None:
        active &= ~np.asarray(avoid_mask, dtype=bool).reshape(-1)
    return active


def _outside_domain_table(grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Summed-area table of the grid points outside D (empty when D fills its bounding box)."""
    if grid.domain_mask is None:
        return np.zeros(0, dtype=np.int32), np.zeros(grid.ndim, dtype=np.int64)
    outside = (~grid.domain_mask).astype(np.uint8).reshape(-1)
    shape = np.asarray(grid.shape, dtype=np.int64)
    return _fp.sat_serial(outside, np.asarray(grid.strides, dtype=np.int64), np.zeros_like(shape), shape, 256)


class _Tally:
    """Model statistics accumulated over chunks from the kernel's per-state figures."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.n_enabled = 0
        self.n_transitions = 0
        self.lower = np.full(n, np.iinfo(np.int64).max, dtype=np.int64)
        self.upper = np.full(n, np.iinfo(np.int64).min, dtype=np.int64)

    def add(self, stats: np.ndarray, dtype: np.dtype, bound: int) -> None:
        n = self.n
        info = np.iinfo(dtype)
        if stats[:, 2:].min() < info.min or stats[:, 2:].max() > info.max:
            raise ModelSizeError(f"internal error: post offsets exceed {dtype} (bound {bound})")
        self.n_transitions += int(stats[:, 1].sum())
        some = stats[:, 0] > 0
        if some.any():
            self.n_enabled += int(stats[:, 0].sum())
            self.lower = np.minimum(self.lower, stats[some, 2 : 2 + n].min(axis=0))
            self.upper = np.maximum(self.upper, stats[some, 2 + n :].max(axis=0))

    def result(self) -> tuple[int, int, np.ndarray, np.ndarray]:
        if self.n_enabled == 0:
            return 0, self.n_transitions, np.zeros(self.n, dtype=np.int64), np.zeros(self.n, dtype=np.int64)
        return self.n_enabled, self.n_transitions, self.lower, self.upper


def _chunk_flows(
    sampled: SampledSystem, grid: Grid, inputs: np.ndarray, multi: np.ndarray, margin_fn: IntegrationMargin
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nominal successors of every (state, input) pair of a chunk ``(S, M, n)``, no increments, margins."""
    S, M, n = multi.shape[0], inputs.shape[0], grid.ndim
    x = grid.points_of_multi(multi)
    x_pairs = np.repeat(x, M, axis=0)
    u_pairs = np.tile(inputs, (S, 1))
    final = sampled.post(x_pairs, u_pairs)
    margin = np.asarray(margin_fn(sampled, x_pairs, u_pairs, final), dtype=float)
    margin = margin.reshape(S, M, n) if margin.shape[0] == S * M else margin.reshape(1, 1, n).repeat(M, axis=1)
    inc = np.zeros((S, M, 0, 0))
    return np.ascontiguousarray(final.reshape(S, M, n)), inc, np.ascontiguousarray(margin)


@dataclass
class _ReducedFlows:
    """Flows of a translation-invariant system, one per value of the other coordinates."""

    final: np.ndarray  # (R, M, n)
    inc: np.ndarray  # (R, M, K, n_inv)
    margin: np.ndarray  # (R or 1, M, n)
    x_rep: np.ndarray  # (R, n): the representative states integrated
    other_dims: list[int]
    other_strides: np.ndarray

    @classmethod
    def compute(cls, sampled, grid, inputs, invariant, margin_fn) -> "_ReducedFlows":
        n, M = grid.ndim, inputs.shape[0]
        other = [d for d in range(n) if d not in invariant]
        other_shape = [grid.shape[d] for d in other]
        R = int(np.prod(other_shape)) if other else 1
        reduced_multi = np.zeros((R, n), dtype=np.int64)
        if other:
            mesh = np.meshgrid(*[np.arange(s) for s in other_shape], indexing="ij")
            for k, d in enumerate(other):
                reduced_multi[:, d] = mesh[k].ravel()
        x = grid.points_of_multi(reduced_multi)
        x_pairs = np.repeat(x, M, axis=0)
        u_pairs = np.tile(inputs, (R, 1))
        final, inc = sampled.post_increments(x_pairs, u_pairs)
        margin = np.asarray(margin_fn(sampled, x_pairs, u_pairs, final), dtype=float)
        margin = margin.reshape(R, M, n) if margin.shape[0] == R * M else margin.reshape(1, 1, n).repeat(M, axis=1)
        strides = np.ones(len(other), dtype=np.int64)
        for k in range(len(other) - 2, -1, -1):
            strides[k] = strides[k + 1] * other_shape[k + 1]
        return cls(
            np.ascontiguousarray(final.reshape(R, M, n)),
            np.ascontiguousarray(inc.reshape(R, M, inc.shape[1], inc.shape[2])),
            np.ascontiguousarray(margin),
            x,
            other,
            strides,
        )

    def rows(self, multi: np.ndarray) -> np.ndarray:
        if not self.other_dims:
            return np.zeros(multi.shape[0], dtype=np.int64)
        return np.ascontiguousarray(multi[:, self.other_dims] @ self.other_strides)
