"""Whether states, inputs and regions sit where a problem needs them: checks made before anything is built.

A state outside the grid, an abstract input outside ``U``, or a region that misses the domain D
would otherwise run to a confusing end ("x0 is losing", "no safe abstract state"); these checks
say what is wrong, with the numbers, while the user can still fix the call or the file.

Examples
--------
>>> import math
>>> from symcontrol.space.grid import Grid
>>> from symcontrol.space.sets import Box
>>> grid = Grid(Box([-math.pi, -1], [math.pi, 1]), [0.2, 0.2])
>>> check_state([math.pi, 0.0], grid, names=["theta", "omega"])
Traceback (most recent call last):
...
symcontrol.InvalidSetError: x0 = [3.141592653589793, 0.0] is outside the grid: theta = 3.141592653589793 is outside its cells, which cover [-3.1, 3.1] (grid points -3 ... 3, eta 0.2); theta's domain [-3.141592653589793, 3.141592653589793] spans a full turn: if theta is an angle, make it periodic
"""

from __future__ import annotations

import math
import warnings
from typing import Callable, Sequence

import numpy as np

from symcontrol.core.errors import InvalidSetError
from symcontrol.space.sets import SetLike, as_union

__all__ = ["check_state", "check_inputs", "check_region_in_domain", "RegionOutsideDomainWarning"]

#: Domain widths read as a full turn: 2 pi (radians) and 360 (degrees).
_TURNS = (2.0 * math.pi, 360.0)


class RegionOutsideDomainWarning(UserWarning):
    """A region sticks out of the domain D: the part outside is never reached by the model."""


def _name(names: Sequence[str] | None, d: int) -> str:
    return names[d] if names is not None else f"x[{d}]"


def _full_turn(width: float) -> bool:
    return any(abs(width - turn) <= 1e-9 * turn for turn in _TURNS)


def check_state(x, grid, *, what: str = "x0", names: Sequence[str] | None = None,
                periodic_fix: Callable[[str], str] | None = None) -> None:
    """An :class:`~symcontrol.core.errors.InvalidSetError` unless the state ``x`` lies in a cell of
    ``grid`` inside the domain, naming the coordinate that misses and its cells' extent; a
    coordinate whose domain spans a full turn (2 pi, 360) gets the hint to make it periodic
    (``periodic_fix(name)`` words it, for example as a problem-file key)."""
    xv = np.asarray(x, dtype=float).reshape(-1)
    if xv.shape != (grid.ndim,):
        raise InvalidSetError(f"{what} must have {grid.ndim} coordinates, got {xv.tolist()}")
    if not np.all(np.isfinite(xv)):
        raise InvalidSetError(f"{what} must be finite, got {xv.tolist()}")
    if grid.containing_cells(xv).size:   # a cell of the model holds it (cells reach half a cell past D)
        return
    half = grid.eta / 2
    lower, upper = grid.domain.bounding_box(grid.ndim)
    for d in range(grid.ndim):
        if d in grid.periodic or grid._containing_axis(d, float(xv[d])).size:
            continue
        name = _name(names, d)
        message = (f"{what} = {xv.tolist()} is outside the grid: {name} = {float(xv[d])!r} is outside its cells, "
                   f"which cover [{float(grid.first[d] - half[d]):.6g}, {float(grid.last[d] + half[d]):.6g}] "
                   f"(grid points {float(grid.first[d]):.6g} ... {float(grid.last[d]):.6g}, eta {float(grid.eta[d]):.6g})")
        if _full_turn(float(upper[d] - lower[d])):
            message += (f"; {name}'s domain [{float(lower[d])!r}, {float(upper[d])!r}] spans a full turn: if {name} "
                        "is an angle, make it periodic")
            if periodic_fix is not None:
                message += f" ({periodic_fix(name)})"
        raise InvalidSetError(message)
    if bool(grid.domain.contains(xv[None, :], grid.period if grid.periodic else None)[0]):
        raise InvalidSetError(f"{what} = {xv.tolist()} lies in D, but the centre of its cell does not, so that "
                              "cell is not a state of the model (D is a union of boxes): move x0, or change eta so "
                              "that its cell's centre lies in D")
    raise InvalidSetError(f"{what} = {xv.tolist()} is outside the domain D (in a hole of it)")


def check_inputs(inputs: np.ndarray, input_set: SetLike | None, *, what: str = "inputs") -> None:
    """An :class:`~symcontrol.core.errors.InvalidSetError` naming the first abstract inputs (rows of
    ``inputs``) outside the system's ``input_set`` U: the model would use inputs the system does not
    have. Within a billionth of a bound counts as on it (``k_first mu + i mu`` may round an ulp past
    the bound a lattice point stands on)."""
    if input_set is None:
        return
    union = as_union(input_set)
    m = inputs.shape[1]
    inside = np.zeros(len(inputs), dtype=bool)
    for box in union:
        lo, hi = box.bounds_in(m)
        slack_lo = np.where(np.isfinite(lo), 1e-9 * np.maximum(1.0, np.abs(lo)), 0.0)
        slack_hi = np.where(np.isfinite(hi), 1e-9 * np.maximum(1.0, np.abs(hi)), 0.0)
        inside |= np.all((inputs >= lo - slack_lo) & (inputs <= hi + slack_hi), axis=1)
    if np.all(inside):
        return
    bad = np.flatnonzero(~inside)
    shown = ", ".join(str(inputs[j].tolist()) for j in bad[:3])
    lower, upper = union.bounding_box(inputs.shape[1])
    raise InvalidSetError(
        f"{len(bad)} of the {len(inputs)} {what} lie outside the system's input_set U (within "
        f"{lower.tolist()} .. {upper.tolist()}), e.g. {shown}",
        fix=("use lattice_points(system.input_set, mu), or widen input_set",
             "keep the inputs within [inputs] lower, upper"))


def check_region_in_domain(region, grid, what: str, names: Sequence[str] | None = None, *,
                           stacklevel: int = 2) -> None:
    """An :class:`~symcontrol.core.errors.InvalidSetError` when a region made of boxes misses the
    extent of the grid's cells entirely (no cell can ever be in it), a
    :class:`RegionOutsideDomainWarning` when it sticks out of it (that part is never reached). The
    cells reach half a cell past the domain D, and count there. Only the dimensions a box
    constrains are compared; regions not made of boxes (inequalities) are decided cell by cell and
    not checked here. A periodic coordinate is not compared: the grid reads it modulo its turn, so
    a box written past the seam (``[2.8, 3.5]`` on ``[-pi, pi]``) holds the cells its wrapped copy
    holds."""
    boxes = region.as_boxes() if hasattr(region, "as_boxes") else None
    if boxes is None:
        return
    n, periodic = grid.ndim, grid.periodic
    lower, upper = grid.first - grid.eta / 2, grid.last + grid.eta / 2
    meets, out = False, []
    compared = np.array([d not in periodic for d in range(n)], dtype=bool)
    for box in boxes:
        lo, hi = box.bounds_in(n)
        if np.all(((lo <= upper) & (hi >= lower)) | ~compared):
            meets = True
        for d in box.constrained_dims:
            if compared[d] and (lo[d] < lower[d] or hi[d] > upper[d]):
                out.append(d)
    if not meets:
        raise InvalidSetError(
            f"{what} misses the domain: its boxes {[b.record()['box'] for b in boxes]} have no point in the "
            f"grid's cells, which cover {_extent(lower, upper)} (check the coordinates, their order and dims)")
    if out:
        dims = ", ".join(_name(names, d) for d in sorted(set(out)))
        warnings.warn(f"{what} sticks out of the domain in {dims} (the grid's cells cover {_extent(lower, upper)}): "
                      "only its part on the cells counts", RegionOutsideDomainWarning, stacklevel=stacklevel)


def _extent(lower: np.ndarray, upper: np.ndarray) -> str:
    return " x ".join(f"[{float(a):.6g}, {float(b):.6g}]" for a, b in zip(lower, upper))
