"""Specifications in continuous space, and what they mean on the grid.

Targets, obstacles and safe sets are boxes (or unions, or cylinders over chosen
dimensions) of the real state space. :meth:`Specification.cells` turns them
into sets of abstract states for a chosen :class:`Semantics`:

``Semantics.GUARANTEED`` (default)
    The refined controller keeps the concrete state in the closed cell
    ``B_{eta/2}(x_q)`` of its abstract state at every sampling instant (the
    relation of :mod:`symcontrol.control.controller`). A cell counts as *target* only if
    it lies inside the target, as *safe* only if it lies inside the safe set and
    touches no obstacle. The guarantee then holds for the real system at the
    sampling instants.
``Semantics.EPSILON_CLOSE``
    The paper's reading: the grid point itself must lie in the target / outside
    the obstacles. The real system is only guaranteed to be within ``eta/2``
    (at most ``epsilon``) of a run that meets the specification.
``Semantics.SCOTS``
    SCOTS v0.2's example conventions: target cells lie inside the target as
    computed in floating point; a cell is unsafe when its centre lies in an
    obstacle grown by ``eta/2 + 1e-10``. Equal to GUARANTEED up to 1e-10 (SCOTS
    does not grow cells by its measurement error here, and neither does this).

With a measurement error ``z`` (growth-bound models), GUARANTEED semantics
grows every cell by ``z``: the controller only knows the state up to ``z``.

Behaviour between sampling instants is not part of any guarantee: the
abstractions of the paper relate states at the instants ``k tau`` only.

Examples
--------
>>> from symcontrol import Box, Grid
>>> from symcontrol.specs.spec import ReachAvoid, Semantics
>>> g = Grid(Box([0], [1]), 0.25)
>>> spec = ReachAvoid(Box([0.6], [1.0]))
>>> spec.cells(g, Semantics.GUARANTEED).target.tolist()      # cell [0.875, 1.125] sticks out
[False, False, False, True, False]
>>> spec.cells(g, Semantics.EPSILON_CLOSE).target.tolist()   # centres 0.75 and 1.0 are inside
[False, False, False, True, True]
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from symcontrol.core.errors import InvalidSetError, SpecificationError
from symcontrol.space.grid import Grid
from symcontrol.space.sets import SetLike, as_union

__all__ = [
    "Semantics",
    "as_semantics",
    "CellSpec",
    "Specification",
    "Safety",
    "Reach",
    "ReachAvoid",
    "ReachAndStay",
]


class Semantics(str, enum.Enum):
    """How continuous sets are read on the grid (see the module docstring)."""

    GUARANTEED = "guaranteed"
    EPSILON_CLOSE = "epsilon-close"
    SCOTS = "scots"


def as_semantics(value: Semantics | str) -> Semantics:
    """A :class:`Semantics` from itself or its name; a clear error otherwise."""
    try:
        return Semantics(value)
    except ValueError:
        names = ", ".join(repr(m.value) for m in Semantics)
        raise SpecificationError(f"semantics must be one of {names}, got {value!r}") from None


_RELATIONS = {
    Semantics.GUARANTEED: ("inside", "touching"),
    Semantics.EPSILON_CLOSE: ("centre", "centre"),
    Semantics.SCOTS: ("scots-inside", "scots-touching"),
}


@dataclass(frozen=True)
class CellSpec:
    """A specification on the grid: boolean arrays over the grid's cells (flattened)."""

    kind: str
    safe: np.ndarray
    target: np.ndarray | None
    semantics: Semantics


@dataclass(frozen=True)
class Specification:
    """Base class: ``safe`` restricts the state space, ``obstacles`` are removed from it."""

    safe: SetLike | None = field(default=None, kw_only=True)
    obstacles: SetLike | None = field(default=None, kw_only=True)

    kind = "safety"

    def __post_init__(self) -> None:
        if type(self) is Specification:
            raise SpecificationError(
                "Specification is the base class: use Safety, Reach, ReachAvoid or ReachAndStay"
            )
        if isinstance(self, Reach) and self.obstacles is not None:
            raise SpecificationError(
                "Reach has no obstacles (eventually reach the target, nothing else); "
                "use ReachAvoid(target, obstacles=...) to avoid them on the way"
            )
        if hasattr(self, "target") and self.target is None:
            raise SpecificationError(f"{type(self).__name__} needs a target set, got None")
        from symcontrol.space.regions import Inequality, Intersection

        for name in ("safe", "obstacles", "target"):
            value = getattr(self, name, None)
            if isinstance(value, (Inequality, Intersection)):
                continue                   # a region decided per cell by interval arithmetic
            if value is not None:
                try:
                    union = as_union(value)
                except InvalidSetError as error:
                    raise SpecificationError(
                        f"{type(self).__name__}'s {name} must be a set (a Box, a BoxUnion or a sequence of "
                        f"boxes): {error}"
                    ) from None
                object.__setattr__(self, name, union)

    @property
    def target_set(self) -> SetLike | None:
        return None

    def _default_safe(self, grid: Grid) -> SetLike | None:
        """The safe set when ``safe`` is not given: none (only the obstacles and D restrict)."""
        return None

    def cells(
        self,
        grid: Grid,
        semantics: Semantics | str = Semantics.GUARANTEED,
        *,
        measurement_error: Sequence[float] | None = None,
    ) -> CellSpec:
        """The specification on ``grid``: safe and target cells under ``semantics``.

        With ``measurement_error`` z the refined controller only knows the state up
        to z, so under guaranteed semantics a grid point stands for its cell grown
        by z (radius eta/2 + z).
        """
        semantics = as_semantics(semantics)
        inner, outer = _RELATIONS[semantics]
        grow = measurement_error if semantics == Semantics.GUARANTEED else None
        safe = np.ones(grid.shape, dtype=bool) if grid.domain_mask is None else grid.domain_mask.copy()
        safe_set = self.safe if self.safe is not None else self._default_safe(grid)
        if safe_set is not None:
            safe &= _cells(safe_set, grid, inner, grow)
        if self.obstacles is not None:
            safe &= ~_cells(self.obstacles, grid, outer, grow)
        target = None
        if self.target_set is not None:
            target = _cells(self.target_set, grid, inner, grow)
            if grid.domain_mask is not None:
                target &= grid.domain_mask
            target = target.reshape(-1)
        return CellSpec(self.kind, safe.reshape(-1), target, semantics)


def _cells(region, grid: Grid, relation: str, grow) -> np.ndarray:
    """Cells of ``grid`` in ``relation`` to ``region``: a set by :meth:`Grid.cell_mask`; an inequality
    region (or an intersection with one) by interval arithmetic over each cell -- inside where
    ``g <= 0`` on the whole cell, touching unless ``g > 0`` on the whole cell, centre at the point."""
    from symcontrol.space.regions import Inequality, Intersection, cell_truth, contains

    if not isinstance(region, (Inequality, Intersection)):
        return grid.cell_mask(as_union(region), relation, grow=grow)
    if relation == "inside":
        return (cell_truth(region, grid, grow) == 1).reshape(grid.shape)
    if relation == "touching":
        return (cell_truth(region, grid, grow) != 0).reshape(grid.shape)
    if relation == "centre":
        return contains(region, grid.all_points(), grid.period).reshape(grid.shape)
    raise SpecificationError(f"an inequality region is decided soundly, not by SCOTS's rule ({relation!r}): "
                             "use the exact cover (no SCOTS profile)")


@dataclass(frozen=True)
class Safety(Specification):
    """Always stay in ``safe`` and away from ``obstacles`` (invariance, a greatest fixed point).

    Without ``safe`` the safe set is the domain D: under guaranteed semantics only the
    cells inside D are safe (a cell sticking out of D is not).
    """

    kind = "safety"

    def _default_safe(self, grid: Grid) -> SetLike | None:
        # "Always stay safe" with no safe set means: always stay in the domain D, read as any set is.
        return grid.domain


@dataclass(frozen=True)
class _WithTarget(Specification):
    target: SetLike

    @property
    def target_set(self) -> SetLike | None:
        return self.target


@dataclass(frozen=True)
class Reach(_WithTarget):
    """Eventually reach ``target`` (no safety constraint beyond the domain)."""

    kind = "reach"


@dataclass(frozen=True)
class ReachAvoid(_WithTarget):
    """Reach ``target`` while staying safe until then (a least fixed point)."""

    kind = "reach-avoid"


@dataclass(frozen=True)
class ReachAndStay(_WithTarget):
    """Stay safe always, and from some time on stay in ``target`` forever (``<>[] target``).

    Solved by the nested fixed point ``mu X. nu Y. (T n Safe n Cpre(Y)) u (Safe n Cpre(X))``.
    """

    kind = "reach-and-stay"
