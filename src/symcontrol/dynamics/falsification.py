"""Falsification: searching for violations of a claimed delta-FC bound or growth bound.

A bound that is wrong makes every abstraction built on it unsound, and no amount of
synthesis can notice. :func:`falsify` samples pairs of trajectories and refines the
worst ones by local optimization, looking for a violation of (2.1) of a
:class:`~symcontrol.dynamics.deltafc.DeltaFCBound`; :func:`falsify_growth` does the same
for a growth bound (:mod:`symcontrol.dynamics.growth`). Neither proves a bound: they find
witnesses against wrong ones (the tests show they catch deliberately broken bounds).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from symcontrol.core.checks import sampling_time
from symcontrol.core.errors import BoundError
from symcontrol.dynamics.deltafc import DeltaFCBound
from symcontrol.dynamics.growth import GrowthBound
from symcontrol.dynamics.integrators import ClosedForm, Integrator, SolveIVP
from symcontrol.dynamics.system import ControlSystem
from symcontrol.space.sets import SetLike, as_union, sample_points

__all__ = ["FalsificationReport", "GrowthFalsificationReport", "falsify", "falsify_growth"]


@dataclass
class FalsificationReport:
    """Outcome of :func:`falsify`.

    ``max_violation`` is the largest ``lhs - rhs`` of (2.1) found (negative when
    every sample satisfied it); ``max_ratio`` the largest ``lhs / rhs``. ``worst``
    holds the witness: states, inputs, time, both sides.
    """

    violated: bool
    max_violation: float
    max_ratio: float
    worst: dict = field(default_factory=dict)
    n_evaluations: int = 0
    tolerance: float = 0.0

    def __str__(self) -> str:
        verdict = "VIOLATED" if self.violated else "no violation found"
        w = self.worst
        return (
            f"{verdict}: max lhs-rhs = {self.max_violation:.3e}, max lhs/rhs = {self.max_ratio:.9f} "
            f"after {self.n_evaluations} evaluations; worst at t={w.get('t')}, "
            f"|x-x'|={w.get('r_state')}, |u-u'|={w.get('r_input')}"
        )


def falsify(
    system: ControlSystem,
    bound: DeltaFCBound,
    region: SetLike,
    t_max: float,
    *,
    inputs: np.ndarray | None = None,
    n_samples: int = 20000,
    r_max: float = 0.5,
    n_refine: int = 6,
    integrator: Integrator | None = None,
    tolerance: float = 1e-9,
    seed: int = 0,
) -> FalsificationReport:
    """Search for pairs of trajectories that violate inequality (2.1).

    Samples pairs ``(x, x')`` in ``region`` with ``|x - x'|`` log-uniform in
    ``[r_max * 1e-4, r_max]`` (half of them on corners of the ball), constant
    inputs from ``U`` (a quarter of them vertices of U) or from the finite set
    ``inputs``, and 64 times in ``(0, t_max]``; then refines the most violating
    samples by bounded quasi-Newton ascent of ``lhs / rhs`` over states, inputs
    and time. When ``bound`` has no gamma only identical inputs are compared.

    Parameters
    ----------
    region
        Box or union of boxes the initial states are drawn from (half of the samples
        shared equally among the boxes, the rest in proportion to volume).
    inputs
        Finite input set (Remark 4.2), shape ``(M, m)``; ``None`` samples ``U``.
    tolerance
        Relative slack below which a violation is attributed to rounding.
    integrator
        How trajectories are computed; defaults to the closed form when the system
        has one, else :class:`~symcontrol.dynamics.system.SolveIVP`.

    Returns
    -------
    FalsificationReport

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box, ControlSystem
    >>> sys = ControlSystem(lambda x, u: x + u, 1, 1, input_set=Box([-1], [1]),
    ...                     flow=lambda x, u, t: (x + u) * np.exp(t) - u)
    >>> too_small = DeltaFCBound(lambda r, t: (1 + t) * r)        # the truth is e^t r
    >>> falsify(sys, too_small, Box([-1], [1]), 1.0, n_samples=500).violated
    True
    >>> falsify(sys, DeltaFCBound.lipschitz(1.0), Box([-1], [1]), 1.0, n_samples=500).violated
    False
    """
    t_max, r_max, tolerance = _check_falsify_arguments(t_max, n_samples, r_max, n_refine, tolerance)
    rng = np.random.default_rng(seed)
    integ = integrator or (ClosedForm() if system.closed_form is not None else SolveIVP())
    n, m = system.state_dim, system.input_dim
    same_input = not bound.has_gamma
    states = as_union(region)
    for b in states:
        lo, hi = b.bounds_in(n)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise BoundError(f"falsify needs a bounded region in all {n} dimensions of {system.name!r}; "
                             f"{b!r} leaves some unbounded")
    if inputs is None:
        if system.input_set is None:
            raise BoundError("falsify needs inputs=... or a system with an input_set")
        input_boxes = [b.bounds_in(m) for b in system.input_set]
    else:
        inputs = np.atleast_2d(np.asarray(inputs, dtype=float))

    x, x2, x_box, u, u2, u_box, t = _draw_pairs(system, states, inputs, same_input, n_samples, r_max, t_max, rng)
    state_boxes = [b.bounds_in(n) for b in states]

    lhs, rhs = _both_sides(system, bound, integ, x, x2, u, u2, t)
    bad = ~(np.isfinite(lhs) & np.isfinite(rhs) & (rhs >= 0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise BoundError(
            f"falsify could not evaluate (2.1) at t={float(t[i])}, |x - x'|={float(np.abs(x[i] - x2[i]).max())}: "
            f"lhs={float(lhs[i])}, rhs={float(rhs[i])} (the bound must be finite and >= 0; "
            "a check that cannot be evaluated is no pass)"
        )
    ratio = lhs / rhs
    evaluations = n_samples
    best = int(np.argmax(ratio))
    best_state = (x[best], x2[best], u[best], u2[best], float(t[best]), float(lhs[best]), float(rhs[best]))

    if n_refine > 0:
        order = np.argsort(-ratio)[:n_refine]
        for i in order:
            # Refine inside the boxes the sample came from; a finite input set is not a
            # continuum, so there the inputs stay fixed.
            u_bounds = input_boxes[u_box[i]] if inputs is None else (u[i], u[i])
            refined, count = _refine(system, bound, integ, x[i], x2[i], u[i], u2[i], t[i],
                                     state_boxes[x_box[i]], u_bounds, t_max, same_input or inputs is not None)
            evaluations += count
            if refined[5] / refined[6] > best_state[5] / best_state[6]:
                best_state = refined

    bx, bx2, bu, bu2, bt, blhs, brhs = best_state
    violation = blhs - brhs
    worst = {
        "x": bx.tolist(), "x_prime": bx2.tolist(), "u": bu.tolist(), "u_prime": bu2.tolist(), "t": bt,
        "r_state": float(np.abs(bx - bx2).max()), "r_input": float(np.abs(bu - bu2).max()),
        "lhs": blhs, "rhs": brhs,
    }
    return FalsificationReport(
        violated=bool(violation > tolerance * max(brhs, 1e-300)),
        max_violation=float(violation),
        max_ratio=float(blhs / brhs),
        worst=worst,
        n_evaluations=evaluations,
        tolerance=tolerance,
    )


def _check_falsify_arguments(t_max, n_samples, r_max, n_refine, tolerance) -> tuple[float, float, float]:
    def number(name, value, positive):
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise BoundError(f"falsify needs a number for {name}, got {value!r}") from None
        if not (np.isfinite(v) and (v > 0 if positive else v >= 0)):
            rule = "finite and > 0" if positive else "finite and >= 0"
            raise BoundError(f"falsify needs {name} {rule}, got {name}={value!r}")
        return v

    for name, value, least in (("n_samples", n_samples, 1), ("n_refine", n_refine, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
            raise BoundError(f"falsify needs an integer {name} >= {least}, got {name}={value!r}")
    return number("t_max", t_max, True), number("r_max", r_max, True), number("tolerance", tolerance, False)


def _draw_pairs(system, states, inputs, same_input, count, r_max, t_max, rng):
    """Random pairs of initial states and inputs, and a time for each (see :func:`falsify`).

    Returns ``x, x', box of x, u, u', box of u, t``.
    """
    n, m = system.state_dim, system.input_dim

    def draw_inputs(k: int) -> tuple[np.ndarray, np.ndarray]:
        if inputs is not None:
            return inputs[rng.integers(len(inputs), size=k)], np.zeros(k, dtype=np.int64)
        return sample_points(system.input_set, k, rng, m, vertex_share=0.25, every_box=True)

    x, x_box = sample_points(states, count, rng, n, every_box=True)
    direction = rng.uniform(-1, 1, size=(count, n))
    corner = rng.random(count) < 0.5
    direction[corner] = np.sign(direction[corner])
    direction /= np.abs(direction).max(axis=1, keepdims=True)
    r = r_max * 10 ** rng.uniform(-4, 0, size=count)
    x2 = x + r[:, None] * direction
    u, u_box = draw_inputs(count)
    if same_input:
        u2 = u.copy()
    else:
        u2, _ = draw_inputs(count)
        keep = rng.random(count) < 0.5
        u2[keep] = u[keep]
    # A fixed set of 64 times (half log-spaced towards 0, half uniform) keeps the flow calls few.
    times = t_max * np.unique(np.concatenate([np.geomspace(1e-3, 1.0, 32), np.linspace(1.0 / 32, 1.0, 32)]))
    t = times[rng.integers(len(times), size=count)]
    return x, x2, x_box, u, u2, u_box, t


def _both_sides(system, bound, integ, x, x2, u, u2, t):
    """lhs and rhs of (2.1) for each sample (time may differ per sample)."""
    lhs = np.empty(len(x))
    for tv in np.unique(t):
        sel = t == tv
        a = integ.flow(system, x[sel], u[sel], float(tv))
        b = integ.flow(system, x2[sel], u2[sel], float(tv))
        lhs[sel] = np.abs(a - b).max(axis=1)
    r_state = np.abs(x - x2).max(axis=1)
    r_input = np.abs(u - u2).max(axis=1)
    rhs = bound.beta(r_state, t)
    if bound.has_gamma:
        rhs = rhs + bound.gamma(r_input, t)
    return lhs, np.maximum(rhs, 1e-300)


def _refine(system, bound, integ, x, x2, u, u2, t, x_bounds, u_bounds, t_max, same_input):
    """Bounded quasi-Newton ascent of lhs/rhs from one sample."""
    from scipy.optimize import minimize  # lazy: scipy loads only for refining witnesses

    n, m = len(x), len(u)
    d = x2 - x
    r = float(np.abs(d).max())
    direction = d / r
    fixed_inputs = bool(np.all(u_bounds[0] == u_bounds[1]))
    params0 = np.concatenate([x, direction, [np.log(r)], u, (u2 - u), [t]])
    lo = np.concatenate([x_bounds[0], -np.ones(n), [np.log(r) - 3], u_bounds[0], -(u_bounds[1] - u_bounds[0]), [t_max * 1e-6]])
    hi = np.concatenate([x_bounds[1], np.ones(n), [np.log(r) + 3], u_bounds[1], (u_bounds[1] - u_bounds[0]), [t_max]])
    if same_input:
        lo[2 * n + 1 + m : 2 * n + 1 + 2 * m] = (u2 - u) if fixed_inputs else 0.0
        hi[2 * n + 1 + m : 2 * n + 1 + 2 * m] = (u2 - u) if fixed_inputs else 0.0
    params0 = np.clip(params0, lo, hi)
    count = 0

    def unpack(p):
        xa = p[:n]
        dirv = p[n : 2 * n]
        scale = np.abs(dirv).max()
        if scale == 0:
            scale = 1.0
        xb = xa + np.exp(p[2 * n]) * dirv / scale
        ua = p[2 * n + 1 : 2 * n + 1 + m]
        ub = ua + p[2 * n + 1 + m : 2 * n + 1 + 2 * m]
        if not fixed_inputs:
            ub = np.clip(ub, u_bounds[0], u_bounds[1])
        return xa, xb, ua, ub, float(p[-1])

    def objective(p):
        nonlocal count
        count += 1
        xa, xb, ua, ub, tt = unpack(p)
        lhs, rhs = _both_sides(system, bound, integ, xa[None], xb[None], ua[None], ub[None], np.array([tt]))
        return -float(lhs[0] / rhs[0])

    result = minimize(objective, params0, method="L-BFGS-B", bounds=list(zip(lo, hi)),
                      options={"maxiter": 200, "eps": 1e-9})
    xa, xb, ua, ub, tt = unpack(result.x)
    lhs, rhs = _both_sides(system, bound, integ, xa[None], xb[None], ua[None], ub[None], np.array([tt]))
    return (xa, xb, ua, ub, tt, float(lhs[0]), float(rhs[0])), count


# -- falsification of growth bounds ---------------------------------------------------------------


@dataclass
class GrowthFalsificationReport(FalsificationReport):
    """Outcome of :func:`falsify_growth`.

    ``max_ratio`` is the largest ``|xi_x(tau) - xi_{x_c}(tau)|_i / r_i`` over the sampled
    points ``x`` of the cells, inputs and components ``i`` (1 means the bound is attained);
    ``max_violation`` the largest ``|xi_x(tau) - xi_{x_c}(tau)|_i - r_i``. ``worst`` holds the
    witness. ``n_unbounded`` counts the (cell, input) pairs the bound gave no finite radius
    (nothing is claimed there, so they are not tested).
    """

    n_unbounded: int = 0

    def __str__(self) -> str:
        verdict = "VIOLATED" if self.violated else "no violation found"
        w = self.worst
        return (
            f"{verdict}: max deviation/radius = {self.max_ratio:.9f} after {self.n_evaluations} trajectories "
            f"({self.n_unbounded} pairs without a bound); worst at centre {w.get('centre')}, point {w.get('x')}, "
            f"u={w.get('u')}, component {w.get('component')}: deviation {w.get('deviation')} > radius {w.get('radius')}"
            if self.violated else
            f"{verdict}: max deviation/radius = {self.max_ratio:.9f} after {self.n_evaluations} trajectories "
            f"({self.n_unbounded} pairs without a bound)"
        )


def falsify_growth(
    f_vectorized: Callable[[np.ndarray, np.ndarray], np.ndarray],
    growth_bound,
    region: SetLike,
    r0,
    inputs: np.ndarray,
    tau: float,
    *,
    n_samples: int = 1000,
    n_random: int = 4,
    tolerance: float = 1e-6,
    seed: int = 0,
) -> GrowthFalsificationReport:
    """Search for trajectories that leave the box a growth bound claims for them.

    A growth bound claims that every trajectory from the cell ``[x_c - r0, x_c + r0]``
    under the constant input ``u`` ends, after ``tau``, within ``r(x_c, u)`` of the
    centre's (componentwise). This samples ``n_samples`` (centre, input) pairs --
    centres uniform in ``region``, inputs taken in turn from ``inputs`` -- and in each
    cell its corners (all of them for ``n <= 6``, else 64 at random) and ``n_random``
    uniform points; all trajectories are integrated accurately by scipy's DOP853
    (``rtol=1e-11``, ``atol=1e-12``, pairs stacked into one ODE in batches of 2048).

    Parameters
    ----------
    f_vectorized
        Right-hand side ``f(x (P, n), u (P, m)) -> (P, n)``.
    growth_bound
        A :class:`~symcontrol.dynamics.growth.GrowthBound` (radii per input), or a per-cell bound
        such as :class:`~symcontrol.dynamics.jacobian.LocalGrowthBound`, called as
        ``bound(centres (S, n), r0, inputs, tau) -> (S, M, n)``; infinite radii mean
        "no bound" and are skipped.
    region
        Box or union of boxes the centres are drawn from.
    r0
        Cell radius, shape ``(n,)``.
    inputs
        The finite input set, shape ``(M, m)``.
    tolerance
        Relative slack (of the radius) below which an excess is attributed to the
        integrator.

    Examples
    --------
    >>> import numpy as np
    >>> from symcontrol import Box, GrowthBound
    >>> f = lambda x, u: -x + u                                    # |e(t)| = e^{-t} |e(0)|
    >>> exact = GrowthBound(lambda r0, inputs, tau: np.exp(-tau) * r0 + 0 * inputs)
    >>> falsify_growth(f, exact, Box([-1], [1]), [0.1], np.array([[0.0], [1.0]]), 1.0, n_samples=40).violated
    False
    >>> small = GrowthBound(lambda r0, inputs, tau: 0.9 * np.exp(-tau) * r0 + 0 * inputs)
    >>> falsify_growth(f, small, Box([-1], [1]), [0.1], np.array([[0.0], [1.0]]), 1.0, n_samples=40).violated
    True
    """
    rng = np.random.default_rng(seed)
    r0 = np.asarray(r0, dtype=float).reshape(-1)
    n = r0.shape[0]
    inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
    tau = sampling_time(tau)
    if not (np.all(np.isfinite(r0)) and np.all(r0 >= 0)):
        raise BoundError(f"r0 must be finite and >= 0, got {r0.tolist()}")
    centres, _ = sample_points(as_union(region), n_samples, rng, n, every_box=True)
    which = rng.permutation(np.arange(n_samples) % len(inputs))
    if isinstance(growth_bound, GrowthBound):
        radius = growth_bound(r0, inputs, tau)[which]
    else:
        radii = np.asarray(growth_bound(centres, r0, inputs, tau), dtype=float)
        if radii.shape != (n_samples, len(inputs), n):
            expected = (n_samples, len(inputs), n)
            raise BoundError(f"a per-cell growth bound must return shape {expected}, got {radii.shape}")
        radius = radii[np.arange(n_samples), which]
    bounded = np.all(np.isfinite(radius), axis=1)
    centres, which, radius = centres[bounded], which[bounded], radius[bounded]
    offsets = _cell_offsets(n, n_random, rng)
    S, Q = len(centres), len(offsets)
    points = centres[:, None, :] + offsets[None, :, :] * r0
    states = np.concatenate([centres, points.reshape(-1, n)])
    controls = np.concatenate([inputs[which], np.repeat(inputs[which], Q, axis=0)])
    final = _flow_vectorized(f_vectorized, states, controls, tau)
    deviation = np.abs(final[S:].reshape(S, Q, n) - final[:S, None, :])
    bound = np.broadcast_to(radius[:, None, :], deviation.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(deviation == 0, 0.0, deviation / bound)
    worst_ratio = float(ratio.max()) if ratio.size else 0.0
    s, q, i = np.unravel_index(int(np.argmax(ratio)), ratio.shape) if ratio.size else (0, 0, 0)
    worst = {} if not ratio.size else {
        "centre": centres[s].tolist(), "x": points[s, q].tolist(), "u": inputs[which[s]].tolist(),
        "component": int(i), "deviation": float(deviation[s, q, i]), "radius": float(bound[s, q, i]),
        "t": tau, "r_state": float(np.abs(points[s, q] - centres[s]).max()), "r_input": 0.0,
    }
    return GrowthFalsificationReport(
        violated=bool(worst_ratio > 1.0 + tolerance),
        max_violation=float((deviation - bound).max()) if ratio.size else -np.inf,
        max_ratio=worst_ratio,
        worst=worst,
        n_evaluations=len(states),
        tolerance=tolerance,
        n_unbounded=int((~bounded).sum()),
    )


def _cell_offsets(n: int, n_random: int, rng: np.random.Generator) -> np.ndarray:
    """Points of the cell ``[-1, 1]^n`` (in units of r0): its corners, then uniform ones."""
    if n <= 6:
        corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * n, indexing="ij")).reshape(n, -1).T
    else:
        corners = np.where(rng.random((64, n)) < 0.5, -1.0, 1.0)
    return np.concatenate([corners, rng.uniform(-1.0, 1.0, size=(n_random, n))])


def _flow_vectorized(f, x: np.ndarray, u: np.ndarray, tau: float, batch: int = 2048) -> np.ndarray:
    """``xi_{x,u}(tau)`` per pair by DOP853 (rtol 1e-11, atol 1e-12), pairs stacked in batches."""
    from scipy.integrate import solve_ivp  # lazy: scipy loads only for reference runs

    n = x.shape[1]
    out = np.empty_like(x)
    for start in range(0, len(x), batch):
        xb, ub = x[start : start + batch], u[start : start + batch]
        p = len(xb)

        def rhs(_t, y, ub=ub, p=p):
            return np.asarray(f(y.reshape(p, n), ub), dtype=float).ravel()

        sol = solve_ivp(rhs, (0.0, tau), xb.ravel(), method="DOP853", rtol=1e-11, atol=1e-12)
        if not sol.success:
            raise BoundError(f"solve_ivp failed while falsifying a growth bound: {sol.message}")
        out[start : start + p] = sol.y[:, -1].reshape(p, n)
    return out
