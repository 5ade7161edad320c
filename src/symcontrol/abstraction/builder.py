"""Building a :class:`~symcontrol.abstraction.model.SymbolicModel`: from a system and a construction to post boxes.

The builder needs the user's callables (the system, the growth bound); the model it
returns holds none of them. It orchestrates four parts, each in its own module:

* the *plan* (:mod:`symcontrol.abstraction.plan`): the checks, the construction's covering
  rule and margin, and the per-chunk work, a pure function of the chunk's bounds;
* the path of the nominal successors ``xi_{x,u}(tau)``: one generated numba kernel for a
  pointwise ``f`` with RK4 or a compiled flow (:mod:`symcontrol.abstraction.compiled`), or
  numpy flows for a vectorized ``f``, a closed form or ``solve_ivp``
  (:mod:`symcontrol.abstraction.flows`) -- the same bits for the same arithmetic;
* the *sizing* (:mod:`symcontrol.abstraction.sizing`): the memory and disk the model will
  take, refused before anything is allocated when it does not fit;
* the *executor* (:mod:`symcontrol.abstraction.executors`): who computes the chunks and where
  the post boxes end up.
"""

from __future__ import annotations

import logging

import numpy as np

from symcontrol.abstraction.constructions import Construction
from symcontrol.abstraction.executors import as_executor
from symcontrol.abstraction.plan import BuildPlan, BuildRecipe
from symcontrol.core.checks import NonFinite, check_nonfinite
from symcontrol.core.progress import Progress
from symcontrol.core.version import __version__
from symcontrol.dynamics.system import SampledSystem
from symcontrol.space.grid import Grid

__all__ = ["build_symbolic_model"]

log = logging.getLogger(__name__)


def build_symbolic_model(
    sampled: SampledSystem,
    grid: Grid,
    inputs: np.ndarray,
    construction: Construction,
    *,
    model_class: type,
    avoid_mask: np.ndarray | None = None,
    progress: Progress | None = None,
    chunk_pairs: int = 1 << 20,
    nonfinite: NonFinite = "error",
    storage=None,
    executor=None,
):
    """Compute a model chunk by chunk (what :meth:`SymbolicModel.build
    <symcontrol.abstraction.model.SymbolicModel.build>` calls).

    Parameters
    ----------
    sampled
        ``S_tau``: the system, the sampling time and the integrator of the nominal
        successors ``xi_{x,u}(tau)``.
    grid, inputs
        Abstract states and inputs.
    construction
        :class:`~symcontrol.abstraction.constructions.PaperConstruction`,
        :class:`~symcontrol.abstraction.constructions.GrowthBoundConstruction` or one of your own.
    model_class
        The class of the model made (:class:`~symcontrol.abstraction.model.SymbolicModel` or a subclass).
    avoid_mask
        Boolean array over the grid: states given no outgoing transitions (never integrated).
    progress
        Called as ``progress("abstraction", done, total)`` after each chunk.
    chunk_pairs
        Approximate number of (state, input) pairs per chunk.
    nonfinite
        ``"error"`` (the default): a pair whose nominal successor ``xi_{x,u}(tau)`` is not
        finite raises :class:`~symcontrol.core.errors.DynamicsError` naming the state and the
        input. ``"unsafe"``: such pairs are disabled (no transitions, so no controller
        uses them) and counted in ``model.parameters["n_nonfinite_pairs"]``.
    storage
        Where the post boxes go: ``None`` (memory if the model fits the memory budget, else a
        temporary file), ``"memory"`` or a directory (see :mod:`symcontrol.abstraction.poststore`).
    executor
        ``None`` (this process), any ``concurrent.futures``-style executor (its workers compute
        the chunks, stored here), or a :class:`~symcontrol.abstraction.executors.ModelExecutor`
        such as :class:`symcontrol.scale.DaskExecutor` (the chunks stay on a cluster's workers).
    """
    nonfinite = check_nonfinite(nonfinite)
    runner = as_executor(executor)
    placement = runner.place(grid, np.atleast_2d(inputs).shape[0], storage, chunk_pairs)
    plan = BuildPlan.prepare(sampled, grid, inputs, construction, avoid_mask, nonfinite=nonfinite)
    recipe = BuildRecipe(sampled, grid, plan.inputs, construction, avoid_mask, nonfinite)
    parameters = construction.parameters()
    parameters["nonfinite"] = nonfinite
    fields = dict(tau=sampled.tau, measurement_error=construction.measurement(grid.eta),
                  construction=construction.name, parameters=parameters,
                  provenance=_provenance(sampled, construction, plan.path))
    model = runner.build(plan, recipe, placement, progress=progress, model_class=model_class, fields=fields)
    if model.parameters.get("n_nonfinite_pairs"):
        log.warning("%d (state, input) pairs of %r have a successor that is not finite; they are disabled "
                    "(nonfinite='unsafe')", model.parameters["n_nonfinite_pairs"], sampled.system.name)
    return model


def _provenance(sampled: SampledSystem, construction: Construction, path: str) -> dict:
    """Where the model came from, and whether it is proven: ``verified`` is true when no ingredient
    is an estimate (``unverified`` lists those); ``assumed`` lists what the user claims and
    symcontrol takes as given, beyond the model ``f`` itself (docs/guarantees.md)."""
    rigour = getattr(construction, "rigour", None)
    estimated, assumed = rigour(sampled) if rigour is not None else (
        [f"the construction {construction.name!r} (it does not say what it proves)"], [])
    return {
        "symcontrol": __version__,
        "system": sampled.system.name,
        "integrator": repr(sampled.integrator),
        "construction": construction.name,
        "build_path": path,
        "verified": not estimated,
        "unverified": estimated,
        "assumed": assumed,
    }
