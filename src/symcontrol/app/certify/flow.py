"""Validated solutions of ``x' = f(x, u)`` by interval Taylor series: the certificate's own integrator.

:func:`enclose_flow` takes starting boxes (usually points) and returns, per start, a box proven to hold
``xi_{x,u}(tau)`` for every ``x`` in it. The method is the classical direct interval Taylor method
(R. E. Moore, *Interval Analysis*, 1966; N. S. Nedialkov, K. R. Jackson and G. F. Corliss,
Appl. Math. Comput. 105, 1999, Sec. 3-4), step by step over ``[0, tau]``:

1. **A-priori enclosure.** With ``X`` the hull of the starting boxes of the step and ``h`` its length,
   a box ``B`` with ``X + [0, h] f(B) ⊆ B`` holds every solution starting in ``X`` over ``[0, h]``
   (Picard-Lindelöf: the operator maps the continuous functions into ``B`` to themselves). ``B`` is
   found by iterating that operator with epsilon-inflation; a step where none is found is halved.
2. **Taylor step.** By Taylor's theorem with the Lagrange remainder, per coordinate,
   ``x(h) = sum_{k<q} x_k(x(0)) h^k + x_q(x(s)) h^q`` for some ``s`` in ``[0, h]``, with ``x_k`` the
   ``k``-th Taylor coefficient of the solution through a point. ``x(s)`` lies in ``B``, so
   ``x(h) ∈ sum_{k<q} x_k(X) h^k + x_q(B) h^q`` (:meth:`~symcontrol.app.certify.series.TracedField.solution`
   on the box ``X`` of one start and on ``B``), intersected with ``B``.

Steps start at ``tau / steps``; a step whose remainder is wider than :data:`REMAINDER_WIDTH` (relative)
is halved too, a few times, so that the enclosures stay far narrower than any cell. Every step
length is ``tau / 2^e``, exact, so the steps sum to ``tau`` exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

from mpmath import libmp

from symcontrol.app.certify.intervals import IV, Undefined, horner, hull, interval, magnitude, subset, width
from symcontrol.app.certify.series import TracedField

__all__ = ["ORDER", "STEPS", "NoEnclosure", "FlowEnclosure", "enclose_flow"]

#: Taylor order ``q`` of a step (the remainder is the ``q``-th coefficient over the a-priori box).
ORDER = 14
#: Steps of ``[0, tau]`` to start with.
STEPS = 8
#: Halvings of a step at most (for the a-priori enclosure), beyond the first ``tau / STEPS``.
HALVINGS = 14
#: Halvings at most to make a remainder narrower than :data:`REMAINDER_WIDTH`.
TIGHTENINGS = 6
#: Width a step's remainder should stay under, relative to ``1 + |B|``: far below any margin a model's
#: cover keeps (:func:`symcontrol.app.certify.check_pair` retries a failed pair far tighter).
REMAINDER_WIDTH = 1e-18
#: Iterations of the Picard operator with inflation before the step is halved.
INFLATIONS = 12
#: Inflation of a candidate box: this much of its width, plus an absolute sliver relative to ``1 + |B|``.
INFLATE_RELATIVE = 0.125
INFLATE_ABSOLUTE = 1e-45


class NoEnclosure(ArithmeticError):
    """No validated enclosure was found (``f`` undefined or unbounded along the way, or the steps became
    too short): the pair is undecided, neither certified nor refuted."""


@dataclass(frozen=True)
class FlowEnclosure:
    """Boxes holding ``xi_{x,u}(tau)``, one list of intervals per start, and the steps they took."""

    boxes: list[list]
    steps: int
    shortest_step: float


def _inflate(box):
    grow = IV.mpf(width(box)) * INFLATE_RELATIVE + INFLATE_ABSOLUTE * (1 + magnitude(box))
    return box + IV.mpf([-1, 1]) * grow


def _a_priori(field: TracedField, x: list, h) -> list | None:
    """A box ``B`` with ``x + [0, h] f(B) ⊆ B``, or ``None``."""
    span = IV.make_mpf((IV.zero._mpi_[0], h._mpi_[1]))
    try:
        candidate = [xd + span * fd for xd, fd in zip(x, field.evaluate(x))]
        for _ in range(INFLATIONS):
            trial = [_inflate(b) for b in candidate]
            image = [xd + span * fd for xd, fd in zip(x, field.evaluate(trial))]
            if all(subset(i, t) for i, t in zip(image, trial)):
                return image
            candidate = image
    except Undefined:
        return None
    return None


def _intersect(a, b):
    """``a ∩ b`` for two boxes that both hold the solution (so they meet)."""
    lo = a._mpi_[0] if libmp.mpf_ge(a._mpi_[0], b._mpi_[0]) else b._mpi_[0]
    hi = a._mpi_[1] if libmp.mpf_le(a._mpi_[1], b._mpi_[1]) else b._mpi_[1]
    if libmp.mpf_gt(lo, hi):
        raise NoEnclosure("two enclosures of one solution do not meet (an inconsistency of the arithmetic)")
    return IV.make_mpf((lo, hi))


def enclose_flow(field: TracedField, starts: list[list], tau: float, *, order: int = ORDER, steps: int = STEPS,
                 remainder_width: float = REMAINDER_WIDTH, tightenings: int = TIGHTENINGS) -> FlowEnclosure:
    """Boxes holding ``xi_{x,u}(tau)`` for every ``x`` in each start (a list of intervals, or numbers).

    ``remainder_width`` and ``tightenings``: a step whose remainder is wider than ``remainder_width``
    (relative to ``1 + |B|``) is halved, up to ``tightenings`` times; a narrower target costs steps.

    Raises
    ------
    NoEnclosure
        When a step finds no a-priori enclosure after :data:`HALVINGS` halvings, or ``f`` or one of
        its Taylor coefficients is undefined at a start.
    """
    boxes = [[interval(v) for v in start] for start in starts]
    tau_iv = interval(float(tau))
    pending = [0] * steps                      # halvings of each step still to take, in order
    base = steps
    taken, shortest = 0, float("inf")
    while pending:
        halvings = pending.pop(0)
        h = tau_iv / (base << halvings)        # exact: a power of 2
        box = boxes[0]
        for other in boxes[1:]:
            box = [hull(a, b) for a, b in zip(box, other)]
        apriori = _a_priori(field, box, h)
        remainder = None
        if apriori is not None:
            try:
                top = [c[order] for c in field.solution(apriori, order)]
                remainder = [r * h ** order for r in top]
            except Undefined:
                remainder = None
        too_wide = remainder is not None and halvings < tightenings and any(
            width(r) > remainder_width * (1 + magnitude(b)) for r, b in zip(remainder, apriori))
        if remainder is None or too_wide:
            if halvings >= HALVINGS:
                raise NoEnclosure(f"no a-priori enclosure of the solutions over a step of tau / {base << halvings} "
                                  f"(f or its derivatives undefined or unbounded near them)")
            pending[:0] = [halvings + 1, halvings + 1]
            continue
        try:
            boxes = [[_intersect(horner(c[:order], h) + r, b)
                      for c, r, b in zip(field.solution(start, order - 1), remainder, apriori)] for start in boxes]
        except Undefined as error:
            raise NoEnclosure(f"f is not smooth along a solution: {error}") from None
        taken += 1
        shortest = min(shortest, float(tau) / (base << halvings))
    return FlowEnclosure(boxes, taken, shortest)
