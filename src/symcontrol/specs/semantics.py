"""How continuous sets are read on the grid: one table from semantics and role to reading.

A specification's sets become sets of abstract states under a :class:`Semantics`:

``Semantics.GUARANTEED`` (default)
    The refined controller keeps the concrete state in the closed cell
    ``B_{eta/2}(x_q)`` of its abstract state at every sampling instant (the
    relation of :mod:`symcontrol.control.controller`). A cell counts as *target*
    (or *safe*) only if it lies inside the target (the safe set), and as unsafe
    if it touches an obstacle. With a measurement error ``z`` (growth-bound
    models) every cell is grown by ``z``: the controller knows the state only up to
    ``z``. The guarantee then holds for the real system at the sampling instants.
``Semantics.EPSILON_CLOSE``
    The paper's reading: the grid point itself must lie in the target / outside
    the obstacles. The real system is only guaranteed to be within ``eta/2``
    (at most ``epsilon``) of a run that meets the specification.
``Semantics.SCOTS``
    SCOTS v0.2's example conventions, for models built with ``profile=sc.SCOTS``
    (synthesis picks it for them; there is no need to name it): target cells lie
    inside the target as computed in floating point; a cell is unsafe when its centre
    lies in an obstacle grown by ``eta/2 + 1e-10``. Equal to GUARANTEED up to 1e-10.
    Defined for boxes only.

:func:`read` is the one place where a semantics and a role -- a set to *keep* to
(targets, safe sets) or to *avoid* (obstacles) -- give the cells: the specifications,
``avoid=`` of the model constructions and the labels of missions (:func:`truth`) all
ask it.
"""

from __future__ import annotations

import enum

import numpy as np

from symcontrol.core.checks import member
from symcontrol.core.errors import SpecificationError
from symcontrol.space.region import Reading
from symcontrol.space.sets import as_region

__all__ = ["Semantics", "as_semantics", "Role", "reading", "read", "truth"]


class Semantics(str, enum.Enum):
    """How continuous sets are read on the grid (see the module docstring)."""

    GUARANTEED = "guaranteed"
    EPSILON_CLOSE = "epsilon-close"
    SCOTS = "scots"


def as_semantics(value: Semantics | str) -> Semantics:
    """A :class:`Semantics` from itself or its name; a clear error otherwise."""
    return member(Semantics, value, SpecificationError, "semantics must be one of {names}, got {value}")


class Role(enum.Enum):
    """What a specification does with a set."""

    #: Targets and safe sets: a cell stands for the set only where it surely lies in it.
    KEEP = "keep"
    #: Obstacles: every cell that may meet the set is unsafe.
    AVOID = "avoid"


_READINGS = {
    Semantics.GUARANTEED: {Role.KEEP: Reading.INNER, Role.AVOID: Reading.OUTER},
    Semantics.EPSILON_CLOSE: {Role.KEEP: Reading.CENTRE, Role.AVOID: Reading.CENTRE},
    Semantics.SCOTS: {Role.KEEP: Reading.SCOTS_INNER, Role.AVOID: Reading.SCOTS_OUTER},
}


def reading(semantics: Semantics | str, role: Role) -> Reading:
    """The cells that stand for a set of ``role`` under ``semantics``."""
    return _READINGS[as_semantics(semantics)][role]


def _grow(semantics: Semantics, measurement_error):
    # only guaranteed semantics promises the real state: it alone grows cells by the measurement error
    return measurement_error if semantics == Semantics.GUARANTEED else None


def read(region, grid, semantics: Semantics | str, role: Role, measurement_error=None) -> np.ndarray:
    """Boolean array over ``grid.shape``: the cells that stand for ``region`` in ``role`` under
    ``semantics`` (cells grown by ``measurement_error`` under guaranteed semantics)."""
    semantics = as_semantics(semantics)
    return as_region(region).cells(grid, reading(semantics, role), _grow(semantics, measurement_error))


def truth(region, grid, semantics: Semantics | str, measurement_error=None) -> np.ndarray:
    """Per cell (flat ``int8``), the three-valued :class:`~symcontrol.space.region.Truth` of a label:
    the region's own cell truth (cells grown under guaranteed semantics), or under epsilon-close
    semantics the truth at the grid point (never across the border)."""
    semantics = as_semantics(semantics)
    region = as_region(region)
    if semantics == Semantics.EPSILON_CLOSE:      # Truth.INSIDE / OUTSIDE at the grid points (the centre reading)
        return region.cells(grid, reading(semantics, Role.KEEP)).reshape(-1).astype(np.int8)
    return region.cell_truth(grid, _grow(semantics, measurement_error))
