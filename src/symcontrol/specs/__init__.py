"""Specifications: what a controller must achieve, written in continuous space.

:mod:`.semantics` (how sets are read on the grid: the one table from semantics and role to
reading), :mod:`.spec` (safety, reach, reach-avoid, reach-and-stay), :mod:`.mission`,
:mod:`.automata` and :mod:`.ltl` (missions: deterministic automata over labelled regions, from
patterns or LTL formulas). It imports the space layer below it, never the dynamics: a
specification knows nothing of the system it will be solved on.
"""

# Every specification kind registers itself for files when its module is imported.
from symcontrol.specs import mission, spec  # noqa: F401
