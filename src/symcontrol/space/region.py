"""The region protocol: every set of the state space answers for itself, on points and on cells.

A specification needs, per grid cell, whether the cell lies inside a region, outside
it, or across its boundary; a controller and a check need whether a point lies in it.
Every region type -- :class:`~symcontrol.space.sets.Box`,
:class:`~symcontrol.space.sets.BoxUnion`, :class:`~symcontrol.space.regions.Inequality`,
:class:`~symcontrol.space.regions.Intersection`, and the next ones -- is a
:class:`Region` and answers three questions itself:

* :meth:`Region.contains` -- which points lie in it;
* :meth:`Region.cell_truth` -- per closed cell of a grid, a :class:`Truth`: inside,
  outside, or across the border. It must be *sound*: ``INSIDE`` only if every point of
  the closed cell lies in the region, ``OUTSIDE`` only if none does (``BORDER`` is
  always allowed). Periodic coordinates are read as the grid reads them; the grid's
  geometry says which copies a turn away a cell or a set has (:class:`~symcontrol.space.grid.Grid`);
* :meth:`Region.check_dimension` -- whether it lies in the state space at hand;
* :meth:`Region.record` -- its record for files (:func:`region_from_record` reads it back).

:meth:`Region.cells` turns the truth into the cells of one :class:`Reading`: the
*inner* cells (inside the region: targets and safe sets under guaranteed semantics),
the *outer* cells (meeting it: obstacles), the *centre* cells (whose grid point lies
in it: the paper's epsilon-close reading), or SCOTS v0.2's floating-point rules, which
are defined for boxes only (any other region refuses them). Which reading a role takes
under which semantics is decided in one place, :func:`symcontrol.specs.semantics.read`.

A new region type is one subclass, in one module of this package, with its own
``record_key``; it registers itself for :func:`region_from_record` by being defined
(the package imports every region module).
"""

from __future__ import annotations

import abc
import enum
from typing import Any, ClassVar

import numpy as np

from symcontrol.core.checks import member
from symcontrol.core.errors import FileFormatError, InvalidSetError, SpecificationError
from symcontrol.core.registry import register

__all__ = ["Region", "Truth", "Reading", "region_from_record"]


class Truth(enum.IntEnum):
    """Where a closed cell lies with respect to a region (stored as ``int8`` arrays over cells)."""

    #: No point of the cell lies in the region.
    OUTSIDE = 0
    #: Every point of the cell lies in the region.
    INSIDE = 1
    #: Not decided either way: the cell may lie across the region's boundary.
    BORDER = 2


class Reading(str, enum.Enum):
    """Which cells of a grid stand for a region."""

    #: The closed cell lies inside the region (an inner approximation).
    INNER = "inside"
    #: The closed cell meets the region (an outer approximation).
    OUTER = "touching"
    #: The grid point itself lies in the region.
    CENTRE = "centre"
    #: SCOTS v0.2's rule for targets, in floating point (boxes only).
    SCOTS_INNER = "scots-inside"
    #: SCOTS v0.2's rule for obstacles: the centre in the box grown by eta/2 + 1e-10 (boxes only).
    SCOTS_OUTER = "scots-touching"

    @property
    def scots(self) -> bool:
        return self in (Reading.SCOTS_INNER, Reading.SCOTS_OUTER)


def as_reading(reading) -> Reading:
    """``reading`` as a :class:`Reading` (the enum or its text); an
    :class:`~symcontrol.core.errors.InvalidSetError` naming the readings otherwise."""
    return member(Reading, reading, InvalidSetError, "{value} is not a way to read a region on a grid: use one of "
                  "{names} (symcontrol.space.region.Reading)")


_TYPES: dict[str, type["Region"]] = {}


class Region(abc.ABC):
    """A set of the state space that decides points and grid cells (see the module docstring).

    Subclasses set ``record_key`` (the key of their file record) and implement
    :meth:`contains`, :meth:`cell_truth`, :meth:`record` and :meth:`from_record`.
    """

    __slots__ = ()

    #: The key of this type's file record (``{"box": ...}``, ``{"inequality": ...}``, ...).
    record_key: ClassVar[str] = ""
    #: Whether cells are decided one by one (interval arithmetic: costly), not by face arithmetic:
    #: an intersection decides such parts last, and only where the others leave a cell open.
    per_cell: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("record_key"):       # its own key: a subclass of a Box is still read as a box
            register(_TYPES, cls.record_key, cls, "the region record key")

    @abc.abstractmethod
    def contains(self, points, period: np.ndarray | None = None) -> np.ndarray:
        """Whether each point (rows of ``points``, shape ``(..., n)``) lies in the region. ``period``
        (per dimension, 0 where not periodic) is how the grid reads periodic coordinates; a region
        type says in its docstring whether it reads points modulo the period or as given."""

    @abc.abstractmethod
    def cell_truth(self, grid, grow=None, cells: np.ndarray | None = None) -> np.ndarray:
        """Per cell of ``grid`` (flat, ``int8``), a :class:`Truth`, sound for the closed cell grown by
        ``grow`` (per dimension, the measurement error). ``cells`` (flat indices): only those need
        deciding; the others may read anything (an intersection asks only where its other parts
        leave a cell open)."""

    @abc.abstractmethod
    def check_dimension(self, ndim: int) -> None:
        """An :class:`~symcontrol.core.errors.InvalidSetError` unless the region lies in ``R^ndim``."""

    @abc.abstractmethod
    def record(self) -> dict:
        """The region as JSON-ready data, ``{record_key: ...}`` (a :class:`SpecificationError` when it
        cannot be written, e.g. a Python function)."""

    @classmethod
    @abc.abstractmethod
    def from_record(cls, data) -> "Region":
        """The region of ``record()[record_key]``."""

    def as_boxes(self):
        """The region as a :class:`~symcontrol.space.sets.BoxUnion` when it is given as boxes (a box or a
        union of them), else ``None``: what SCOTS's rules and box-only features accept."""
        return None

    def projected_boxes(self, lower: np.ndarray, upper: np.ndarray, dims) -> Any:
        """An outline for figures: boxes over the two state dimensions ``dims``, within ``[lower, upper]``
        on them, whose union holds the region's projection (a ``BoxUnion`` with ``dims``); ``None``
        when the region has no such description (an inequality)."""
        return None

    def cells(self, grid, reading: Reading, grow=None) -> np.ndarray:
        """Boolean array over ``grid.shape``: the cells of ``reading`` (inner, outer or centre)."""
        reading = as_reading(reading)
        if reading == Reading.INNER:
            return (self.cell_truth(grid, grow) == Truth.INSIDE).reshape(grid.shape)
        if reading == Reading.OUTER:
            return (self.cell_truth(grid, grow) != Truth.OUTSIDE).reshape(grid.shape)
        if reading == Reading.CENTRE:
            return np.asarray(self.contains(grid.all_points(), grid.period), dtype=bool).reshape(grid.shape)
        raise SpecificationError(
            f"{self!r} is decided soundly, not by SCOTS v0.2's floating-point rule (defined for boxes only): "
            "build the model without the SCOTS profile (the exact cover) to use this region")


def region_from_record(data) -> Region:
    """The region a :meth:`Region.record` wrote (a :class:`~symcontrol.core.errors.FileFormatError` for
    anything else)."""
    if isinstance(data, dict) and len(data) == 1:
        (key, value), = data.items()
        if key in _TYPES:
            return _TYPES[key].from_record(value)
    raise FileFormatError(f"unknown region {data!r}")
