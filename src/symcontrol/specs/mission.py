"""Missions: a deterministic automaton over labelled regions, always avoiding obstacles.

A :class:`Mission` names regions of the state space (labels) and gives a
deterministic automaton over them (:mod:`symcontrol.specs.automata`). Synthesis
solves it on the product of a symbolic model and the automaton
(:mod:`symcontrol.synthesis.product`); its controller carries the automaton state
(:mod:`symcontrol.control.mission`).

Obstacles and the safe set of the mission hold at every sampling instant, in
every automaton state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from symcontrol.core.errors import SpecificationError
from symcontrol.space.region import Region, region_from_record
from symcontrol.space.sets import as_region
from symcontrol.specs.automata import Automaton
from symcontrol.specs.semantics import Semantics, truth
from symcontrol.specs.spec import Specification

__all__ = ["Mission"]


@dataclass(frozen=True, eq=False)
class Mission(Specification):
    """A deterministic automaton over labelled regions, always avoiding ``obstacles``.

    Parameters
    ----------
    automaton
        An :class:`~symcontrol.specs.automata.Automaton` (or a pattern:
        :func:`~symcontrol.specs.automata.sequence`, :func:`~symcontrol.specs.automata.patrol`, ...).
    labels
        Label name -> region (a box, a union, an
        :class:`~symcontrol.space.regions.Inequality` or an
        :class:`~symcontrol.space.regions.Intersection`); every label the automaton reads
        must be defined.
    """

    automaton: Automaton = None          # defaults only so that Mission() says what it needs
    labels: Mapping[str, Region] = field(default_factory=dict)
    safe: Region | None = field(default=None, kw_only=True)
    obstacles: Region | None = field(default=None, kw_only=True)

    kind = "mission"

    def __post_init__(self) -> None:
        if not isinstance(self.automaton, Automaton):
            raise SpecificationError(f"Mission needs an Automaton, got {self.automaton!r}")
        if not isinstance(self.labels, Mapping):
            raise SpecificationError(f"Mission labels must map names to regions, got {self.labels!r}")
        regions = {}
        for name, region in self.labels.items():
            try:
                regions[str(name)] = as_region(region)
            except Exception as error:  # noqa: BLE001 -- name the label whose region is malformed
                raise SpecificationError(f"Mission label {name!r} must be a region: {error}") from None
        missing = sorted(set(self.automaton.labels) - set(regions))
        if missing:
            raise SpecificationError(f"the automaton reads labels {missing} that the mission does not define")
        object.__setattr__(self, "labels", MappingProxyType(regions))
        super().__post_init__()

    def regions(self) -> dict[str, Region]:
        return {**super().regions(), **{f"label {name!r}": region for name, region in self.labels.items()}}

    def label_truth(self, grid, semantics: Semantics | str = Semantics.GUARANTEED,
                    measurement_error: Sequence[float] | None = None) -> dict[str, np.ndarray]:
        """Per label, an int8 array over the cells of :class:`~symcontrol.space.region.Truth` values
        (:func:`symcontrol.specs.semantics.truth`): inside, outside, or across the border.

        Under epsilon-close semantics a cell reads the label of its grid point (never the border).
        """
        return {name: truth(region, grid, semantics, measurement_error) for name, region in self.labels.items()}

    def record(self) -> dict:
        out = super().record()
        out["automaton"] = self.automaton.record()
        out["labels"] = {name: region.record() for name, region in self.labels.items()}
        return out

    @classmethod
    def from_record(cls, data: dict) -> "Mission":
        labels = {name: region_from_record(region) for name, region in data["labels"].items()}
        return cls(Automaton.from_record(data["automaton"]), labels, **cls._sets_of_record(data))
