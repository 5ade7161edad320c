"""Validated integration: an interval box proven to hold ``xi_{x,u}(tau)``, by interval Taylor series.

:class:`Taylor` encloses the solution of ``x' = f(x, u)`` (``u`` held constant) from a point
or a box over ``[0, tau]``, in ``substeps`` steps of length ``h``, each one

1. an *a-priori enclosure*: a box ``B`` with ``X + [0, h] F(B) subset B`` (``F`` an interval
   extension of ``f``), which by Picard-Lindelof holds every solution from the box ``X`` over
   ``[0, h]`` (the enclosure code of the automatic growth bound,
   :func:`symcontrol.kernels.enclosures.enclose_step`); a step without one is halved;
2. the *Taylor step* with Lagrange's remainder, per coordinate:
   ``x(h) = sum_{k<p} x_[k](x0) h^k + x_[p](x(t*)) h^p`` for some ``t*`` in ``[0, h]``, so
   ``x(h) in sum_{k<p} X_[k] h^k + X_[p](B) h^p``, where ``X_[k]`` encloses the ``k``-th Taylor
   coefficient ``x^(k)(0) / k!`` of the solutions from ``X`` and ``X_[p](B)`` that of the
   solutions through any point of ``B`` (Moore 1966; Nedialkov, Jackson and Corliss 1999).
   The coefficients come from ``f``'s traced tape (:mod:`symcontrol.lang.tracing`) by
   Taylor-mode automatic differentiation in outward-rounded interval arithmetic
   (:mod:`symcontrol.kernels.taylor`).

The remainder needs ``f`` to be ``p`` times differentiable on ``B``: where it is not (``abs``
at 0, ``sqrt`` at 0, ``atan2`` on its cut, a pole of ``tan``) the coefficients are not finite
and there is no enclosure. Steps chain boxes directly, without Lohner's QR wrapping control: a
box of width ``w`` grows like ``w e^{||J||_abs h}`` per step even where the dynamics contract. For
the thin boxes of a nominal successor over one sampling period (a few ulps to start with) this
stays far below a cell; over long horizons of strongly contracting or rotating systems
(``x' = -30 x`` over ``tau = 1``) it does not, and the enclosure is sound but wide (more
transitions, never fewer).

Sums and products of points that floating point represents exactly stay points (TwoSum and
TwoProduct errors of 0), so an exact motion (``x + u t`` with dyadic numbers) gets a point
enclosure, and a coordinate that does not move keeps its value bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from symcontrol.core.checks import integer, number
from symcontrol.core.errors import BoundError, InvalidSetError
from symcontrol.lang.interval import IntervalTape
from symcontrol.lang.tracing import Trace, TraceError, TraceNode, group_traces, trace_fix

__all__ = ["Taylor", "NotVerifiable", "taylor_tape", "midpoint_radius"]

#: Multiplies the Lagrange remainder: 1 always, except in the test that breaks it on purpose to
#: show that ``symcontrol certify`` catches an unsound enclosure.
_REMAINDER_SCALE = 1.0


class NotVerifiable(BoundError):
    """``f`` cannot be integrated with a proof (it does not trace, or uses an operation without
    Taylor recurrence)."""


def taylor_tape(t: Trace) -> Trace:
    """``t`` with integer powers written as products and variable powers as ``exp(b log a)``, so
    that every node has a Taylor recurrence; one extra constant slot holds 1.

    Depends only on ``t.structure`` (plus the appended constant), so inputs sharing a structure
    share the rewritten one.
    """
    nodes: list[TraceNode] = []
    where: dict[int, int] = {}
    one_slot = len(t.constants)
    one: list[int] = []

    def add(op: str, args: tuple, arg: int = 0) -> int:
        nodes.append(TraceNode(op, args, arg))
        return len(nodes) - 1

    def const_one() -> int:
        if not one:
            one.append(add("const", (), one_slot))
        return one[0]

    def power(base: int, k: int) -> int:
        if k == 0:
            return const_one()
        result, square = None, base
        while True:
            if k & 1:
                result = square if result is None else add("mul", (result, square))
            k >>= 1
            if not k:
                return result
            square = add("mul", (square, square))

    for i, node in enumerate(t.nodes):
        args = tuple(where[a] for a in node.args)
        if node.op == "powi":
            k = int(node.arg)
            p = power(args[0], abs(k))
            where[i] = add("div", (const_one(), p)) if k < 0 else p
        elif node.op == "pow" and t.nodes[node.args[1]].op != "const":
            log_a = add("log", (args[0],))
            where[i] = add("exp", (add("mul", (args[1], log_a)),))
        else:
            where[i] = add(node.op, args, node.arg)
    return Trace(tuple(nodes), tuple(where[o] for o in t.outputs), np.append(np.asarray(t.constants, float), 1.0))


def midpoint_radius(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(m, r)`` with ``[lo, hi]`` inside ``[m - r, m + r]`` (``r`` rounded up; ``r = 0`` and
    ``m = lo`` for a point)."""
    mid = 0.5 * lo + 0.5 * hi
    rad = np.maximum(hi - mid, mid - lo)
    rad = np.where(rad > 0, np.nextafter(rad, np.inf), 0.0)
    point = lo == hi
    return np.where(point, lo, mid), np.where(point, 0.0, rad)


#: Pairs per block of nearby starts with one input, which share one a-priori enclosure (and one
#: remainder bound) per step: wider blocks cost fewer enclosures and give wider remainders.
BLOCK_PAIRS = 64


def _blocks(rows: np.ndarray, lo: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Pairs binned by input row and by a coarse grid of their starts, about ``size`` per block:
    the pairs in block order, and where each block starts in it (and the end)."""
    P, n = lo.shape
    keys = [rows]
    for d in range(n):
        count = max(1, int(math.ceil((P / size) ** (1.0 / n))))
        span = lo[:, d].max() - lo[:, d].min()
        if count > 1 and span > 0:
            keys.append(np.minimum(((lo[:, d] - lo[:, d].min()) / span * count).astype(np.int64), count - 1))
    order = np.lexsort(keys[::-1])
    stacked = np.stack([k[order] for k in keys], axis=1)
    cuts = np.flatnonzero(np.any(stacked[1:] != stacked[:-1], axis=1)) + 1
    return order, np.concatenate([[0], cuts, [P]]).astype(np.int64)


@dataclass(frozen=True)
class _Group:
    tape: IntervalTape
    constants: np.ndarray  # (inputs of the group, slots)
    members: np.ndarray  # indices into the distinct inputs


@dataclass(frozen=True)
class Taylor:
    """Validated integration by interval Taylor series: an enclosure proven to hold ``xi_{x,u}(tau)``.

    Parameters
    ----------
    order
        ``p``: Taylor terms per step (the remainder is the ``p``-th).
    substeps
        The longest step is ``tau / substeps``, a power of 2 (so that every step length is exact
        in floating point).
    tolerance
        Step control: a step is halved (for the rest of a block's way, 6 times at most) while its
        remainder term exceeds ``tolerance (1 + |x|)``, or while the step has no a-priori
        enclosure. Smaller is tighter and slower, never less sound.

    :meth:`enclose` gives the boxes; :meth:`flow` their midpoints, and the abstraction covers
    each midpoint grown by the box's radius (rounded up) and the growth bound. Pairs without an
    enclosure get no transitions. ``f`` must be a pointwise function that traces
    (:func:`symcontrol.lang.tracing.trace`); anything else is refused with
    :class:`NotVerifiable`, never estimated.

    Examples
    --------
    >>> import math, numpy as np
    >>> from symcontrol.dynamics.system import ControlSystem
    >>> pendulum = ControlSystem(lambda x, u: (x[1], -9.81 * math.sin(x[0]) + u[0]), 2, 1)
    >>> lo, hi = Taylor().enclose(pendulum, np.array([[1.0, 0.0]]), np.array([[0.0]]), 0.5)
    >>> bool(np.all(hi - lo < 1e-6))            # proven: the true successor lies in [lo, hi]
    True
    """

    order: int = 12
    substeps: int = 1
    tolerance: float = 1e-6
    exact = False
    verified = True
    estimated = assumed = None  # proven: see the module docstring
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "order", integer(self.order, "Taylor order", minimum=1))
        substeps = integer(self.substeps, "Taylor substeps", minimum=1)
        if substeps & (substeps - 1):
            raise InvalidSetError(f"Taylor substeps must be a power of 2 (so every step length is exact in "
                                  f"floating point), got {substeps}; use {1 << (substeps - 1).bit_length()}")
        object.__setattr__(self, "substeps", substeps)
        object.__setattr__(self, "tolerance", number(self.tolerance, "Taylor tolerance", positive=True))
        if self.order > 40:
            raise InvalidSetError(f"Taylor order must be at most 40, got {self.order}")

    def __repr__(self) -> str:
        return f"Taylor(order={self.order}, substeps={self.substeps}, tolerance={self.tolerance!r})"

    # -- the integrator protocol ---------------------------------------------------------------

    def flow(self, system, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        """Midpoints of the enclosures (NaN where there is none)."""
        lo, hi = self.enclose(system, x, u, t)
        return midpoint_radius(lo, hi)[0]

    def increments(self, system, x, u, t, dims):
        final = self.flow(system, x, u, t)
        inc = (final[:, list(dims)] - np.asarray(x, dtype=float)[:, list(dims)])[:, None, :]
        return final, inc

    def enclose(self, system, x: np.ndarray, u: np.ndarray, t: float, *, upper: np.ndarray | None = None,
                tube: bool = False, input_index: np.ndarray | None = None):
        """Boxes ``(lo, hi)``, shape ``(P, n)``, holding ``xi_{x_p,u_p}(t)`` for the pairs ``(x_p, u_p)``
        (NaN where no enclosure was found). With ``upper`` the starts are the boxes ``[x_p, upper_p]``.
        With ``tube=True`` also the boxes holding the solutions over all of ``[0, t]``:
        ``(lo, hi, tube_lo, tube_hi)``. With ``input_index`` (``(P,)``), ``u`` holds distinct inputs
        (``(M, m)``) and pair ``p`` has ``u[input_index[p]]`` (no search for the distinct rows)."""
        from symcontrol.kernels.taylor import flows  # lazy: numba compiles on first use
        from symcontrol.kernels.threads import run_split

        start_lo = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=float)))
        start_hi = start_lo if upper is None else np.ascontiguousarray(np.atleast_2d(np.asarray(upper, dtype=float)))
        u = np.atleast_2d(np.asarray(u, dtype=float))
        P, n = start_lo.shape
        if input_index is None and u.shape[0] != P:
            u = np.broadcast_to(u, (P, u.shape[1]))
        t = float(t)
        if not (math.isfinite(t) and t >= 0):
            raise InvalidSetError(f"the integration time must be finite and >= 0, got {t}")
        out = [np.full((P, n), np.nan) for _ in range(4)]
        if P == 0:
            return tuple(out) if tube else tuple(out[:2])
        if input_index is None:
            distinct, which = np.unique(u, axis=0, return_inverse=True)
            which = which.reshape(-1)
        else:
            distinct, which = u, np.asarray(input_index, dtype=np.int64).reshape(-1)
        for group in self._groups(system, distinct):
            position = np.full(distinct.shape[0], -1, dtype=np.int64)
            position[group.members] = np.arange(group.members.size)
            pairs = np.flatnonzero(position[which] >= 0)
            if not pairs.size:
                continue
            rows = position[which[pairs]]
            order, starts = _blocks(rows, start_lo[pairs], BLOCK_PAIRS)
            chosen = pairs[order]
            g = group.tape
            part = [np.empty((chosen.size, n)) for _ in range(4)]
            run_split(flows, starts.size - 1, g.codes, g.first, g.second, g.integer, g.outputs, g.columns,
                      group.constants, np.ascontiguousarray(rows[order]), starts,
                      np.ascontiguousarray(start_lo[chosen]), np.ascontiguousarray(start_hi[chosen]), t, self.order,
                      self.substeps, self.tolerance, float(_REMAINDER_SCALE), bool(tube), *part, min_items=4, balance=4)
            for whole, piece in zip(out, part):
                whole[chosen] = piece
        return tuple(out) if tube else tuple(out[:2])

    def groups(self, system, inputs: np.ndarray) -> list[_Group]:
        """The traced tapes of ``f``, one per structure, with the inputs they serve (``.tape.columns``:
        the coordinates ``f`` reads); :class:`NotVerifiable` when ``f`` does not trace."""
        return self._groups(system, np.unique(np.atleast_2d(np.asarray(inputs, dtype=float)), axis=0))

    def _groups(self, system, inputs: np.ndarray) -> list[_Group]:
        f = getattr(system, "pointwise", None)
        key = (id(f), getattr(system, "state_dim", 0), inputs.shape[1], inputs.tobytes())
        cached = self._cache.get(key)
        if cached is not None and cached[0] is f:
            return cached[1]
        if f is None:
            raise NotVerifiable(
                f"Taylor (validated integration) needs f of {getattr(system, 'name', system)!r} as a pointwise "
                "function f(x, u) that traces; a Vectorized right-hand side cannot be proven. Give f pointwise, "
                "or ask for RK4(10) by name (unverified)")
        try:
            # the slot taylor_tape appends holds 1 in every row
            traced = group_traces(f, system.state_dim, inputs, extra=(1.0,))
        except TraceError as exc:
            advice = (trace_fix(exc)[0] if exc.mistake else "write f as a straight-line program of math functions, "
                      "or ask for RK4(10) by name (unverified)")
            raise NotVerifiable(
                f"Taylor (validated integration) cannot trace f of {system.name!r} at the input u={exc.u.tolist()} "
                f"({exc.reason}); {advice}") from exc
        groups = []
        for g in traced:
            try:
                tape = IntervalTape.from_trace(taylor_tape(g.representative))
            except BoundError as exc:
                raise NotVerifiable(f"Taylor (validated integration) of {system.name!r}: {exc}") from exc
            groups.append(_Group(tape, np.ascontiguousarray(g.constants), g.members))
        if len(self._cache) >= 8:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = (f, groups)  # f kept alive with its key, so its id cannot be reused
        return groups

    def check(self, system, inputs: np.ndarray) -> None:
        """Raise :class:`NotVerifiable` unless ``f`` traces at every input (what :meth:`enclose` needs)."""
        self._groups(system, np.unique(np.atleast_2d(np.asarray(inputs, dtype=float)), axis=0))
