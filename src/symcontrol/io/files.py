"""Models, results and controllers as files: :func:`load` reads whatever a file holds.

Each saved class writes its own record and rebuilds itself from one
(:class:`~symcontrol.core.archive.Stored`: ``model.save(path)``, ``SymbolicModel.load(path)``,
``result.save(path)``, ``ConcreteController.load(path)``, ...); the container -- a zip of
``.npy`` arrays and a checksummed JSON manifest, no pickle -- is :mod:`symcontrol.core.archive`.
:func:`load` only dispatches on the kind the file names. Formats and sizes: ``docs/files.md``.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> import symcontrol as sc
>>> sys = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
>>> same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
>>> model = sc.SymbolicModel.growth_bound(sys, same, sc.Box([0], [6]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.0]]),
...                                       tau=1.5)
>>> result = sc.synthesize(model, sc.ReachAndStay(sc.Box([2.5], [5.5])))
>>> path = pathlib.Path(tempfile.mkdtemp()) / "result.scz"
>>> _ = result.save(path)
>>> again = sc.load(path)
>>> bool(np.array_equal(again.winning, result.winning)), again.model.n_transitions == model.n_transitions
(True, True)
"""

from __future__ import annotations

import warnings
from pathlib import Path

# the kinds of file: importing their classes registers each in archive.KINDS
import symcontrol.abstraction.model  # noqa: F401
import symcontrol.control.controller  # noqa: F401
import symcontrol.synthesis.results  # noqa: F401
from symcontrol.core import archive
from symcontrol.core.errors import FileFormatError, SpecificationError

__all__ = ["load", "save", "KINDS"]

#: The class that rebuilds each kind of file (each class registers its kinds: the imports above fill it).
KINDS = archive.KINDS


def _build(kind: str, manifest: dict, arrays: dict):
    if kind not in KINDS:
        raise FileFormatError(f"unknown kind {kind!r}")
    return KINDS[kind].from_record(kind, manifest, arrays)


def load(path: str | Path, *, expect: str | tuple[str, ...] | None = None, mmap: bool = False):
    """Read a symcontrol file: the model, result, mission result or controller it holds.

    ``expect`` names the kinds accepted (``"model"``, ``"result"``, ``"mission-result"``,
    ``"controller"``); ``mmap=True`` maps the arrays from the file instead of reading them (for
    models larger than memory). A damaged, truncated or other-version file, or one of another
    kind, is a :class:`~symcontrol.core.errors.FileFormatError`, never a different object.
    """
    return archive.read(path, _build, expect=expect, mmap=mmap)


def save(obj, path: str | Path) -> Path:
    """Deprecated: ``obj.save(path)`` (every model, result and controller saves itself)."""
    warnings.warn("symcontrol.save(obj, path) is deprecated: use obj.save(path)", DeprecationWarning, stacklevel=2)
    if not isinstance(obj, archive.Stored):
        raise SpecificationError(f"cannot save a {type(obj).__name__}: a SymbolicModel, a SynthesisResult, a "
                                 "MissionResult or a controller can be saved")
    return obj.save(path)
