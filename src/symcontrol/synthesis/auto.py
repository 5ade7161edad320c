"""``AUTO``: the frontier solver, handing over to counters when they look clearly cheaper for the rest."""

from __future__ import annotations

import logging
import math

import numpy as np

from symcontrol.core.progress import Progress
from symcontrol.kernels.threads import n_threads
from symcontrol.synthesis.counters import CounterSolver
from symcontrol.synthesis.frontier import FrontierSolver
from symcontrol.synthesis.kernel import SynthesisKernel

__all__ = ["AutoSolver"]

log = logging.getLogger(__name__)


class AutoSolver(CounterSolver):
    """:data:`SynthesisKernel.AUTO`: the frontier solver, handing over to counters when they
    look clearly cheaper for the rest.

    The frontier's cost depends on the number of iterations and on how far the
    model's reach window dilates each frontier, neither known up front; so it is
    measured as it goes: the work per state decided so far, against what counters
    would spend per state (:meth:`~symcontrol.synthesis.counters.CounterSolver.estimate`). It hands over only once
    it has spent at least the counters' setup (a ski-rental rule: a model where
    the frontier finishes cheaply never pays for counting or a CSR table).
    """

    def __init__(self, model, progress: Progress | None, controllable: np.ndarray) -> None:
        super().__init__(model, progress, controllable)
        self.handed_over_at: int | None = None

    @property
    def kernel(self) -> SynthesisKernel:
        return SynthesisKernel.FRONTIER if self.handed_over_at is None else SynthesisKernel.COUNTERS

    def statistics(self) -> dict:
        return {**super().statistics(), "frontier_iterations": self.handed_over_at}

    def _hand_over(self, n_live: int, n_decided: int, spent: int) -> bool:
        if self.handed_over_at is None:
            predecessors, setup, per_state = self.estimate(n_live)
            # The frontier's kernels run on all threads, the counters' queue on one.
            spent /= math.sqrt(n_threads())
            if self.work < setup or spent < HAND_OVER_MARGIN * per_state * n_decided:
                return False
            self.predecessors = predecessors
            self.handed_over_at = self.iterations
            log.debug("synthesis hands over to counters (%s) after %d iterations", predecessors.value,
                      self.iterations)
        return True

    def attractor(self, *args) -> int:
        if self.handed_over_at is None:
            return FrontierSolver.attractor(self, *args)
        return super().attractor(*args)

    def invariant(self, *args) -> None:
        if self.handed_over_at is None:
            return FrontierSolver.invariant(self, *args)
        return super().invariant(*args)


#: How much more work per decided state the frontier must spend before AUTO hands over.
HAND_OVER_MARGIN = 2.0
