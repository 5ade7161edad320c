"""Two stable foci and a switch between them: a switched linear system with two modes.

    x' = A_p x,   p in {1, 2},

    A_1 = [[-0.1,  1  ],        A_2 = [[-0.1,  2  ],
           [-2,   -0.1]],              [-1,   -0.1]].

Source: D. Liberzon and A. S. Morse, "Basic problems in stability and design of
switched systems", IEEE Control Systems Magazine 19(5):59-70, 1999,
doi:10.1109/37.793443 -- the standard example of two asymptotically stable modes
(both with eigenvalues -0.1 +- i sqrt(2)) that some switching signals drive to
infinity; here the switching signal is the control input, held over each
sampling period. The input is the mode number as a number, ``u = (p,)``, so
``f`` switches with a plain ``if`` on the input.

Growth bound. The Jacobian of mode p is A_p, so the Metzler matrix L_p with the
diagonal of A_p and the magnitudes of its off-diagonal entries bounds it, and
``r(tau) = e^{L_p tau} r0`` (:meth:`~symcontrol.dynamics.growth.GrowthBound.metzler`).
L_p has the eigenvalue -0.1 + sqrt(2) > 0 although A_p is stable: a componentwise
bound cannot see the rotation that makes A_p contract, so over a long sampling
period it grows a cell e^{1.31 tau}-fold along each axis.
"""

from __future__ import annotations

import numpy as np

from symcontrol.dynamics.growth import GrowthBound
from symcontrol.space.sets import Box
from symcontrol.dynamics.system import ControlSystem

__all__ = ["A", "MODES", "INPUT_SET", "f", "rhs", "metzler", "growth_bound", "system"]

#: The two modes' matrices A_1, A_2.
A = (np.array([[-0.1, 1.0], [-2.0, -0.1]]), np.array([[-0.1, 2.0], [-1.0, -0.1]]))
#: The finite input set: mode 1 and mode 2, as inputs of shape (2, 1).
MODES = np.array([[1.0], [2.0]])
INPUT_SET = Box([1.0], [2.0])


def f(x, u):
    """The right-hand side for one state and one input (``u[0]`` is the mode, 1 or 2)."""
    if u[0] < 1.5:
        return (-0.1 * x[0] + x[1], -2.0 * x[0] - 0.1 * x[1])
    return (-0.1 * x[0] + 2.0 * x[1], -x[0] - 0.1 * x[1])


def rhs(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Vectorized right-hand side: ``x`` of shape ``(P, 2)``, ``u`` of shape ``(P, 1)``."""
    first = (u[:, 0] < 1.5)[:, None]
    return np.where(first, x @ A[0].T, x @ A[1].T)


def metzler(u) -> np.ndarray:
    """``L_p``: the diagonal of ``A_p`` and the magnitudes of its off-diagonal entries."""
    matrix = A[0] if u[0] < 1.5 else A[1]
    L = np.abs(matrix)
    np.fill_diagonal(L, np.diag(matrix))
    return L


def growth_bound() -> GrowthBound:
    """``r(tau) = e^{L_p tau} r0``, exact for the componentwise bound of a linear mode."""
    return GrowthBound.metzler(metzler)


def system() -> ControlSystem:
    """The switched system with a pointwise ``f`` (no structure declared).

    Examples
    --------
    >>> import numpy as np
    >>> sys = system()
    >>> sys.rhs(np.array([[1.0, 0.0], [1.0, 0.0]]), MODES).tolist()
    [[-0.1, -2.0], [-0.1, -1.0]]
    """
    return ControlSystem(f, 2, 1, input_set=INPUT_SET, name="switched foci")
