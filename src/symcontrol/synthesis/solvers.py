"""The fixed-point solvers behind :func:`symcontrol.synthesize`, and which one a solve gets.

:class:`~symcontrol.synthesis.frontier.FrontierSolver` re-tests, per iteration, the states whose
boxes can reach a changed cell; :class:`~symcontrol.synthesis.counters.CounterSolver` keeps
per-pair counters of unwon successors and touches each transition at most once;
:class:`~symcontrol.synthesis.auto.AutoSolver` starts with the frontier and hands over to
counters when they are estimated cheaper (see :class:`~symcontrol.synthesis.kernel.SynthesisKernel`).
A new solver is one class (the two primitives ``attractor`` and ``invariant``) and one entry of
:data:`SOLVERS`.
"""

from __future__ import annotations

import numpy as np

from symcontrol.core.checks import member
from symcontrol.core.errors import ArgumentTypeError
from symcontrol.core.progress import Progress
from symcontrol.synthesis.auto import AutoSolver
from symcontrol.synthesis.counters import CounterSolver
from symcontrol.synthesis.frontier import FrontierSolver
from symcontrol.synthesis.kernel import SynthesisKernel

__all__ = ["SOLVERS", "make_solver", "as_kernel"]

#: The solver of each kernel.
SOLVERS = {SynthesisKernel.FRONTIER: FrontierSolver, SynthesisKernel.COUNTERS: CounterSolver,
           SynthesisKernel.AUTO: AutoSolver}


def as_kernel(value: SynthesisKernel | str) -> SynthesisKernel:
    """A :class:`SynthesisKernel` from itself or its name; a clear error otherwise."""
    return member(SynthesisKernel, value, ArgumentTypeError, "solver must be a SynthesisKernel ({names}), got {value}")


def make_solver(model, kernel: SynthesisKernel, controllable: np.ndarray, progress: Progress | None) -> FrontierSolver:
    """The solver for ``kernel`` on ``model``, given where the model keeps its post boxes.

    Boxes on disk are read a chunk at a time by the frontier kernel and boxes on a cluster's
    workers are tested there; the counters visit predecessors all over the model, so ``AUTO``
    stays with the frontier for both, and ``COUNTERS``, asked for, maps boxes on disk whole and
    refuses boxes it cannot reach.
    """
    storage = model.post_storage
    if kernel == SynthesisKernel.COUNTERS and storage == "workers":
        raise ArgumentTypeError("solver='counters' needs all post boxes in one process; a model that keeps them on "
                                "its workers is solved by the frontier kernel in rounds (solver='auto' or "
                                "'frontier'), or gather() it first")
    if kernel == SynthesisKernel.AUTO and storage != "memory":
        kernel = SynthesisKernel.FRONTIER
    return SOLVERS[kernel](model, progress, controllable)
