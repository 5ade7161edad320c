"""A closed-form flow is checked where it is used: at t = 0 it must return x (the paths between sampling
instants start there), and across (0, tau] it must agree with an integration of f, not only at tau.

The flows here are the math's: right closed forms, and wrong ones built to agree with the truth exactly at
the times a sparser check would look (t = 0, 0.1, 1, or tau)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.app.problems import load_problem
from symcontrol.core.errors import DynamicsError, SpecificationError
from symcontrol.systems import vehicle

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
LINE_INPUTS = sc.Box([-1], [1])
UNICYCLE_INPUTS = sc.Box([-0.5, -1], [1, 1])

START = re.compile(r"at the state x = \[(.+?)\] with the input u = \[(.+?)\], flow\(x, u, 0\) = \[(.+?)\]")
SOLVES = re.compile(r"at the state x = \[(.+?)\] with the input u = \[(.+?)\] and t = ([^,]+), flow\(x, u, t\) = "
                    r"\[(.+?)\] but integrating f gives \[(.+?)\]")


def vector(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split(",")])


def line(x, u):
    """x' = u, whose flow is x + u t."""
    return (u[0],)


def unicycle(x, u):
    return (u[0] * math.cos(x[2]), u[0] * math.sin(x[2]), u[1])


def unicycle_flow(guard):
    """The unicycle's flow written with a sinc, ``guard(omega, t)`` choosing where the quotient is taken."""
    def flow(x, u, t):
        v, omega = u[:, 0], u[:, 1]
        half = omega * t / 2
        with np.errstate(invalid="ignore", divide="ignore"):
            sinc = np.where(guard(omega, t), np.sin(half) / half, 1.0)
        return np.stack([x[:, 0] + v * t * sinc * np.cos(x[:, 2] + half),
                         x[:, 1] + v * t * sinc * np.sin(x[:, 2] + half), x[:, 2] + omega * t], axis=1)
    return flow


def unicycle_arc(x, u, t):
    """The same flow by another formula: (v / omega) (sin(theta + omega t) - sin theta), ... for omega != 0."""
    v, omega, theta = u[:, 0], u[:, 1], x[:, 2]
    return np.stack([x[:, 0] + v / omega * (np.sin(theta + omega * t) - np.sin(theta)),
                     x[:, 1] - v / omega * (np.cos(theta + omega * t) - np.cos(theta)), theta + omega * t], axis=1)


# -- t = 0 ----------------------------------------------------------------------------------------


def test_a_sinc_guarded_on_the_input_alone_is_refused():
    """``if omega != 0`` takes sin(0) / 0 at t = 0 for every turning input: the path would start at NaN."""
    with pytest.raises(DynamicsError, match="does not start at x") as info:
        sc.ControlSystem(unicycle, 3, 2, input_set=UNICYCLE_INPUTS, flow=unicycle_flow(lambda omega, t: omega != 0),
                         name="unicycle")
    message = str(info.value)
    assert message.startswith("the flow of 'unicycle' does not start at x")
    assert "flow(x, u, 0) must return x" in message
    assert "guard on `omega * t != 0`" in message
    x, u, value = (vector(g) for g in START.search(message).groups())
    assert u[1] != 0 and np.isnan(value[:2]).all() and value[2] == x[2]


def test_the_right_guard_passes_and_starts_at_x_bit_for_bit():
    flow = unicycle_flow(lambda omega, t: omega * t != 0)
    sc.ControlSystem(unicycle, 3, 2, input_set=UNICYCLE_INPUTS, flow=flow).sampled(0.5)
    x = np.array([[1.0, -2.0, 0.3], [0.0, 0.5, -3.0]])
    u = np.array([[0.7, 0.9], [-0.5, 0.0]])
    np.testing.assert_array_equal(flow(x, u, 0.0), x)


def test_a_flow_that_is_off_at_t_0_is_refused():
    """x + u (t + 1e-3) has the right derivative but starts 1e-3 u away from x."""
    flow = lambda x, u, t: x + u * (t + 1e-3)                                  # noqa: E731
    with pytest.raises(DynamicsError, match="does not start at x") as info:
        sc.ControlSystem(line, 1, 1, input_set=LINE_INPUTS, flow=flow, name="line")
    message = str(info.value)
    assert "a term that does not vanish at t = 0" in message
    x, u, value = (vector(g) for g in START.search(message).groups())
    assert value == pytest.approx(x + 1e-3 * u, abs=1e-15) and value != x


def test_a_right_flow_that_rounds_at_t_0_passes():
    """(x + u) e^t - u is the flow of x' = x + u; at t = 0 it is x up to one rounding, not bit for bit."""
    flow = lambda x, u, t: (x + u) * np.exp(t) - u                             # noqa: E731
    x, u = np.array([[0.1]]), np.array([[0.7]])
    assert flow(x, u, 0.0)[0, 0] != 0.1                                        # 0.10000000000000009
    sc.ControlSystem(lambda x, u: (x[0] + u[0],), 1, 1, input_set=LINE_INPUTS, flow=flow).sampled(0.3)


def test_check_flow_false_skips_the_start_too():
    flow = lambda x, u, t: x + u * (t + 1e-3)                                  # noqa: E731
    assert sc.ControlSystem(line, 1, 1, input_set=LINE_INPUTS, flow=flow, check_flow=False).closed_form is flow


# -- across (0, tau] ------------------------------------------------------------------------------


def test_a_flow_right_at_the_old_check_times_only_is_refused():
    """Exact at t = 0, 0.1 and 1 (the old check's times), wrong in between: at t = 0.5 it is x + 0.45 u."""
    flow = lambda x, u, t: x + u * t + u * t * (t - 0.1) * (t - 1.0)          # noqa: E731
    with pytest.raises(DynamicsError, match="does not solve x' = f") as info:
        sc.ControlSystem(line, 1, 1, input_set=LINE_INPUTS, flow=flow, name="line")
    x, u, t, claimed, integrated = map(float, SOLVES.search(str(info.value)).groups())
    assert t not in (0.0, 0.1, 1.0)
    assert integrated == pytest.approx(x + u * t, abs=1e-12)                   # the true flow of x' = u
    assert claimed == pytest.approx(x + u * t + u * t * (t - 0.1) * (t - 1.0), abs=1e-15)


def test_a_flow_right_at_tau_only_is_refused_by_sampled():
    """x + u t + u sin(80 pi t) / 10 is exact at every t = k / 80, so at the construction's points
    (multiples of 0.1 / 8 and 1 / 8) and at tau = 0.25, and wrong at 0.25 / 8 and most points between."""
    flow = lambda x, u, t: x + u * t + u * np.sin(80 * np.pi * t) / 10        # noqa: E731
    system = sc.ControlSystem(line, 1, 1, input_set=LINE_INPUTS, flow=flow, name="line")
    np.testing.assert_allclose(flow(np.array([[0.3]]), np.array([[0.5]]), 0.25), [[0.3 + 0.5 * 0.25]], atol=1e-14)
    with pytest.raises(DynamicsError, match="does not solve x' = f") as info:
        system.sampled(0.25)
    x, u, t, claimed, integrated = map(float, SOLVES.search(str(info.value)).groups())
    assert 0 < t < 0.25 and integrated == pytest.approx(x + u * t, abs=1e-12)
    assert claimed == pytest.approx(x + u * t + u * math.sin(80 * math.pi * t) / 10, abs=1e-15)
    assert abs(claimed - integrated) > 1e-3 * abs(u)
    system.sampled(0.5)                                                        # right at every k / 16 too


def test_sampled_checks_each_new_tau_once():
    times = []

    def flow(x, u, t):
        times.append(t)
        return x + u * t

    system = sc.ControlSystem(line, 1, 1, input_set=LINE_INPUTS, flow=flow)
    assert 0.0 in times and 0.05 in times and 0.5 in times and 1.0 in times
    times.clear()
    system.sampled(0.3)
    assert sorted(times) == pytest.approx([0.3 * k / 8 for k in range(1, 9)])
    times.clear()
    system.sampled(0.3)
    system.sampled(1.0)                                                        # checked at construction
    assert times == []


# -- the shipped flows ----------------------------------------------------------------------------


def test_the_unicycle_patrol_flow_passes_and_is_the_unicycles_flow():
    problem = load_problem(EXAMPLES / "unicycle_patrol.toml")
    problem.system.sampled(problem.tau)
    rng = np.random.default_rng(7)
    x = rng.uniform([0, 0, -math.pi], [5, 5, math.pi], size=(40, 3))
    u = problem.inputs[rng.integers(0, len(problem.inputs), size=40)]
    flow = problem.system.closed_form
    np.testing.assert_array_equal(flow(x, u, 0.0), x)
    turning = u[:, 1] != 0
    assert turning.any() and (~turning).any()
    for t in (problem.tau / 8, problem.tau / 2, problem.tau):
        value = flow(x, u, t)
        np.testing.assert_allclose(value[turning], unicycle_arc(x[turning], u[turning], t), rtol=0, atol=1e-12)
        straight = x[~turning] + t * u[~turning, :1] * np.stack([np.cos(x[~turning, 2]), np.sin(x[~turning, 2]),
                                                                 np.zeros((~turning).sum())], axis=1)
        np.testing.assert_allclose(value[~turning], straight, rtol=0, atol=1e-12)


def test_the_old_unicycle_patrol_guard_is_refused_by_the_problem_file(tmp_path):
    text = (EXAMPLES / "unicycle_patrol.toml").read_text()
    assert text.count("if omega * t != 0 else 1") == 2
    path = tmp_path / "unicycle_patrol.toml"
    path.write_text(text.replace("if omega * t != 0 else 1", "if omega != 0 else 1"))
    with pytest.raises(SpecificationError, match=r"\[dynamics\]: the flow of 'unicycle patrol' does not start at x"):
        load_problem(path)


def test_the_vehicle_flows_pass():
    vehicle.system().sampled(0.3)
    sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET, flow=vehicle.flow).sampled(0.3)
    problem = load_problem(EXAMPLES / "vehicle.toml")
    problem.system.sampled(problem.tau)
    rng = np.random.default_rng(11)
    x = rng.uniform([0, 0, -math.pi], [10, 10, math.pi], size=(30, 3))
    u = problem.inputs[rng.integers(0, len(problem.inputs), size=30)]
    np.testing.assert_array_equal(problem.system.closed_form(x, u, 0.0), x)
    np.testing.assert_array_equal(vehicle.flow(x, u, 0.0), x)
