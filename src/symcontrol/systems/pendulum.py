"""The damped pendulum driven by a bounded torque, and its swing-up from the downward rest.

State ``(theta, omega)``: the angle from the downward vertical (rad) and the angular velocity
(rad/s); input ``u``: the torque per unit inertia (rad/s^2), ``|u| <= 2``::

    theta' = omega
    omega' = -(g / l) sin(theta) - (k / m) omega + u

with ``g / l = 9.81`` s^-2 (a 1 m pendulum) and ``k / m = 0.1`` s^-1. ``theta = 0`` is the
stable rest hanging down, ``theta = +-pi`` the unstable one upright. The angle is periodic:
the state space is the cylinder ``[-pi, pi) x R``.

Sources: H. K. Khalil, *Nonlinear Systems*, 3rd ed., Prentice Hall, 2002, Section 1.2.1 (the
pendulum equation ``m l theta'' = -m g sin(theta) - k l theta'`` with a torque ``T`` applied at
the pivot, here ``u = T / (m l^2)``); the swing-up with a torque too weak to lift the pendulum
directly is the task of K. J. Astrom and K. Furuta, "Swinging up a pendulum by energy control",
Automatica 36(2):287-295, 2000.

The specification (:data:`TARGET`, :data:`X0`): from the downward rest, reach the upright band
``|theta -+ pi| <= 0.3``, ``|omega| <= 2`` (a reach game; the band crosses the seam at ``+-pi``
and is read modulo the turn). ``|u| <= 2`` is a fifth of the gravity torque at ``theta = pi/2``,
so the controller has to pump energy over several swings: the upright rest has the energy
``omega^2 / 2 + (g / l)(1 - cos(theta)) = 2 g / l = 19.62``, the torque adds at most
``pi |u|_max = 2 pi`` over the half turn up, so the last swing passes the bottom at ``|omega| >= 5.2``.
The domain (:data:`DOMAIN`) bounds the velocity at the sampling instants by 7 (with 4 or 5 the
swing-up is lost from :data:`X0`). Staying upright is out of reach: beyond
``asin(2 / 9.81) = 0.205`` rad of upright gravity beats the torque, and an input held for
``tau = 0.5`` s (1.6 time constants of the upright's instability, ``sqrt(l / g) = 0.32`` s)
cannot keep it inside the band (``ReachAndStay`` of the band is unrealizable on this grid).

Grid: tau = 0.5 s; states on ``[-pi, pi) x [-7, 7]`` with ``eta = (2 pi / 256, 0.07)``
(256 x 201 = 51,456 states); the 5 torques ``-2, -1, 0, 1, 2`` (:data:`INPUTS`). The swing-up
is won from :data:`X0` there (on 200 x 160 states it still is, on 180 x 144 no longer).

Growth bound: :func:`growth_bound` is computed from ``f`` alone
(:meth:`~symcontrol.dynamics.growth.GrowthBound.automatic`), as for the cart-pole: the Jacobian
``[[0, 1], [-(g / l) cos(theta), -k / m]]`` bounded over an enclosure of the trajectories from the
domain gives the Metzler matrix ``[[0, 1], [g / l, -k / m]]`` (every angle is reached), and
``r = e^{L tau} r0``.
"""

from __future__ import annotations

import math

import numpy as np

from symcontrol.dynamics.growth import GrowthBound
from symcontrol.dynamics.system import ControlSystem
from symcontrol.space.sets import Box
from symcontrol.specs.spec import Reach

__all__ = ["GRAVITY", "DAMPING", "TORQUE_MAX", "INPUT_SET", "PERIODIC", "DOMAIN", "ETA", "INPUTS", "TAU",
           "TARGET", "SPECIFICATION", "X0", "f", "rhs", "system", "growth_bound"]

#: ``g / l`` (s^-2) and ``k / m`` (s^-1).
GRAVITY, DAMPING = 9.81, 0.1
TORQUE_MAX = 2.0
INPUT_SET = Box([-TORQUE_MAX], [TORQUE_MAX])
#: The angle is periodic (``periodic=`` of the model builders).
PERIODIC = (0,)
VELOCITY_MAX = 7.0
DOMAIN = Box([-math.pi, -VELOCITY_MAX], [math.pi, VELOCITY_MAX])
ETA = (2 * math.pi / 256, 0.07)
INPUTS = np.linspace(-TORQUE_MAX, TORQUE_MAX, 5)[:, None]
TAU = 0.5
#: The upright band ``|theta -+ pi| <= 0.3``, ``|omega| <= 2`` (written across the seam at pi).
TARGET = Box([math.pi - 0.3, -2.0], [math.pi + 0.3, 2.0])
SPECIFICATION = Reach(TARGET)
#: The downward rest.
X0 = (0.0, 0.0)


def f(x, u):
    """The right-hand side for one state and one input (plain Python, traced and compiled)."""
    return (x[1], -GRAVITY * math.sin(x[0]) - DAMPING * x[1] + u[0])


def rhs(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Vectorized right-hand side: ``x`` of shape ``(P, 2)``, ``u`` of shape ``(P, 1)``."""
    return np.stack([x[:, 1], -GRAVITY * np.sin(x[:, 0]) - DAMPING * x[:, 1] + u[:, 0]], axis=1)


def system() -> ControlSystem:
    """The pendulum with a pointwise ``f`` (no structure declared; build with ``periodic=PERIODIC``).

    Examples
    --------
    >>> import math, numpy as np
    >>> system().rhs(np.array([[math.pi / 2, 1.0]]), np.array([[0.5]])).round(6).tolist()   # level, swinging up
    [[1.0, -9.41]]
    """
    return ControlSystem(f, 2, 1, input_set=INPUT_SET, name="pendulum")


def growth_bound() -> GrowthBound:
    """``r = e^{L tau} r0`` with ``L`` an interval bound of the Jacobian over the enclosure of the
    trajectories from :data:`DOMAIN` (:meth:`~symcontrol.dynamics.growth.GrowthBound.automatic`)."""
    return GrowthBound.automatic(system(), DOMAIN)
