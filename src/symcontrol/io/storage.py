"""Models, results and controllers as files: one zip of ``.npy`` arrays and a JSON manifest.

A symcontrol file (``.scz`` by convention) is a zip archive, stored without
compression, holding

* ``manifest.json``: the format name and version, the symcontrol version, what the
  file holds (``model``, ``result``, ``mission-result`` or ``controller``), the grid,
  the inputs' shape, tau, the construction and its parameters, the specification
  (sets as boxes, automata as guarded transitions), the controller's input choice,
  and per array its dtype, shape and SHA-256;
* ``manifest.sha256``: the SHA-256 of the manifest itself;
* one ``.npy`` file per array (the post boxes, the active mask, the inputs, the
  winning set, the values, the controls, ...).

No pickle anywhere: arrays are read with ``allow_pickle=False`` and everything
else is JSON. Writes are atomic (a temporary file beside the target, then
``os.replace``). On load every checksum is verified, the format version must be
this library's, and every array must have the dtype and shape the manifest says;
anything else -- a truncated file, a flipped byte, another format version -- is a
:class:`~symcontrol.core.errors.FileFormatError` naming the file and what is wrong,
never a model or controller that differs from the one saved. ``mmap=True`` maps
the arrays from the file instead of reading them (they are stored uncompressed and
aligned), for models larger than memory; the checksums are still verified, by
streaming over the mapped data.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> import symcontrol as sc
>>> sys = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
>>> same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
>>> model = sc.SymbolicModel.growth_bound(sys, same, sc.Box([0], [6]), 1.0, np.array([[-1.0], [0.0], [1.0]]), 1.5)
>>> result = sc.synthesize(model, sc.ReachAndStay(sc.Box([2.5], [5.5])))
>>> path = pathlib.Path(tempfile.mkdtemp()) / "result.scz"
>>> _ = result.save(path)
>>> again = sc.SynthesisResult.load(path)
>>> bool(np.array_equal(again.winning, result.winning)), again.model.n_transitions == model.n_transitions
(True, True)
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import struct
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from symcontrol.core.errors import FileFormatError, SpecificationError

__all__ = ["FORMAT", "FORMAT_VERSION", "Stored", "save", "load", "read_manifest"]

#: The format's name, in every manifest.
FORMAT = "symcontrol"
#: The version of the file layout this library writes and reads.
FORMAT_VERSION = 1

_MANIFEST = "manifest.json"
_MANIFEST_SUM = "manifest.sha256"
#: Bytes hashed at a time when verifying a (possibly memory-mapped) array.
_HASH_CHUNK = 1 << 24
#: Alignment of array data in the file (so that it can be memory-mapped).
_ALIGN = 64


class Stored:
    """``save(path)`` and ``cls.load(path)`` for the classes a file holds (models, results,
    controllers); ``_stored_kinds`` are the manifest kinds ``load`` accepts for the class."""

    _stored_kinds: tuple[str, ...] = ()

    def save(self, path: str | Path) -> Path:
        """Write to ``path`` (a zip of ``.npy`` arrays and a JSON manifest, atomically; a result
        holds its model, a controller its result and its input choice)."""
        return save(self, path)

    @classmethod
    def load(cls, path: str | Path, *, mmap: bool = False):
        """Read what :meth:`save` wrote; a :class:`~symcontrol.core.errors.FileFormatError` for a damaged
        file, another format version or another kind of content (``mmap``: map the arrays)."""
        return load(path, expect=cls._stored_kinds, mmap=mmap)


# -- values to JSON -----------------------------------------------------------------------------

def _set_json(region) -> Any:
    from symcontrol.space.regions import Inequality, Intersection
    from symcontrol.space.sets import Box, BoxUnion

    if region is None:
        return None
    if isinstance(region, Box):
        return {"box": {"lower": list(region.lower), "upper": list(region.upper),
                        "dims": None if region.dims is None else list(region.dims)}}
    if isinstance(region, BoxUnion):
        return {"union": [_set_json(b) for b in region]}
    if isinstance(region, Intersection):
        return {"intersection": [_set_json(p) for p in region.parts]}
    if isinstance(region, Inequality):
        expression = getattr(region, "expression", None)
        if expression is None:
            raise SpecificationError(
                f"the region {region!r} is a Python function g(x) <= 0, which a file cannot hold; give it as an "
                "expression (symcontrol.space.regions.Inequality.from_expression) to save it")
        return {"inequality": expression}
    raise SpecificationError(f"cannot save the region {region!r}")


def _set_value(data):
    from symcontrol.space.regions import Inequality, Intersection
    from symcontrol.space.sets import Box, BoxUnion

    if data is None:
        return None
    if "box" in data:
        b = data["box"]
        return Box(b["lower"], b["upper"], dims=b["dims"])
    if "union" in data:
        return BoxUnion([_set_value(b) for b in data["union"]])
    if "intersection" in data:
        return Intersection(*[_set_value(p) for p in data["intersection"]])
    if "inequality" in data:
        return Inequality.from_expression(**data["inequality"])
    raise FileFormatError(f"unknown region {data!r}")


def _automaton_json(automaton) -> dict:
    return {"states": list(automaton.states), "initial": automaton.initial,
            "transitions": [[s, str(g), t] for s, g, t in automaton.transitions],
            "accepting": sorted(automaton.accepting), "acceptance": automaton.acceptance.value}


def _automaton_value(data):
    from symcontrol.specs.automata import Automaton

    return Automaton(data["states"], data["initial"], [tuple(e) for e in data["transitions"]],
                     data["accepting"], data["acceptance"])


def _spec_json(spec) -> dict:
    from symcontrol.specs.missions import Mission

    out = {"kind": spec.kind, "safe": _set_json(spec.safe), "obstacles": _set_json(spec.obstacles)}
    if isinstance(spec, Mission):
        out["automaton"] = _automaton_json(spec.automaton)
        out["labels"] = {name: _set_json(region) for name, region in spec.labels.items()}
    elif spec.target_set is not None:
        out["target"] = _set_json(spec.target_set)
    return out


def _spec_value(data):
    from symcontrol.specs.missions import Mission
    from symcontrol.specs.spec import Reach, ReachAndStay, ReachAvoid, Safety

    kinds = {"safety": Safety, "reach": Reach, "reach-avoid": ReachAvoid, "reach-and-stay": ReachAndStay}
    common = {"safe": _set_value(data["safe"]), "obstacles": _set_value(data["obstacles"])}
    if data["kind"] == "mission":
        labels = {name: _set_value(region) for name, region in data["labels"].items()}
        return Mission(_automaton_value(data["automaton"]), labels, **common)
    if data["kind"] not in kinds:
        raise FileFormatError(f"unknown specification kind {data['kind']!r}")
    if data["kind"] == "safety":
        return Safety(**common)
    if data["kind"] == "reach":
        return Reach(_set_value(data["target"]), safe=common["safe"])
    return kinds[data["kind"]](_set_value(data["target"]), **common)


def _grid_json(grid) -> dict:
    return {"domain": _set_json(grid.domain), "eta": grid.eta.tolist(), "scots_rounding": grid.scots_rounding,
            "periodic": list(grid.periodic), "shape": list(grid.shape), "first_index": grid.first_index.tolist()}


def _grid_value(data):
    from symcontrol.space.grid import Grid

    grid = Grid(_set_value(data["domain"]), data["eta"], scots_rounding=data["scots_rounding"],
                periodic=data["periodic"])
    if list(grid.shape) != data["shape"] or grid.first_index.tolist() != data["first_index"] \
            or grid.eta.tolist() != data["eta"]:
        raise FileFormatError(f"the grid rebuilt from the file ({grid!r}) is not the grid saved "
                              f"(shape {data['shape']}, first index {data['first_index']}, eta {data['eta']})")
    return grid


def _plain(value):
    """JSON-ready statistics and parameters (numpy scalars to numbers, tuples to lists)."""
    if isinstance(value, dict) or hasattr(value, "items"):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


# -- objects to (manifest, arrays) ----------------------------------------------------------------

def _model_parts(model, prefix: str = "model/") -> tuple[dict, dict]:
    arrays = {f"{prefix}inputs": model.inputs, f"{prefix}post": model.post, f"{prefix}active": model.active,
              f"{prefix}measurement_error": model.measurement_error,
              f"{prefix}reach_lower": model.reach_lower, f"{prefix}reach_upper": model.reach_upper}
    info = {"grid": _grid_json(model.grid), "tau": model.tau, "construction": model.construction,
            "parameters": _plain(model.parameters), "provenance": _plain(model.provenance),
            "n_enabled_pairs": model.n_enabled_pairs, "n_transitions": model.n_transitions,
            "seconds": model.seconds}
    return info, arrays


def _model_value(info: dict, arrays: dict, prefix: str = "model/"):
    from symcontrol.abstraction.model import SymbolicModel

    grid = _grid_value(info["grid"])
    statistics = (info["n_enabled_pairs"], info["n_transitions"], arrays[f"{prefix}reach_lower"],
                  arrays[f"{prefix}reach_upper"])
    return SymbolicModel(grid, arrays[f"{prefix}inputs"], arrays[f"{prefix}post"], arrays[f"{prefix}active"],
                         tau=info["tau"], measurement_error=arrays[f"{prefix}measurement_error"],
                         construction=info["construction"], parameters=info["parameters"],
                         provenance=info["provenance"], statistics=statistics, seconds=info["seconds"])


_RESULT_ARRAYS = ("winning", "value", "control", "stay")
_MISSION_ARRAYS = ("winning", "value", "control")


def _result_parts(result) -> tuple[dict, dict]:
    from symcontrol.specs.missions import MissionResult

    mission = isinstance(result, MissionResult)
    info, arrays = _model_parts(result.model)
    names = _MISSION_ARRAYS if mission else _RESULT_ARRAYS
    arrays.update({f"result/{name}": getattr(result, name) for name in names})
    arrays["cells/safe"] = result.cells.safe
    if result.cells.target is not None:
        arrays["cells/target"] = result.cells.target
    if mission:
        for label, truth in result.truth.items():
            arrays[f"truth/{label}"] = truth
    if result.x0 is not None:
        arrays["result/x0"] = result.x0
    out = {"model": info, "status": result.status.value, "spec": _spec_json(result.spec),
           "cells": {"kind": result.cells.kind, "semantics": result.cells.semantics.value},
           "statistics": _plain(dict(result.statistics)), "message": result.message,
           "labels": sorted(result.truth) if mission else None}
    return out, arrays


def _result_value(info: dict, arrays: dict):
    from symcontrol.specs.missions import MissionResult
    from symcontrol.specs.spec import CellSpec, Semantics
    from symcontrol.synthesis.solve import Status, SynthesisResult

    model = _model_value(info["model"], arrays)
    cells = CellSpec(info["cells"]["kind"], arrays["cells/safe"], arrays.get("cells/target"),
                     Semantics(info["cells"]["semantics"]))
    spec = _spec_value(info["spec"])
    x0 = arrays.get("result/x0")
    common = dict(statistics=info["statistics"], message=info["message"], x0=x0)
    if info["labels"] is not None:
        truth = {label: arrays[f"truth/{label}"] for label in info["labels"]}
        return MissionResult(Status(info["status"]), spec, cells, model, arrays["result/winning"],
                             arrays["result/value"], arrays["result/control"], truth, **common)
    return SynthesisResult(Status(info["status"]), spec, cells, model, *(arrays[f"result/{n}"] for n in _RESULT_ARRAYS),
                           **common)


def _parts(obj) -> tuple[str, dict, dict]:
    from symcontrol.abstraction.model import SymbolicModel
    from symcontrol.control.controller import ConcreteController, Choice
    from symcontrol.specs.missions import MissionController, MissionResult
    from symcontrol.synthesis.solve import SynthesisResult

    if isinstance(obj, SymbolicModel):
        info, arrays = _model_parts(obj)
        return "model", {"model": info}, arrays
    if isinstance(obj, (SynthesisResult, MissionResult)):
        info, arrays = _result_parts(obj)
        return ("mission-result" if isinstance(obj, MissionResult) else "result"), info, arrays
    if isinstance(obj, (ConcreteController, MissionController)):
        if obj.choose == Choice.USER:
            raise SpecificationError("a controller that chooses its inputs with a Python function cannot be saved: "
                                     "save its result, and give the function again after loading")
        info, arrays = _result_parts(obj.result)
        info["choose"] = obj.choose.value
        return "controller", info, arrays
    raise SpecificationError(f"cannot save a {type(obj).__name__}: a SymbolicModel, a SynthesisResult, a "
                             "MissionResult or a controller can be saved")


# -- the file ----------------------------------------------------------------------------------

def _digest(array: np.ndarray) -> str:
    from symcontrol.abstraction.poststore import byte_chunks

    digest = hashlib.sha256()
    for piece in byte_chunks(array, _HASH_CHUNK):
        digest.update(piece)
    return digest.hexdigest()


def save(obj, path: str | Path) -> Path:
    """Write ``obj`` (a model, a result, a mission result or a controller) to ``path``, atomically."""
    from symcontrol.core.version import __version__

    kind, info, arrays = _parts(obj)
    path = Path(path)
    manifest = {"format": FORMAT, "format_version": FORMAT_VERSION, "symcontrol_version": __version__,
                "kind": kind, **info, "arrays": {}}
    for name, array in arrays.items():
        array = array if isinstance(array, np.memmap) else np.asarray(array)
        if array.dtype.hasobject:
            raise SpecificationError(f"array {name!r} holds Python objects, which a file cannot hold")
        manifest["arrays"][name] = {"dtype": array.dtype.str, "shape": list(array.shape), "sha256": _digest(array)}
    text = json.dumps(manifest, indent=1, allow_nan=False).encode()
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            zf.writestr(_MANIFEST, text)
            zf.writestr(_MANIFEST_SUM, hashlib.sha256(text).hexdigest())
            for name, array in arrays.items():
                if not isinstance(array, np.memmap) or not array.flags.c_contiguous:
                    array = np.ascontiguousarray(array)
                _write_array(zf, f"{name}.npy", array)
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _write_array(zf: zipfile.ZipFile, member: str, array: np.ndarray) -> None:
    """An ``.npy`` member whose data starts at a multiple of :data:`_ALIGN` bytes in the file: the
    local header's extra field pads it (so the data can be memory-mapped)."""
    from symcontrol.abstraction.poststore import byte_chunks

    buffer = io.BytesIO()
    np.lib.format.write_array_header_2_0(buffer, np.lib.format.header_data_from_array_1_0(array))
    header = buffer.getvalue()
    info = zipfile.ZipInfo(member, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_STORED
    start = zf.fp.tell() + 30 + len(member.encode()) + len(header)
    # 4 bytes of an extra-field header, then the padding (ZIP64 extra data may follow for big members)
    zip64 = 20 if array.nbytes + len(header) >= zipfile.ZIP64_LIMIT else 0
    pad = (-(start + 4 + zip64)) % _ALIGN
    info.extra = struct.pack("<HH", 0xCAFE, pad) + b"\0" * pad
    with zf.open(info, "w", force_zip64=bool(zip64)) as out:
        out.write(header)
        for piece in byte_chunks(array, _HASH_CHUNK):
            out.write(piece)


def read_manifest(path: str | Path) -> dict:
    """The checked manifest of a symcontrol file (format, version, kind, ...)."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            return _checked_manifest(path, zf)
    except FileFormatError:
        raise
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except Exception as error:  # noqa: BLE001 -- any failure to read is a damaged file
        raise FileFormatError(f"{path}: not a readable symcontrol file ({type(error).__name__}: {error})") from None


def _checked_manifest(path: Path, zf: zipfile.ZipFile) -> dict:
    text = zf.read(_MANIFEST)
    expected = zf.read(_MANIFEST_SUM).decode()
    if hashlib.sha256(text).hexdigest() != expected:
        raise FileFormatError(f"{path}: the manifest's checksum does not match: the file is damaged")
    manifest = json.loads(text)
    if manifest.get("format") != FORMAT:
        raise FileFormatError(f"{path}: not a symcontrol file (format {manifest.get('format')!r})")
    if manifest.get("format_version") != FORMAT_VERSION:
        raise FileFormatError(
            f"{path}: written in format version {manifest.get('format_version')!r} (symcontrol "
            f"{manifest.get('symcontrol_version')}); this symcontrol reads version {FORMAT_VERSION}")
    return manifest


def load(path: str | Path, *, expect: str | tuple[str, ...] | None = None, mmap: bool = False):
    """Read a symcontrol file: the model, result, mission result or controller it holds.

    ``expect`` names the kinds the caller accepts (a :class:`~symcontrol.core.errors.FileFormatError`
    otherwise); ``mmap=True`` maps the arrays from the file instead of reading them.
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            manifest = _checked_manifest(path, zf)
            kind = manifest["kind"]
            wanted = (expect,) if isinstance(expect, str) else expect
            if wanted is not None and kind not in wanted:
                raise FileFormatError(f"{path} holds a {kind}, not a {' or a '.join(wanted)}")
            arrays = {name: _read_array(path, zf, name, meta, mmap) for name, meta in manifest["arrays"].items()}
        obj = _value(kind, manifest, arrays)
    except (FileFormatError, SpecificationError):
        raise
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except Exception as error:  # noqa: BLE001 -- any failure to read is a damaged file
        raise FileFormatError(f"{path}: not a readable symcontrol file ({type(error).__name__}: {error})") from None
    return obj


def _value(kind: str, manifest: dict, arrays: dict):
    if kind == "model":
        return _model_value(manifest["model"], arrays)
    if kind in ("result", "mission-result"):
        return _result_value(manifest, arrays)
    if kind == "controller":
        return _result_value(manifest, arrays).concrete_controller(choose=manifest["choose"])
    raise FileFormatError(f"unknown kind {kind!r}")


def _read_array(path: Path, zf: zipfile.ZipFile, name: str, meta: dict, mmap: bool) -> np.ndarray:
    member = zf.getinfo(f"{name}.npy")
    if member.compress_type != zipfile.ZIP_STORED:
        raise FileFormatError(f"{path}: array {name!r} is compressed; symcontrol stores arrays uncompressed")
    if mmap:
        array = _mapped(path, zf, member)
    else:
        with zf.open(member) as handle:       # zipfile checks the member's CRC-32 as it reads
            array = np.lib.format.read_array(handle, allow_pickle=False)
    dtype = np.dtype(meta["dtype"])
    if array.dtype != dtype or list(array.shape) != meta["shape"]:
        raise FileFormatError(f"{path}: array {name!r} is {array.dtype} {list(array.shape)}, the manifest says "
                              f"{dtype} {meta['shape']}")
    if _digest(array) != meta["sha256"]:
        raise FileFormatError(f"{path}: array {name!r} does not match its checksum: the file is damaged")
    return array


def _mapped(path: Path, zf: zipfile.ZipFile, member: zipfile.ZipInfo) -> np.ndarray:
    with open(path, "rb") as handle:
        handle.seek(member.header_offset)
        local = handle.read(30)
        if local[:4] != b"PK\x03\x04":
            raise FileFormatError(f"{path}: member {member.filename!r} has no local header")
        name_length, extra_length = struct.unpack("<HH", local[26:30])
        start = member.header_offset + 30 + name_length + extra_length
        handle.seek(start)
        version = np.lib.format.read_magic(handle)
        read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, fortran, dtype = read_header(handle)
        offset = handle.tell()
    if dtype.hasobject:
        raise FileFormatError(f"{path}: member {member.filename!r} holds Python objects")
    if offset - start + int(np.prod(shape)) * dtype.itemsize > member.file_size:
        raise FileFormatError(f"{path}: member {member.filename!r} is truncated")
    return np.memmap(path, dtype=dtype, mode="r", offset=offset, shape=shape, order="F" if fortran else "C")
