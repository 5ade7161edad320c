"""Figures: the workspace with the closed-loop path (Figure 1 of the paper), the
input signals (Figure 2) and the winning set projected on two dimensions.

Uses matplotlib's object-oriented API (no pyplot, no display needed); every
function returns a :class:`matplotlib.figure.Figure` and :func:`save_figure`
writes it as PNG and SVG. The workspace and winning-set figures draw two state
dimensions (``dims``), so they need a system with at least two.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Sequence

import numpy as np

from symcontrol.core.errors import InvalidSetError
from symcontrol.space.region import Region
from symcontrol.space.sets import SetLike, as_region

__all__ = ["plot_workspace", "plot_inputs", "plot_winning_set", "save_figure"]

_LOSING_TEXT = "x0 is losing: no controller from x0,\nso no closed loop was run"


def _figure(size=(6.4, 6.0)):
    from matplotlib.figure import Figure  # lazy: matplotlib loads only when a figure is drawn

    return Figure(figsize=size, layout="constrained")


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


def _draw_boxes(ax, outline, dims: tuple[int, int], color: str, label: str, alpha: float) -> None:
    from matplotlib.patches import Rectangle  # lazy: matplotlib

    if outline is None:
        return
    first = True
    for box in outline:
        lo, hi = box.bounds_in(max(max(box.constrained_dims) + 1, max(dims) + 1))
        (x0, y0), (x1, y1) = lo[list(dims)], hi[list(dims)]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=color, edgecolor=color, alpha=alpha,
                               label=label if first else None))
        first = False


def _centre_text(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=11, color="darkred",
            bbox={"boxstyle": "round", "facecolor": "white", "edgecolor": "darkred", "alpha": 0.9})


def _draw_by_automaton_state(ax, trajectory, dims, memory, names) -> None:
    """The closed loop's path, each period in the colour of the automaton state it was driven in."""
    colours = matplotlib_colours(len(names))
    tau = trajectory.times[1] - trajectory.times[0]
    seen = set()
    for k in range(trajectory.n_steps):
        q = int(memory[k])
        if q < 0:
            continue
        path = trajectory.states_at(np.linspace(k * tau, (k + 1) * tau, 9))[:, list(dims)]
        ax.plot(path[:, 0], path[:, 1], color=colours[q], lw=1.3,
                label=f"automaton state {names[q]}" if q not in seen else None)
        seen.add(q)


def matplotlib_colours(count: int) -> list:
    """``count`` distinct colours of matplotlib's qualitative map."""
    import matplotlib  # lazy: matplotlib loads only when a figure is drawn

    cmap = matplotlib.colormaps["tab10"]
    return [cmap(k % 10) for k in range(count)]


def plot_workspace(
    trajectory,
    *,
    obstacles: SetLike | Region | None = None,
    target: SetLike | Region | None = None,
    contacts: Sequence | None = None,
    labels: dict | None = None,
    automaton_states: Sequence[str] | None = None,
    limits: Sequence[Sequence[float]] = ((0.0, 10.0), (0.0, 10.0)),
    dims: tuple[int, int] = (0, 1),
    title: str | None = None,
    note: str | None = None,
):
    """Figure 1: obstacles in blue, target in red, the closed-loop path and its sampling instants.

    ``contacts`` (from :meth:`~symcontrol.control.simulation.Trajectory.contacts`) are drawn in red
    over the path, with a cross where each goes deepest. When no period was simulated
    there is no closed loop to draw: only ``x0``, and, when ``x0`` is losing, a text
    saying so. ``note`` is added under the title (e.g. how long the path stayed in the
    target). ``labels`` (name -> region) are a mission's regions, drawn in green with their names.
    Any region is drawn by its outline of boxes cut to ``limits`` (an inequality, which has none,
    is not drawn).
    ``automaton_states`` (the names of a mission's automaton states) colours each period of
    the path by the automaton state it was driven in (:attr:`Trajectory.automaton_states`).

    Raises
    ------
    InvalidSetError
        For a system with fewer than two state dimensions, or ``dims`` that are not two
        of its dimensions.
    """
    n = trajectory.states.shape[1]
    dims = _check_dims("plot_workspace", n, dims, "trajectory")
    fig = _figure()
    ax = fig.add_subplot()
    _draw_boxes(ax, _outline(obstacles, n, dims, limits), dims, "tab:blue", "obstacles", 0.85)
    _draw_boxes(ax, _outline(target, n, dims, limits), dims, "tab:red", "target W", 0.85)
    legend = "mission regions"                # on the first label drawn
    for name, region in (labels or {}).items():
        outline = _outline(region, n, dims, limits)
        if region is target or outline is None:
            continue
        _draw_boxes(ax, outline, dims, "tab:green", legend, 0.35)
        legend = None
        lo, hi = outline.bounding_box(max(dims) + 1)
        ax.annotate(name, ((lo[dims[0]] + hi[dims[0]]) / 2, hi[dims[1]]), ha="center", va="bottom",
                    fontsize=10, color="darkgreen", weight="bold")
    pts = trajectory.states[:, list(dims)]
    memory = trajectory.automaton_states
    if trajectory.n_steps > 0 and automaton_states is not None and memory is not None:
        _draw_by_automaton_state(ax, trajectory, dims, memory, automaton_states)
    elif trajectory.n_steps > 0:
        path = trajectory.dense_states[:, list(dims)]
        ax.plot(path[:, 0], path[:, 1], color="black", lw=1.2, label="closed loop")
        ax.plot(pts[:, 0], pts[:, 1], ".", color="black", ms=3)
    x0 = ", ".join(f"{v:g}" for v in np.round(trajectory.states[0], 3))
    ax.plot(pts[0, 0], pts[0, 1], "o", color="tab:green", ms=7, label=f"x0 = ({x0})")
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
    ax.set_aspect("equal")
    ax.set_xlabel("x" if dims == (0, 1) else f"x{dims[0]}")
    ax.set_ylabel("y" if dims == (0, 1) else f"x{dims[1]}")
    fig.legend(loc="outside lower center", ncols=3, fontsize=8, frameon=False)
    heading = title or "Evolution of the vehicle"
    if note:
        heading += "\n" + "\n".join(textwrap.fill(line, 86) for line in note.splitlines())
    ax.set_title(heading, fontsize=10)
    return fig


def plot_inputs(trajectory, input_names: Sequence[str] = ("v0", "delta"), *, title: str | None = None):
    """Figure 2: the piecewise-constant input signals against time.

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
        ax.set_ylabel(input_names[i] if i < len(input_names) else f"u{i}")
        ax.grid(alpha=0.3)
    if not len(trajectory.inputs):
        why = (_LOSING_TEXT if trajectory.status == "initial-state-losing"
               else f"no input was applied (the run ended at x0: {trajectory.status})")
        for ax in axes:
            ax.set_yticks([])
            ax.set_xticks([])
        _centre_text(axes[0], why)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(title or "Evolution of the input signals", fontsize=10)
    return fig


def plot_states(trajectory, state_names: Sequence[str], dims: Sequence[int] | None = None, *,
                title: str | None = None):
    """Chosen state coordinates against time: the real path (between instants too) and the sampling
    instants, one panel each (the aircraft's landing: ``dims=(2, 0)`` for h and V)."""
    n = trajectory.states.shape[1]
    dims = list(range(n)) if dims is None else [int(d) for d in dims]
    for d in dims:
        if not 0 <= d < n:
            raise InvalidSetError(f"plot_states: dimension {d} is not a state dimension (0 .. {n - 1})")
    fig = _figure((7.0, 2.2 * len(dims) + 0.6))
    axes = fig.subplots(len(dims), 1, sharex=True, squeeze=False)[:, 0]
    for ax, d in zip(axes, dims):
        if trajectory.n_steps:
            ax.plot(trajectory.dense_times, trajectory.dense_states[:, d], color="black", lw=1.0)
        ax.plot(trajectory.times, trajectory.states[:, d], ".", color="tab:blue", ms=3)
        ax.set_ylabel(state_names[d] if d < len(state_names) else f"x{d}")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(title or "Evolution of the state", fontsize=10)
    return fig


def plot_winning_set(
    result,
    *,
    dims: tuple[int, int] = (0, 1),
    obstacles: SetLike | Region | None = None,
    target: SetLike | Region | None = None,
    title: str | None = None,
):
    """The winning set projected on two dimensions: the share of the other
    dimensions' grid points that are winning, per grid point of the projection.

    Raises
    ------
    InvalidSetError
        For a model with fewer than two state dimensions, or ``dims`` that are not two
        of its dimensions.
    """
    grid = result.model.grid
    dims = _check_dims("plot_winning_set", grid.ndim, dims, "model")
    winning = np.asarray(result.winning)
    if winning.ndim == 2:  # a mission: the winning cells of its initial automaton state
        winning = winning[result.automaton.index(result.automaton.initial)]
    win = winning.reshape(grid.shape)
    other = tuple(d for d in range(grid.ndim) if d not in dims)
    share = win.mean(axis=other) if other else win.astype(float)
    if dims[0] > dims[1]:
        share = share.T
    fig = _figure()
    ax = fig.add_subplot()
    ax0, ax1 = grid.axis(dims[0]), grid.axis(dims[1])
    e0, e1 = grid.eta[dims[0]] / 2, grid.eta[dims[1]] / 2
    image = ax.imshow(share.T, origin="lower", cmap="Greens", vmin=0, vmax=1, interpolation="nearest",
                      extent=(ax0[0] - e0, ax0[-1] + e0, ax1[0] - e1, ax1[-1] + e1))
    fig.colorbar(image, ax=ax, shrink=0.8, label="share of winning states")
    limits = [(ax0[0] - e0, ax0[-1] + e0), (ax1[0] - e1, ax1[-1] + e1)]
    _draw_boxes(ax, _outline(obstacles, grid.ndim, dims, limits), dims, "tab:blue", "obstacles", 0.9)
    _draw_boxes(ax, _outline(target, grid.ndim, dims, limits), dims, "tab:red", "target", 0.9)
    ax.set_aspect("equal")
    ax.set_xlabel(f"x{dims[0]}" if dims != (0, 1) else "x")
    ax.set_ylabel(f"x{dims[1]}" if dims != (0, 1) else "y")
    outside = " outside the target" if result.cells.target is not None else ""
    ax.set_title(title or f"Winning set ({result.n_winning} winning abstract states{outside})", fontsize=10)
    return fig


def save_figure(fig, stem: str | Path) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg``; returns both paths."""
    stem = Path(stem)
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    fig.savefig(paths[0], dpi=150)
    fig.savefig(paths[1])
    return paths
