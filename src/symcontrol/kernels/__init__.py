"""Compiled numba kernels.

The math-facing modules (:mod:`symcontrol.abstraction.model`,
:mod:`symcontrol.synthesis.solve`) prepare plain arrays and call these kernels; the
kernels know nothing of systems or specifications. All are compiled with
``cache=True``, so only the first run on a machine pays for compilation.

Array conventions shared by all kernels:

* grids are C-ordered; a multi-index ``i`` has flat index ``sum(i * strides)``;
* a post box of pair (state ``s``, input ``j``) is ``post[s, j, 0, :]`` (lower
  corner) and ``post[s, j, 1, :]`` (upper corner), both as offsets from the
  multi-index of ``s``; a disabled pair has ``post[s, j, 0, 0] > post[s, j, 1, 0]``.
"""
