"""Tubes: the cells every path from a cell may cross between two sampling instants.

For a cell ``X0`` (its closed box grown by the measurement error and the grid point's rounding)
and an input ``u`` held for ``tau``, :meth:`Taylor.enclose(..., upper=, tube=True)
<symcontrol.dynamics.taylor.Taylor.enclose>` gives a box proven to hold ``xi_{x,u}(t)`` for every
``x`` in ``X0`` and every ``t`` in ``[0, tau]``: the hull of the Taylor polynomials of every step
evaluated over the step (``s`` in ``[0, h]``), remainders included. :class:`Tubes` stores that
box as cell offsets relative to the cell (rounded outward as the exact cover rounds post boxes),
one per pair -- or, for a system translation invariant in some coordinates, one per value of
the others, since the tube relative to the cell does not depend on the invariant ones.

A specification with ``between_instants=True`` then disables every pair whose tube meets a cell
the specification makes unsafe (:func:`restrict_to_safe_tubes`), so the controller avoids the
obstacles at every time, not only at the instants. Pairs without an enclosure are disabled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symcontrol.abstraction.rows import Rows
from symcontrol.core.errors import FileFormatError, SpecificationError
from symcontrol.kernels.rules import GUARD, ROUNDING

__all__ = ["Tubes", "restrict_to_safe_tubes"]

#: Offsets of a pair without a tube: wider than any grid, so it meets every unsafe cell.
NO_TUBE = 2**30
#: States of one batch of tube enclosures.
BATCH_STATES = 1 << 14


@dataclass
class Tubes:
    """Per pair, the box of cells (offsets ``(rows, M, 2, n)`` from the cell) its paths may cross."""

    offsets: np.ndarray
    index: Rows  # the row of each state: the values of the coordinates f reads
    integrator: str

    @classmethod
    def compute(cls, sampled, grid, inputs: np.ndarray, r0: np.ndarray) -> "Tubes":
        """The tubes of every pair of ``grid`` x ``inputs`` under ``sampled``, from the cell radius ``r0``.

        Enclosed by a :class:`~symcontrol.dynamics.taylor.Taylor` integration of ``f`` from the whole
        cell (also when the model's successors come from another integrator): the system must give
        ``f`` pointwise, as a function that traces."""
        from symcontrol.dynamics.taylor import Taylor  # lazy: the validated integrator's kernels load numba

        system = sampled.system
        integrator = sampled.integrator if isinstance(sampled.integrator, Taylor) else Taylor()
        n, M = grid.ndim, inputs.shape[0]
        # The coordinates f never reads (on its traces) move the tube with the cell: one tube per
        # value of the others. Declared invariance is the same claim, already checked.
        read = set(np.concatenate([g.tape.columns for g in integrator.groups(system, inputs)]).tolist())
        invariant = set(system.translation_invariant) | {d for d in range(n) if d not in read}
        index = Rows.over(grid, [d for d in range(n) if d not in invariant])
        rows = index.count
        offsets = np.empty((rows, M, 2, n), dtype=np.int32)
        extent = np.maximum(np.abs(grid.first), np.abs(grid.last)) + r0
        for begin in range(0, rows, BATCH_STATES):
            end = min(rows, begin + BATCH_STATES)
            multi = index.representatives(begin, end, n)
            centres = grid.points_of_multi(multi)
            lo = np.repeat(centres - r0, M, axis=0)
            hi = np.repeat(centres + r0, M, axis=0)
            u = np.tile(inputs, (end - begin, 1))
            _, _, t_lo, t_hi = integrator.enclose(system, lo, u, sampled.tau, upper=hi, tube=True)
            c = np.repeat(centres, M, axis=0)
            with np.errstate(invalid="ignore"):
                # The exact cover's rule: both ends rounded outward by GUARD cells and ROUNDING relative.
                slack = GUARD + ROUNDING * (np.abs(t_lo) + np.abs(t_hi) + extent) / grid.eta
                low = np.floor((t_lo - c) / grid.eta + 0.5 - slack)
                high = np.ceil((t_hi - c) / grid.eta - 0.5 + slack)
            missing = ~(np.isfinite(low) & np.isfinite(high)).all(axis=1)
            low[missing], high[missing] = -NO_TUBE, NO_TUBE
            low = np.clip(low, -NO_TUBE, NO_TUBE)
            high = np.clip(high, -NO_TUBE, NO_TUBE)
            offsets[begin:end, :, 0, :] = low.reshape(end - begin, M, n)
            offsets[begin:end, :, 1, :] = high.reshape(end - begin, M, n)
        return cls(offsets, index, repr(integrator))

    def rows(self, multi: np.ndarray) -> np.ndarray:
        """The row of ``offsets`` of each state (multi-indices ``(S, n)``)."""
        return self.index.of(multi)

    @property
    def nbytes(self) -> int:
        return int(self.offsets.nbytes)

    def record(self) -> tuple[dict, np.ndarray]:
        """``(info, offsets)`` for a model's file."""
        return {"other_dims": list(self.index.dims), "integrator": self.integrator}, self.offsets

    @classmethod
    def from_record(cls, info: dict, offsets: np.ndarray, grid) -> "Tubes":
        index = Rows.over(grid, info["other_dims"])
        if offsets.ndim != 4 or offsets.shape[0] != index.count or offsets.shape[-1] != grid.ndim:
            raise FileFormatError(f"the tubes of this file have shape {offsets.shape}, not ({index.count}, M, 2, "
                                  f"{grid.ndim}) for its grid: the file is damaged")
        return cls(np.asarray(offsets, dtype=np.int32), index, str(info["integrator"]))


def restrict_to_safe_tubes(model, safe: np.ndarray, *, outside_unsafe: bool):
    """``model`` with every pair disabled whose tube meets a cell that is not ``safe`` (boolean per
    cell), or leaves the grid when ``outside_unsafe``; the same model when none is."""
    from symcontrol.kernels.tubes import unsafe_tubes  # lazy: numba loads with the first synthesis

    tubes = getattr(model, "tubes", None)
    if tubes is None:
        raise SpecificationError(
            "between_instants=True reads the paths between sampling instants, and this model has no tubes: "
            "build it with tubes=True (SymbolicModel.growth_bound(..., tubes=True))")
    if model.post_storage != "memory":
        raise SpecificationError(
            f"between_instants=True needs the post boxes in memory; this model keeps them in {model.post_storage!r}")
    grid = model.grid
    n = grid.ndim
    unsafe = (~np.asarray(safe, dtype=bool)).reshape(grid.shape)
    sat = np.zeros(tuple(s + 1 for s in grid.shape), dtype=np.int64)
    sat[tuple(slice(1, None) for _ in range(n))] = unsafe
    for d in range(n):
        sat = np.cumsum(sat, axis=d)
    sat_strides = np.array(sat.strides, dtype=np.int64) // sat.itemsize
    multi = np.ascontiguousarray(grid.multi_index(np.arange(grid.n_cells, dtype=np.int64)))
    rows = tubes.rows(multi)
    enabled = model.enabled_mask()
    bad = np.zeros(enabled.shape, dtype=np.bool_)
    unsafe_tubes(multi, rows, tubes.offsets, np.asarray(grid.shape, dtype=np.int64),
                 np.asarray(grid.period_cells, dtype=np.int64), sat.reshape(-1), sat_strides, bool(outside_unsafe),
                 enabled, bad)
    if not bad.any():
        return model
    post = np.array(model.post, copy=True)
    post[bad, 0, 0] = 1
    post[bad, 1, 0] = 0
    post[bad, :, 1:] = 0
    restricted = type(model)(grid, model.inputs, post, model.active, tau=model.tau,
                             measurement_error=model.measurement_error, construction=model.construction,
                             parameters={**model.parameters, "n_pairs_disabled_by_tubes": int(bad.sum())},
                             provenance=model.provenance, seconds=model.seconds)
    restricted.tubes = tubes
    return restricted
