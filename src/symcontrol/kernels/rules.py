"""The covering rules of the post kernels and their tolerances (no numba here: cheap to import).

See :mod:`symcontrol.kernels.posts` for what each rule computes.
"""

RULE_LATTICE = 0
RULE_EXACT_COVER = 1
RULE_SCOTS = 2

#: Inclusive slack of RULE_LATTICE, in grid spacings (same value as sets.LATTICE_TOL).
LATTICE_TOL = 1e-9
#: Outward push of RULE_EXACT_COVER faces that do not fall exactly on a cell face.
GUARD = 1e-9
