"""Symbolic models: the value, how it is built, and where its post boxes live.

:mod:`.model` (:class:`~symcontrol.abstraction.model.SymbolicModel`, a value of arrays and
numbers, with its factories), :mod:`.constructions` (how a nominal successor becomes a box:
the paper's S_qD, growth-bound cells, SCOTS's profile), :mod:`.builder` (the orchestration),
:mod:`.plan` (the per-chunk work), :mod:`.compiled` and :mod:`.flows` (the two paths of the
nominal successors), :mod:`.sizing` (what a model will cost), :mod:`.executors` (who computes
the chunks), :mod:`.poststore` (post boxes out of core), :mod:`.offsets` (their storage type)
and :mod:`.boxtests` (the fixed points' one question to a model's boxes). It imports the
dynamics, the specifications (``avoid=`` reads a specification's obstacles) and everything
below them.
"""
