"""Sets, grids and regions of the state space: where "which cells does this set stand for" is decided.

:mod:`.sets` (boxes and unions, the lattices ``[A]_eta``), :mod:`.grid` (the grid ``[D]_eta``,
its cells and their geometry, periodic dimensions), :mod:`.region` (the protocol every region
answers: points, cells, records), :mod:`.regions` (inequality sets and intersections) and
:mod:`.quantization` (the paper's ``q = (tau, eta, mu, theta)``). It imports the language layer
(an inequality's ``g`` is traced and bounded by interval arithmetic), the kernels and the core.
"""

# Every region type registers itself for files when its module is imported.
from symcontrol.space import regions, sets  # noqa: F401
