"""The aircraft landing of SCOTS v0.2's ``examples/aircraft`` (Rungger and Zamani,
doi:10.1109/TAC.2016.2593947): a DC-9 on its final approach.

State ``(V, gamma, h)``: speed (m/s), flight path angle (rad), altitude (m); inputs
``(T, alpha)``: thrust (N) and angle of attack (rad)::

    V'     = (T cos(alpha) - D(alpha, V) - m g sin(gamma)) / m
    gamma' = (T sin(alpha) + L(alpha, V) - m g cos(gamma)) / (m V)
    h'     = V sin(gamma)

with ``m = 60000``, ``g = 9.81``, ``c(alpha) = 1.25 + 4.2 alpha``,
``D = (2.7 + 3.08 c^2) V^2`` and ``L = 68.6 c V^2``.

Grids (SCOTS's): tau = 0.25 s; states on ``[58, 83] x [-3 deg, 0] x [0, 56]`` with
``eta = (25/362, (3 deg)/66, 56/334)`` (362 x 67 x 335 = 8,125,090 states); inputs
``T in {0, 32000}`` and ``alpha in {0, 9/8 deg, ..., 63/8 deg}`` (16 inputs).

Growth bound ``r' = L(u) r + w`` with ``w = (0.108, 0.002, 0)`` and the Metzler matrix
of :func:`growth_matrix`; measurement error ``z = (0.0125, 0.0025 deg, 0.05)``.

Target: the cells inside ``[63, 75] x [-3 deg, 0] x [0, 2.5]`` whose sink rate
``V sin(gamma)`` is at least -0.91 m/s. :data:`TARGET` decides the sink rate soundly
(interval arithmetic over the cell, :class:`~symcontrol.space.regions.Inequality`);
:func:`scots_target_mask` is SCOTS's own reading (the sink rate at the cell's corner,
grown by hand with eta/2 and z).
"""

from __future__ import annotations

import math

import numpy as np

from symcontrol.dynamics.growth import GrowthBound
from symcontrol.space.regions import Inequality, Intersection
from symcontrol.space.sets import Box
from symcontrol.dynamics.system import ControlSystem

__all__ = ["system", "growth_bound", "growth_matrix", "DOMAIN", "ETA", "INPUTS", "TAU", "MEASUREMENT_ERROR",
           "TARGET", "TARGET_BOX", "SINK_RATE", "scots_target_mask", "X0"]

DEG = math.pi / 180
MASS, GRAVITY = 60000.0, 9.81
TAU = 0.25
DOMAIN = Box([58.0, -3 * DEG, 0.0], [83.0, 0.0, 56.0])
ETA = (25.0 / 362, 3 * DEG / 66, 56.0 / 334)
#: The 16 inputs: thrust {0, 32000} x angle of attack {0, 9/8, ..., 63/8} deg (SCOTS's input grid).
INPUTS = np.array([[t, a * 9.0 / 8.0 * DEG] for a in range(8) for t in (0.0, 32000.0)])
W = (0.108, 0.002, 0.0)
MEASUREMENT_ERROR = (0.0125, 0.0025 * DEG, 0.05)
TARGET_BOX = Box([63.0, -3 * DEG, 0.0], [75.0, 0.0, 2.5])
#: ``{x : V sin(gamma) >= -0.91}``, as g(x) = -0.91 - V sin(gamma) <= 0.
SINK_RATE = Inequality.from_expression("-0.91 - V * sin(gamma)", ["V", "gamma", "h"], what="aircraft sink rate")
TARGET = Intersection(TARGET_BOX, SINK_RATE)
#: An initial state of SCOTS's example: 81 m/s, -0.55 deg, 55 m.
X0 = (81.0, -0.55 * DEG, 55.0)


def f(x, u):
    """The right-hand side for one state and one input (plain Python, traced and compiled)."""
    c = 1.25 + 4.2 * u[1]
    drag = (2.7 + 3.08 * c * c) * x[0] * x[0]
    lift = 68.6 * c * x[0] * x[0]
    return ((u[0] * math.cos(u[1]) - drag - MASS * GRAVITY * math.sin(x[1])) / MASS,
            (u[0] * math.sin(u[1]) + lift - MASS * GRAVITY * math.cos(x[1])) / (MASS * x[0]),
            x[0] * math.sin(x[1]))


def system() -> ControlSystem:
    """The aircraft, f given pointwise (no structure hint: every cell is integrated)."""
    return ControlSystem(f, 3, 2, input_set=Box([0.0, 0.0], [32000.0, 8 * DEG]), name="aircraft")


def growth_matrix(u: np.ndarray) -> np.ndarray:
    """SCOTS's Metzler matrix ``L(u)`` of the aircraft's growth bound."""
    c = 1.25 + 4.2 * u[1]
    L = np.zeros((3, 3))
    L[0, 0] = -0.00191867 * (2.7 + 3.08 * c * c)
    L[0, 1] = 9.81
    L[1, 0] = 0.002933 + 0.004802 * u[1]
    L[1, 1] = 0.003623
    L[2, 0] = 0.07483
    L[2, 1] = 83.22
    return L


def growth_bound(*, scots_rk4: bool = False) -> GrowthBound:
    """``r' = L(u) r + w``: by a rigorous matrix exponential (default), or integrated by RK4 with
    5 substeps as SCOTS does (``scots_rk4=True``; RK4's truncation error is then not bounded)."""
    return GrowthBound.metzler(growth_matrix, np.array(W), substeps=5 if scots_rk4 else None)


def scots_target_mask(grid) -> np.ndarray:
    """SCOTS's reading of the target (``examples/aircraft/aircraft.cc``), per cell (flat): the cell
    grown by z inside the box, and ``-0.91 <= V sin(gamma) - eta_V/2 - z_V - (V + eta_V/2 + z_V)
    (eta_gamma/2 - z_gamma)`` at the cell's centre."""
    eta, z = grid.eta, np.asarray(MEASUREMENT_ERROR)
    lo, hi = TARGET_BOX.bounds_in(3)
    half = eta / 2 + z
    # per axis, then broadcast: no array of all points (65e6 of them on the fine grid)
    axes = [grid.axis(d) for d in range(3)]
    inside = [(a - half[d] >= lo[d]) & (a + half[d] <= hi[d]) for d, a in enumerate(axes)]
    V, gamma = axes[0][:, None], axes[1][None, :]
    sink = V * np.sin(gamma) - eta[0] / 2 - z[0] - (V + eta[0] / 2 + z[0]) * (eta[1] / 2 - z[1])
    plane = inside[0][:, None] & inside[1][None, :] & (sink >= -0.91)
    return (plane[:, :, None] & inside[2][None, None, :]).reshape(-1)
