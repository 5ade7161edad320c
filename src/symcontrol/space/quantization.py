"""Quantization parameters ``q = (tau, eta, mu, theta)`` and precision ``epsilon`` (Section 4).

Theorem 4.1 needs ``mu <= mu_hat`` and ``eta <= epsilon <= theta``; the finite
model S_qD also needs ``eta <= eta_hat`` for its domain D. :class:`Quantization`
checks the conditions that involve only its own numbers on construction, and
:meth:`Quantization.validate` the ones involving D and U; each failure names the
condition and the values.

Examples
--------
>>> from symcontrol import Quantization, Box
>>> q = Quantization(tau=0.3, eta=0.2, mu=0.3, theta=0.2, epsilon=0.2)
>>> q.validate(domain=Box([0, 0], [10, 10]), input_set=Box([-1, -1], [1, 1]))
>>> Quantization(tau=0.3, eta=0.2, mu=0.3, theta=0.1)
Traceback (most recent call last):
...
symcontrol.QuantizationError: Theorem 4.1 requires epsilon <= theta, got epsilon=0.2 > theta=0.1
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from symcontrol.core.checks import sampling_time, show
from symcontrol.core.errors import QuantizationError
from symcontrol.space.sets import SetLike, min_width

__all__ = ["Quantization"]


@dataclass(frozen=True)
class Quantization:
    """``q = (tau, eta, mu, theta)`` with precision ``epsilon``.

    Parameters
    ----------
    tau
        Sampling time.
    eta
        State-space quantization: states are the points of ``[D]_eta``.
    mu
        Input-set quantization: inputs are the points of ``[U]_mu``.
    theta
        Design parameter of the transition relation; defaults to ``epsilon``.
    epsilon
        Precision of the approximate alternating simulation; defaults to ``eta``.
    """

    tau: float
    eta: float
    mu: float
    theta: float | None = None
    epsilon: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "tau", sampling_time(self.tau))
        for name in ("eta", "mu", "theta", "epsilon"):
            raw = getattr(self, name)
            if raw is None and name in ("theta", "epsilon"):
                continue
            try:
                value = float(raw)
            except (TypeError, ValueError, OverflowError):
                raise QuantizationError(f"quantization parameter {name} must be a positive number, got {show(raw)}") from None
            if not (math.isfinite(value) and value > 0):
                raise QuantizationError(f"quantization parameter {name} must be a positive number, got {value}")
            object.__setattr__(self, name, value)
        if self.epsilon is None:
            object.__setattr__(self, "epsilon", self.eta)
        if self.theta is None:
            object.__setattr__(self, "theta", self.epsilon)
        if self.eta > self.epsilon:
            raise QuantizationError(
                f"Theorem 4.1 requires eta <= epsilon, got eta={self.eta} > epsilon={self.epsilon}"
            )
        if self.epsilon > self.theta:
            raise QuantizationError(
                f"Theorem 4.1 requires epsilon <= theta, got epsilon={self.epsilon} > theta={self.theta}"
            )

    def validate(self, *, domain: SetLike | None = None, input_set: SetLike | None = None) -> None:
        """Check ``eta <= eta_hat(D)`` and ``mu <= mu_hat(U)``."""
        if domain is not None:
            eta_hat = min_width(domain, "the domain D")
            if self.eta > eta_hat:
                raise QuantizationError(
                    f"S_qD requires eta <= eta_hat (the least side of D's boxes), got eta={self.eta} > "
                    f"eta_hat={eta_hat}"
                )
        if input_set is not None:
            mu_hat = min_width(input_set, "the input set U")
            if self.mu > mu_hat:
                raise QuantizationError(
                    f"Theorem 4.1 requires mu <= mu_hat (the least side of U's boxes), got mu={self.mu} > "
                    f"mu_hat={mu_hat}"
                )
