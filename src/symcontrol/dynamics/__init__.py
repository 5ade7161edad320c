"""The continuous systems and what is known of them: dynamics, integrators, bounds.

:mod:`.system` (control systems, Definition 2.1, and their sampled systems ``S_tau``),
:mod:`.integrators` (how ``xi_{x,u}(tau)`` is computed), :mod:`.compiled` (a pointwise ``f``
evaluated on arrays), :mod:`.deltafc` (beta and gamma, Definition 2.2), :mod:`.growth` and
:mod:`.radii` (growth bounds, Remark 4.3), :mod:`.jacobian` (sound growth bounds from ``f``
alone), :mod:`.margins` (integration error) and :mod:`.falsification` (searching for
violations). It imports the space, language, kernels and core layers, never the
specifications: a system knows nothing of what it will be asked to do.
"""
