"""Specifications in continuous space, and what they mean on the grid.

Targets, obstacles and safe sets are regions of the real state space: boxes, unions,
cylinders over chosen dimensions, inequality sets and intersections
(:mod:`symcontrol.space`). :meth:`Specification.cells` turns them into sets of
abstract states for a chosen :class:`~symcontrol.specs.semantics.Semantics`, through
the one reading of :func:`symcontrol.specs.semantics.read`.

Behaviour between sampling instants is not part of any guarantee: the
abstractions of the paper relate states at the instants ``k tau`` only.

Examples
--------
>>> from symcontrol import Box, Grid
>>> from symcontrol.specs.spec import ReachAvoid
>>> g = Grid(Box([0], [1]), 0.25)
>>> spec = ReachAvoid(Box([0.6], [1.0]))
>>> spec.cells(g, "guaranteed").target.tolist()      # cell [0.875, 1.125] sticks out
[False, False, False, True, False]
>>> spec.cells(g, "epsilon-close").target.tolist()   # centres 0.75 and 1.0 are inside
[False, False, False, True, True]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Sequence

import numpy as np

from symcontrol.core.errors import FileFormatError, InvalidSetError, SpecificationError
from symcontrol.core.registry import register
from symcontrol.space.region import Region, region_from_record
from symcontrol.space.sets import SetLike, as_region
from symcontrol.specs.semantics import Role, Semantics, as_semantics, read

__all__ = [
    "CellSpec",
    "Specification",
    "Safety",
    "Reach",
    "ReachAvoid",
    "ReachAndStay",
    "spec_from_record",
]


@dataclass(frozen=True)
class CellSpec:
    """A specification on the grid: boolean arrays over the grid's cells (flattened)."""

    kind: str
    safe: np.ndarray
    target: np.ndarray | None
    semantics: Semantics


_KINDS: dict[str, type["Specification"]] = {}


class Specification:
    """Base class: a specification's sets, and their cells on a grid.

    ``safe`` restricts the state space, ``obstacles`` are removed from it; a subclass with a
    target reads it as a set to keep to. Each subclass names its ``kind`` (the kind of its
    fixed point, also written in files).
    """

    kind: ClassVar[str] = ""
    safe: Region | None
    obstacles: Region | None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("kind") and not cls.__name__.startswith("_"):
            register(_KINDS, cls.kind, cls, "the specification kind")

    def __init__(self, *args, **kwargs) -> None:
        raise SpecificationError(
            "Specification is the base class: use Safety, Reach, ReachAvoid, ReachAndStay or Mission"
        )

    def __post_init__(self) -> None:
        if not isinstance(getattr(self, "between_instants", False), bool):
            raise SpecificationError(f"between_instants must be True or False, got {self.between_instants!r}")
        for name in ("safe", "obstacles", "target"):
            value = getattr(self, name, None)
            if value is None:
                if name == "target" and hasattr(self, "target"):
                    raise SpecificationError(f"{type(self).__name__} needs a target set, got None")
                continue
            try:
                region = as_region(value)
            except InvalidSetError as error:
                raise SpecificationError(
                    f"{type(self).__name__}'s {name} must be a region (a Box, a BoxUnion, a sequence of boxes, "
                    f"an Inequality or an Intersection): {error}"
                ) from None
            object.__setattr__(self, name, region)

    @property
    def target_set(self) -> Region | None:
        return None

    def _default_safe(self, grid) -> SetLike | None:
        """The safe set when ``safe`` is not given: none (only the obstacles and D restrict)."""
        return None

    def regions(self) -> dict[str, Region]:
        """The regions it reads, by the name of the argument that gave each (``target``, ``safe``, ...)."""
        named = {"target": self.target_set, "safe": self.safe, "obstacles": self.obstacles}
        return {name: region for name, region in named.items() if region is not None}

    def cells(self, grid, semantics: Semantics | str = Semantics.GUARANTEED, *,
              measurement_error: Sequence[float] | None = None) -> CellSpec:
        """The specification on ``grid``: safe and target cells under ``semantics``.

        With ``measurement_error`` z the refined controller only knows the state up
        to z, so under guaranteed semantics a grid point stands for its cell grown
        by z (radius eta/2 + z).
        """
        semantics = as_semantics(semantics)
        safe = np.ones(grid.shape, dtype=bool) if grid.domain_mask is None else grid.domain_mask.copy()
        safe_set = self.safe if self.safe is not None else self._default_safe(grid)
        if safe_set is not None:
            safe &= read(safe_set, grid, semantics, Role.KEEP, measurement_error)
        safe &= ~self.avoided(grid, semantics, measurement_error)
        target = None
        if self.target_set is not None:
            target = read(self.target_set, grid, semantics, Role.KEEP, measurement_error)
            if grid.domain_mask is not None:
                target &= grid.domain_mask
            target = target.reshape(-1)
        return CellSpec(self.kind, safe.reshape(-1), target, semantics)

    def avoided(self, grid, semantics: Semantics | str = Semantics.GUARANTEED,
                measurement_error: Sequence[float] | None = None) -> np.ndarray:
        """Boolean array over ``grid.shape``: the cells its obstacles make unsafe (what a model built
        with ``avoid=`` this specification skips)."""
        if self.obstacles is None:
            return np.zeros(grid.shape, dtype=bool)
        return read(self.obstacles, grid, semantics, Role.AVOID, measurement_error)

    # -- files ------------------------------------------------------------------------------------
    def record(self) -> dict:
        """The specification as JSON-ready data (its regions' records)."""
        out = {"kind": self.kind, "safe": _record(self.safe), "obstacles": _record(self.obstacles)}
        if self.target_set is not None:
            out["target"] = _record(self.target_set)
        if getattr(self, "between_instants", False):
            out["between_instants"] = True
        return out

    @staticmethod
    def _sets_of_record(data: dict) -> dict:
        """``safe=`` and ``obstacles=`` of a :meth:`record` (a mission's too)."""
        return {"safe": _region(data["safe"]), "obstacles": _region(data["obstacles"])}

    @classmethod
    def from_record(cls, data: dict) -> "Specification":
        common = cls._sets_of_record(data)
        if data.get("between_instants"):
            common["between_instants"] = True
        if "target" in data:
            return cls(_region(data["target"]), **common)
        return cls(**common)


def _record(region: Region | None):
    return None if region is None else region.record()


def _region(data) -> Region | None:
    return None if data is None else region_from_record(data)


def spec_from_record(data: dict) -> Specification:
    """The specification a :meth:`Specification.record` wrote."""
    kind = data.get("kind")
    if kind not in _KINDS:
        raise FileFormatError(f"unknown specification kind {kind!r}")
    return _KINDS[kind].from_record(data)


@dataclass(frozen=True)
class Safety(Specification):
    """Always stay in ``safe`` and away from ``obstacles`` (invariance, a greatest fixed point).

    Without ``safe`` the safe set is the domain D: under guaranteed semantics only the
    cells inside D are safe (a cell sticking out of D is not).
    """

    safe: Region | None = None
    obstacles: Region | None = field(default=None, kw_only=True)
    #: ``True``: the obstacles are avoided, and the safe set kept, at every time, not only at the
    #: sampling instants (synthesis reads the model's tubes: :mod:`symcontrol.abstraction.tubes`).
    between_instants: bool = field(default=False, kw_only=True)

    kind = "safety"

    def _default_safe(self, grid) -> SetLike | None:
        # "Always stay safe" with no safe set means: always stay in the domain D, read as any set is.
        return grid.domain


@dataclass(frozen=True)
class _WithTarget(Specification):
    target: Region
    safe: Region | None = field(default=None, kw_only=True)
    obstacles: Region | None = field(default=None, kw_only=True)
    #: ``True``: the obstacles are avoided, and the safe set kept, at every time, not only at the
    #: sampling instants (synthesis reads the model's tubes: :mod:`symcontrol.abstraction.tubes`).
    between_instants: bool = field(default=False, kw_only=True)

    @property
    def target_set(self) -> Region | None:
        return self.target


@dataclass(frozen=True)
class Reach(_WithTarget):
    """Eventually reach ``target`` (no safety constraint beyond the domain)."""

    kind = "reach"

    def __post_init__(self) -> None:
        if self.obstacles is not None:
            raise SpecificationError(
                "Reach has no obstacles (eventually reach the target, nothing else); "
                "use ReachAvoid(target, obstacles=...) to avoid them on the way"
            )
        super().__post_init__()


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
