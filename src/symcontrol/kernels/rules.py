"""The covering rules of the post kernels and their tolerances (no numba here: cheap to import).

See :mod:`symcontrol.kernels.posts` for what each rule computes.
"""

RULE_LATTICE = 0
RULE_EXACT_COVER = 1
RULE_SCOTS = 2

#: Inclusive slack of RULE_LATTICE, in grid spacings (same value as sets.LATTICE_TOL).
LATTICE_TOL = 1e-9
#: Outward push of RULE_EXACT_COVER box ends, in grid spacings.
GUARD = 1e-9
#: Relative rounding allowance of RULE_EXACT_COVER box ends: 2^-40 (about 4,000 units in the
#: last place) of the magnitudes of the successor, the centre and the radius.
ROUNDING = 2.0**-40
