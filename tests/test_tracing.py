"""Traces of pointwise right-hand sides against the functions themselves."""

from __future__ import annotations

import math
from math import cos, sin

import numpy as np
import pytest

from symcontrol.lang.tracing import TraceError, trace


def pendulum(x, u):
    return (x[1], -9.81 * math.sin(x[0]) - 0.1 * x[1] + u[0])


def imported_names(x, u):
    return (cos(x[0]) * sin(x[1]) + u[0], x[0] ** 3 - abs(x[1]) / (1.0 + x[0] ** 2))


def with_numpy(x, u):
    return np.array([np.tanh(x[0]) * u[1], np.exp(-x[1]) + np.sqrt(1.0 + x[0] ** 2) - np.arctan(u[0] * x[1])])


def mode_switch(x, u):
    if u[0] > 0:
        return (-x[0], x[0] * x[1])
    return (x[1], -x[0] + u[1])


@pytest.mark.parametrize("f", [pendulum, imported_names, with_numpy, mode_switch])
def test_trace_evaluates_like_the_function(f):
    rng = np.random.default_rng(0)
    for _ in range(20):
        u = rng.uniform(-1, 1, size=2)
        t = trace(f, 2, u)
        for x in rng.uniform(-2, 2, size=(5, 2)):
            assert t.evaluate(x) == pytest.approx(tuple(float(v) for v in f(x, u)), rel=1e-15, abs=1e-300)


def test_structure_groups_inputs_by_mode():
    a = trace(mode_switch, 2, [1.0, 0.3])
    b = trace(mode_switch, 2, [0.5, -0.7])
    c = trace(mode_switch, 2, [-1.0, 0.3])
    d = trace(mode_switch, 2, [-1.0, -0.6])
    assert a.structure == b.structure != c.structure == d.structure
    assert c.constants.tolist() == [0.3] and d.constants.tolist() == [-0.6]   # the input's numbers: slots


def test_input_only_terms_are_folded():
    def f(x, u):
        gain = math.exp(u[0]) * math.cos(u[1])        # no state: computed while tracing
        return (gain * x[0],)

    t = trace(f, 1, [0.3, 0.2])
    assert [n.op for n in t.nodes] == ["x", "const", "mul"]
    assert t.constants[0] == math.exp(0.3) * math.cos(0.2)


def test_equal_numbers_in_different_places_stay_apart():
    """Structure never depends on values: u = (0, 0) must not merge slots that other inputs keep apart."""
    def f(x, u):
        return (u[0] * x[0] + u[1],)

    assert trace(f, 1, [0.0, 0.0]).structure == trace(f, 1, [1.0, 2.0]).structure


@pytest.mark.parametrize("f, message", [
    (lambda x, u: (1.0 if x[0] > 0 else 0.0,), "branches on the state"),
    (lambda x, u: (x[0], x[0]), "must return 1 components"),
    (lambda x, u: (x[0] % 2.0,), "branches on the state"),
])
def test_untraceable_functions_are_refused(f, message):
    with pytest.raises(TraceError, match=message):
        trace(f, 1, [0.0])


def sliced(x, u):
    s = x[0:2] + x[2:4]                      # elementwise, as on the ndarray f gets elsewhere
    return (x[1], -x[0], s[0] * u[0], s[1])


def log_base(x, u):
    return (math.log(x[0] * x[0] + 1.0, 2),)


@pytest.mark.parametrize("f, n", [(sliced, 4), (log_base, 1)])
def test_slices_and_two_argument_log_trace_like_python(f, n):
    rng = np.random.default_rng(5)
    t = trace(f, n, [0.5])
    for x in rng.uniform(-2, 2, size=(10, n)):
        assert t.evaluate(x) == pytest.approx(tuple(float(v) for v in f(x, [0.5])), rel=1e-15)
