"""Control: refined controllers, closed loops and their audit.

:mod:`.controller` (the concrete controller of a result, SCOTS's table controllers, permissive
tables), :mod:`.mission` (a mission's controller with its automaton memory), :mod:`.simulation`
(closed loops of the real system, contacts between instants) and :mod:`.auditing` (checking a
result against the true dynamics). It imports synthesis and everything below, never
:mod:`symcontrol.scale`: a controller does not know where its model was computed.
"""

# A mission's controller registers itself with ConcreteController when its module is imported.
from symcontrol.control import controller, mission  # noqa: F401
