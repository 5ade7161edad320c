"""The vehicle of Section 5 (a kinematic bicycle), its bounds and its workspace.

    x'     = v0 cos(alpha + theta) / cos(alpha)
    y'     = v0 sin(alpha + theta) / cos(alpha)
    theta' = v0 tan(delta) / b,          alpha = arctan(a tan(delta) / b)

with a = 0.5, b = 1 and inputs (v0, delta) in U = [-1, 1]^2.

Closed form. For inputs constant over [0, t], with ``omega = v0 tan(delta) / b``,
theta moves linearly and the position integrates in closed form. The paper
states it as ``x(t) = b/(cos(alpha) tan(delta)) [sin(alpha + omega t + theta0) -
sin(alpha + theta0)] + x0`` and the same bracket with cosines for ``y``; the
``y`` line carries the wrong sign (integrating ``sin`` gives ``-cos``):
``y(t) = y0 - b/(cos(alpha) tan(delta)) [cos(alpha + omega t + theta0) - cos(alpha + theta0)]``.
:func:`flow` uses the equivalent, well-conditioned form

    x(t) = x0 + (v0 t / cos(alpha)) cos(alpha + theta0 + omega t / 2) sinc(omega t / 2)
    y(t) = y0 + (v0 t / cos(alpha)) sin(alpha + theta0 + omega t / 2) sinc(omega t / 2)

(``sinc(z) = sin(z)/z``), which needs no special case for ``tan(delta) = 0`` and
keeps a stationary input (``v0 = 0``) exactly stationary.

delta-FC bound. For identical inputs theta-differences stay constant and
``|d/dtheta (v0 cos(alpha+theta)/cos(alpha))| <= |v0| / cos(alpha) = |v0| sqrt(1 +
tan(delta)^2 / 4)``, so ``beta(r, t) = (1 + c t) r`` with ``c = max over U``
``= sqrt(1 + tan(1)^2/4) = 1.26743...``. The paper rounds this to 1.267, which
is slightly *below* the maximum over U (the falsifier finds the violation); it
is sound for the quantized inputs ``[U]_0.3`` (their maximum is 1.0638), which is
all the paper's abstraction uses. :func:`delta_fc_bound` uses the exact constant.

The same argument per input gives the growth bound of SCOTS's vehicle example:
``c(u) = |v0| sqrt(tan(delta)^2/4 + 1)``, ``r_x = r_y = r0_x + c r0_theta tau``,
``r_theta = r0_theta``.
"""

from __future__ import annotations

import math

import numpy as np

from symcontrol.dynamics.deltafc import DeltaFCBound
from symcontrol.dynamics.growth import GrowthBound
from symcontrol.space.sets import Box, BoxUnion
from symcontrol.dynamics.system import ControlSystem, Vectorized

__all__ = [
    "A",
    "B",
    "f",
    "rhs",
    "flow",
    "system",
    "delta_fc_bound",
    "paper_delta_fc_bound",
    "growth_bound",
    "INPUT_SET",
    "PAPER_DOMAIN",
    "SCOTS_DOMAIN",
    "WORKSPACE",
    "TARGET",
    "OBSTACLES",
    "X0",
    "C_MAX",
]

A = 0.5
B = 1.0

#: ``max_{u in U} |v0| / cos(alpha)`` = sqrt(1 + tan(1)^2 / 4), rounded up.
C_MAX = math.nextafter(math.sqrt(1.0 + (A * math.tan(1.0) / B) ** 2), math.inf)

INPUT_SET = Box([-1.0, -1.0], [1.0, 1.0])
#: D of Section 5.
PAPER_DOMAIN = Box([0.0, 0.0, -math.pi], [10.0, 10.0, math.pi])
#: The state grid bounds of SCOTS v0.2's vehicle example.
SCOTS_DOMAIN = Box([0.0, 0.0, -3.5], [10.0, 10.0, 3.5])
#: The workspace of Figure 1, for every heading.
WORKSPACE = Box([0.0, 0.0], [10.0, 10.0], dims=(0, 1))
#: W = [9, 9.5] x [0, 0.5], for every heading.
TARGET = Box([9.0, 0.0], [9.5, 0.5], dims=(0, 1))
#: The standard obstacles of this example (SCOTS v0.2), (x_lo, x_hi, y_lo, y_hi), every heading.
OBSTACLE_BOUNDS = (
    (1.0, 1.2, 0.0, 9.0),
    (2.2, 2.4, 0.0, 5.0),
    (2.2, 2.4, 6.0, 10.0),
    (3.4, 3.6, 0.0, 9.0),
    (4.6, 4.8, 1.0, 10.0),
    (5.8, 6.0, 0.0, 6.0),
    (5.8, 6.0, 7.0, 10.0),
    (7.0, 7.2, 1.0, 10.0),
    (8.2, 8.4, 0.0, 8.5),
    (8.4, 9.3, 8.3, 8.5),
    (9.3, 10.0, 7.1, 7.3),
    (8.4, 9.3, 5.9, 6.1),
    (9.3, 10.0, 4.7, 4.9),
    (8.4, 9.3, 3.5, 3.7),
    (9.3, 10.0, 2.3, 2.5),
)
OBSTACLES = BoxUnion([Box([a, c], [b, d], dims=(0, 1)) for a, b, c, d in OBSTACLE_BOUNDS])
#: Initial state of Figure 1.
X0 = (0.4, 0.4, 0.0)


def f(x, u):
    """The right-hand side for one state and one input, in the arithmetic order of SCOTS's example."""
    tan_delta = math.tan(u[1])
    alpha = math.atan(A * tan_delta / B)
    cos_alpha = math.cos(alpha)
    return (u[0] * math.cos(alpha + x[2]) / cos_alpha,
            u[0] * math.sin(alpha + x[2]) / cos_alpha,
            u[0] * tan_delta / B)


def rhs(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Vectorized right-hand side, in the arithmetic order of SCOTS's vehicle example."""
    theta = x[:, 2]
    v0 = u[:, 0]
    tan_delta = np.tan(u[:, 1])
    alpha = np.arctan(A * tan_delta / B)
    cos_alpha = np.cos(alpha)
    out = np.empty_like(x, dtype=float)
    out[:, 0] = v0 * np.cos(alpha + theta) / cos_alpha
    out[:, 1] = v0 * np.sin(alpha + theta) / cos_alpha
    out[:, 2] = v0 * tan_delta / B
    return out


def flow(x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
    """Closed-form flow ``xi_{x,u}(t)`` for inputs constant on ``[0, t]`` (see the module docstring)."""
    x = np.asarray(x, dtype=float)
    v0 = u[:, 0]
    tan_delta = np.tan(u[:, 1])
    alpha = np.arctan(A * tan_delta / B)
    omega = v0 * tan_delta / B
    half = omega * t / 2.0
    speed = v0 * t / np.cos(alpha) * np.sinc(half / np.pi)
    mid = alpha + x[:, 2] + half
    out = np.empty_like(x)
    out[:, 0] = x[:, 0] + speed * np.cos(mid)
    out[:, 1] = x[:, 1] + speed * np.sin(mid)
    out[:, 2] = x[:, 2] + omega * t
    return out


def system() -> ControlSystem:
    """The vehicle as a :class:`~symcontrol.dynamics.system.ControlSystem` (closed-form flow, invariant in x and y)."""
    return ControlSystem(Vectorized(rhs), 3, 2, input_set=INPUT_SET, flow=flow, translation_invariant=(0, 1),
                         name="vehicle")


def delta_fc_bound() -> DeltaFCBound:
    """``beta(r, t) = (1 + C_MAX t) r``: sound over all of U (identical inputs, Remark 4.2)."""
    c = C_MAX
    return DeltaFCBound(lambda r, t: (1.0 + c * t) * r, None, description=f"beta(r,t) = (1 + {c:.6f} t) r")


def paper_delta_fc_bound() -> DeltaFCBound:
    """The paper's ``beta(r, t) = (1 + 1.267 t) r`` (slightly optimistic over U; sound on [U]_0.3)."""
    return DeltaFCBound(lambda r, t: (1.0 + 1.267 * t) * r, None, description="beta(r,t) = (1 + 1.267 t) r")


def growth_bound() -> GrowthBound:
    """SCOTS's vehicle growth bound, in SCOTS's arithmetic order."""

    def radius(r0: np.ndarray, inputs: np.ndarray, tau: float) -> np.ndarray:
        tan_delta = np.tan(inputs[:, 1])
        c = np.abs(inputs[:, 0]) * np.sqrt(tan_delta * tan_delta / 4.0 + 1)
        out = np.empty((inputs.shape[0], 3))
        out[:, 0] = r0[0] + c * r0[2] * tau
        out[:, 1] = r0[1] + c * r0[2] * tau
        out[:, 2] = r0[2]
        return out

    return GrowthBound(radius, description="vehicle: r_xy = r0_xy + |v0| sqrt(tan(delta)^2/4 + 1) r0_theta tau")
