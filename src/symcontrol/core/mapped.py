"""Arrays in memory-mapped files, read a piece at a time with their pages dropped after use.

Models larger than memory keep their post boxes in a ``.npy`` file mapped into the process
(:mod:`symcontrol.abstraction.poststore`), and saved models can be loaded mapped
(:mod:`symcontrol.core.archive`). Whoever reads such an array whole (a checksum, a save)
reads it here, a piece at a time, and drops each piece's pages from the process
(``madvise(MADV_DONTNEED)``), so the resident memory holds one piece whatever the array's
size. The data never changes: dropped pages are read again from the page cache or the file.
"""

from __future__ import annotations

import mmap
from typing import Iterator

import numpy as np

__all__ = ["on_disk", "release", "byte_chunks"]


def on_disk(array: np.ndarray) -> bool:
    """Whether ``array`` is a C-contiguous array of a memory-mapped file (read in pieces)."""
    return isinstance(array, np.memmap) and isinstance(getattr(array, "_mmap", None), mmap.mmap) \
        and array.flags.c_contiguous and array.size > 0


def release(array: np.ndarray, begin_byte: int, end_byte: int) -> None:
    """Drop the resident pages of bytes ``begin_byte .. end_byte - 1`` of a memory-mapped ``array``
    (they are read again from the page cache or the file when touched; the data never changes)."""
    mapping = array._mmap
    if mapping.closed or not hasattr(mapping, "madvise") or not hasattr(mmap, "MADV_DONTNEED"):
        return                           # elsewhere than Linux the pages simply stay resident
    base = np.frombuffer(mapping, dtype=np.uint8).ctypes.data
    start = array.ctypes.data - base + int(begin_byte)
    stop = min(array.ctypes.data - base + int(end_byte), len(mapping))
    start -= start % mmap.PAGESIZE
    if stop > start:
        mapping.madvise(mmap.MADV_DONTNEED, start, stop - start)


def byte_chunks(array: np.ndarray, size: int) -> Iterator[np.ndarray]:
    """The bytes of ``array`` in C order, in pieces of ``size`` (uint8 arrays); the pages of a
    memory-mapped file are dropped after each piece, so reading it all keeps one piece resident."""
    disk = on_disk(array)
    flat = (array if disk else np.ascontiguousarray(array)).reshape(-1).view(np.uint8)
    for begin in range(0, flat.size, size):
        yield flat[begin:begin + size]
        if disk:
            release(array, begin, begin + size)
