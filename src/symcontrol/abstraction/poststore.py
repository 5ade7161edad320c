"""Where a model's post boxes live: in memory, or out of core in a memory-mapped ``.npy`` file.

The post boxes are the only per-pair data of a model (``2 n`` small integers per
pair); everything else is per cell. When they do not fit the memory budget
(:mod:`symcontrol.core.resources`) they are written to disk as the build computes
them (:class:`PostWriter`, one chunk of states at a time) and the model's
``post`` is a read-only :class:`numpy.memmap` of the file. The fixed-point
solvers then read them in chunks (:class:`PostChunks`): each chunk of states is
read from the mapping, its candidates tested, and its pages dropped from the
process (``madvise(MADV_DONTNEED)``), so the resident memory holds one chunk of
post boxes at a time (:data:`CHUNK_BYTES`) whatever the model's size. Chunks are
always read through the array's own mapping, never by reopening the file (which
may have been replaced since). The file's pages stay in the operating system's page cache while
memory allows (then a round re-reads them from disk: slower, never wrong).

``storage=`` of :meth:`SymbolicModel.growth_bound <symcontrol.abstraction.model.SymbolicModel.growth_bound>`
and :meth:`~symcontrol.abstraction.model.SymbolicModel.paper`:

``None`` (the default)
    in memory when the model fits the budget, else on disk in a temporary
    directory (``SYMCONTROL_SCRATCH`` or the system's), deleted with the model;
``"memory"``
    in memory, or :class:`~symcontrol.core.errors.ModelSizeError`;
a directory
    on disk there (the file stays: ``posts-<id>.npy``).

A model loaded with ``SymbolicModel.load(path, mmap=True)`` is read in chunks
the same way.
"""

from __future__ import annotations

import logging
import math
import os
import shutil
import tempfile
import uuid
import weakref
from pathlib import Path
from typing import Iterator

import numpy as np

from symcontrol.core.errors import ArgumentTypeError, ModelSizeError
from symcontrol.core.mapped import on_disk, release
from symcontrol.core.resources import format_bytes, memory_budget

__all__ = ["CHUNK_BYTES", "PostWriter", "PostSink", "PostChunks", "resolve_storage", "scratch_directory"]

log = logging.getLogger(__name__)

#: Bytes of post boxes a solver maps at once when they live on disk (at most a sixteenth of the budget).
CHUNK_BYTES = 32 << 20


def scratch_directory() -> Path:
    """Where out-of-core models go by default: ``SYMCONTROL_SCRATCH``, else the system's temporary directory."""
    return Path(os.environ.get("SYMCONTROL_SCRATCH") or tempfile.gettempdir())


def resolve_storage(storage, *, post_bytes: int, describe: str) -> Path:
    """The directory the post boxes go to: ``storage``, or the scratch directory for ``None``;
    :class:`~symcontrol.core.errors.ModelSizeError` when the disk lacks room for them."""
    if storage is not None and not isinstance(storage, (str, os.PathLike)):
        raise ArgumentTypeError(f"storage must be None, 'memory' or a directory, got {storage!r}")
    directory = scratch_directory() if storage is None else Path(storage)
    if not directory.is_dir():
        raise ArgumentTypeError(f"storage={str(storage)!r} is not an existing directory (or 'memory', or None)")
    free = shutil.disk_usage(directory).free
    if post_bytes > free:
        raise ModelSizeError(
            f"{describe} needs {format_bytes(post_bytes)} of disk for its post boxes, but {directory} has "
            f"{format_bytes(free)} free; pass storage= a directory with room (or set SYMCONTROL_SCRATCH)")
    return directory


class PostWriter:
    """Writes a model's post boxes into a ``.npy`` file, a chunk of states at a time.

    The file is created at full size (sparse) with a standard ``.npy`` header, so
    chunks may come in any order; :meth:`finish` returns the read-only memmap.
    ``temporary=True``: the file is deleted when the returned array is.
    """

    def __init__(self, directory: Path, shape: tuple[int, ...], dtype, *, temporary: bool) -> None:
        self.path = Path(directory) / f"posts-{uuid.uuid4().hex[:12]}.npy"
        self.shape = tuple(int(v) for v in shape)
        self.temporary = temporary
        self._open(np.dtype(dtype))

    def _open(self, dtype: np.dtype) -> None:
        self.dtype = dtype
        self.row_bytes = math.prod(self.shape[1:]) * dtype.itemsize
        self._fh = open(self.path, "w+b")
        np.lib.format.write_array_header_2_0(
            self._fh, {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": self.shape})
        self.offset = self._fh.tell()
        self._fh.truncate(self.offset + self.shape[0] * self.row_bytes)

    def write(self, begin: int, rows: np.ndarray) -> None:
        """Rows ``begin .. begin + len(rows) - 1`` (any integer type that :attr:`dtype` holds)."""
        self._fh.seek(self.offset + int(begin) * self.row_bytes)
        self._fh.write(memoryview(np.ascontiguousarray(rows, dtype=self.dtype)).cast("B"))

    def widen(self, dtype) -> None:
        """Rewrite what was written in a wider integer type (chunk by chunk, into a new file)."""
        dtype = np.dtype(dtype)
        need = self.shape[0] * math.prod(self.shape[1:]) * dtype.itemsize
        free = shutil.disk_usage(self.path.parent).free
        if need > free:
            self.discard()
            raise ModelSizeError(f"the post boxes need {dtype} offsets: {format_bytes(need)} of disk, but "
                                 f"{self.path.parent} has {format_bytes(free)} free")
        old_path, old_dtype, old_offset = self.path, self.dtype, self.offset
        self._fh.close()
        self.path = old_path.with_name(f"posts-{uuid.uuid4().hex[:12]}.npy")
        try:
            self._open(dtype)
            old = np.memmap(old_path, dtype=old_dtype, mode="r", offset=old_offset, shape=self.shape)
            step = max(1, CHUNK_BYTES // max(1, self.row_bytes))
            for begin in range(0, self.shape[0], step):
                self.write(begin, old[begin:begin + step])
            del old
        except BaseException:
            self.discard()
            raise
        finally:
            _unlink(str(old_path))

    def finish(self) -> np.memmap:
        self._fh.close()
        post = np.load(self.path, mmap_mode="r")
        if self.temporary:
            weakref.finalize(post._mmap, _unlink, str(self.path))
        return post

    def discard(self) -> None:
        if not self._fh.closed:
            self._fh.close()
        _unlink(str(self.path))


class PostSink:
    """Rows of post boxes collected in memory or, given a ``directory``, in a :class:`PostWriter`
    file; rows wider than what is stored widen the storage (``check_widen(dtype)`` is asked
    first when in memory). :meth:`discard` after a failure, :meth:`finish` for the array."""

    def __init__(self, shape: tuple[int, ...], dtype, directory: Path | None = None, *, temporary: bool = True,
                 check_widen=None) -> None:
        self.writer = None if directory is None else PostWriter(directory, shape, dtype, temporary=temporary)
        self.post = np.empty(shape if self.writer is None else (0,) + tuple(shape[1:]), dtype=dtype)
        self.check_widen = check_widen

    def put(self, begin: int, rows: np.ndarray) -> None:
        needed = np.promote_types(rows.dtype, self.post.dtype)
        if needed != self.post.dtype:
            log.info("widening post-box storage from %s to %s", self.post.dtype, needed)
            if self.writer is not None:
                self.writer.widen(needed)
            elif self.check_widen is not None:
                self.check_widen(needed)
            self.post = self.post.astype(needed)
        if self.writer is None:
            self.post[begin:begin + rows.shape[0]] = rows
        else:
            self.writer.write(begin, rows)

    def finish(self) -> np.ndarray:
        return self.post if self.writer is None else self.writer.finish()

    def discard(self) -> None:
        if self.writer is not None:
            self.writer.discard()


def _unlink(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


class PostChunks:
    """The post boxes of a model as chunks of states, for kernels that take ``(post, post_base)``.

    In memory: one chunk, the array itself. On disk: each call of :meth:`split`
    maps at most :data:`CHUNK_BYTES` of rows at a time and drops each mapping
    before the next.
    """

    def __init__(self, post: np.ndarray, chunk_bytes: int | None = None, *, base: int = 0) -> None:
        if chunk_bytes is None:
            chunk_bytes = min(CHUNK_BYTES, memory_budget() // 16)
        self.post = post
        #: The state of ``post``'s first row (0 for a whole model; a worker's first state for its chunk).
        self.base = int(base)
        self.disk = on_disk(post)
        row_bytes = math.prod(post.shape[1:]) * post.dtype.itemsize
        self.row_bytes = row_bytes
        self.rows = max(1, int(chunk_bytes) // max(1, row_bytes))

    def read(self, begin: int, end: int) -> np.ndarray:
        """Rows of the states ``begin .. end - 1`` (a view of the array's own mapping)."""
        return self.post[int(begin) - self.base:int(end) - self.base]

    def release(self, begin: int, end: int) -> None:
        """Drop the resident pages of the rows of states ``begin .. end - 1`` (on disk only)."""
        if self.disk:
            release(self.post, (int(begin) - self.base) * self.row_bytes, (int(end) - self.base) * self.row_bytes)

    def split(self, states: np.ndarray) -> Iterator[tuple[int, int, int, np.ndarray]]:
        """For ascending ``states``: ``(q0, q1, base, rows)`` where ``rows`` holds the boxes of
        ``states[q0:q1]`` from row ``base`` on; on disk, each chunk's pages are dropped after use."""
        if not self.disk or states.size == 0:
            yield 0, states.size, self.base, self.post
            return
        if states.size > 1 and not bool(np.all(states[1:] > states[:-1])):
            raise ValueError("PostChunks.split needs ascending states")
        q0 = 0
        while q0 < states.size:
            first = int(states[q0])
            q1 = int(np.searchsorted(states, first + self.rows, side="left"))
            last = int(states[q1 - 1]) + 1
            yield q0, q1, first, self.read(first, last)
            self.release(first, last)
            q0 = q1

    def chunks(self) -> Iterator[tuple[int, np.ndarray]]:
        """``(first state, rows)`` over all rows, in order (each chunk released after use)."""
        step = self.rows if self.disk else max(1, self.post.shape[0])
        stop = self.base + self.post.shape[0]
        for begin in range(self.base, stop, step):
            end = min(stop, begin + step)
            yield begin, self.read(begin, end)
            self.release(begin, end)
