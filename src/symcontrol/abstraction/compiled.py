"""The compiled path of the build: one generated numba kernel per system integrates every pair.

For a pointwise ``f`` integrated by :class:`~symcontrol.dynamics.integrators.RK4` (and for a
:class:`~symcontrol.dynamics.integrators.CompiledFlow`), :mod:`symcontrol.lang.tracing` runs
``f`` once per input with a symbolic state: input-only terms are computed while tracing,
branches on the input resolve, and inputs whose tapes differ only in numbers share one
structure. :mod:`symcontrol.kernels.templates` writes numba source for the structures and
:mod:`symcontrol.kernels.generated` loads it (from numba's disk cache in later processes). The
kernel integrates each active (cell, input) pair, adds the growth bound and the integration
margin, and writes the post box; avoided cells are never integrated. An ``f`` that branches
on the state cannot be traced and is compiled as written.
"""

from __future__ import annotations

import logging

import numpy as np

from symcontrol.abstraction.constructions import Covering
from symcontrol.core.errors import ArgumentTypeError, BoundError, InvalidSetError
from symcontrol.dynamics.integrators import RK4, CompiledFlow
from symcontrol.dynamics.margins import AbsoluteMargin, IntegrationMargin, NoMargin, StepDoublingMargin
from symcontrol.dynamics.system import SampledSystem
from symcontrol.lang.tracing import TraceError, group_traces

__all__ = ["CompiledDynamics", "trace_inputs"]

log = logging.getLogger(__name__)


class CompiledDynamics:
    """The generated kernel of a pointwise ``f`` (or compiled flow) and the arrays it reads."""

    def __init__(self, kind, module, groups, constants, h, substeps, margin_mode, margin_value, safety):
        self.kind = kind
        self.module = module
        self.groups = groups
        self.constants = constants
        self.h = h
        self.substeps = substeps
        self.margin_mode = margin_mode
        self.margin_value = margin_value
        self.safety = safety

    @classmethod
    def prepare(cls, sampled: SampledSystem, inputs: np.ndarray, covering: Covering,
                margin: IntegrationMargin) -> "CompiledDynamics | None":
        system, integ = sampled.system, sampled.integrator
        n = system.state_dim
        if isinstance(integ, CompiledFlow):
            kind, objects, traces = "flow", {"flow": _jit(integ.post)}, None
            h, substeps = sampled.tau, 1
        elif isinstance(integ, RK4) and system.pointwise is not None and not system.translation_invariant:
            h, substeps = sampled.tau / integ.substeps, integ.substeps
            traces = trace_inputs(system, inputs)
            if traces is None:
                kind, objects = "direct", {"f": _jit(system.pointwise)}
            else:
                kind, objects = "traced", {}
        else:
            return None
        if kind == "flow" and isinstance(margin, StepDoublingMargin):
            raise BoundError(f"StepDoublingMargin needs an RK4 integrator, got {integ!r}")
        modes = _margin_mode(margin, n)
        if modes is None:   # a user's own margin function: the numpy path calls it
            return None
        margin_mode, margin_value, safety = modes
        pointwise_radius = covering.radius is None and covering.radii.pointwise is not None
        if pointwise_radius:
            objects["radius"] = _jit(covering.radii.pointwise)
        from symcontrol.kernels.generated import load_module  # lazy: numba loads with the first build
        from symcontrol.kernels.templates import module_source

        if kind == "traced":
            representatives, groups, constants = traces
        else:
            representatives, groups = None, np.zeros(inputs.shape[0], dtype=np.int64)
            constants = np.zeros((inputs.shape[0], 1))
        module = load_module(module_source(n, kind, representatives, pointwise_radius), objects)
        return cls(kind, module, groups, constants, h, substeps, margin_mode, margin_value, safety)

    def run(self, plan, multi, active, out, stats) -> np.ndarray:
        """Post boxes of the chunk into ``out`` and ``stats``, for the states ``multi`` of ``plan`` (a
        :class:`~symcontrol.abstraction.plan.BuildPlan`); returns the non-finite pairs per state."""
        cov = plan.covering
        n = plan.grid.ndim
        if cov.radius is not None:
            radius, rows = cov.radius[None], 0
        elif cov.radii.per_chunk is not None:
            radius = cov.radii.per_chunk(plan.grid.points_of_multi(multi)) + cov.pad
            radius, rows = np.ascontiguousarray(radius.reshape(multi.shape[0], -1, n)), 1
        else:
            radius, rows = np.zeros((1, 1, n)), 0
        from numba.core.errors import NumbaError  # lazy: numba

        bad_radius = np.zeros(multi.shape[0], dtype=np.uint8)
        # Per state: pairs whose successor is not finite and the first such input; that pair's successor.
        nonfinite = np.zeros((multi.shape[0], 2), dtype=np.int64)
        nonfinite_xi = np.zeros((multi.shape[0], n))
        pad = np.zeros(n) if cov.pad is None else np.ascontiguousarray(cov.pad, dtype=float)
        try:
            self._posts(plan, multi, active, out, stats, radius, rows, pad, bad_radius, nonfinite, nonfinite_xi)
        except NumbaError as exc:
            raise ArgumentTypeError(
                f"numba cannot compile the user function(s) of {plan.sampled.system.name!r} ({self.kind} path): "
                f"{str(exc).splitlines()[0]}. Write f (and a pointwise growth bound) with math and numpy "
                "functions only, or give the system as Vectorized(rhs)"
            ) from exc
        if bad_radius.any():
            p = int(np.flatnonzero(bad_radius)[0])
            centre = plan.grid.points_of_multi(multi[p])
            raise BoundError(
                f"the pointwise growth bound returned a negative or NaN radius at the cell centred at "
                f"{centre.tolist()}: a growth bound must be a radius >= 0"
            )
        counts = nonfinite[:, 0]
        if plan.nonfinite == "error" and counts.any():
            p = int(np.flatnonzero(counts)[0])
            plan.nonfinite_found(multi[p], int(nonfinite[p, 1]), nonfinite_xi[p], int(counts.sum()),
                                 multi.shape[0] * plan.inputs.shape[0])
        return counts

    def _posts(self, plan, multi, active, out, stats, radius, rows, pad, bad_radius, nonfinite,
               nonfinite_xi) -> None:
        from symcontrol.kernels.threads import run_split  # lazy: numba

        cov = plan.covering
        run_split(
            self.module.posts, multi.shape[0],
            multi, active, self.groups, self.constants, plan.inputs, plan.first, plan.eta, plan.shape,
            plan.period, plan.sampled.tau, self.h, self.substeps, self.margin_mode, self.margin_value, self.safety,
            radius, rows, cov.r0, pad, cov.rule, cov.z, plan.domain_sat, plan.domain_sat_strides, out, stats,
            bad_radius, nonfinite, nonfinite_xi, min_items=64, balance=8,
        )


def _jit(func):
    from numba import njit  # lazy: numba

    return func if hasattr(func, "py_func") else njit(func)


def trace_inputs(system, inputs: np.ndarray):
    """Trace ``f`` once per input: representatives per structure, each input's group and constants;
    ``None`` when ``f`` cannot be traced (it is then compiled as written)."""
    try:
        traced = group_traces(system.pointwise, system.state_dim, inputs)
    except TraceError as exc:
        log.info("f of %r is compiled as written (%s)", system.name, exc)
        return None
    groups = np.empty(inputs.shape[0], dtype=np.int64)
    width = max(g.constants.shape[1] for g in traced)
    constants = np.zeros((inputs.shape[0], width))
    for number, g in enumerate(traced):
        groups[g.members] = number
        constants[g.members, : g.constants.shape[1]] = g.constants
    return [g.representative for g in traced], groups, constants


def _margin_mode(margin: IntegrationMargin, n: int) -> tuple[int, np.ndarray, float] | None:
    """The compiled kernel's margin: 0 none, 1 fixed, 2 step doubling; ``None`` for any other margin."""
    if isinstance(margin, NoMargin):
        return 0, np.zeros(n), 0.0
    if isinstance(margin, AbsoluteMargin):
        value = np.broadcast_to(np.asarray(margin.value, dtype=float), (n,)).copy()
        if np.any(value < 0) or not np.all(np.isfinite(value)):
            raise InvalidSetError(f"an integration margin must be finite and >= 0, got {margin.value}")
        return 1, value, 0.0
    if isinstance(margin, StepDoublingMargin):
        return 2, np.zeros(n), float(margin.safety)
    return None
