"""Hand-made trajectories shared by the tests of contacts, figures and the demo summary."""

from __future__ import annotations

import numpy as np

from symcontrol.control.simulation import Trajectory


def crossing_trajectory() -> Trajectory:
    """One period of tau = 1 straight from (0.5, 0.4) to (1.5, 0.4): through the vehicle's obstacle
    [1, 1.2] x [0, 9] for t in [0.5, 0.7], while both instants are outside it."""
    start, end = np.array([0.5, 0.4, 0.0]), np.array([1.5, 0.4, 0.0])
    states = np.stack([start, end])

    def segment(s):
        return start + np.asarray(s, dtype=float)[:, None] * (end - start)

    return Trajectory(np.array([0.0, 1.0]), states, np.array([[1.0, 0.0]]), np.zeros(2, int), np.zeros(2, int),
                      np.array([0.0, 1.0]), states, "max-steps", tau=1.0, segments=(segment,))
