"""Sets and the quantization [A]_eta of Section 2.1, against their definitions."""

from __future__ import annotations

import itertools
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symcontrol import Box, BoxUnion, InvalidSetError, lattice_points, min_width


def lattice_by_definition(lower, upper, eta):
    """[A]_eta for a box, by exact rational arithmetic: the k * eta with lower <= k * eta <= upper."""
    eta_q = Fraction(str(eta))
    axes = []
    for lo, hi in zip(lower, upper):
        lo_q, hi_q = Fraction(str(lo)), Fraction(str(hi))
        k = int(np.floor(float(lo_q / eta_q))) - 2
        ks = []
        while k * eta_q <= hi_q + eta_q:
            if lo_q <= k * eta_q <= hi_q:
                ks.append(k)
            k += 1
        axes.append(ks)
    return sorted(tuple(float(k * eta_q) for k in combo) for combo in itertools.product(*axes))


@pytest.mark.parametrize(
    "lower, upper, eta",
    [
        ([-1, -1], [1, 1], 0.3),          # [U]_0.3 of the vehicle: 7 x 7 inputs
        ([0, 0], [0.6, 0.4], 0.2),        # 0.6 / 0.2 = 2.9999999999999996 in floating point
        ([9, 0], [9.5, 0.5], 0.05),       # 9.5 / 0.05 = 189.99999999999997
        ([0.05, -0.35], [0.95, 0.35], 0.1),
        ([-3.14159], [3.14159], 0.2),
    ],
)
def test_lattice_points_match_definition(lower, upper, eta):
    got = lattice_points(Box(lower, upper), eta)
    expected = np.array(lattice_by_definition(lower, upper, eta))
    assert got.shape == expected.shape
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_vehicle_input_grid_has_49_points_and_an_exact_zero():
    inputs = lattice_points(Box([-1, -1], [1, 1]), 0.3)
    assert len(inputs) == 49
    assert np.count_nonzero((inputs == 0.0).all(axis=1)) == 1   # exactly zero, not 1e-16


def test_lattice_of_union_is_union_of_lattices():
    A = BoxUnion([Box([0, 0], [1, 1]), Box([0.5, 0.5], [2, 1.5])])
    got = {tuple(p) for p in np.round(lattice_points(A, 0.5), 9)}
    expected = {tuple(p) for p in np.round(lattice_by_definition([0, 0], [1, 1], 0.5), 9)}
    expected |= {tuple(p) for p in np.round(lattice_by_definition([0.5, 0.5], [2, 1.5], 0.5), 9)}
    assert got == expected


def test_min_width_is_eta_hat():
    D = BoxUnion([Box([0, 0], [10, 10]), Box([10, 2], [12, 2.5])])
    assert min_width(D) == 0.5


@settings(max_examples=60, deadline=None)
@given(
    lo=st.lists(st.floats(-5, 5), min_size=2, max_size=2),
    widths=st.lists(st.floats(0.3, 4), min_size=2, max_size=2),
    eta=st.sampled_from([0.05, 0.1, 0.2, 0.25, 0.3]),
    seed=st.integers(0, 2**31),
)
def test_lattice_covers_the_set(lo, widths, eta, seed):
    """Section 2.1: for eta <= eta_hat, the balls B_eta(p), p in [A]_eta, cover A."""
    box = Box(lo, np.add(lo, widths))
    points = lattice_points(box, eta)
    assert len(points) > 0
    hi = np.add(lo, widths)
    assert np.all((points >= np.asarray(lo) - 1e-9 * eta) & (points <= hi + 1e-9 * eta))
    samples = np.random.default_rng(seed).uniform(lo, hi, size=(200, 2))
    dist = np.abs(samples[:, None, :] - points[None, :, :]).max(axis=2).min(axis=1)
    assert np.all(dist <= eta + 1e-12)


def test_cylinder_membership():
    obstacle = Box([1, 0], [1.2, 9], dims=(0, 1))
    pts = np.array([[1.1, 4.0, 3.0], [1.1, 4.0, -3.0], [1.3, 4.0, 0.0], [1.2, 9.0, 0.0]])
    assert obstacle.contains(pts).tolist() == [True, True, False, True]


@pytest.mark.parametrize(
    "args, message",
    [
        (([1, 0], [0, 1]), "lower <= upper"),
        (([0, 0], [1]), "same length"),
        (([0, np.nan], [1, 1]), "finite"),
        (([0], [1], (0, 0)), "one dimension per bound"),
    ],
)
def test_bad_boxes_are_rejected(args, message):
    with pytest.raises(InvalidSetError, match=message):
        Box(*args)


def test_quantizing_a_cylinder_is_rejected():
    with pytest.raises(InvalidSetError, match="constrain every one"):
        lattice_points(Box([0], [1], dims=(1,)), 0.1)
