"""The check of one (state, input) pair of a symbolic model against certified enclosures.

For the pair ``(x_c, u)`` -- the cell of centre ``x_c`` (the closed box of lattice faces
``(k -+ 1/2) eta``, :class:`~symcontrol.space.grid.Grid`) and the input ``u`` -- :func:`check_pair`
encloses ``xi_{x,u}(tau)`` (:func:`~symcontrol.app.certify.flow.enclose_flow`) for ``x`` the centre,
the ``2^n`` corners and :data:`INTERIOR_POINTS` random points of the cell, and asks:

(a) **post**: each enclosure lies in the union of the post's closed cells, the box from the lower
    face of its lowest cell to the upper face of its highest (along a periodic dimension modulo the
    turn; a post a whole turn wide holds everything there);
(b) **builder**: where the model was built by a validated integrator (``Taylor`` of
    ``symcontrol.dynamics.taylor``), its enclosure of the centre's successor holds the
    certificate's.

A failure is ``proven`` when an enclosure lies wholly outside (the successor is outside the post, or
the builder's enclosure misses the solution); an enclosure across a face is not, and its pair is
enclosed again far tighter (:data:`RETRY_WIDTH`) before it is reported, so that such a failure is not
the certificate's own width.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from mpmath import libmp

from symcontrol.app.certify.flow import NoEnclosure, enclose_flow
from symcontrol.app.certify.intervals import IV, Undefined, interval, lower, outward, upper
from symcontrol.app.certify.series import TracedField
from symcontrol.core.errors import ArgumentTypeError
from symcontrol.lang.tracing import TraceError, trace

__all__ = ["INTERIOR_POINTS", "RETRY_WIDTH", "check_pair", "traced_field", "starts_of", "post_bounds", "snippet"]

#: Random points of the cell whose successors are enclosed besides its centre and corners.
INTERIOR_POINTS = 2
#: Remainder width (relative) of the second, tighter enclosure of a pair that failed.
RETRY_WIDTH = 1e-40
#: Halvings at most of a step of that enclosure, for its remainder's width.
RETRY_TIGHTENINGS = 10


def starts_of(model, state: int, seed: int) -> list[tuple[str, list, list[float]]]:
    """``(name, start, start as floats)`` of a cell: its centre (the model's grid point), its corners
    (exact lattice faces) and random interior points (seeded by ``seed`` and the state)."""
    grid = model.grid
    multi = grid.multi_index(state)
    centre = grid.points_of_multi(multi)
    k = grid.first_index + multi
    # a measured state is within z of the real one: the cell grown by the model's measurement error
    z = [interval(float(v)) for v in model.measurement_error]
    faces = [[interval(float(e)) * int(2 * kd + side) / 2 + side * zd for side in (-1, 1)]
             for kd, e, zd in zip(k, grid.eta, z)]
    starts = [("centre", [interval(float(v)) for v in centre], [float(v) for v in centre])]
    for signs in itertools.product((0, 1), repeat=grid.ndim):
        corner = [faces[d][s] for d, s in enumerate(signs)]
        label = ", ".join("-+"[s] for s in signs)
        starts.append((f"corner ({label})", corner, [float(v.mid) for v in corner]))
    rng = np.random.default_rng([seed, int(state)])
    for i in range(INTERIOR_POINTS):
        share = rng.uniform(0.02, 0.98, size=grid.ndim)
        point = [faces[d][0] + IV.mpf(float(share[d])) * (faces[d][1] - faces[d][0]) for d in range(grid.ndim)]
        starts.append((f"interior point {i + 1}", point, [float(v.mid) for v in point]))
    return starts


def _period(grid, d: int):
    lo, hi = grid.domain.bounding_box(grid.ndim)
    return interval(float(hi[d])) - interval(float(lo[d]))


def post_bounds(model, state: int, input_index: int) -> list | None:
    """The post of a pair as a continuous box, per dimension ``(lower face, upper face)`` as intervals
    (``None`` along a periodic dimension where it spans a whole turn); ``None`` for a disabled pair."""
    box = model.post_box(state, input_index)
    if box is None:
        return None
    grid = model.grid
    bounds = []
    for d, (first, last) in enumerate(zip(*box)):
        first, last = int(first), int(last)
        eta = interval(float(grid.eta[d]))
        k0 = int(grid.first_index[d])
        turn = int(grid.period_cells[d])
        if not turn:
            bounds.append((eta * (2 * (k0 + first) - 1) / 2, eta * (2 * (k0 + last) + 1) / 2))
            continue
        if last - first + 1 >= turn:
            bounds.append(None)
            continue
        period = _period(grid, d)
        bounds.append(tuple(_periodic_face(index, side, eta, k0, turn, period)
                            for index, side in ((first, -1), (last, 1))))
    return bounds


def _periodic_face(index: int, side: int, eta, k0: int, turn: int, period):
    """The lower (``side = -1``) or upper face of the cell ``index`` of a periodic dimension, an index
    outside ``0 .. turn - 1`` standing for the cell a whole number of turns away."""
    turns, cell = divmod(index, turn)
    return eta * (2 * (k0 + cell) + side) / 2 + period * turns


def _placement(box, low, high, period) -> str:
    """Where ``box`` lies against ``[low, high]`` (closed; ``low`` and ``high`` are intervals, so for every
    value they stand for), or a copy of it whole turns of ``period`` away (``None``: not periodic):
    ``"inside"``, ``"outside"`` (disjoint from it: the successor is proven outside) or ``"across"``
    (over a face: not proven inside, nor outside)."""
    def place(shift) -> str:
        below, above = low + shift, high + shift
        if libmp.mpf_ge(lower(box), upper(below)) and libmp.mpf_le(upper(box), lower(above)):
            return "inside"
        if libmp.mpf_lt(upper(box), lower(below)) or libmp.mpf_gt(lower(box), upper(above)):
            return "outside"
        return "across"

    if period is None:
        return place(0)
    turns = float(((box.mid - (low + high) / 2) / period).mid)
    nearest = round(turns) if math.isfinite(turns) else 0
    places = {place(period * m) for m in (nearest - 1, nearest, nearest + 1)}
    return "inside" if "inside" in places else "across" if "across" in places else "outside"


def _floats(box: list) -> list[list[float]]:
    return [list(outward(b)) for b in box]


def snippet(state: int, input_index: int, files: tuple[str, str]) -> str:
    """Python that checks the pair again (from the saved model and the problem file)."""
    model_file, problem_file = files
    return ("from symcontrol.app.certify import check_pair, load_model\n"
            "from symcontrol.app.problems import load_problem\n"
            f"print(check_pair(load_model({model_file!r}), load_problem({problem_file!r}).system, "
            f"{state}, {input_index}))")


def _enclose(field: TracedField, starts, tau: float, tight: bool):
    width = {"remainder_width": RETRY_WIDTH, "tightenings": RETRY_TIGHTENINGS} if tight else {}
    return enclose_flow(field, [start for _, start, _ in starts], tau, **width).boxes


def check_pair(model, system_or_field, state: int, input_index: int, *, seed: int = 0, builder=None,
               files: tuple[str, str] = ("MODEL.scz", "PROBLEM.toml")) -> list[dict]:
    """The failures of one pair (empty: certified), each a dict with a reproducer; a pair whose
    solutions could not be enclosed gives one entry of kind ``"undecided"``.

    ``system_or_field``: the problem's ``ControlSystem`` (its ``f`` is traced at the pair's input) or
    a :class:`~symcontrol.app.certify.series.TracedField`; ``builder``: the builder's enclosure of the
    centre's successor, ``(lo, hi)`` float arrays of shape ``(n,)``, for check (b).
    """
    field = system_or_field if isinstance(system_or_field, TracedField) else \
        traced_field(system_or_field, model.inputs[input_index], model.grid.ndim)
    tau = float(model.tau)
    u = [float(v) for v in model.inputs[input_index]]
    grid = model.grid
    where = {"state": int(state), "input_index": int(input_index),
             "centre": [float(v) for v in grid.point(state)], "input": u, "tau": tau,
             "snippet": snippet(int(state), int(input_index), files)}
    bounds = post_bounds(model, state, input_index)
    if bounds is None:
        return []
    starts = starts_of(model, state, seed)
    periods = [_period(grid, d) if grid.period_cells[d] else None for d in range(grid.ndim)]
    failures: list[dict] = []
    for tight in (False, True):
        try:
            boxes = _enclose(field, starts, tau, tight)
        except NoEnclosure as error:
            return [dict(where, kind="undecided", reason=str(error))]
        failures = []
        grow = [IV.make_mpf((libmp.mpf_neg(upper(zd)), upper(zd))) for zd in
                (interval(float(v)) for v in model.measurement_error)]
        for (name, _, point), box in zip(starts, boxes):
            box = [b + g for b, g in zip(box, grow)]     # and the successor is measured within z again
            places = [b and _placement(box[d], *b, periods[d]) for d, b in enumerate(bounds)]
            outside = [d for d, place in enumerate(places) if place not in (None, "inside")]
            if outside:
                failures.append(dict(where, kind="post", start=name, start_point=point, dimensions=outside,
                                     proven="outside" in places, enclosure=_floats(box),
                                     post_box=[None if b is None else [float(b[0].mid), float(b[1].mid)]
                                               for b in bounds]))
        if builder is not None:
            failures += _builder_failures(where, builder, boxes[0], periods)
        if all(failure["proven"] for failure in failures):
            break       # none over a face only: a tighter enclosure would change nothing
    return failures


def _builder_failures(where: dict, builder, centre: list, periods: list) -> list[dict]:
    """Check (b): the builder's enclosure ``(lo, hi)`` of the centre's successor holds ours."""
    lo, hi = (np.asarray(v, dtype=float) for v in builder)
    theirs = [[float(a) if math.isfinite(a) else None, float(b) if math.isfinite(b) else None]   # JSON: no NaN
              for a, b in zip(lo, hi)]
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return [dict(where, kind="builder", start="centre", proven=True, enclosure=_floats(centre),
                     builder_enclosure=theirs, reason="the builder's integrator gives no enclosure of this "
                                                      "enabled pair")]
    places = [_placement(centre[d], interval(float(lo[d])), interval(float(hi[d])), periods[d])
              for d in range(len(centre))]
    outside = [d for d, place in enumerate(places) if place != "inside"]
    if not outside:
        return []
    return [dict(where, kind="builder", start="centre", dimensions=outside, proven="outside" in places,
                 enclosure=_floats(centre), builder_enclosure=theirs)]


def traced_field(system, u, state_dim: int) -> TracedField:
    """``f(., u)`` of a system as a :class:`~symcontrol.app.certify.series.TracedField`: its trace at ``u``.

    Raises
    ------
    ArgumentTypeError
        When ``f`` is not a pointwise function that traces (a ``Vectorized`` right-hand side, or an ``f``
        that branches on the state): the certificate evaluates the trace, nothing else.
    """
    if getattr(system, "pointwise", None) is None:
        raise ArgumentTypeError(f"certify needs a traceable f: {getattr(system, 'name', 'the system')!r} has no "
                                "pointwise f(x, u) (a Vectorized right-hand side cannot be traced)")
    try:
        tape = trace(system.pointwise, state_dim, [float(v) for v in u])
        return TracedField(tape, state_dim)
    except (TraceError, Undefined) as error:
        raise ArgumentTypeError(f"certify needs a traceable f (a straight-line program over the state): "
                                f"{error}") from None
