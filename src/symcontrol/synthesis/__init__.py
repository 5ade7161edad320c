"""Controller synthesis by fixed points on a symbolic model.

:mod:`.solve` (:func:`~symcontrol.synthesis.solve.synthesize`: a specification read on the grid,
solved, explained), :mod:`.results` (what it returns: immutable values that save as files),
:mod:`.kernel` and :mod:`.solvers` (which fixed-point kernel runs), :mod:`.frontier`,
:mod:`.counters` and :mod:`.auto` (the kernels), :mod:`.product` (missions, on the product with
an automaton). It imports the abstraction layer and everything below; a result does not make its
controller (:mod:`symcontrol.control` takes the result).
"""
