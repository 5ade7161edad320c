"""The file every saved object shares: one zip of ``.npy`` arrays and a JSON manifest.

A symcontrol file (``.scz`` by convention) is a zip archive, stored without
compression, holding

* ``manifest.json``: the format name and version, the symcontrol version, what the
  file holds (its *kind*: ``model``, ``result``, ``mission-result`` or ``controller``),
  what that object wrote about itself (the grid, tau, the construction, the
  specification, ...), and per array its dtype, shape and SHA-256;
* ``manifest.sha256``: the SHA-256 of the manifest itself;
* one ``.npy`` file per array.

This module knows the container and nothing of what it holds. Each saved class writes
its own record -- ``(kind, info, arrays)``, :meth:`Stored.record` -- and rebuilds itself
from one (:meth:`Stored.from_record`); :func:`symcontrol.io.files.load` only dispatches
on the kind.

No pickle anywhere: arrays are read with ``allow_pickle=False`` and everything else is
JSON. Writes are atomic (a temporary file beside the target, then ``os.replace``). On
load every checksum is verified, the format version must be this library's, and every
array must have the dtype and shape the manifest says; anything else -- a truncated
file, a flipped byte, another format version -- is a
:class:`~symcontrol.core.errors.FileFormatError` naming the file and what is wrong, never an
object that differs from the one saved. ``mmap=True`` maps the arrays from the file
instead of reading them (they are stored uncompressed and aligned), for models larger
than memory; the checksums are still verified, by streaming over the mapped data.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import struct
import zipfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from symcontrol.core.errors import FileFormatError, SpecificationError
from symcontrol.core.mapped import byte_chunks
from symcontrol.core.registry import register
from symcontrol.core.version import __version__

__all__ = ["FORMAT", "FORMAT_VERSION", "KINDS", "Record", "Stored", "write", "read", "read_manifest", "plain"]

#: The format's name, in every manifest.
FORMAT = "symcontrol"
#: The version of the file layout this library writes and reads.
FORMAT_VERSION = 1

#: What an object writes about itself: its kind, the manifest entries and the arrays by name.
Record = tuple[str, dict, dict[str, np.ndarray]]

_MANIFEST = "manifest.json"
_MANIFEST_SUM = "manifest.sha256"
#: Bytes hashed at a time when verifying a (possibly memory-mapped) array.
_HASH_CHUNK = 1 << 24
#: Alignment of array data in the file (so that it can be memory-mapped).
_ALIGN = 64


#: The class that rebuilds each kind of file: every :class:`Stored` class that names its own kinds.
KINDS: dict[str, type] = {}


class Stored:
    """``save(path)`` and ``cls.load(path)`` for a class that writes its own record.

    A subclass implements :meth:`record` and :meth:`from_record`, and names in
    ``_stored_kinds`` the kinds of file its ``load`` accepts; the first class to name a kind
    rebuilds it for :func:`symcontrol.io.files.load` (:data:`KINDS`).
    """

    _stored_kinds: tuple[str, ...] = ()

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        for kind in cls.__dict__.get("_stored_kinds", ()):
            register(KINDS, kind, cls, "the file kind")

    def record(self) -> Record:
        """``(kind, info, arrays)``: what a file of this object holds."""
        raise NotImplementedError

    @classmethod
    def from_record(cls, kind: str, info: dict, arrays: dict[str, np.ndarray]):
        """The object a :meth:`record` describes (``info`` is the whole manifest)."""
        raise NotImplementedError

    def save(self, path: str | Path) -> Path:
        """Write to ``path``, atomically (a zip of ``.npy`` arrays and a JSON manifest)."""
        return write(path, *self.record())

    @classmethod
    def load(cls, path: str | Path, *, mmap: bool = False):
        """Read what :meth:`save` wrote; a :class:`~symcontrol.core.errors.FileFormatError` for a damaged
        file, another format version or another kind of content (``mmap``: map the arrays)."""
        return read(path, cls.from_record, expect=cls._stored_kinds, mmap=mmap)


def plain(value):
    """JSON-ready statistics and parameters (numpy scalars to numbers, tuples to lists)."""
    if isinstance(value, dict) or hasattr(value, "items"):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _digest(array: np.ndarray) -> str:
    digest = hashlib.sha256()
    for piece in byte_chunks(array, _HASH_CHUNK):
        digest.update(piece)
    return digest.hexdigest()


def write(path: str | Path, kind: str, info: dict, arrays: dict[str, np.ndarray]) -> Path:
    """Write a record to ``path``, atomically."""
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


def read(path: str | Path, build: Callable[[str, dict, dict], Any], *,
         expect: str | tuple[str, ...] | None = None, mmap: bool = False):
    """Read a symcontrol file and rebuild what it holds: ``build(kind, manifest, arrays)``.

    ``expect`` names the kinds the caller accepts (a :class:`~symcontrol.core.errors.FileFormatError`
    otherwise); ``mmap=True`` maps the arrays from the file instead of reading them. Any failure of
    ``build`` on what the file holds is the file's fault: a ``FileFormatError`` too.
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            manifest = _checked_manifest(path, zf)
            kind = manifest["kind"]
            wanted = (expect,) if isinstance(expect, str) else expect
            if wanted is not None and kind not in wanted:
                raise FileFormatError(f"{path} holds a {kind}, not a {' or a '.join(wanted) or 'kind this class reads'}")
            arrays = {name: _read_array(path, zf, name, meta, mmap) for name, meta in manifest["arrays"].items()}
        return build(kind, manifest, arrays)
    except (FileFormatError, SpecificationError):
        raise
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except Exception as error:  # noqa: BLE001 -- any failure to read is a damaged file
        raise FileFormatError(f"{path}: not a readable symcontrol file ({type(error).__name__}: {error})") from None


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
