"""Compiled numba kernels.

The math-facing modules (:mod:`symcontrol.abstraction`,
:mod:`symcontrol.synthesis`) prepare plain arrays and call these kernels; the
kernels know nothing of systems or specifications. All are compiled with
``cache=True``, so only the first run on a machine pays for compilation.

Array conventions shared by all kernels:

* grids are C-ordered; a multi-index ``i`` has flat index ``sum(i * strides)``;
* a post box of pair (state ``s``, input ``j``) is ``post[s, j, 0, :]`` (lower
  corner) and ``post[s, j, 1, :]`` (upper corner), both as offsets from the
  multi-index of ``s``; a disabled pair has ``post[s, j, 0, 0] > post[s, j, 1, 0]``.
"""

import importlib.abc
import sys


class _SkipScipyLinalg(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "scipy.linalg" or name.startswith("scipy.linalg."):
            raise ImportError("skipped while numba loads its array-math registry")
        return None


def _load_numba_registry() -> None:
    """Load numba's array-math registry without its BLAS probe.

    On the first compile or cache load of a process, numba imports
    ``numba.np.arraymath``, whose module-level ``_check_blas()`` imports
    ``scipy.linalg`` only to set a flag for ``np.convolve``/``np.correlate``
    (about 0.4 s of a fresh process). symcontrol's kernels use no BLAS, so the
    probe is skipped; ``np.dot`` and friends in a user's ``f`` still work, because
    numba's linear algebra imports scipy itself when such code is compiled.
    """
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    finder = _SkipScipyLinalg()
    sys.meta_path.insert(0, finder)
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        sys.meta_path.remove(finder)


_load_numba_registry()
