"""Theorem 4.1's conditions on q = (tau, eta, mu, theta) and epsilon are enforced."""

from __future__ import annotations

import pytest

import symcontrol as sc
from symcontrol.systems import vehicle


def test_paper_parameters_are_accepted():
    q = sc.Quantization(tau=0.3, eta=0.2, mu=0.3, theta=0.2, epsilon=0.2)
    q.validate(domain=vehicle.PAPER_DOMAIN, input_set=vehicle.INPUT_SET)
    assert (q.tau, q.eta, q.mu, q.theta, q.epsilon) == (0.3, 0.2, 0.3, 0.2, 0.2)


def test_defaults_epsilon_eta_theta_epsilon():
    q = sc.Quantization(tau=0.3, eta=0.1, mu=0.3)
    assert q.epsilon == 0.1 and q.theta == 0.1
    assert sc.Quantization(tau=0.3, eta=0.1, mu=0.3, epsilon=0.15).theta == 0.15


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(tau=0.3, eta=0.3, mu=0.3, theta=0.3, epsilon=0.2), r"eta <= epsilon, got eta=0.3 > epsilon=0.2"),
        (dict(tau=0.3, eta=0.1, mu=0.3, theta=0.1, epsilon=0.2), r"epsilon <= theta, got epsilon=0.2 > theta=0.1"),
        (dict(tau=0.0, eta=0.1, mu=0.3), r"the sampling time tau must be a finite positive number, got 0.0"),
        (dict(tau=0.3, eta=-0.1, mu=0.3, epsilon=0.1), r"eta must be a positive number"),
        (dict(tau=0.3, eta=0.1, mu=float("nan")), r"mu must be a positive number"),
    ],
)
def test_broken_conditions_name_the_rule(kwargs, message):
    with pytest.raises(sc.QuantizationError, match=message):
        sc.Quantization(**kwargs)


def test_mu_above_mu_hat_is_rejected():
    q = sc.Quantization(tau=0.3, eta=0.2, mu=2.5)
    with pytest.raises(sc.QuantizationError, match=r"mu <= mu_hat.*mu=2.5 > mu_hat=2.0"):
        q.validate(input_set=vehicle.INPUT_SET)


def test_eta_above_eta_hat_is_rejected():
    q = sc.Quantization(tau=0.3, eta=0.6, mu=0.3)
    D = sc.BoxUnion([sc.Box([0, 0], [10, 10]), sc.Box([10, 0], [10.5, 1])])
    with pytest.raises(sc.QuantizationError, match=r"eta <= eta_hat.*eta=0.6 > eta_hat=0.5"):
        q.validate(domain=D)


def test_paper_model_validates_before_building():
    q = sc.Quantization(tau=0.3, eta=0.2, mu=3.0)
    with pytest.raises(sc.QuantizationError, match="mu_hat"):
        sc.SymbolicModel.paper(vehicle.system(), vehicle.delta_fc_bound(), q, vehicle.PAPER_DOMAIN)


@pytest.mark.parametrize("eta", [[0.1, 0.1], "a", None])
def test_non_numbers_are_rejected(eta):
    with pytest.raises(sc.QuantizationError, match="eta must be a positive number"):
        sc.Quantization(tau=0.3, eta=eta, mu=0.3)
