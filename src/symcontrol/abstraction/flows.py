"""The numpy path of the build: nominal successors for a chunk of states at a time.

A :class:`~symcontrol.dynamics.system.Vectorized` right-hand side, a closed-form flow or
``solve_ivp`` integrate the active pairs of a chunk (:func:`chunk_flows`), and
:func:`symcontrol.kernels.posts.compute_post_boxes` covers them. A system translation
invariant in some coordinates -- declared, or detected on the traces of a pointwise ``f``
(:func:`with_detected_invariance`) -- is integrated once per value of the other coordinates
(:class:`ReducedFlows`) and the increments are replayed per state, bit for bit the arithmetic
of a full integration.
"""

from __future__ import annotations

import copy
import logging
import math
from dataclasses import dataclass

import numpy as np

from symcontrol.abstraction.compiled import trace_inputs
from symcontrol.abstraction.constructions import Covering
from symcontrol.abstraction.rows import Rows
from symcontrol.core.errors import BoundError
from symcontrol.dynamics.integrators import RK4
from symcontrol.dynamics.margins import IntegrationMargin
from symcontrol.dynamics.system import SampledSystem
from symcontrol.dynamics.taylor import Taylor, midpoint_radius
from symcontrol.kernels.rules import RULE_SCOTS
from symcontrol.space.grid import Grid

__all__ = ["INVARIANCE_GAIN", "ReducedFlows", "chunk_flows", "successors", "invariant_positions", "with_detected_invariance"]

log = logging.getLogger(__name__)

#: Least factor by which detected translation invariance must cut the integrations (cells of the
#: grid over rows of its other coordinates) before the build uses it.
INVARIANCE_GAIN = 64


def with_detected_invariance(sampled: SampledSystem, grid: Grid, inputs: np.ndarray, covering: Covering):
    """``sampled`` with the state coordinates its ``f`` never reads declared translation invariant,
    when the user gave no hint and that cuts the integrations by :data:`INVARIANCE_GAIN` or more.

    A coordinate ``f`` does not read (found on the traces of every input) moves by an increment
    that depends on the others only, which is what the hint means: the flows are integrated once
    per value of the other coordinates (:class:`ReducedFlows`). Only for a pointwise ``f`` that
    traces, integrated by RK4, with the exact or lattice cover and a radius per input; SCOTS's
    profile keeps its own arithmetic (bit-exact parity).
    """
    system = sampled.system
    if (not system.detect_invariance or system.translation_invariant or system.pointwise is None
            or not isinstance(sampled.integrator, (RK4, Taylor)) or covering.rule == RULE_SCOTS
            or covering.radius is None):
        return sampled
    traces = trace_inputs(system, inputs)
    if traces is None:
        return sampled
    read = {node.arg for t in traces[0] for node in t.nodes if node.op == "x"}
    unread = tuple(d for d in range(system.state_dim) if d not in read)
    if not unread or math.prod(grid.shape[d] for d in unread) < INVARIANCE_GAIN:
        return sampled
    detected = copy.copy(system)
    detected.translation_invariant = unread
    detected.invariance_detected = True
    log.info("f of %r reads no coordinate %s: integrated once per value of the others", system.name, list(unread))
    return SampledSystem(detected, sampled.tau, sampled.integrator)


def invariant_positions(sampled: SampledSystem, n: int) -> np.ndarray:
    inv_pos = np.full(n, -1, dtype=np.int64)
    for k, d in enumerate(sampled.system.translation_invariant):
        inv_pos[d] = k
    return inv_pos


def successors(sampled: SampledSystem, x: np.ndarray, u: np.ndarray, margin_fn: IntegrationMargin,
               inputs: np.ndarray | None = None, covering: Covering | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Nominal successors ``(P, n)`` of the pairs and their margins (``(P, n)`` or ``(1, n)``).

    A validated integrator's enclosure ``[lo, hi]`` becomes its midpoint and a margin of its radius
    (rounded up) on top of ``margin_fn``'s; a pair without an enclosure keeps its state as the
    successor with an infinite margin, so it gets no transitions (never an estimate). ``inputs``:
    the pairs are every state of ``x[::M]`` with each of the ``M`` inputs, in that order.
    ``covering`` with ``cell_enclosure``: the growth-bound box is intersected with an enclosure of
    the whole cell's reachable set (:func:`_intersect_cells`).
    """
    enclose = getattr(sampled.integrator, "enclose", None)
    if enclose is None:
        computed = sampled.post(x, u)
        return computed, np.asarray(margin_fn(sampled, x, u, computed), dtype=float)
    index = None if inputs is None else np.tile(np.arange(inputs.shape[0]), x.shape[0] // inputs.shape[0])
    if index is None:
        lo, hi = enclose(sampled.system, x, u, sampled.tau)
    else:
        lo, hi = enclose(sampled.system, x, inputs, sampled.tau, input_index=index)
    computed, radius = midpoint_radius(lo, hi)
    missing = np.flatnonzero(~np.all(np.isfinite(lo) & np.isfinite(hi), axis=1))
    if missing.size:
        # Where f itself is not finite on the way (RK4 says so), the successor is not finite, as on
        # every other path (an error unless nonfinite="unsafe"); elsewhere only the proof failed.
        with np.errstate(all="ignore"):
            estimate = RK4(10).flow(sampled.system, x[missing], u[missing], sampled.tau)
        undefined = ~np.all(np.isfinite(estimate), axis=1)
        computed[missing[undefined]] = np.nan
        unproven = missing[~undefined]
        if unproven.size:
            log.warning("%d of %d (state, input) pairs of %r have no validated enclosure of their successor "
                        "(f not smooth there, or the step too long); they get no transitions",
                        unproven.size, x.shape[0], sampled.system.name)
            computed[unproven] = x[unproven]
            radius[unproven] = np.inf
    extra = np.asarray(margin_fn(sampled, x, u, computed), dtype=float)
    margin = radius + extra
    if covering is not None and covering.cell_enclosure:
        computed, margin = _intersect_cells(sampled, x, inputs, index, covering, computed, margin)
    return computed, margin


def _intersect_cells(sampled, x, inputs, index, covering: Covering, centre, margin):
    """Per pair and dimension, the growth-bound box ``centre -/+ (radius_u + margin)`` cut by an
    enclosure of every successor of the cell ``x -/+ r0`` (grown by the cover's pad), where that is
    tighter; as a centre and a margin over the growth bound's radius. Both boxes are sound, so is
    their intersection. The growth-bound box is rounded outward before it is cut."""
    r0 = np.asarray(covering.r0, dtype=float)
    pad = 0.0 if covering.pad is None else np.asarray(covering.pad, dtype=float)
    lo, hi = sampled.integrator.enclose(sampled.system, x - r0, inputs, sampled.tau, upper=x + r0,
                                        input_index=index)
    radius = covering.radius[index]
    total = np.nextafter(radius + margin, np.inf)   # each sum and difference rounded outward once
    with np.errstate(invalid="ignore"):
        box_lo = np.nextafter(centre - total, -np.inf)
        box_hi = np.nextafter(centre + total, np.inf)
        cell_lo = np.nextafter(lo - pad, -np.inf)
        cell_hi = np.nextafter(hi + pad, np.inf)
        tighter = np.isfinite(cell_lo) & np.isfinite(cell_hi) & ((cell_lo > box_lo) | (cell_hi < box_hi))
        new_lo = np.maximum(box_lo, cell_lo)
        new_hi = np.minimum(box_hi, cell_hi)
    disjoint = tighter & ~(new_lo <= new_hi)
    if disjoint.any():   # both hold the true successors: they cannot miss each other but by a bug
        p, d = np.argwhere(disjoint)[0]
        raise BoundError(
            f"the growth-bound box [{box_lo[p, d]!r}, {box_hi[p, d]!r}] and the cell enclosure [{cell_lo[p, d]!r}, "
            f"{cell_hi[p, d]!r}] of the cell centred at {x[p].tolist()} (input {inputs[index[p]].tolist()}) do not "
            f"meet in coordinate {d}: one of them is unsound (a growth bound given by hand that does not hold?)")
    mid, rad = midpoint_radius(new_lo, new_hi)
    rad = np.nextafter(rad, np.inf)
    centre = np.where(tighter, mid, centre)
    margin = np.where(tighter, rad - radius, margin)
    return centre, margin


def chunk_flows(
    sampled: SampledSystem, grid: Grid, inputs: np.ndarray, multi: np.ndarray, active: np.ndarray,
    margin_fn: IntegrationMargin, covering: Covering | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nominal successors of the (state, input) pairs of a chunk ``(S, M, n)``, no increments, margins.

    Only active states are integrated; the others get NaN (the kernel disables them anyway)."""
    S, M, n = multi.shape[0], inputs.shape[0], grid.ndim
    rows = np.flatnonzero(active)
    x_pairs = np.repeat(grid.points_of_multi(multi[rows]), M, axis=0)
    u_pairs = np.tile(inputs, (rows.size, 1))
    final = np.full((S, M, n), np.nan)
    margin = np.zeros((S, M, n))
    if rows.size:
        computed, pair_margin = successors(sampled, x_pairs, u_pairs, margin_fn, inputs, covering)
        final[rows] = computed.reshape(rows.size, M, n)
        if pair_margin.shape[0] == rows.size * M:
            margin[rows] = pair_margin.reshape(rows.size, M, n)
        else:
            margin[:] = pair_margin.reshape(1, 1, n)
    inc = np.zeros((S, M, 0, 0))
    return final, inc, margin


@dataclass
class ReducedFlows:
    """Flows of a translation-invariant system, one per value of the other coordinates."""

    final: np.ndarray  # (R, M, n)
    inc: np.ndarray  # (R, M, K, n_inv)
    margin: np.ndarray  # (R or 1, M, n)
    x_rep: np.ndarray  # (R, n): the representative states integrated
    index: Rows  # the row of each state: the values of its coordinates that are not invariant
    nonfinite: np.ndarray  # (R, M): a successor or increment that is not finite

    @classmethod
    def compute(cls, sampled, grid, inputs, invariant, margin_fn, covering: Covering | None = None) -> "ReducedFlows":
        n, M = grid.ndim, inputs.shape[0]
        index = Rows.over(grid, [d for d in range(n) if d not in invariant])
        R = index.count
        reduced_multi = index.representatives(0, R, n)
        x = grid.points_of_multi(reduced_multi)
        x_pairs = np.repeat(x, M, axis=0)
        u_pairs = np.tile(inputs, (R, 1))
        if getattr(sampled.integrator, "enclose", None) is not None:
            final, margin = successors(sampled, x_pairs, u_pairs, margin_fn, inputs, covering)
            dims = list(invariant)
            # xi_d = x_d + (xi_d - x_d): the subtraction here and the addition of the cover round once each.
            inc = final[:, dims] - x_pairs[:, dims]
            # The subtraction rounds at most half an ulp where it is not exact (TwoSum error), and
            # the cover's replay x_d + inc is checked for exactness there (kernels.posts).
            back = inc - final[:, dims]
            error = (final[:, dims] - (inc - back)) + (-x_pairs[:, dims] - back)
            margin = np.array(np.broadcast_to(margin, final.shape))
            margin[:, dims] += np.where(error == 0, 0.0, 2.0**-52 * (np.abs(final[:, dims]) + np.abs(x_pairs[:, dims])))
            inc = inc[:, None, :]
        else:
            final, inc = sampled.post_increments(x_pairs, u_pairs)
            margin = np.asarray(margin_fn(sampled, x_pairs, u_pairs, final), dtype=float)
        margin = margin.reshape(R, M, n) if margin.shape[0] == R * M else margin.reshape(1, 1, n).repeat(M, axis=1)
        final = np.ascontiguousarray(final.reshape(R, M, n))
        inc = np.ascontiguousarray(inc.reshape(R, M, inc.shape[1], inc.shape[2]))
        nonfinite = ~np.isfinite(final).all(axis=2) | ~np.isfinite(inc).all(axis=(2, 3))
        return cls(final, inc, np.ascontiguousarray(margin), x, index, nonfinite)

    def rows(self, multi: np.ndarray) -> np.ndarray:
        return self.index.of(multi)
