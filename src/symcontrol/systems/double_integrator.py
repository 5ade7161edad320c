"""A point mass in the plane: the double integrator, one per axis (4 states, 2 inputs).

    p1' = v1,   p2' = v2,   v1' = a1,   v2' = a2

with state ``x = (p1, p2, v1, v2)`` and input ``u = (a1, a2)`` in ``[-1, 1]^2``.

Source: K. J. Astrom and R. M. Murray, *Feedback Systems: An Introduction for
Scientists and Engineers*, Princeton University Press, 2008 (the double
integrator ``x' = [[0, 1], [0, 0]] x + [0, 1]^T u``, here once for each
coordinate of the plane).

Growth bound. The Jacobian is the constant nilpotent matrix ``L`` with ones at
(p1, v1) and (p2, v2), which is Metzler, so ``r(tau) = e^{L tau} r0`` gives
``r_p = r0_p + tau r0_v`` and ``r_v = r0_v`` -- exact for this system.
"""

from __future__ import annotations

import numpy as np

from symcontrol.dynamics.growth import GrowthBound
from symcontrol.space.sets import Box
from symcontrol.dynamics.system import ControlSystem

__all__ = ["L", "INPUT_SET", "f", "rhs", "growth_bound", "system"]

#: The Jacobian (constant): positions are driven by the velocities.
L = np.array([[0.0, 0.0, 1.0, 0.0],
              [0.0, 0.0, 0.0, 1.0],
              [0.0, 0.0, 0.0, 0.0],
              [0.0, 0.0, 0.0, 0.0]])
INPUT_SET = Box([-1.0, -1.0], [1.0, 1.0])


def f(x, u):
    """The right-hand side for one state and one input."""
    return (x[2], x[3], u[0], u[1])


def rhs(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Vectorized right-hand side: ``x`` of shape ``(P, 4)``, ``u`` of shape ``(P, 2)``."""
    return np.concatenate([x[:, 2:4], u[:, 0:2]], axis=1)


def growth_bound() -> GrowthBound:
    """``r(tau) = e^{L tau} r0`` with the constant Jacobian ``L`` (exact)."""
    return GrowthBound.metzler(L)


def system() -> ControlSystem:
    """The double integrator with a pointwise ``f`` (no structure declared).

    Examples
    --------
    >>> import numpy as np
    >>> system().rhs(np.array([[0.0, 0.0, 0.5, -0.5]]), np.array([[1.0, 0.0]])).tolist()
    [[0.5, -0.5, 1.0, 0.0]]
    """
    return ControlSystem(f, 4, 2, input_set=INPUT_SET, name="double integrator")
