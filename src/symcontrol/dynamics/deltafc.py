"""Incremental forward completeness: the functions beta and gamma (Definition 2.2).

A control system is delta-FC when, for all states x, x', inputs v, v' and times
t in [0, tau],

    |xi_{x v}(t) - xi_{x' v'}(t)| <= beta(|x - x'|, t) + gamma(|v - v'|_inf, t)      (2.1)

in the infinity norm. :class:`DeltaFCBound` holds beta and gamma and offers the
derivations of the paper:

* :meth:`DeltaFCBound.linear` -- Section 2.3 for ``x' = A x + B u``;
* :meth:`DeltaFCBound.from_lyapunov` -- Theorem 2.5 from a delta-FC Lyapunov function;
* :meth:`DeltaFCBound.lipschitz` -- a Gronwall bound from global Lipschitz constants.

A claimed bound can be tested with :func:`~symcontrol.dynamics.falsification.falsify`,
which searches for pairs of trajectories violating (2.1); a growth bound
(:mod:`symcontrol.dynamics.growth`) with
:func:`~symcontrol.dynamics.falsification.falsify_growth`.

Examples
--------
>>> import numpy as np
>>> from symcontrol import DeltaFCBound
>>> b = DeltaFCBound.linear(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]))
>>> round(float(b.beta(1.0, 2.0)), 12)   # ||e^{At}|| = 1 + t
3.0
>>> round(float(b.gamma(1.0, 2.0)), 6)   # integral of max(s, 1) over [0, 2]
2.5
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from symcontrol.core.checks import float_array, show
from symcontrol.core.errors import BoundError

__all__ = ["DeltaFCBound"]

ScalarBound = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _finite_nonnegative(name: str, value) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        raise BoundError(f"a Lipschitz constant {name} must be a number, got {show(value)}") from None
    if not (number >= 0 and number < float("inf")):
        raise BoundError(f"a Lipschitz constant {name} must be finite and >= 0, got {name}={value!r}")
    return number


class DeltaFCBound:
    """The pair (beta, gamma) of inequality (2.1).

    Parameters
    ----------
    beta
        ``beta(r, t)``, class K_inf in ``r`` for each ``t``; vectorized over arrays.
    gamma
        ``gamma(r, t)``, or ``None`` when the bound is only claimed for identical
        inputs (enough for finitely many input curves, Remark 4.2).
    description
        Human-readable formula, shown in reports.
    """

    def __init__(self, beta: ScalarBound, gamma: ScalarBound | None = None, *, description: str = "") -> None:
        self._beta = beta
        self._gamma = gamma
        self.description = description or "user-supplied beta/gamma"

    def beta(self, r, t) -> np.ndarray:
        """``beta(r, t)``."""
        return np.asarray(self._beta(np.asarray(r, dtype=float), np.asarray(t, dtype=float)), dtype=float)

    def gamma(self, r, t) -> np.ndarray:
        """``gamma(r, t)``; raises :class:`BoundError` when the bound has none."""
        if self._gamma is None:
            raise BoundError(
                f"the bound {self.description!r} has no gamma: it only covers identical inputs "
                "(Remark 4.2). Use finitely many input curves or give gamma."
            )
        return np.asarray(self._gamma(np.asarray(r, dtype=float), np.asarray(t, dtype=float)), dtype=float)

    @property
    def has_gamma(self) -> bool:
        return self._gamma is not None

    def __call__(self, r_state, r_input, t) -> np.ndarray:
        """Right-hand side of (2.1): ``beta(r_state, t) + gamma(r_input, t)``."""
        total = self.beta(r_state, t)
        if np.any(np.asarray(r_input) != 0):
            total = total + self.gamma(r_input, t)
        return total

    def __repr__(self) -> str:
        return f"DeltaFCBound({self.description})"

    # -- derivations --------------------------------------------------------------------
    @classmethod
    def linear(cls, A: np.ndarray, B: np.ndarray) -> "DeltaFCBound":
        """Section 2.3: ``beta(r,t) = ||e^{At}|| r`` and ``gamma(r,t) = (int_0^t ||e^{As}B|| ds) r``.

        Infinity norms. The integral is computed by adaptive quadrature and its
        error estimate is added, so gamma is not under-estimated by the quadrature.
        """
        from scipy.integrate import quad  # lazy: scipy loads only for this derivation
        from scipy.linalg import expm  # lazy: scipy

        A = np.atleast_2d(float_array(A, "the linear bound's A", BoundError))
        B = float_array(B, "the linear bound's B", BoundError)
        if B.ndim == 1:
            B = B[:, None]
        n = A.shape[0]
        if A.ndim != 2 or B.ndim != 2 or A.shape != (n, n) or B.shape[0] != n:
            raise BoundError(f"linear bound needs A of shape (n, n) and B of shape (n, m); got {A.shape}, {B.shape}")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
            raise BoundError(f"linear bound needs finite A and B, got A={A.tolist()}, B={B.tolist()}")

        def inf_norm(M: np.ndarray) -> float:
            return float(np.abs(M).sum(axis=1).max())

        def beta_coeff(t: float) -> float:
            return inf_norm(expm(A * t))

        def gamma_coeff(t: float) -> float:
            if t <= 0:
                return 0.0
            value, error = quad(lambda s: inf_norm(expm(A * s) @ B), 0.0, t, limit=200, epsabs=1e-13, epsrel=1e-11)
            return value + abs(error)

        return cls(
            _per_time(beta_coeff),
            _per_time(gamma_coeff),
            description="linear: beta=||e^{At}|| r, gamma=(int_0^t ||e^{As}B|| ds) r",
        )

    @classmethod
    def from_lyapunov(
        cls,
        alpha_lower: Callable[[np.ndarray], np.ndarray],
        alpha_upper: Callable[[np.ndarray], np.ndarray],
        sigma: Callable[[np.ndarray], np.ndarray],
        kappa: float,
        *,
        alpha_lower_inverse: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> "DeltaFCBound":
        """Theorem 2.5 from a delta-FC Lyapunov function V (Definition 2.4).

        ``beta(r,t) = alpha_lo^{-1}(2 e^{kappa t} alpha_up(r))`` and
        ``gamma(r,t) = alpha_lo^{-1}(2 (e^{kappa t} - 1)/kappa sigma(r))``
        (``2 t sigma(r)`` when ``kappa = 0``). Without ``alpha_lower_inverse`` the
        inverse is computed by bisection and rounded up.

        Examples
        --------
        >>> import numpy as np
        >>> b = DeltaFCBound.from_lyapunov(np.square, np.square, np.square, 1.0)
        >>> round(float(b.beta(1.0, np.log(2.0))), 9)   # sqrt(2 * 2 * 1)
        2.0
        """
        kappa = float(kappa)
        inverse = alpha_lower_inverse or _monotone_inverse(alpha_lower)

        def beta(r, t):
            return inverse(2.0 * np.exp(kappa * t) * alpha_upper(r))

        def gamma(r, t):
            factor = 2.0 * t if kappa == 0.0 else 2.0 * np.expm1(kappa * t) / kappa
            return inverse(factor * sigma(r))

        return cls(beta, gamma, description=f"delta-FC Lyapunov function (Theorem 2.5), kappa={kappa}")

    @classmethod
    def lipschitz(cls, L: float, L_input: float | None = None) -> "DeltaFCBound":
        """Gronwall: ``beta(r,t) = e^{L t} r``, ``gamma(r,t) = L_u (e^{L t} - 1)/L r``.

        Valid when ``|f(x,u) - f(y,u)| <= L |x - y|`` and ``|f(x,u) - f(x,v)| <= L_u |u - v|``
        hold globally (infinity norms).
        """
        L = _finite_nonnegative("L", L)

        def beta(r, t):
            return np.exp(L * t) * r

        gamma = None
        if L_input is not None:
            Lu = _finite_nonnegative("L_input", L_input)

            def gamma(r, t):
                factor = t if L == 0.0 else np.expm1(L * t) / L
                return Lu * factor * r

        return cls(beta, gamma, description=f"Lipschitz/Gronwall, L={L}, L_u={L_input}")


def _per_time(coeff: Callable[[float], float]) -> ScalarBound:
    cache: dict[float, float] = {}

    def bound(r, t):
        r = np.asarray(r, dtype=float)
        t = np.asarray(t, dtype=float)
        r_b, t_b = np.broadcast_arrays(r, t)
        values = np.empty(t_b.shape)
        for idx, tv in np.ndenumerate(t_b):
            key = float(tv)
            if key not in cache:
                cache[key] = coeff(key)
            values[idx] = cache[key]
        return values * r_b

    return bound


def _monotone_inverse(func: Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    """Inverse of a class K_inf function by bisection, rounded up (never below the inverse)."""

    def inverse(y):
        y = np.asarray(y, dtype=float)
        lo = np.zeros_like(y)
        hi = np.ones_like(y)
        for _ in range(200):
            small = func(hi) < y
            if not np.any(small):
                break
            hi = np.where(small, hi * 2.0, hi)
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            below = func(mid) < y
            lo = np.where(below, mid, lo)
            hi = np.where(below, hi, mid)
        return hi

    return inverse
