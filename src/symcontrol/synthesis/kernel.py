"""Which kernel evaluates the fixed points: the user's choice (``synthesize(..., solver=...)``)."""

from __future__ import annotations

import enum

__all__ = ["SynthesisKernel"]


class SynthesisKernel(str, enum.Enum):
    """How :func:`synthesize` evaluates the fixed points (same results, different cost).

    ``FRONTIER``
        Each iteration re-tests the states whose boxes can reach a changed cell,
        with summed-area-table box tests: cost per iteration ~ candidates x inputs,
        whatever the box size.
    ``COUNTERS``
        Predecessor counters: each transition is touched at most once, whatever
        the number of iterations; predecessors come from a CSR table when it fits
        :data:`CSR_BUDGET_BYTES` and is estimated cheaper, else from scanning the
        reach window of each cell.
    ``AUTO``
        ``FRONTIER``, handing over to ``COUNTERS`` once it has spent at least their
        setup and twice their estimated work per state decided (so wide boxes and
        small reach windows stay with the frontier; narrow boxes with a wide
        reach window and many iterations go to counters).
        ``statistics["synthesis_kernel"]`` is the kernel that finished,
        ``statistics["frontier_iterations"]`` the iteration of the hand-over
        (``None`` if none).
    """

    AUTO = "auto"
    FRONTIER = "frontier"
    COUNTERS = "counters"
