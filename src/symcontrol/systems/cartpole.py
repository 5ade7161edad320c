"""The cart-pole: an inverted pendulum on a cart, balanced by a horizontal force (4 states, 1 input).

State ``(x, v, theta, omega)``: cart position (m), cart velocity (m/s), pole angle from
upright (rad) and its rate (rad/s); input ``F``: the horizontal force on the cart (N)::

    x'     = v
    v'     = (F + m_p l (omega^2 sin(theta) - theta'' cos(theta))) / (m_c + m_p)
    theta' = omega
    omega' = theta''
           = (g sin(theta) + cos(theta) (-F - m_p l omega^2 sin(theta)) / (m_c + m_p))
             / (l (4/3 - m_p cos(theta)^2 / (m_c + m_p)))

with cart mass ``m_c = 1.0`` kg, pole mass ``m_p = 0.1`` kg, half pole length ``l = 0.5`` m
and ``g = 9.8`` m/s^2.

Sources: R. V. Florian, "Correct equations for the dynamics of the cart-pole system",
Center for Cognitive and Neural Studies (Coneural), Cluj-Napoca, Romania, 2007, in the
frictionless case (no cart-track and no pole-pivot friction), where Florian's equations agree
with those of A. G. Barto, R. S. Sutton and C. W. Anderson, "Neuronlike adaptive elements that
can solve difficult learning control problems", IEEE Transactions on Systems, Man, and
Cybernetics SMC-13(5):834-846, 1983. The parameters, the force bound of 10 N and the failure
conditions (the pole beyond 12 degrees, the cart beyond 2.4 m of the track's centre) are
Barto, Sutton and Anderson's.

The specification (:data:`SAFE`) is their task read as a safety game: keep
``|theta| <= 12 deg`` and ``|x| <= 2.4`` forever. The abstraction also bounds the velocities
(:data:`DOMAIN`: ``|v| <= 2`` m/s, ``|omega| <= 2`` rad/s), so a winning controller keeps them
there too.

Grids: tau = 0.1 s; states on ``[-2.4, 2.4] x [-2, 2] x [-12 deg, 12 deg] x [-2, 2]`` with
``eta = (0.075, 0.08, 0.48 deg, 0.08)`` (65 x 51 x 51 x 51 = 8,622,315 states); 16 forces evenly
spaced over ``[-10, 10]`` N (137,957,040 (cell, input) pairs).

Growth bound: :func:`growth_bound` is computed from ``f`` alone
(:meth:`~symcontrol.dynamics.growth.GrowthBound.automatic`): an interval Jacobian over an a-priori
enclosure of every trajectory over ``[0, tau]`` from the domain's bounding box (grown by the cell
radius), per input, gives a Metzler ``L(u)`` and ``r = e^{L(u) tau} r0``, bounded from above in
floating point (:mod:`symcontrol.dynamics.jacobian`). The nominal successors are RK4 with 10 substeps with
the default step-doubling margin, an error estimate (not a proof), as for the aircraft.

``f`` does not read the cart position, so :func:`system` declares the system translation
invariant in ``x``: the flows are integrated once per ``(v, theta, omega)`` grid point (65 times
fewer integrations), which the builder does on its numpy path.
"""

from __future__ import annotations

import math

import numpy as np

from symcontrol.dynamics.growth import GrowthBound
from symcontrol.space.sets import Box
from symcontrol.dynamics.system import ControlSystem

__all__ = ["f", "system", "growth_bound", "CART_MASS", "POLE_MASS", "HALF_LENGTH", "GRAVITY", "FORCE_MAX",
           "DOMAIN", "ETA", "INPUTS", "TAU", "SAFE", "X0"]

CART_MASS, POLE_MASS, HALF_LENGTH, GRAVITY = 1.0, 0.1, 0.5, 9.8
TOTAL_MASS = CART_MASS + POLE_MASS
#: Barto, Sutton and Anderson's force bound (N).
FORCE_MAX = 10.0
DEG = math.pi / 180
#: Their failure conditions: the pole beyond 12 degrees, the cart beyond 2.4 m.
THETA_MAX, TRACK_HALF_LENGTH = 12 * DEG, 2.4
VELOCITY_MAX, RATE_MAX = 2.0, 2.0
TAU = 0.1
DOMAIN = Box([-TRACK_HALF_LENGTH, -VELOCITY_MAX, -THETA_MAX, -RATE_MAX],
             [TRACK_HALF_LENGTH, VELOCITY_MAX, THETA_MAX, RATE_MAX])
ETA = (0.075, 0.08, 0.48 * DEG, 0.08)
#: 16 forces evenly spaced over [-10, 10] N (0 is not among them; +-2/3 N are).
INPUTS = np.linspace(-FORCE_MAX, FORCE_MAX, 16)[:, None]
#: ``|x| <= 2.4`` and ``|theta| <= 12 deg`` (a cylinder over the position and the angle).
SAFE = Box([-TRACK_HALF_LENGTH, -THETA_MAX], [TRACK_HALF_LENGTH, THETA_MAX], dims=(0, 2))
#: An initial state away from the origin: the cart 1 m right of centre, moving left, the pole 4 degrees off.
X0 = (1.0, -0.5, 4 * DEG, 0.2)


def f(x, u):
    """The right-hand side for one state and one input (plain Python, traced and compiled)."""
    sin_theta = math.sin(x[2])
    cos_theta = math.cos(x[2])
    push = (u[0] + POLE_MASS * HALF_LENGTH * x[3] * x[3] * sin_theta) / TOTAL_MASS
    theta_acc = (GRAVITY * sin_theta - cos_theta * push) / (
        HALF_LENGTH * (4.0 / 3.0 - POLE_MASS * cos_theta * cos_theta / TOTAL_MASS))
    x_acc = push - POLE_MASS * HALF_LENGTH * theta_acc * cos_theta / TOTAL_MASS
    return (x[1], x_acc, x[3], theta_acc)


def system() -> ControlSystem:
    """The cart-pole with a pointwise ``f``, translation invariant in the cart position.

    Examples
    --------
    >>> import numpy as np
    >>> system().rhs(np.zeros((1, 4)), np.array([[1.1]])).round(6).tolist()   # pushed right, at rest upright
    [[0.0, 1.073171, 0.0, -1.609756]]
    """
    return ControlSystem(f, 4, 1, input_set=Box([-FORCE_MAX], [FORCE_MAX]), translation_invariant=(0,),
                         name="cart-pole")


def growth_bound() -> GrowthBound:
    """``r = e^{L(u) tau} r0`` with ``L(u)`` an interval bound of the Jacobian over the enclosure
    of the trajectories from :data:`DOMAIN` (:meth:`~symcontrol.dynamics.growth.GrowthBound.automatic`)."""
    return GrowthBound.automatic(system(), DOMAIN)
