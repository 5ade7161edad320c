"""Figures: the closed-loop path in two state dimensions (Figure 1 of the paper), the input
signals (Figure 2), the states against time, the winning set projected on two dimensions (one
panel per automaton state for a mission) and the controller's input per cell on a slice.

Uses matplotlib's object-oriented API (no pyplot, no display needed); every function returns a
:class:`matplotlib.figure.Figure` and :func:`save_figure` writes it as PNG and SVG. Names and
units come from the caller (``state_names``, ``state_units``, ``input_names``, ``input_units``:
axis labels read ``theta [rad]``); without them coordinates are ``x0, x1, ...`` and ``u0, ...``.
A periodic coordinate (an angle; the trajectory's ``period``) is drawn in its turn: the line is
cut where it wraps (a step of more than half a period between consecutive samples,
:func:`break_at_wraps`), not drawn across the figure.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Sequence

import numpy as np

from symcontrol.control.controller import Choice
from symcontrol.core.errors import ArgumentTypeError, InvalidSetError
from symcontrol.space.region import Region
from symcontrol.space.sets import SetLike, as_region

__all__ = ["plot_workspace", "plot_inputs", "plot_states", "plot_winning_set", "plot_winning_by_automaton_state",
           "plot_controller", "break_at_wraps", "axis_label", "save_figure"]

_LOSING_TEXT = "x0 is losing: no controller from x0,\nso no closed loop was run"
#: Fills of labelled regions (Set2 without its blue and red, which mean obstacles and target).
_LABEL_COLOURS = ("#66c2a5", "#fc8d62", "#e78ac3", "#a6d854", "#ffd92f", "#e5c494", "#b3b3b3", "#8da0cb")
#: Lines of the path per automaton state (black, then Dark2): dark enough over the pale fills.
_PATH_COLOURS = ("black", "#d95f02", "#7570b3", "#e7298a", "#1b9e77", "#66a61e", "#a6761d", "#666666")
_OBSTACLE, _TARGET, _SAFE = "tab:blue", "tab:red", "tab:green"
#: Runs longer than this many periods are drawn without a marker per sampling instant (they would hide the path).
_MANY_INSTANTS = 200
#: "Unbounded" for outlines, which are boxes and so finite: a side this far out is open.
_FAR = 1e300


def _figure(size=(6.4, 6.0)):
    from matplotlib.figure import Figure  # lazy: matplotlib loads only when a figure is drawn

    return Figure(figsize=size, layout="constrained")


def axis_label(names: Sequence[str] | None, units: Sequence[str | None] | None, d: int, prefix: str = "x") -> str:
    """``name [unit]`` of coordinate ``d`` (``x{d}`` without a name, no brackets without a unit)."""
    name = names[d] if names is not None and d < len(names) else f"{prefix}{d}"
    unit = units[d] if units is not None and d < len(units) else None
    return f"{name} [{unit}]" if unit else name


def _name(names: Sequence[str] | None, d: int, prefix: str = "x") -> str:
    return names[d] if names is not None and d < len(names) else f"{prefix}{d}"


def break_at_wraps(points, period) -> np.ndarray:
    """A path ``(K, d)`` ready to plot with its periodic columns (``period[c] > 0``) cut at each wrap.

    Where consecutive points step by more than half a period in a periodic column, the path wrapped
    (it left the turn on one side and came back on the other): three rows go in between, the next
    point moved back by the whole turns it jumped, a row of NaN (matplotlib's break in a line) and
    the previous point moved on by them. Each side of the cut thus runs on past the edge of the turn,
    and a figure limited to the turn shows the path leaving on one side and entering on the other.
    A column with ``period`` 0 (or ``period=None``) is never cut.
    """
    pts = np.asarray(points, dtype=float)
    if period is None or len(pts) < 2:
        return pts
    period = np.broadcast_to(np.asarray(period, dtype=float), (pts.shape[1],))
    periodic = period > 0
    if not periodic.any():
        return pts
    step = np.diff(pts, axis=0)
    shift = np.zeros_like(step)
    shift[:, periodic] = np.round(step[:, periodic] / period[periodic]) * period[periodic]
    wraps = np.flatnonzero(np.any(np.abs(step[:, periodic]) > period[periodic] / 2, axis=1))
    pieces, start = [], 0
    for i in wraps:
        pieces += [pts[start:i + 1], pts[i + 1] - shift[i], np.full(pts.shape[1], np.nan), pts[i] + shift[i]]
        start = i + 1
    pieces.append(pts[start:])
    return np.vstack(pieces)


def _check_dims(function: str, ndim: int, dims, what: str) -> tuple[int, int]:
    """``dims`` as two distinct state dimensions of a system with ``ndim`` >= 2 of them."""
    if ndim < 2:
        raise InvalidSetError(
            f"{function} draws two state dimensions (dims={tuple(dims)}) and supports systems with 2 or more; "
            f"this {what} has {ndim} state dimension{'s' if ndim != 1 else ''}"
        )
    try:
        pair = tuple(int(d) for d in dims)
    except (TypeError, ValueError):
        pair = ()
    if len(pair) != 2 or pair[0] == pair[1] or not all(0 <= d < ndim for d in pair):
        raise InvalidSetError(
            f"{function} needs dims = two distinct state dimensions in 0..{ndim - 1}, got {dims!r}"
        )
    return pair


def _outline(region, n: int, dims: tuple[int, int], limits):
    """What a figure draws of ``region``: boxes over ``dims``, cut to the figure's ``limits``, whose
    union holds the region's projection (:meth:`~symcontrol.space.region.Region.projected_boxes`);
    ``None`` for nothing to draw (no region, or one with no such outline: an inequality)."""
    if region is None:
        return None
    lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
    for d, (lo, hi) in zip(dims, limits):
        lower[d], upper[d] = min(lo, hi), max(lo, hi)     # limits may be given reversed (a flipped axis)
    return as_region(region).projected_boxes(lower, upper, dims)


def _draw_boxes(ax, outline, dims: tuple[int, int], color: str, label: str | None, alpha: float, *,
                filled: bool = True, linestyle: str = "-") -> None:
    """The boxes of ``outline``, filled (or only their edges), the first one carrying ``label``."""
    from matplotlib.patches import Rectangle  # lazy: matplotlib

    if outline is None:
        return
    for k, box in enumerate(outline):
        lo, hi = box.bounds_in(max(max(box.constrained_dims) + 1, max(dims) + 1))
        (x0, y0), (x1, y1) = lo[list(dims)], hi[list(dims)]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=color if filled else "none", edgecolor=color,
                               alpha=alpha, lw=1.6 if not filled else 1.0, linestyle=linestyle,
                               label=label if k == 0 else None))


def _draw_regions(ax, n: int, dims, limits, *, obstacles=None, target=None, safe=None, labels=None,
                  filled: bool = True) -> None:
    """Obstacles (blue), the target (red), the safe set (green, dashed edge) and each labelled region
    (its own colour, its name on it and in the legend). ``filled=False`` (winning-set figures, where the
    cells beneath must show) draws only the edges of all but the obstacles."""
    _draw_boxes(ax, _outline(safe, n, dims, limits), dims, _SAFE, "safe set", 0.12 if filled else 0.9,
                linestyle="--", filled=filled)
    if safe is not None and filled:    # the fill is faint: its edge is drawn again, dashed and solid in colour
        _draw_boxes(ax, _outline(safe, n, dims, limits), dims, _SAFE, None, 0.9, linestyle="--", filled=False)
    _draw_boxes(ax, _outline(obstacles, n, dims, limits), dims, _OBSTACLE, "obstacles", 0.85)
    _draw_boxes(ax, _outline(target, n, dims, limits), dims, _TARGET, "target", 0.85 if filled else 1.0,
                filled=filled)
    for k, (name, region) in enumerate((labels or {}).items()):
        outline = _outline(region, n, dims, limits)
        if region is target or outline is None:
            continue
        colour = _LABEL_COLOURS[k % len(_LABEL_COLOURS)]
        _draw_boxes(ax, outline, dims, colour, f"region {name}", 0.6 if filled else 1.0, filled=filled)
        lo, hi = outline.bounding_box(max(dims) + 1)
        ax.annotate(name, ((lo[dims[0]] + hi[dims[0]]) / 2, hi[dims[1]]), ha="center", va="bottom",
                    fontsize=10, color="black", weight="bold", path_effects=[_halo()])


def _halo():
    """A white outline that keeps a region's name readable over a path or a dark fill."""
    from matplotlib.patheffects import withStroke  # lazy: matplotlib

    return withStroke(linewidth=3, foreground="white")


def _centre_text(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=11, color="darkred",
            bbox={"boxstyle": "round", "facecolor": "white", "edgecolor": "darkred", "alpha": 0.9})


def _periods_of_dense_points(trajectory) -> np.ndarray:
    """The sampling period each dense point ends (point 0, ``x0``, in period 0): points of period k
    lie in ``(k tau, (k + 1) tau]``."""
    tau = trajectory.tau if trajectory.tau is not None else trajectory.times[1] - trajectory.times[0]
    k = np.ceil(trajectory.dense_times / tau - 1e-9).astype(np.int64) - 1
    return np.clip(k, 0, trajectory.n_steps - 1)


def _draw_by_automaton_state(ax, trajectory, dims, memory, names, period) -> None:
    """The closed loop's path, one unbroken line per stretch driven in one automaton state (each in its
    state's colour; a stretch starts where the previous one ended)."""
    path = trajectory.dense_states[:, list(dims)]
    driven = np.asarray(memory)[_periods_of_dense_points(trajectory)]
    driven[0] = memory[0]
    changes = np.flatnonzero(np.diff(driven)) + 1
    for q in sorted(set(driven.tolist()) - {-1}):        # the legend in the automaton's order
        ax.plot([], [], color=_PATH_COLOURS[q % len(_PATH_COLOURS)], lw=1.6, label=f"path in automaton state {names[q]}")
    for start, stop in zip(np.r_[0, changes], np.r_[changes, len(path)]):
        q = int(driven[start])
        if q < 0:
            continue
        stretch = break_at_wraps(path[max(start - 1, 0):stop], period)
        ax.plot(stretch[:, 0], stretch[:, 1], color=_PATH_COLOURS[q % len(_PATH_COLOURS)], lw=1.6)


def _plotted_period(trajectory, dims) -> np.ndarray | None:
    period = getattr(trajectory, "period", None)
    return None if period is None else np.asarray(period, dtype=float)[list(dims)]


def _auto_limits(points: np.ndarray, regions, n: int, dims) -> list[tuple[float, float]]:
    """The path's range with the finite parts of the regions' outlines, 5 % wider on each side."""
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    for region in regions:
        outline = _outline(region, n, dims, ((-_FAR, _FAR), (-_FAR, _FAR)))
        if outline is None:
            continue
        r_lo, r_hi = outline.bounding_box(max(dims) + 1)
        for k, d in enumerate(dims):
            if r_lo[d] > -_FAR:
                lo[k] = min(lo[k], r_lo[d])
            if r_hi[d] < _FAR:
                hi[k] = max(hi[k], r_hi[d])
    pad = np.where(hi > lo, 0.05 * (hi - lo), 0.5)
    return [(float(lo[k] - pad[k]), float(hi[k] + pad[k])) for k in range(2)]


def _aspect(ax, limits, units=None, dims=(0, 1)) -> None:
    """Equal scales for two coordinates of one unit whose ranges are alike (a workspace), free ones
    otherwise (a phase plane: an angle against its rate)."""
    spans = [abs(hi - lo) for lo, hi in limits]
    same_unit = units is None or len(units) <= max(dims) or units[dims[0]] == units[dims[1]]
    ax.set_aspect("equal" if same_unit and max(spans) <= 1.5 * min(spans) else "auto")


def plot_workspace(
    trajectory,
    *,
    obstacles: SetLike | Region | None = None,
    target: SetLike | Region | None = None,
    safe: SetLike | Region | None = None,
    contacts: Sequence | None = None,
    labels: dict | None = None,
    automaton_states: Sequence[str] | None = None,
    limits: Sequence[Sequence[float]] | None = None,
    dims: tuple[int, int] = (0, 1),
    state_names: Sequence[str] | None = None,
    state_units: Sequence[str | None] | None = None,
    title: str | None = None,
    note: str | None = None,
):
    """Figure 1: the closed-loop path in two state dimensions, its sampling instants and the regions.

    Obstacles are blue, the target red, the safe set green (dashed edge), each labelled region
    (``labels``, name -> region: a mission's) in a colour of its own with its name; every one is in
    the legend. Any region is drawn by its outline of boxes cut to ``limits`` (an inequality, which
    has none, is not drawn). ``limits`` (one ``(low, high)`` per drawn dimension) default to the
    path and the regions' finite extent. A periodic coordinate's line is cut where it wraps
    (:func:`break_at_wraps`).
    ``contacts`` (from :meth:`~symcontrol.control.simulation.Trajectory.contacts`) are drawn in red
    over the path, with a cross where each goes deepest. When no period was simulated there is no
    closed loop to draw: only ``x0``, and, when ``x0`` is losing, a text saying so. ``note`` is added
    under the title. ``automaton_states`` (the names of a mission's automaton states) colours the
    path by the automaton state it was driven in (:attr:`Trajectory.automaton_states`), one unbroken
    line per stretch.

    Raises
    ------
    InvalidSetError
        For a system with fewer than two state dimensions, or ``dims`` that are not two
        of its dimensions.
    """
    n = trajectory.states.shape[1]
    dims = _check_dims("plot_workspace", n, dims, "trajectory")
    period = _plotted_period(trajectory, dims)
    pts = trajectory.states[:, list(dims)]
    if limits is None:
        limits = _auto_limits(np.vstack([pts, trajectory.dense_states[:, list(dims)]]),
                              (obstacles, target, safe, *(labels or {}).values()), n, dims)
    fig = _figure()
    ax = fig.add_subplot()
    _draw_regions(ax, n, dims, limits, obstacles=obstacles, target=target, safe=safe, labels=labels)
    memory = trajectory.automaton_states
    if trajectory.n_steps > 0 and automaton_states is not None and memory is not None:
        _draw_by_automaton_state(ax, trajectory, dims, memory, automaton_states, period)
    elif trajectory.n_steps > 0:
        path = break_at_wraps(trajectory.dense_states[:, list(dims)], period)
        ax.plot(path[:, 0], path[:, 1], color="black", lw=1.2, label="closed loop")
    if 0 < trajectory.n_steps <= _MANY_INSTANTS:
        ax.plot(pts[:, 0], pts[:, 1], ".", color="black", ms=3, label="sampling instants")
    x0 = ", ".join(f"{v:g}" for v in np.round(trajectory.states[0], 3))
    ax.plot(pts[0, 0], pts[0, 1], "o", color="tab:green", mec="black", mew=0.6, ms=7, label=f"x0 = ({x0})")
    if trajectory.arrival_index is not None:
        arrival = trajectory.states[trajectory.arrival_index, list(dims)]
        ax.plot(arrival[0], arrival[1], "*", color="gold", ms=12, mec="black", mew=0.6, label="arrival")
    for i, contact in enumerate(contacts or ()):
        inside = trajectory.states_at(np.linspace(contact.entry_time, contact.exit_time, 25))[:, list(dims)]
        ax.plot(inside[:, 0], inside[:, 1], color="red", lw=3.0, solid_capstyle="round",
                label="path inside an obstacle (between instants)" if i == 0 else None)
        deepest = contact.deepest_state[list(dims)]
        ax.plot(deepest[0], deepest[1], "x", color="red", ms=10, mew=2.2)
        ax.plot(deepest[0], deepest[1], "o", mfc="none", mec="red", ms=16, mew=1.5)   # visible at any scale
    if trajectory.status == "initial-state-losing":
        _centre_text(ax, _LOSING_TEXT)
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])
    _aspect(ax, limits, state_units, dims)
    ax.set_xlabel(axis_label(state_names, state_units, dims[0]))
    ax.set_ylabel(axis_label(state_names, state_units, dims[1]))
    fig.legend(loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    heading = title or f"Closed loop from x0 in ({_name(state_names, dims[0])}, {_name(state_names, dims[1])})"
    if note:
        heading += "\n" + "\n".join(textwrap.fill(line, 86) for line in note.splitlines())
    ax.set_title(heading, fontsize=10)
    return fig


def plot_inputs(trajectory, input_names: Sequence[str] | None = None, *,
                input_units: Sequence[str | None] | None = None, title: str | None = None):
    """Figure 2: the piecewise-constant input signals against time, one panel per input.

    A run that applied no input (``x0`` losing, or already meeting a reach
    specification) gets a text saying why instead of empty axes.
    """
    m = trajectory.inputs.shape[1]
    fig = _figure((7.0, 2.2 * m + 0.6))
    axes = fig.subplots(m, 1, sharex=True, squeeze=False)[:, 0]
    t = trajectory.times
    for i, ax in enumerate(axes):
        if len(trajectory.inputs):
            values = np.append(trajectory.inputs[:, i], trajectory.inputs[-1, i])
            ax.step(t[: len(values)], values, where="post", color="tab:blue")
        ax.set_ylabel(axis_label(input_names, input_units, i, "u"))
        ax.grid(alpha=0.3)
    if not len(trajectory.inputs):
        why = (_LOSING_TEXT if trajectory.status == "initial-state-losing"
               else f"no input was applied (the run ended at x0: {trajectory.status})")
        for ax in axes:
            ax.set_yticks([])
            ax.set_xticks([])
        _centre_text(axes[0], why)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title or "Input signals", fontsize=10)
    return fig


def _intervals(region, n: int, d: int) -> list[tuple[float, float]]:
    """The intervals along state dimension ``d`` of ``region``'s outline (a box's side, each box's of a
    union), those with a finite end; none for no region, an inequality or a one-dimensional state."""
    if region is None or n < 2:
        return []
    pair = (d, 1 if d == 0 else 0)
    outline = _outline(region, n, pair, ((-_FAR, _FAR), (-_FAR, _FAR)))
    spans = set()
    for box in outline or ():
        lo, hi = box.bounds_in(max(pair) + 1)
        spans.add((float(lo[d]) if lo[d] > -_FAR else -np.inf, float(hi[d]) if hi[d] < _FAR else np.inf))
    return [span for span in sorted(spans) if np.isfinite(span).any()]


def plot_states(trajectory, state_names: Sequence[str] | None = None, dims: Sequence[int] | None = None, *,
                state_units: Sequence[str | None] | None = None, limits: Sequence | None = None,
                safe: SetLike | Region | None = None, target: SetLike | Region | None = None,
                title: str | None = None):
    """Chosen state coordinates against time, one panel each: the real path (between instants too)
    and, for runs of up to 200 periods, the sampling instants (the aircraft's landing: ``dims=(2, 0)``
    for h and V). The sides of the ``safe`` set (green, dashed edges) and of the ``target`` (red)
    along each coordinate are drawn as bands.

    A periodic coordinate is cut where it wraps (:func:`break_at_wraps`) and its panel spans its
    turn: ``limits[d]`` (one ``(low, high)`` per state dimension, ``None`` for the data's range)
    when given, else the range of the sampling instants (which lie in the turn).
    """
    n = trajectory.states.shape[1]
    dims = list(range(n)) if dims is None else [int(d) for d in dims]
    for d in dims:
        if not 0 <= d < n:
            raise InvalidSetError(f"plot_states: dimension {d} is not a state dimension (0 .. {n - 1})")
    from matplotlib.colors import to_rgba  # lazy: matplotlib

    period = getattr(trajectory, "period", None)
    fig = _figure((7.0, 2.2 * len(dims) + 0.6))
    axes = fig.subplots(len(dims), 1, sharex=True, squeeze=False)[:, 0]
    for ax, d in zip(axes, dims):
        p = 0.0 if period is None else float(period[d])
        values = trajectory.dense_states[:, d] if trajectory.n_steps else trajectory.states[:, d]
        if trajectory.n_steps:
            path = break_at_wraps(np.column_stack([trajectory.dense_times, values]), np.array([0.0, p]))
            ax.plot(path[:, 0], path[:, 1], color="black", lw=1.0, label="closed loop")
        if trajectory.n_steps <= _MANY_INSTANTS:
            ax.plot(trajectory.times, trajectory.states[:, d], ".", color="tab:blue", ms=3, label="sampling instants")
        for region, colour, name in ((safe, _SAFE, "safe set"), (target, _TARGET, "target")):
            for k, (lo, hi) in enumerate(_intervals(region, n, d)):
                lo = lo if np.isfinite(lo) else min(values.min(), hi)      # an open side reaches past the data
                hi = hi if np.isfinite(hi) else max(values.max(), lo)
                ax.axhspan(lo, hi, facecolor=to_rgba(colour, 0.12), edgecolor=colour, linestyle="--", lw=1.2,
                           label=name if k == 0 else None)
        if limits is not None and limits[d] is not None:
            ax.set_ylim(*limits[d])
        elif p > 0 and trajectory.n_steps:
            ax.set_ylim(trajectory.states[:, d].min(), trajectory.states[:, d].max())
        ax.set_ylabel(axis_label(state_names, state_units, d))
        ax.grid(alpha=0.3)
    if safe is not None or target is not None:
        handles = {name: h for ax in axes for h, name in zip(*ax.get_legend_handles_labels())}
        fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncols=4, fontsize=8,
                   frameon=False)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title or "States against time", fontsize=10)
    return fig


def _winning_share(grid, winning: np.ndarray, dims: tuple[int, int]) -> np.ndarray:
    """Per cell of the projection on ``dims`` (indexed ``[i0, i1]``): the share of the cells over it
    that win (0 or 1 for a two-dimensional grid)."""
    win = np.asarray(winning).reshape(grid.shape)
    other = tuple(d for d in range(grid.ndim) if d not in dims)
    share = win.mean(axis=other) if other else win.astype(float)
    return share.T if dims[0] > dims[1] else share


def _extent(grid, dims) -> tuple[list[tuple[float, float]], tuple[float, float, float, float]]:
    ax0, ax1 = grid.axis(dims[0]), grid.axis(dims[1])
    e0, e1 = grid.eta[dims[0]] / 2, grid.eta[dims[1]] / 2
    limits = [(ax0[0] - e0, ax0[-1] + e0), (ax1[0] - e1, ax1[-1] + e1)]
    return limits, (*limits[0], *limits[1])


def _share_label(grid, dims, state_names) -> str:
    other = [_name(state_names, d) for d in range(grid.ndim) if d not in dims]
    return f"share of winning cells along ({', '.join(other)})" if other else "winning cells"


def _winning_axes(fig, ax, grid, winning, dims, regions: dict, state_names, state_units, with_colourbar: bool):
    """One winning-set panel: the share image, the regions' edges (obstacles filled), axis labels."""
    limits, extent = _extent(grid, dims)
    image = ax.imshow(_winning_share(grid, winning, dims).T, origin="lower", cmap="Greens", vmin=0, vmax=1,
                      interpolation="nearest", extent=extent)
    _draw_regions(ax, grid.ndim, dims, limits, filled=False, **regions)
    _aspect(ax, limits, state_units, dims)
    ax.set_xlabel(axis_label(state_names, state_units, dims[0]))
    ax.set_ylabel(axis_label(state_names, state_units, dims[1]))
    if with_colourbar and grid.ndim > 2:
        fig.colorbar(image, ax=ax, shrink=0.8, label=_share_label(grid, dims, state_names))
    return image


def _winning_legend(fig, grid) -> None:
    """The regions' entries, and for a two-dimensional grid (no colour bar) what green means."""
    from matplotlib.patches import Patch  # lazy: matplotlib

    handles, names = [], []
    for ax in fig.axes:
        for handle, name in zip(*ax.get_legend_handles_labels()):
            if name not in names:
                handles.append(handle)
                names.append(name)
    if grid.ndim == 2:
        import matplotlib  # lazy: matplotlib

        handles.insert(0, Patch(color=matplotlib.colormaps["Greens"](1.0)))
        names.insert(0, "winning cells")
    if handles:
        fig.legend(handles, names, loc="outside lower center", ncols=4, fontsize=8, frameon=False)


def plot_winning_set(
    result,
    *,
    dims: tuple[int, int] = (0, 1),
    obstacles: SetLike | Region | None = None,
    target: SetLike | Region | None = None,
    safe: SetLike | Region | None = None,
    labels: dict | None = None,
    automaton_state: str | None = None,
    state_names: Sequence[str] | None = None,
    state_units: Sequence[str | None] | None = None,
    title: str | None = None,
):
    """The winning set projected on two dimensions: per cell of the projection, the share of the
    cells over it (along the other dimensions) that win; for a two-dimensional model, the winning
    cells themselves. Obstacles are drawn filled, the target, the safe set and ``labels`` by their
    edges, all in the legend. For a mission, the winning cells of ``automaton_state`` (default: the
    automaton's initial state; :func:`plot_winning_by_automaton_state` draws them all).

    Raises
    ------
    InvalidSetError
        For a model with fewer than two state dimensions, or ``dims`` that are not two
        of its dimensions.
    """
    grid = result.model.grid
    dims = _check_dims("plot_winning_set", grid.ndim, dims, "model")
    winning = np.asarray(result.winning)
    mission = winning.ndim == 2
    if mission:
        q = result.automaton.index(automaton_state if automaton_state is not None else result.automaton.initial)
        winning = winning[q]
    fig = _figure()
    ax = fig.add_subplot()
    regions = {"obstacles": obstacles, "target": target, "safe": safe, "labels": labels}
    _winning_axes(fig, ax, grid, winning, dims, regions, state_names, state_units, True)
    _winning_legend(fig, grid)
    on = f"({_name(state_names, dims[0])}, {_name(state_names, dims[1])})"
    if mission:
        count = f"{int(winning.sum())} winning cells in automaton state {result.automaton.states[q]!r}"
    else:
        outside = " outside the target" if result.cells.target is not None else ""
        count = f"{result.n_winning} winning abstract states{outside}"
    projected = f"projected on {on}" if grid.ndim > 2 else f"in {on}"
    ax.set_title(title or f"Winning set {projected}\n{count}", fontsize=10)
    return fig


def plot_winning_by_automaton_state(
    result,
    *,
    dims: tuple[int, int] = (0, 1),
    obstacles: SetLike | Region | None = None,
    safe: SetLike | Region | None = None,
    labels: dict | None = None,
    state_names: Sequence[str] | None = None,
    state_units: Sequence[str | None] | None = None,
    title: str | None = None,
):
    """A mission's winning set, one panel per automaton state (as :func:`plot_winning_set` draws one):
    where the run may be, having seen what that state records, and still meet the mission.

    Raises
    ------
    InvalidSetError
        For a result that is not a mission's, or ``dims`` as :func:`plot_winning_set` refuses them.
    """
    winning = np.asarray(result.winning)
    if winning.ndim != 2:
        raise InvalidSetError("plot_winning_by_automaton_state draws a mission's result (one winning set per "
                              "automaton state); for this result use plot_winning_set")
    grid = result.model.grid
    dims = _check_dims("plot_winning_by_automaton_state", grid.ndim, dims, "model")
    automaton = result.automaton
    count = automaton.n_states
    columns = min(count, 3)
    rows = -(-count // columns)
    fig = _figure((4.2 * columns + 1.0, 3.9 * rows + 0.9))
    axes = fig.subplots(rows, columns, squeeze=False, sharex=True, sharey=True)
    regions = {"obstacles": obstacles, "safe": safe, "labels": labels}
    image = None
    for q in range(count):
        ax = axes[q // columns, q % columns]
        image = _winning_axes(fig, ax, grid, winning[q], dims, regions, state_names, state_units, False)
        marks = [word for word, flag in (("initial", automaton.states[q] == automaton.initial),
                                         ("accepting", bool(automaton.accepting_mask[q]))) if flag]
        ax.set_title(f"{automaton.states[q]}{' (' + ', '.join(marks) + ')' if marks else ''}: "
                     f"{int(winning[q].sum())} cells", fontsize=9)
    for k in range(count, rows * columns):
        axes[k // columns, k % columns].set_visible(False)
    if grid.ndim > 2:
        fig.colorbar(image, ax=axes.ravel().tolist(), shrink=0.8, label=_share_label(grid, dims, state_names))
    _winning_legend(fig, grid)
    fig.suptitle(title or "Winning set per automaton state", fontsize=10)
    return fig


def _slice_cells(grid, dims, at) -> tuple[np.ndarray, dict[int, float]]:
    """Flat cell indices ``[i0, i1]`` of the slice through ``at`` along ``dims`` (the other coordinates
    fixed at the grid point nearest ``at``), and those fixed values."""
    at = grid.wrap(np.asarray(at, dtype=float)) if grid.periodic else np.asarray(at, dtype=float)
    fixed = {}
    index = []
    for d in range(grid.ndim):
        axis = grid.axis(d)
        if d in dims:
            index.append(np.arange(len(axis)))
        else:
            k = int(np.argmin(np.abs(axis - at[d])))
            fixed[d] = float(axis[k])
            index.append(np.array([k]))
    mesh = np.meshgrid(*index, indexing="ij")
    multi = np.stack([m.ravel() for m in mesh], axis=1)
    cells = grid.flat_index(multi).reshape(len(grid.axis(dims[0])), len(grid.axis(dims[1]))) if dims[0] < dims[1] \
        else grid.flat_index(multi).reshape(len(grid.axis(dims[1])), len(grid.axis(dims[0]))).T
    return cells, fixed


def _chosen_inputs(controller, cells: np.ndarray, automaton_state: int | None) -> tuple[np.ndarray, np.ndarray, str]:
    """Per cell: the input index the controller applies there (-1 for none), whether the cell wins,
    and which inputs these are, in words (the controller's choice, or the synthesized ones)."""
    result = controller.result
    flat = cells.ravel()
    if automaton_state is not None:
        return (result.control[automaton_state, flat].reshape(cells.shape),
                result.winning[automaton_state, flat].reshape(cells.shape), "synthesized (least-value) inputs")
    winning = result.winning[flat]
    try:
        _, inputs = controller.decide_many(controller.grid.point(flat))
        how = f"{Choice(controller.choose).value} inputs, as the controller chooses them"
    except ArgumentTypeError:          # a choice with memory (smooth, a function): the synthesized inputs
        inputs, how = np.asarray(result.control)[flat], "synthesized (least-value) inputs"
    return np.where(winning, inputs, -1).reshape(cells.shape), winning.reshape(cells.shape), how


def plot_controller(
    controller,
    *,
    dims: tuple[int, int] = (0, 1),
    at: Sequence[float] | None = None,
    input_dim: int | None = 0,
    automaton_state: str | None = None,
    obstacles: SetLike | Region | None = None,
    target: SetLike | Region | None = None,
    safe: SetLike | Region | None = None,
    labels: dict | None = None,
    state_names: Sequence[str] | None = None,
    state_units: Sequence[str | None] | None = None,
    input_names: Sequence[str] | None = None,
    input_units: Sequence[str | None] | None = None,
    title: str | None = None,
):
    """The controller's map on a slice: per cell of the two dimensions ``dims``, with the other
    coordinates fixed at the grid point nearest ``at`` (default: the middle of the grid; ``x0`` is a
    good choice), the colour of the input it applies there: input coordinate ``input_dim``'s value,
    or, with ``input_dim=None``, the input's index in ``model.inputs``. Losing cells are grey; winning
    cells that need no input (a reach target) are marked apart.

    A controller without memory is asked (:meth:`~symcontrol.control.controller.ConcreteController.decide_many`
    at each cell's centre); for one whose choice has memory (``smooth``, a function) the map shows the
    synthesized inputs, and for a mission's controller those of ``automaton_state`` (default: the
    initial one); the title says which.

    Raises
    ------
    InvalidSetError
        For a model with fewer than two state dimensions, ``dims`` that are not two of its
        dimensions, or an ``input_dim`` that is not an input coordinate.
    """
    import matplotlib  # lazy: matplotlib
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    if getattr(controller, "model", None) is None:   # a TableController (SCOTS's table) has no model to draw from
        raise ArgumentTypeError(f"plot_controller needs a controller refined from a result "
                                f"(ConcreteController(result)), got a {type(controller).__name__} with no model")
    grid, model = controller.grid, controller.model
    dims = _check_dims("plot_controller", grid.ndim, dims, "model")
    m = model.inputs.shape[1]
    if input_dim is not None and not 0 <= int(input_dim) < m:
        raise InvalidSetError(f"plot_controller: input_dim={input_dim} is not an input coordinate (0 .. {m - 1})")
    if at is None:
        at = (grid.first + grid.last) / 2
    q = None
    if np.asarray(controller.result.winning).ndim == 2:
        automaton = controller.result.automaton
        q = automaton.index(automaton_state if automaton_state is not None else automaton.initial)
    cells, fixed = _slice_cells(grid, dims, at)
    chosen, winning, how = _chosen_inputs(controller, cells, q)
    if input_dim is None:
        levels = np.arange(model.n_inputs, dtype=float)
        values = np.where(chosen >= 0, chosen, np.nan).astype(float)
        colour_label = "index of the input in model.inputs"
    else:
        levels = np.unique(model.inputs[:, input_dim])
        values = np.where(chosen >= 0, model.inputs[np.maximum(chosen, 0), input_dim], np.nan)
        colour_label = axis_label(input_names, input_units, int(input_dim), "u")
    fig = _figure()
    ax = fig.add_subplot()
    limits, extent = _extent(grid, dims)
    colours = matplotlib.colormaps["viridis"].resampled(max(len(levels), 2)).with_extremes(bad="lightgrey")
    half = np.diff(levels) / 2 if len(levels) > 1 else np.array([0.5])      # bins centred on the values
    edges = np.r_[levels[0] - half[0], levels[:-1] + half, levels[-1] + half[-1]]
    image = ax.imshow(values.T, origin="lower", cmap=colours, norm=BoundaryNorm(edges, colours.N),
                      interpolation="nearest", extent=extent)
    bar = fig.colorbar(image, ax=ax, shrink=0.8, label=colour_label)
    if len(levels) <= 12:
        bar.set_ticks(levels)
    no_input = winning & (chosen < 0)
    handles = [Patch(color="lightgrey", label="losing (no controller)")]
    if no_input.any():
        ax.imshow(np.ma.masked_where(~no_input.T, np.ones(no_input.T.shape)), origin="lower",
                  cmap=ListedColormap(["tab:red"]), alpha=0.55, interpolation="nearest", extent=extent)
        handles.append(Patch(color="tab:red", alpha=0.55, label="target: no input needed"))
    _draw_regions(ax, grid.ndim, dims, limits, obstacles=obstacles, target=target, safe=safe, labels=labels,
                  filled=False)
    _aspect(ax, limits, state_units, dims)
    ax.set_xlabel(axis_label(state_names, state_units, dims[0]))
    ax.set_ylabel(axis_label(state_names, state_units, dims[1]))
    region_handles, _ = ax.get_legend_handles_labels()
    fig.legend(handles=handles + region_handles, loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    where = ", ".join(f"{_name(state_names, d)} = {v:.3g}" + (f" {state_units[d]}" if state_units and
                                                               d < len(state_units) and state_units[d] else "")
                      for d, v in fixed.items())
    what = how + ("" if q is None else f" in automaton state {controller.result.automaton.states[q]!r}")
    heading = f"Controller: {colour_label} per cell\n{what}" + (f"\non the slice {where}" if where else "")
    ax.set_title(title or heading, fontsize=10)
    return fig


def save_figure(fig, stem: str | Path) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg``; returns both paths."""
    stem = Path(stem)
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    fig.savefig(paths[0], dpi=150)
    fig.savefig(paths[1])
    return paths
