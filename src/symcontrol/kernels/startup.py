"""numba's start in a fresh process, without the parts symcontrol never uses.

On the first compile or cache load of a process numba loads its registries:
``numba.np.arraymath`` probes for BLAS by importing ``scipy.linalg`` (only to
pick an inner product for ``np.convolve``/``np.correlate``), and the typing
registry imports ``cffi`` (with ``pycparser``) for cffi function support.
Together that is about half a second of every fresh process, for nothing a
symcontrol kernel does. Every kernel module imports this one first, which loads
the registries with those two imports skipped. ``np.dot`` and the rest of
numba's linear algebra still work in a user's ``f``: numba imports scipy itself
when such code is compiled. cffi functions in a user's ``f`` need
``SYMCONTROL_FULL_NUMBA=1`` in the environment (or cffi imported first).
"""

from __future__ import annotations

import hashlib
import importlib.abc
import os
import sys
import threading
from pathlib import Path

_SKIPPED = ("scipy.linalg", "cffi")


class _Skip(importlib.abc.MetaPathFinder):
    """Refuses the skipped imports in the loading thread only: other threads import as usual."""

    def __init__(self) -> None:
        self.thread = threading.get_ident()

    def find_spec(self, name, path=None, target=None):
        if threading.get_ident() != self.thread:
            return None
        if any(name == skipped or name.startswith(skipped + ".") for skipped in _SKIPPED):
            raise ImportError(f"{name} is skipped while numba loads its registries (symcontrol.kernels.startup)")
        return None


def load_registries() -> None:
    """Load numba's CPU registries now, skipping the BLAS probe and cffi (see the module docstring)."""
    if os.environ.get("SYMCONTROL_FULL_NUMBA") or "numba.np.arraymath" in sys.modules:
        return
    finder = _Skip()
    sys.meta_path.insert(0, finder)
    try:
        # lazy: numba's registries load here, once the hook that skips the BLAS probe is in place
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()
        cpu_target.typing_context.refresh()
    finally:
        sys.meta_path.remove(finder)


def invalidate_stale_cache(module_file: str, *dependencies: str) -> None:
    """Drop numba's on-disk cache of ``module_file`` when a file its kernels call into changed.

    numba checks only a module's own source stamp, but it inlines the kernels a
    module calls from other files (and freezes their module constants), so an
    edit there would leave stale compiled code. A marker named after the hash of
    the dependencies sits beside the cache; when it is missing the module's cache
    files go. Only numba's default cache location (``__pycache__`` beside the
    source) is handled; with ``NUMBA_CACHE_DIR`` set, clear that directory after
    editing symcontrol's kernels.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    source = Path(module_file)
    cache = source.parent / "__pycache__"
    digest = hashlib.sha256()
    for name in dependencies:
        digest.update((source.parent / name).read_bytes())
    marker = cache / f"{source.stem}.deps-{digest.hexdigest()[:16]}"
    try:
        if marker.exists():
            return
        cache.mkdir(exist_ok=True)
        for stale in list(cache.glob(f"{source.stem}.*.nbi")) + list(cache.glob(f"{source.stem}.*.nbc")):
            stale.unlink(missing_ok=True)
        for old in cache.glob(f"{source.stem}.deps-*"):
            old.unlink(missing_ok=True)
        marker.write_text("")
    except OSError:  # a read-only install: numba cannot write its cache there either
        return


load_registries()
