"""Symbolic models S_qD (Section 4) and cell abstractions with growth bounds.

A :class:`SymbolicModel` is a finite system whose states are the points (or
cells) of a :class:`~symcontrol.space.grid.Grid` and whose inputs are a finite list of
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
    The default exact cover uses the fewest closed cells (a stationary input keeps
    a cell to itself); ``profile=SCOTS`` reproduces SCOTS v0.2 exactly.

The model is computed in chunks of the state space. A system declared
translation invariant in some coordinates is integrated once per value of
the remaining coordinates; see :mod:`symcontrol.dynamics.system`.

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
from typing import Callable, Sequence

import numpy as np

from symcontrol.dynamics.bounds import DeltaFCBound
from symcontrol.abstraction.builder import NonFinite, build_symbolic_model, narrow
from symcontrol.abstraction.constructions import Cover, GrowthBoundConstruction, PaperConstruction, ScotsProfile
from symcontrol.core.checks import float_array, show
from symcontrol.core.errors import ArgumentTypeError, InvalidSetError
from symcontrol.space.grid import CellRelation, Grid
from symcontrol.dynamics.growth import IntegrationMargin
from symcontrol.space.quantization import Quantization
from symcontrol.space.sets import SetLike, lattice_points
from symcontrol.dynamics.system import RK4, ControlSystem, Integrator, check_sampling_time
from symcontrol.io.storage import Stored

__all__ = [
    "PaperConstruction",
    "GrowthBoundConstruction",
    "SymbolicModel",
    "build_symbolic_model",
]

log = logging.getLogger(__name__)

Progress = Callable[[str, float, float], None]


class SymbolicModel(Stored):
    """A finite symbolic model with box-shaped posts: a value (arrays, numbers and strings).

    It holds no user callables, so it can be saved, sent to a worker and compared;
    :mod:`symcontrol.abstraction.builder` makes it from a system and a construction.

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
    tau
        The sampling time the model was built for (``None`` for hand-made boxes).
    measurement_error
        Bound ``z`` on the state measurement error per dimension that the
        construction assumed (zeros when none).
    construction
        Its name (``"paper"``, ``"growth-bound"``, ...).
    parameters
        The construction's numbers and settings (radius, cover, profile, ...).
    provenance
        Strings saying where the model came from (system, integrator, symcontrol version).
    statistics
        ``(n_enabled_pairs, n_transitions, reach_lower, reach_upper)`` when already
        known; computed from ``post`` otherwise.
    """

    _stored_kinds = ("model",)

    def __init__(
        self,
        grid: Grid,
        inputs: np.ndarray,
        post: np.ndarray,
        active: np.ndarray,
        *,
        tau: float | None = None,
        measurement_error: np.ndarray | None = None,
        construction: str = "boxes",
        parameters: dict | None = None,
        provenance: dict[str, str] | None = None,
        statistics: tuple | None = None,
        seconds: float = 0.0,
    ) -> None:
        from symcontrol.kernels import posts as _posts

        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        if tau is not None:
            tau = check_sampling_time(tau)
        self.grid = grid
        self.inputs = inputs
        self._set_post(post)
        self.active = np.asarray(active, dtype=bool).reshape(-1)
        self.tau = None if tau is None else float(tau)
        z = np.zeros(grid.ndim) if measurement_error is None else np.asarray(measurement_error, dtype=float)
        self.measurement_error = np.broadcast_to(z, (grid.ndim,)).copy()
        self.construction = construction
        self.parameters = dict(parameters or {})
        self.provenance = dict(provenance or {})
        if statistics is None:
            statistics = _posts.post_statistics(post)
        n_enabled, n_transitions, lower, upper = statistics
        self._n_enabled = int(n_enabled)
        self._n_transitions = int(n_transitions)
        self.reach_lower = np.asarray(lower, dtype=np.int64)
        self.reach_upper = np.asarray(upper, dtype=np.int64)
        self.seconds = seconds

    def _set_post(self, post: np.ndarray) -> None:
        expected = (self.grid.n_cells, self.inputs.shape[0], 2, self.grid.ndim)
        if post.shape != expected:
            raise InvalidSetError(f"post must have shape {expected}, got {post.shape}")
        self.post = post

    @property
    def profile(self) -> str | None:
        """``"scots"`` for a model built with the SCOTS profile, else ``None``."""
        return self.parameters.get("profile")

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
        """Lower and upper multi-index of the successor box, or ``None`` if disabled. Along a
        periodic dimension the indices may lie outside ``0 .. shape[d] - 1``: they are read
        modulo ``shape[d]`` (the box spans at most one turn)."""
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
        axes = [axis % self.grid.shape[d] if self.grid.period_cells[d] else axis for d, axis in enumerate(axes)]
        mesh = np.meshgrid(*axes, indexing="ij")
        return self.grid.flat_index(np.stack([m.ravel() for m in mesh], axis=1))

    def enabled_inputs(self, state: int) -> np.ndarray:
        """Input indices with successors at ``state`` (``U(x)`` of Section 3)."""
        return np.flatnonzero(self.post[state, :, 0, 0] <= self.post[state, :, 1, 0])

    def summary(self) -> dict:
        """Sizes and build time, as plain numbers (for reports and JSON)."""
        return {
            "construction": self.construction,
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
                   enabled: np.ndarray | None = None, *, tau: float | None = None) -> "SymbolicModel":
        """A model from explicit successor boxes (absolute multi-indices, shape ``(n_cells, M, n)``).

        Useful for any user-made over-approximation (Remark 4.3) and for tests; ``tau`` is
        the sampling time the boxes stand for (needed to simulate a controller). Along a
        periodic dimension of ``grid`` a box may cross the seam (indices read modulo the
        turn); one a turn wide or more is the whole turn.
        """
        lower = np.asarray(lower, dtype=np.int64).copy()
        upper = np.asarray(upper, dtype=np.int64).copy()
        n_cells, M = grid.n_cells, np.atleast_2d(inputs).shape[0]
        multi = grid.multi_index(np.arange(n_cells))[:, None, :]
        if enabled is None:
            enabled = np.ones((n_cells, M), dtype=bool)
        enabled = enabled & np.all(lower <= upper, axis=2)
        inside = (lower >= 0) & (upper < np.asarray(grid.shape))
        for d in grid.periodic:
            turn = grid.shape[d]
            whole = upper[..., d] - lower[..., d] + 1 >= turn
            lower[..., d] = np.where(whole, multi[..., d], lower[..., d])
            upper[..., d] = np.where(whole, multi[..., d] + turn - 1, upper[..., d])
            # a box given whole turns away: brought within a turn of its state (offsets stay small)
            shift = np.where(np.abs(lower[..., d] - multi[..., d]) > turn,
                             np.floor_divide(lower[..., d] - multi[..., d], turn) * turn, 0)
            lower[..., d] -= shift
            upper[..., d] -= shift
            inside[..., d] = True
        enabled &= np.all(inside, axis=2)
        post = np.zeros((n_cells, M, 2, grid.ndim), dtype=np.int32)
        post[:, :, 0, :] = lower - multi
        post[:, :, 1, :] = upper - multi
        post[~enabled] = 0
        post[~enabled, 0, 0] = 1
        active = np.ones(n_cells, dtype=bool) if grid.domain_mask is None else grid.domain_mask.ravel()
        post[~active] = 0
        post[~active, :, 0, 0] = 1
        return cls(grid, inputs, narrow(post), active, tau=tau)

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
        periodic: Sequence[int] = (),
        progress: Progress | None = None,
        nonfinite: NonFinite = "error",
        storage=None,
        executor=None,
    ) -> "SymbolicModel":
        """The paper's S_qD: states ``[D]_eta``, inputs ``[U]_mu``, radius
        ``beta(theta, tau) + gamma(mu, tau) + eta`` (Section 4, Theorem 4.1).

        Parameters
        ----------
        avoid
            Optional set (or a specification, whose obstacles are taken) whose cells get
            no outgoing transitions and are never integrated (``avoid_relation`` picks
            which cells: ``touching`` by default, as for guaranteed obstacles).
        periodic
            Dimensions that are angles: D's extent there is one turn, read modulo its
            length (see :class:`~symcontrol.space.grid.Grid`); ``f`` is checked to be periodic.
        nonfinite
            ``"error"`` (default): a pair whose nominal successor is not finite (``f``
            undefined there, or a solution escaping within tau) raises
            :class:`~symcontrol.core.errors.DynamicsError`; ``"unsafe"``: such pairs are
            disabled, and counted in ``parameters["n_nonfinite_pairs"]``.
        storage
            Where the post boxes live: ``None`` (default) in memory when the model fits the
            memory budget, else out of core in a temporary file; ``"memory"``; or a
            directory to write them to (see :mod:`symcontrol.abstraction.poststore`). Same model either way.
        executor
            Computes the chunks elsewhere: any ``concurrent.futures``-style executor, or a
            ``dask.distributed.Client``, whose workers then keep them (see
            :mod:`symcontrol.scale.dask`). Same model either way.

        Examples
        --------
        >>> from symcontrol import Box, ControlSystem, DeltaFCBound, Quantization
        >>> sys = ControlSystem(lambda x, u: -x + u, 1, 1, input_set=Box([-1], [1]),
        ...                     flow=lambda x, u, t: u + (x - u) * np.exp(-t))
        >>> bound = DeltaFCBound.linear([[-1.0]], [[1.0]])                      # Section 2.3
        >>> q = Quantization(tau=0.5, eta=0.1, mu=0.5, theta=0.1)
        >>> model = SymbolicModel.paper(sys, bound, q, Box([-1], [1]))
        >>> model.n_states, model.n_inputs, round(model.parameters["radius"], 6)  # beta(theta,tau)+eta
        (21, 5, 0.160653)
        """
        _check_types(system=(system, ControlSystem), bound=(bound, DeltaFCBound),
                     quantization=(quantization, Quantization))
        U = input_set if input_set is not None else system.input_set
        if U is None:
            raise InvalidSetError("the paper's construction needs the input set U (input_set=...)")
        quantization.validate(domain=domain, input_set=U)
        grid = Grid(domain, quantization.eta, periodic=periodic)
        inputs = lattice_points(U, quantization.mu, ndim=system.input_dim)
        sampled = system.sampled(quantization.tau, integrator=integrator)
        construction = PaperConstruction(bound, quantization, finite_inputs, integration_margin)
        avoid_set = avoid if _is_set(avoid) else getattr(avoid, "obstacles", avoid)
        avoid_mask = None if avoid_set is None else grid.cell_mask(avoid_set, avoid_relation)
        return build_symbolic_model(sampled, grid, inputs, construction, avoid_mask=avoid_mask, progress=progress,
                                     nonfinite=nonfinite, storage=storage, executor=executor)

    @classmethod
    def growth_bound(
        cls,
        system: ControlSystem,
        growth_bound,
        domain: SetLike,
        eta: float | Sequence[float],
        inputs: np.ndarray,
        tau: float,
        *,
        profile: ScotsProfile | None = None,
        measurement_error: float | Sequence[float] | None = None,
        integration_margin: IntegrationMargin | None = None,
        integrator: Integrator | None = None,
        avoid=None,
        avoid_relation: CellRelation | None = None,
        periodic: Sequence[int] = (),
        progress: Progress | None = None,
        nonfinite: NonFinite = "error",
        storage=None,
        executor=None,
    ) -> "SymbolicModel":
        """Cell abstraction on the grid of spacing ``eta`` over ``domain`` with a growth bound.

        Parameters
        ----------
        growth_bound
            A :class:`~symcontrol.dynamics.growth.GrowthBound` (radii per input, e.g.
            ``GrowthBound.metzler`` or ``GrowthBound.automatic``), a
            :class:`~symcontrol.dynamics.growth.PointwiseGrowthBound` ``r(x_c, r0, u, tau)``
            or a local bound evaluated per cell.
        profile
            ``None``: the exact cover (the fewest closed cells; a stationary input
            keeps a cell to itself) with an integration margin for RK4.
            :data:`~symcontrol.abstraction.constructions.SCOTS` (or ``ScotsProfile(substeps=k)``):
            SCOTS v0.2's grid rounding, cover, padding, RK4 and obstacle rule, for
            bit-exact parity; synthesis then reads the specification as SCOTS does.
        avoid
            A set, or a specification whose obstacles are taken: those cells get no
            transitions and are never integrated.
        periodic
            Dimensions that are angles (the vehicle's heading): D's extent there is one
            turn, ``eta`` is refined to divide it, post boxes wrap around (see
            :class:`~symcontrol.space.grid.Grid`); ``f`` is checked to be periodic.
        nonfinite
            ``"error"`` (default): a pair whose nominal successor is not finite (``f``
            undefined there, or a solution escaping within tau) raises
            :class:`~symcontrol.core.errors.DynamicsError`; ``"unsafe"``: such pairs are
            disabled, and counted in ``parameters["n_nonfinite_pairs"]``.
        storage, executor
            Where the post boxes live and who computes them, as for :meth:`paper`.

        Examples
        --------
        >>> from symcontrol import Box, ControlSystem, GrowthBound
        >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
        >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
        >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [4]), 1.0, np.array([[0.0], [0.5]]), 1.0)
        >>> model.successors(1, 0).tolist(), model.successors(1, 1).tolist()   # stay exactly; half a cell
        ([1], [1, 2])
        """
        _check_types(system=(system, ControlSystem))
        inputs = _as_inputs(inputs, system.input_dim)
        if profile is not None and not isinstance(profile, ScotsProfile):
            raise ArgumentTypeError(f"profile must be symcontrol.SCOTS (a ScotsProfile) or None, got {profile!r}")
        scots = profile is not None
        if scots and integrator is not None:
            raise InvalidSetError("the SCOTS profile integrates with RK4: set ScotsProfile(substeps=...) instead "
                                  f"of integrator={integrator!r}")
        grid = Grid(domain, eta, scots_rounding=scots, periodic=periodic)
        sampled = system.sampled(tau, integrator=RK4(profile.substeps) if scots else integrator)
        construction = GrowthBoundConstruction(growth_bound, Cover.SCOTS if scots else Cover.EXACT,
                                               measurement_error, integration_margin)
        relation = avoid_relation or ("scots-touching" if scots else "touching")
        avoid_set = avoid if _is_set(avoid) else getattr(avoid, "obstacles", avoid)
        avoid_mask = None if avoid_set is None else grid.cell_mask(avoid_set, relation)
        model = build_symbolic_model(sampled, grid, inputs, construction, avoid_mask=avoid_mask, progress=progress,
                                     nonfinite=nonfinite, storage=storage, executor=executor)
        if scots:
            model.parameters["profile"] = profile.name
            model.parameters["substeps"] = profile.substeps
        return model


def model_bytes(grid: Grid, n_inputs: int) -> int:
    """Estimated peak bytes of building and solving a model on ``grid``: one byte per box corner
    coordinate (the narrowest storage; a model whose offsets need wider integers is checked again
    before it widens), a byte per pair for the counter solver, the chunk's scratch and float
    arrays, and about 48 bytes of per-cell arrays."""
    return _model_bytes(grid.n_cells, grid.ndim, n_inputs)


def _chunk_bytes(n: int, chunk_pairs: int) -> int:
    # per chunk pair: the int32 scratch box and about six float64 arrays of n values (states,
    # successors, increments, margins) on the numpy path
    return chunk_pairs * (2 * n * 4 + 6 * n * 8)


def _default_chunk_pairs(n_cells: int, M: int) -> int:
    return min(n_cells, max(1, (1 << 20) // M)) * M


def _model_bytes(n_cells: int, n: int, n_inputs: int) -> int:
    M = max(1, n_inputs)
    # posts (1 byte per corner coordinate), counters of the counter solver (1 byte per pair at least)
    return n_cells * M * (2 * n + 1) + _chunk_bytes(n, _default_chunk_pairs(n_cells, M)) + 48 * n_cells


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
    from symcontrol.abstraction.poststore import resolve_storage
    from symcontrol.core.resources import memory_budget

    n, M, N = grid.ndim, max(1, n_inputs), grid.n_cells
    budget = memory_budget()
    if storage == "memory" or (storage is None and _model_bytes(N, n, M) <= budget):
        check_model_size(grid, M)
        return None, chunk_pairs
    check_cells_fit(grid, M, f"a model of {N:,} cells x {M:,} inputs, even with its post boxes on disk,")
    chunk_pairs = max(M, min(chunk_pairs, budget // (16 * _chunk_bytes(n, 1))))
    directory = resolve_storage(storage, post_bytes=N * M * 2 * n, describe=f"a model of {N:,} cells x {M:,} inputs")
    return directory, chunk_pairs


def check_cells_fit(grid: Grid, n_inputs: int, what: str) -> None:
    """Refuse a model whose per-cell arrays (and one chunk of its post boxes) exceed the budget in
    this process (the post boxes on disk or on workers), naming an eta that fits."""
    from symcontrol.core.resources import check_memory, memory_budget
    from symcontrol.space.sets import lattice_range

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
    from symcontrol.core.resources import check_memory
    from symcontrol.space.sets import lattice_range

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


def _check_types(**arguments) -> None:
    """Each keyword is ``(value, expected class)``: a clear error naming the argument otherwise."""
    for name, (value, kind) in arguments.items():
        if not isinstance(value, kind):
            raise ArgumentTypeError(f"{name} must be a {kind.__name__}, got {show(value)}")


def _as_inputs(inputs, m: int) -> np.ndarray:
    """The abstract inputs as a float array ``(M, m)``; a clear error naming ``inputs`` otherwise."""
    array = float_array(inputs, "inputs", InvalidSetError)
    if array.ndim == 1 and m == 1:
        array = array[:, None]
    array = np.atleast_2d(array)
    if array.ndim != 2 or array.shape[1] != m or array.shape[0] == 0:
        raise InvalidSetError(f"inputs must be an array of shape (M, {m}) with M >= 1 (one row per input), "
                              f"got shape {array.shape}")
    return array


def _is_set(value) -> bool:
    from symcontrol.space.sets import Box, BoxUnion

    return value is None or isinstance(value, (Box, BoxUnion, list, tuple))
