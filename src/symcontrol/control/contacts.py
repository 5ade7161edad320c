"""Contacts between sampling instants: where a simulated path is inside an obstacle.

The symbolic model speaks of sampling instants only; between them the real path may still
clip an obstacle's corner. :func:`find_contacts` looks: per period and box it samples the
signed distance to the box along the real path (:class:`Segment`: the closed form, or
``solve_ivp``'s dense output) and finds entries and exits by root finding. It checks one run,
it is not a guarantee.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from symcontrol.core.errors import BoundError, InvalidSetError
from symcontrol.dynamics.integrators import Integrator, SolveIVP
from symcontrol.dynamics.system import ControlSystem
from symcontrol.space.sets import Box, SetLike, as_region

__all__ = ["CONTACT_SAMPLES", "Contact", "Segment", "find_contacts"]

#: Points per sampling period at which :func:`find_contacts` samples the path before root finding.
CONTACT_SAMPLES = 32


@dataclass(frozen=True)
class Contact:
    """A time interval in which the real path lies in one obstacle box (closed box: touching counts).

    Attributes
    ----------
    box
        The obstacle box.
    entry_time, exit_time
        Start and end of the interval, in the trajectory's time (seconds from ``x0``).
    depth
        Largest distance (infinity norm) from the path to the box's boundary in the interval:
        how far inside the obstacle the path went (0 when it only touches a face).
    deepest_time, deepest_state
        Where that depth is reached.
    """

    box: Box
    entry_time: float
    exit_time: float
    depth: float
    deepest_time: float
    deepest_state: np.ndarray


def find_contacts(trajectory, obstacles: SetLike, samples: int = CONTACT_SAMPLES) -> list[Contact]:
    """Every interval in which ``trajectory``'s real path lies in an obstacle, also between sampling instants.

    Event detection on the obstacle faces: per period and box, the signed distance
    ``g(t) = max_d max(lo_d - x_d(t), x_d(t) - hi_d)`` (negative inside) is sampled at
    ``samples + 1`` points; where a sample is inside, the entry and exit are found by
    ``brentq`` between samples; between two outside samples that the path could
    bridge into the box (their distances add up to less than twice the largest step
    between samples), ``g`` is minimized (bounded Brent) and a minimum ``<= 0`` is
    bracketed the same way. Contacts that continue across an instant are merged.

    This checks one simulated run; it is not a guarantee (the abstraction guarantees
    the sampling instants only), and a dip into a box shorter than the sample spacing
    with no sign of it at the samples could still be missed, as can the crossing of a
    wall thinner than about 2e-9 (its depth, the half-width, is below the root
    finder's resolution).
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise InvalidSetError(f"samples must be an integer >= 2, got {samples!r}")
    union = as_region(obstacles).as_boxes()
    if union is None:
        raise InvalidSetError(f"contacts are found on the faces of boxes; the obstacles {obstacles!r} are not given "
                              "as boxes (a Box or a union of them)")
    boxes = list(union)
    n = trajectory.states.shape[1]
    lower, upper = (np.stack(b) for b in zip(*(box.bounds_in(n) for box in boxes)))
    if trajectory.n_steps == 0:  # the run is the one instant x0: a contact there is a contact
        x0 = trajectory.states[0]
        depth = np.minimum(x0 - lower, upper - x0).min(axis=1)
        return [Contact(boxes[b], 0.0, 0.0, float(depth[b]), 0.0, x0.copy()) for b in np.flatnonzero(depth >= 0)]
    trajectory._need_segments("contacts")
    found: list[tuple[int, float, float, float, float]] = []
    paths = _sampled_paths(trajectory.segments, trajectory.tau, int(samples))
    for k, segment in enumerate(trajectory.segments):
        for b, entry, exit_, depth, deepest in _period_contacts(segment, trajectory.tau, lower, upper, int(samples),
                                                                None if paths is None else paths[k]):
            t0 = k * trajectory.tau
            found.append((b, t0 + entry, t0 + exit_, depth, t0 + deepest))
    merged: list[list] = []
    for item in sorted(found):
        last = merged[-1] if merged else None
        if last is not None and last[0] == item[0] and item[1] <= last[2] + 1e-9 * trajectory.tau:
            last[2] = max(last[2], item[2])
            if item[3] > last[3]:
                last[3], last[4] = item[3], item[4]
        else:
            merged.append(list(item))
    merged.sort(key=lambda c: c[1])
    return [Contact(boxes[b], float(entry), float(exit_), float(depth), float(deepest),
                    trajectory.states_at([deepest])[0]) for b, entry, exit_, depth, deepest in merged]


class Segment:
    """The real path over one sampling period from ``x`` under the held input ``u``.

    ``solve_ivp`` is run once with dense output (its interpolant has the solver's
    accuracy); a closed form or another integrator is evaluated at each offset.
    """

    __slots__ = ("system", "integ", "x", "u", "end", "_dense")

    def __init__(self, system: ControlSystem, integ: Integrator, x: np.ndarray, u: np.ndarray, tau: float) -> None:
        self.system, self.integ = system, integ
        self.x, self.u = x, u                # the run's own arrays, never written to afterwards
        self._dense = None
        if isinstance(integ, SolveIVP):
            from scipy.integrate import solve_ivp  # lazy: scipy loads only for dense paths

            def rhs(_t, y):
                return np.asarray(system.rhs(y[None, :], self.u[None, :]), dtype=float)[0]

            sol = solve_ivp(rhs, (0.0, tau), self.x, method=integ.method, rtol=integ.rtol, atol=integ.atol,
                            dense_output=True)
            if not sol.success:
                raise BoundError(f"solve_ivp failed on {system.name!r} from {self.x.tolist()}: {sol.message}")
            self._dense = sol.sol
            self.end = sol.y[:, -1].copy()
        else:
            self.end = np.asarray(integ.flow(system, self.x[None, :], self.u[None, :], float(tau)), dtype=float)[0]

    @classmethod
    def many(cls, system: ControlSystem, integ: Integrator, x: np.ndarray, u: np.ndarray,
             tau: float) -> list["Segment"]:
        """The paths of many rows ``x[i]`` under ``u[i]`` at once: one evaluation of the integrator's flow
        for all rows, or one ``solve_ivp`` call on the stacked states whose steps are accepted only
        where every row's own error norm accepts them (:func:`_stacked_method`): each step passes
        the test each row would pass alone, at the step sizes its stack-mates allow, so a row's
        error is of the tolerances' order as alone (not the same number: the steps differ). Methods
        other than RK45, RK23 and DOP853 solve each row alone."""
        rows, n = x.shape
        if not isinstance(integ, SolveIVP):
            ends = np.asarray(integ.flow(system, x, u, float(tau)), dtype=float).reshape(rows, n)
            return [cls._made(system, integ, x[i], u[i], ends[i].copy(), None) for i in range(rows)]
        if rows == 1 or integ.method not in _STACKABLE:
            return [cls(system, integ, x[i], u[i], tau) for i in range(rows)]
        from scipy.integrate import solve_ivp  # lazy: scipy loads only for dense paths

        def rhs(_t, y):
            return np.asarray(system.rhs(y.reshape(rows, n), u), dtype=float).reshape(-1)

        sol = solve_ivp(rhs, (0.0, tau), x.reshape(-1), method=_stacked_method(integ.method, rows, n),
                        rtol=integ.rtol, atol=integ.atol, dense_output=True)
        if not sol.success:
            raise BoundError(f"solve_ivp failed on {system.name!r} from {rows} states: {sol.message}")
        ends = sol.y[:, -1].reshape(rows, n)
        stack = _Stack(sol.sol)
        return [cls._made(system, integ, x[i], u[i], ends[i].copy(), _Rows(stack, slice(i * n, (i + 1) * n)))
                for i in range(rows)]

    @classmethod
    def _made(cls, system, integ, x, u, end, dense) -> "Segment":
        segment = cls.__new__(cls)
        segment.system, segment.integ, segment.x, segment.u, segment.end, segment._dense = \
            system, integ, x, u, end, dense
        return segment

    def __call__(self, offsets: np.ndarray) -> np.ndarray:
        s = np.atleast_1d(np.asarray(offsets, dtype=float))
        if self._dense is not None:
            return np.asarray(self._dense(s), dtype=float).T.reshape(s.size, -1)
        if s.size == 0:
            return np.empty((0, self.x.size))
        return np.concatenate([
            self.integ.flow(self.system, self.x[None, :], self.u[None, :], float(t)) for t in s
        ]).reshape(s.size, -1)


def _signed_distance(states: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``(n_boxes, n_points)``: infinity-norm signed distance to each closed box (<= 0 inside)."""
    below = lower[:, None, :] - states[None, :, :]
    above = states[None, :, :] - upper[:, None, :]
    return np.maximum(below, above).max(axis=2)


#: solve_ivp's explicit Runge-Kutta methods, whose error norms :func:`_stacked_method` takes row by row.
_STACKABLE = ("RK45", "RK23", "DOP853")


@functools.lru_cache(maxsize=64)
def _stacked_method(method: str, rows: int, n: int) -> type:
    """``method`` for ``rows`` systems of ``n`` states stacked into one: its error norm is the largest of
    the rows' own norms (scipy's, row by row), so a step is accepted only where it would be accepted
    for every row alone. The plain norm over the stack would let the rows share their error: a root
    mean square over ``rows n`` components, and for DOP853 a ratio of two estimates that another
    row's third-order error shrinks."""
    from scipy.integrate import DOP853, RK23, RK45  # lazy: scipy loads only for dense paths

    base = {"RK45": RK45, "RK23": RK23, "DOP853": DOP853}[method]
    if base is DOP853:
        def error_norm(self, K, h, scale):
            err5 = (np.dot(K.T, self.E5) / scale).reshape(rows, n)
            err3 = (np.dot(K.T, self.E3) / scale).reshape(rows, n)
            square5, square3 = np.sum(err5 * err5, axis=1), np.sum(err3 * err3, axis=1)
            denominator = square5 + 0.01 * square3
            safe = np.where(denominator > 0, denominator, 1.0)
            return float(np.max(np.where(denominator > 0, np.abs(h) * square5 / np.sqrt(safe * n), 0.0)))
    else:
        def error_norm(self, K, h, scale):
            err = (self._estimate_error(K, h) / scale).reshape(rows, n)
            return float(np.max(np.sqrt(np.mean(err * err, axis=1))))
    return type(f"Stacked{method}", (base,), {"_estimate_error_norm": error_norm})


class _Stack:
    """The dense output of a stacked ``solve_ivp`` call, evaluated once for all its rows at the offsets
    the last caller asked for (the runs of a batch ask for the same ones)."""

    __slots__ = ("solution", "offsets", "values")

    def __init__(self, solution) -> None:
        self.solution, self.offsets, self.values = solution, None, None

    def at(self, s: np.ndarray) -> np.ndarray:
        if self.offsets is None or self.offsets.shape != s.shape or not np.array_equal(self.offsets, s):
            self.offsets, self.values = s.copy(), np.asarray(self.solution(s), dtype=float)
        return self.values


class _Rows:
    """The rows of one run in the dense output of a stacked ``solve_ivp`` call."""

    __slots__ = ("stack", "rows")

    def __init__(self, stack: _Stack, rows: slice) -> None:
        self.stack, self.rows = stack, rows

    def __call__(self, s: np.ndarray) -> np.ndarray:
        return self.stack.at(np.atleast_1d(np.asarray(s, dtype=float)))[self.rows].copy()


def _sampled_paths(segments: list[Segment], tau: float, samples: int) -> np.ndarray | None:
    """``(periods, samples + 1, n)``: closed-form paths at the sample offsets of every period, one flow
    call per offset over all periods at once (``None`` for paths integrated by ``solve_ivp``)."""
    if not segments or any(not isinstance(seg, Segment) or seg._dense is not None for seg in segments):
        return None
    first = segments[0]
    x = np.stack([seg.x for seg in segments])
    u = np.stack([seg.u for seg in segments])
    offsets = np.linspace(0.0, tau, samples + 1)
    out = np.empty((len(segments), offsets.size, x.shape[1]))
    for i, t in enumerate(offsets):
        out[:, i] = np.asarray(first.integ.flow(first.system, x, u, float(t)), dtype=float).reshape(len(segments), -1)
    return out


def _period_contacts(segment: Segment, tau: float, lower: np.ndarray, upper: np.ndarray, samples: int,
                     path: np.ndarray | None = None):
    """``(box, entry, exit, depth, deepest)`` offsets within one period where the path is in a box
    (``path``: the samples, when already computed)."""
    s = np.linspace(0.0, tau, samples + 1)
    if path is None:
        path = segment(s)
    distances = _signed_distance(path, lower, upper)
    step = float(np.abs(np.diff(path, axis=0)).max())
    # Between two outside samples the path can reach the box only if it can cover both distances
    # at the speed it shows between samples; twice that speed leaves room for curvature.
    bridges = distances[:, :-1] + distances[:, 1:] <= 2.0 * step
    for b in np.flatnonzero((distances <= 0).any(axis=1) | bridges.any(axis=1)):
        lo, hi = lower[b : b + 1], upper[b : b + 1]

        def g(t, lo=lo, hi=hi):
            return float(_signed_distance(segment([t]), lo, hi)[0, 0])

        for entry, exit_, depth, deepest in _box_contacts(g, s, distances[b], bridges[b]):
            yield int(b), entry, exit_, depth, deepest


def _box_contacts(g, s: np.ndarray, dist: np.ndarray, bridge: np.ndarray):
    """Contacts with one box: runs of inside samples, and dips between two outside samples."""
    from scipy.optimize import brentq, minimize_scalar  # lazy: scipy loads only to locate contacts

    last = len(s) - 1
    xtol = 1e-12 * max(float(s[-1]), 1.0)

    def deepest(a, c):
        # bounded Brent's tolerance is relative to |t| (about 1.5e-8 t): search over [0, 1] of the bracket
        width = c - a
        res = minimize_scalar(lambda r: g(a + r * width), bounds=(0.0, 1.0), method="bounded",
                              options={"xatol": 1e-12})
        t = a + float(res.x) * width
        return t, float(g(t))

    inside = dist <= 0
    i = 0
    while i <= last:
        if inside[i]:
            j = i
            while j < last and inside[j + 1]:
                j += 1
            entry = 0.0 if i == 0 else _crossing(g, s[i - 1], s[i], dist[i], deepest, xtol, entering=True)
            exit_ = float(s[-1]) if j == last else _crossing(g, s[j], s[j + 1], dist[j], deepest, xtol,
                                                             entering=False)
            m = i + int(np.argmin(dist[i : j + 1]))
            t_deep, g_deep = deepest(s[max(m - 1, 0)], s[min(m + 1, last)])
            if g_deep > dist[m]:
                t_deep, g_deep = float(s[m]), float(dist[m])
            yield float(entry), float(exit_), -g_deep, t_deep
            i = j + 1
            continue
        if i < last and not inside[i + 1] and bridge[i]:
            t_deep, g_deep = deepest(s[i], s[i + 1])
            if g_deep <= 0:
                yield (float(brentq(g, s[i], t_deep, xtol=xtol)), float(brentq(g, t_deep, s[i + 1], xtol=xtol)),
                       -g_deep, t_deep)
        i += 1


def _crossing(g, a: float, b: float, g_inside: float, deepest, xtol: float, *, entering: bool) -> float:
    """Where ``g`` crosses 0 between an outside and an inside sample (``a < b``; the inside one is
    ``b`` when ``entering``, else ``a``). An inside sample exactly on a face (``g == 0``) may be where
    the path only touches: then the crossing lies beyond it if ``g`` goes below 0 in between."""
    from scipy.optimize import brentq  # lazy: scipy

    if g_inside < 0:
        return float(brentq(g, a, b, xtol=xtol))
    t_min, g_min = deepest(a, b)
    if g_min >= 0:
        return b if entering else a
    return float(brentq(g, a, t_min, xtol=xtol) if entering else brentq(g, t_min, b, xtol=xtol))
