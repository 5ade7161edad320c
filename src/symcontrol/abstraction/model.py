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

The model is computed in chunks of the state space by :mod:`symcontrol.abstraction.builder`;
:meth:`SymbolicModel.build` takes any construction, and :meth:`SymbolicModel.paper` and
:meth:`SymbolicModel.growth_bound` assemble the two above. A model is a value: arrays,
numbers and strings, so it can be saved (:meth:`~symcontrol.core.archive.Stored.save`),
sent to a worker and compared.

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
import warnings
from typing import TYPE_CHECKING, Sequence

import numpy as np

from symcontrol.abstraction.offsets import narrow
from symcontrol.core.archive import Record, Stored, plain
from symcontrol.core.checks import NonFinite, float_array, sampling_time, show
from symcontrol.abstraction.tubes import Tubes
from symcontrol.core.errors import ArgumentTypeError, InvalidSetError, NotVerifiedError
from symcontrol.core.mapped import on_disk
from symcontrol.core.progress import Progress
from symcontrol.core.reprs import html_table, text_repr
from symcontrol.dynamics.deltafc import DeltaFCBound
from symcontrol.dynamics.integrators import RK4, Integrator
from symcontrol.dynamics.margins import IntegrationMargin
from symcontrol.dynamics.system import ControlSystem, SampledSystem
from symcontrol.space.grid import Grid
from symcontrol.space.quantization import Quantization
from symcontrol.space.placement import check_inputs
from symcontrol.space.sets import SetLike, as_region, lattice_points
from symcontrol.specs.semantics import Role, Semantics, read
from symcontrol.specs.spec import Specification

if TYPE_CHECKING:
    from symcontrol.abstraction.boxtests import BoxTests

__all__ = ["SymbolicModel"]

log = logging.getLogger(__name__)


class SymbolicModel(Stored):
    """A finite symbolic model with box-shaped posts: a value (arrays, numbers and strings).

    It holds no user callables, so it can be saved, sent to a worker and compared;
    :meth:`build` (and the factories :meth:`paper` and :meth:`growth_bound`) make it from a
    system and a construction.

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
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
        if tau is not None:
            tau = sampling_time(tau)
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
        #: :class:`~symcontrol.abstraction.tubes.Tubes` when built with ``tubes=True``, else ``None``.
        self.tubes = None
        if statistics is None:
            from symcontrol.kernels import posts as _posts  # lazy: numba loads only when boxes are counted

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
            **self.verification(),
        }

    def verification(self) -> dict:
        """``verified`` (no ingredient of the model is an estimate), ``unverified`` (those that are)
        and ``assumed`` (what the user claims and symcontrol takes as given), from the provenance."""
        p = self.provenance
        if "verified" not in p:
            return {"verified": False, "unverified": ["built by a symcontrol that did not record it"], "assumed": []}
        return {"verified": bool(p["verified"]), "unverified": list(p.get("unverified", [])),
                "assumed": list(p.get("assumed", []))}

    def _repr_rows(self) -> list[tuple[str, object]]:
        """The key numbers a repr shows (:mod:`symcontrol.core.reprs`)."""
        return [("n_states", self.n_states), ("n_inputs", self.n_inputs),
                ("n_enabled_pairs", self.n_enabled_pairs), ("n_transitions", self.n_transitions),
                ("construction", self.construction), ("tau", self.tau),
                ("eta", tuple(float(f"{e:.6g}") for e in self.grid.eta)),
                ("stored_mb", round(self.nbytes / 2**20, 3)), ("verified", self.verification()["verified"])]

    def __repr__(self) -> str:
        return text_repr("SymbolicModel", self._repr_rows())

    def _repr_html_(self) -> str:
        return html_table("SymbolicModel", self._repr_rows())

    # -- where the post boxes are ------------------------------------------------------------------
    @property
    def post_storage(self) -> str:
        """Where the post boxes are: ``"memory"``, ``"disk"`` (a memory-mapped file, read a chunk at
        a time) or ``"workers"`` (a cluster's, for a model that keeps them there)."""
        return "disk" if on_disk(self.post) else "memory"

    def box_tests(self) -> "BoxTests":
        """A fresh box test for one solve (:mod:`symcontrol.abstraction.boxtests`), run where the post
        boxes are; a model that keeps them elsewhere gives its own."""
        from symcontrol.abstraction.boxtests import LocalBoxTests  # lazy: the kernels load numba

        return LocalBoxTests(self)

    # -- files ------------------------------------------------------------------------------------
    def record(self, prefix: str = "model/") -> Record:
        """``("model", {"model": info}, arrays)``: the grid, tau, the construction and its numbers
        in the manifest, the post boxes and per-cell arrays as arrays (a result's file holds its
        model's record too)."""
        arrays = {f"{prefix}inputs": self.inputs, f"{prefix}post": self.post, f"{prefix}active": self.active,
                  f"{prefix}measurement_error": self.measurement_error,
                  f"{prefix}reach_lower": self.reach_lower, f"{prefix}reach_upper": self.reach_upper}
        info = {"grid": self.grid.record(), "tau": self.tau, "construction": self.construction,
                "parameters": plain(self.parameters), "provenance": plain(self.provenance),
                "n_enabled_pairs": self.n_enabled_pairs, "n_transitions": self.n_transitions,
                "seconds": self.seconds}
        if self.tubes is not None:
            info["tubes"], arrays[f"{prefix}tubes"] = self.tubes.record()
        return "model", {"model": info}, arrays

    @classmethod
    def from_record(cls, kind: str, info: dict, arrays: dict, prefix: str = "model/") -> "SymbolicModel":
        info = info["model"]
        grid = Grid.from_record(info["grid"])
        statistics = (info["n_enabled_pairs"], info["n_transitions"], arrays[f"{prefix}reach_lower"],
                      arrays[f"{prefix}reach_upper"])
        model = cls(grid, arrays[f"{prefix}inputs"], arrays[f"{prefix}post"], arrays[f"{prefix}active"],
                    tau=info["tau"], measurement_error=arrays[f"{prefix}measurement_error"],
                    construction=info["construction"], parameters=info["parameters"],
                    provenance=info["provenance"], statistics=statistics, seconds=info["seconds"])
        if "tubes" in info:
            model.tubes = Tubes.from_record(info["tubes"], arrays[f"{prefix}tubes"], grid)
        return model

    # -- factories -------------------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        sampled: SampledSystem,
        grid: Grid,
        inputs: np.ndarray,
        construction,
        *,
        avoid_mask: np.ndarray | None = None,
        progress: Progress | None = None,
        chunk_pairs: int = 1 << 20,
        nonfinite: NonFinite = "error",
        storage=None,
        executor=None,
    ) -> "SymbolicModel":
        """The model of any construction: ``S_tau`` (``system.sampled(tau)``), the grid and inputs,
        and a construction that turns nominal successors into boxes
        (:mod:`symcontrol.abstraction.constructions`). :meth:`paper` and :meth:`growth_bound`
        assemble their constructions and call this; a construction of your own comes here.
        ``avoid_mask`` (boolean over the grid): cells given no transitions and never integrated;
        the other arguments as for :meth:`growth_bound` (:func:`~symcontrol.abstraction.builder.build_symbolic_model`).
        """
        # lazy: the builder (plans, executors, the chunk store) loads when a model is built, not read
        from symcontrol.abstraction.builder import build_symbolic_model

        return build_symbolic_model(sampled, grid, inputs, construction, model_class=cls, avoid_mask=avoid_mask,
                                    progress=progress, chunk_pairs=chunk_pairs, nonfinite=nonfinite,
                                    storage=storage, executor=executor)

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
        avoid=None,
        avoid_relation=None,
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
            A specification (its obstacles are taken) or a region: the cells its obstacles make
            unsafe under guaranteed semantics get no outgoing transitions and are never
            integrated (:meth:`~symcontrol.specs.spec.Specification.avoided`).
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
            Computes the chunks elsewhere: any ``concurrent.futures``-style executor
            (``sc.distributed.ChunkExecutor(client)`` for a Dask client), or a
            ``sc.distributed.DaskExecutor`` (``sc.distributed.local_cluster()``, ``connect()``)
            whose workers then keep them (:mod:`symcontrol.abstraction.executors`); a raw Dask
            ``Client`` is refused, naming both. Same model either way.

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
        _refuse_avoid_relation(avoid_relation, "guaranteed semantics")
        U = input_set if input_set is not None else system.input_set
        if U is None:
            raise InvalidSetError("the paper's construction needs the input set U (input_set=...)")
        quantization.validate(domain=domain, input_set=U)
        grid = Grid(domain, quantization.eta, periodic=periodic)
        inputs = lattice_points(U, quantization.mu, ndim=system.input_dim)
        sampled = system.sampled(quantization.tau, integrator=integrator)
        # lazy: the constructions load when a model is built, not when one is read
        from symcontrol.abstraction.constructions import PaperConstruction

        construction = PaperConstruction(bound, quantization, finite_inputs, integration_margin)
        return cls.build(sampled, grid, inputs, construction, avoid_mask=_avoided(avoid, grid, Semantics.GUARANTEED),
                         progress=progress, nonfinite=nonfinite, storage=storage, executor=executor)

    @classmethod
    def growth_bound(
        cls,
        system: ControlSystem,
        growth_bound,
        domain: SetLike,
        *deprecated_positional,
        eta: float | Sequence[float] | None = None,
        inputs: np.ndarray | None = None,
        tau: float | None = None,
        profile=None,
        measurement_error: float | Sequence[float] | None = None,
        integration_margin: IntegrationMargin | None = None,
        integrator: Integrator | None = None,
        avoid=None,
        avoid_relation=None,
        periodic: Sequence[int] = (),
        progress: Progress | None = None,
        nonfinite: NonFinite = "error",
        storage=None,
        executor=None,
        verified: bool = False,
        tubes: bool = False,
        cell_enclosure: bool = False,
    ) -> "SymbolicModel":
        """Cell abstraction on the grid of spacing ``eta`` over ``domain`` with a growth bound.

        Parameters
        ----------
        eta, inputs, tau
            The state quantization (a number or one per dimension), the abstract inputs (shape
            ``(M, m)``, e.g. :func:`~symcontrol.space.sets.lattice_points` of ``U``) and the sampling
            time, by keyword (they read like the paper and cannot be confused).
        growth_bound
            A :class:`~symcontrol.dynamics.growth.GrowthBound` (radii per input, e.g.
            ``GrowthBound.metzler`` or ``GrowthBound.automatic``), a
            :class:`~symcontrol.dynamics.growth.PointwiseGrowthBound` ``r(x_c, r0, u, tau)``
            or a local bound evaluated per cell.
        profile
            ``None``: the exact cover (the fewest closed cells; a stationary input
            keeps a cell to itself) with an integration margin for RK4.
            ``sc.SCOTS`` (or ``sc.SCOTS(substeps=k)``): SCOTS v0.2's grid rounding, cover,
            padding, RK4 and obstacle rule, for bit-exact parity; synthesis then reads the
            specification as SCOTS does.
        avoid
            A specification (its obstacles are taken) or a region: the cells its obstacles make
            unsafe, read as synthesis will read them (SCOTS's rule under the SCOTS profile), get
            no transitions and are never integrated.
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
        verified
            ``True``: every ingredient must be proven (``provenance["verified"]``), checked before
            anything is computed; an estimate (RK4, SCOTS's profile, a Metzler bound integrated by
            RK4) raises :class:`~symcontrol.core.errors.NotVerifiedError` naming it.
        tubes
            ``True``: also enclose, per pair, every path from the cell over ``[0, tau]``
            (:class:`~symcontrol.abstraction.tubes.Tubes`, validated Taylor integration of ``f``
            from the whole cell), so that a specification with ``between_instants=True`` can be
            solved on the model (obstacles avoided at every time). Off by default: it costs one
            more integration per pair (per value of the coordinates ``f`` reads, for a
            translation-invariant system).
        cell_enclosure
            ``True``: each post is the intersection of the growth-bound box with a validated enclosure
            of the whole cell's reachable set (:class:`~symcontrol.abstraction.constructions.GrowthBoundConstruction`);
            never larger, one more integration per pair.

        Examples
        --------
        >>> from symcontrol import Box, ControlSystem, GrowthBound
        >>> sys = ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
        >>> same = GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
        >>> model = SymbolicModel.growth_bound(sys, same, Box([0], [4]), eta=1.0, inputs=np.array([[0.0], [0.5]]), tau=1.0)
        >>> model.successors(1, 0).tolist(), model.successors(1, 1).tolist()   # stay exactly; half a cell
        ([1], [1, 2])
        """
        # lazy: the constructions load when a model is built, not when one is read
        from symcontrol.abstraction.constructions import Cover, GrowthBoundConstruction, ScotsProfile, grid_point_rounding

        _check_types(system=(system, ControlSystem))
        eta, inputs, tau = _keywords("SymbolicModel.growth_bound", deprecated_positional, eta=eta, inputs=inputs,
                                     tau=tau)
        _refuse_avoid_relation(avoid_relation, "guaranteed semantics, or SCOTS's rule with profile=sc.SCOTS")
        inputs = _as_inputs(inputs, system.input_dim)
        check_inputs(inputs, system.input_set)   # a model must not use inputs the system does not have
        if profile is not None and not isinstance(profile, ScotsProfile):
            raise ArgumentTypeError(f"profile must be symcontrol.SCOTS (or SCOTS(substeps=k)) or None, got {profile!r}")
        scots = profile is not None
        if scots and integrator is not None:
            raise InvalidSetError("the SCOTS profile integrates with RK4: set sc.SCOTS(substeps=...) instead "
                                  f"of integrator={integrator!r}")
        grid = Grid(domain, eta, scots_rounding=scots, periodic=periodic)
        sampled = system.sampled(tau, integrator=RK4(profile.substeps) if scots else integrator)
        construction = GrowthBoundConstruction(growth_bound, Cover.SCOTS if scots else Cover.EXACT,
                                               measurement_error, integration_margin, cell_enclosure)
        if verified:
            estimated, _ = construction.rigour(sampled)
            if estimated:
                raise NotVerifiedError(
                    "a verified model was asked for (verified=True), and these ingredients are estimates: "
                    + "; ".join(estimated) + ". Use the default integrator (validated Taylor) or integrator=sc.Taylor(), "
                    "an automatic growth bound or GrowthBound.metzler without substeps, and no SCOTS profile",
                    estimated)
        avoid_mask = _avoided(avoid, grid, Semantics.SCOTS if scots else Semantics.GUARANTEED)
        model = cls.build(sampled, grid, inputs, construction, avoid_mask=avoid_mask, progress=progress,
                          nonfinite=nonfinite, storage=storage, executor=executor)
        if scots:
            model.parameters["profile"] = profile.name
            model.parameters["substeps"] = profile.substeps
        if tubes:
            r0 = grid.eta / 2.0 + construction.measurement(grid.eta) + grid_point_rounding(grid)
            model.tubes = Tubes.compute(sampled, grid, inputs, r0)
        return model


def _check_types(**arguments) -> None:
    """Each keyword is ``(value, expected class)``: a clear error naming the argument otherwise."""
    for name, (value, kind) in arguments.items():
        if not isinstance(value, kind):
            raise ArgumentTypeError(f"{name} must be a {kind.__name__}, got {show(value)}")


def _refuse_avoid_relation(avoid_relation, reading: str) -> None:
    if avoid_relation is not None:
        raise ArgumentTypeError(f"avoid_relation={avoid_relation!r} was removed: avoid= is read as synthesis reads "
                                f"the specification's obstacles ({reading})")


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


def _keywords(call: str, positional: tuple, **values):
    """``eta``, ``inputs``, ``tau`` by keyword; the old positional form still works for one release,
    with a :class:`DeprecationWarning`."""
    names = list(values)
    if positional:
        if len(positional) > len(names):
            raise ArgumentTypeError(f"{call} takes the system, the growth bound and the domain positionally, "
                                    f"then {', '.join(n + '=' for n in names)} by keyword; got {3 + len(positional)} "
                                    "positional arguments")
        warnings.warn(f"{call}(system, bound, domain, eta, inputs, tau) with eta, inputs and tau positional is "
                      f"deprecated: pass {', '.join(n + '=' for n in names)} by keyword", DeprecationWarning,
                      stacklevel=3)
        for name, value in zip(names, positional):
            if values[name] is not None:
                raise ArgumentTypeError(f"{call} got {name} both positionally and as {name}=")
            values[name] = value
    missing = [name for name, value in values.items() if value is None]
    if missing:
        raise ArgumentTypeError(f"{call} needs {', '.join(n + '=' for n in missing)} (keyword arguments)")
    return tuple(values[name] for name in names)


def _avoided(avoid, grid: Grid, semantics: Semantics) -> np.ndarray | None:
    """The cells ``avoid=`` skips: what a specification's obstacles (or a region, as obstacles) make
    unsafe under ``semantics`` (:meth:`~symcontrol.specs.spec.Specification.avoided`)."""
    if avoid is None:
        return None
    if isinstance(avoid, Specification):
        return avoid.avoided(grid, semantics)
    try:
        region = as_region(avoid)
    except (InvalidSetError, ArgumentTypeError) as error:
        raise ArgumentTypeError(f"avoid= must be a specification (its obstacles are skipped) or a region, got "
                                f"{show(avoid)}: {error}") from None
    return read(region, grid, semantics, Role.AVOID)     # a region's own error (its dimension, ...) as it is
