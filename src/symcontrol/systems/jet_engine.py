"""The Moore-Greitzer jet engine compressor, surge dynamics with the throttle as input.

    phi' = -psi - 3/2 phi^2 - 1/2 phi^3
    psi' = (phi - u) / beta^2

``phi`` is the mass flow, ``psi`` the pressure rise and ``u`` the throttle flow,
each a deviation from the design point, and ``beta = 1``. Both states drive the
dynamics (no coordinate is translation invariant).

Sources: F. K. Moore and E. M. Greitzer, "A theory of post-stall transients in
axial compression systems: Part I -- Development of equations", Journal of
Engineering for Gas Turbines and Power 108(1):68-76, 1986, doi:10.1115/1.3239887;
in the form used for control by M. Krstic, I. Kanellakopoulos and P. Kokotovic,
*Nonlinear and Adaptive Control Design*, Wiley, 1995 (the jet engine compressor
example):

    Phi' = -Psi + Psi_C(Phi) - 3 Phi R,   Psi' = (Phi - Phi_T) / beta^2,
    R' = sigma R (1 - Phi^2 - R),          Psi_C(Phi) = psi_c0 + 1 + 3/2 Phi - 1/2 Phi^3.

Without rotating stall (``R = 0``, an invariant set) and in the coordinates
``phi = Phi - 1``, ``psi = Psi - psi_c0 - 2``, ``u = Phi_T - 1``, this is the
system above, with its equilibrium for ``u = 0`` at the origin.

Growth bound. The Jacobian is ``[[-3 phi - 3/2 phi^2, -1], [1/beta^2, 0]]`` and
``-3 phi - 3/2 phi^2 <= 3/2`` for every ``phi`` (the maximum is at ``phi = -1``), so
the Metzler matrix ``L = [[3/2, 1], [1/beta^2, 0]]`` bounds it everywhere, for
every input and every trajectory, with no a-priori enclosure needed.
"""

from __future__ import annotations

import numpy as np

from symcontrol.dynamics.growth import GrowthBound
from symcontrol.space.sets import Box
from symcontrol.dynamics.system import ControlSystem

__all__ = ["BETA", "L", "INPUT_SET", "f", "rhs", "growth_bound", "system"]

BETA = 1.0
#: A Metzler bound of the Jacobian over the whole state space.
L = np.array([[1.5, 1.0], [1.0 / BETA**2, 0.0]])
INPUT_SET = Box([-1.0], [1.0])


def f(x, u):
    """The right-hand side for one state and one input."""
    phi = x[0]
    return (-x[1] - 1.5 * phi * phi - 0.5 * phi * phi * phi, (phi - u[0]) / (BETA * BETA))


def rhs(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Vectorized right-hand side: ``x`` of shape ``(P, 2)``, ``u`` of shape ``(P, 1)``."""
    phi, psi = x[:, 0], x[:, 1]
    return np.stack([-psi - 1.5 * phi**2 - 0.5 * phi**3, (phi - u[:, 0]) / BETA**2], axis=1)


def growth_bound() -> GrowthBound:
    """``r(tau) = e^{L tau} r0`` with the global Metzler bound ``L``."""
    return GrowthBound.metzler(L)


def system() -> ControlSystem:
    """The compressor with a pointwise ``f`` (no structure declared).

    Examples
    --------
    >>> import numpy as np
    >>> system().rhs(np.array([[1.0, 0.5]]), np.array([[0.25]])).tolist()
    [[-2.5, 0.75]]
    """
    return ControlSystem(f, 2, 1, input_set=INPUT_SET, name="jet engine")
