"""Constructions: the radius of S_qD (Section 4) and the growth-bound cover options."""

from __future__ import annotations

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.abstraction.constructions import Cover, GrowthBoundConstruction, PaperConstruction, covering
from symcontrol.kernels import posts
from symcontrol.systems import vehicle


def test_gamma_enters_the_radius_without_finite_inputs():
    q = sc.Quantization(tau=0.3, eta=0.1, mu=0.3, theta=0.2)
    bound = sc.DeltaFCBound.lipschitz(1.0, 2.0)
    with_gamma = PaperConstruction(bound, q, finite_inputs=False).radius()
    assert with_gamma == pytest.approx(np.exp(0.3) * 0.2 + 2.0 * np.expm1(0.3) * 0.3 + 0.1)
    assert PaperConstruction(bound, q).radius() == pytest.approx(np.exp(0.3) * 0.2 + 0.1)
    with pytest.raises(sc.BoundError, match="no gamma"):
        PaperConstruction(vehicle.delta_fc_bound(), q, finite_inputs=False).radius()


def test_paper_radius_for_the_vehicle():
    """beta(theta, tau) + eta with beta(r, t) = (1 + c t) r: 2.38 eta at theta = eta, tau = 0.3."""
    q = sc.Quantization(tau=0.3, eta=0.05, mu=0.3, theta=0.05)
    radius = PaperConstruction(vehicle.delta_fc_bound(), q).radius()
    assert radius == pytest.approx(0.05 * (2 + vehicle.C_MAX * 0.3))
    assert radius / 0.05 == pytest.approx(2.38023, abs=1e-5)


def test_cover_is_an_enum_and_validated():
    gb = vehicle.growth_bound()
    assert GrowthBoundConstruction(gb, "scots").cover is Cover.SCOTS
    with pytest.raises(sc.InvalidSetError, match="cover must be 'exact' or 'scots'"):
        GrowthBoundConstruction(gb, "padded")


def test_covering_radii_and_padding():
    """Exact cover: radius r(eta/2 + z) + z; SCOTS: radius r(eta/2 + z), the kernel adds z on both sides."""
    grid = sc.Grid(vehicle.SCOTS_DOMAIN, 0.2)
    inputs = sc.lattice_points(vehicle.INPUT_SET, 0.3)
    S = vehicle.system().sampled(0.3)
    gb = vehicle.growth_bound()
    cov = covering(GrowthBoundConstruction(gb, measurement_error=0.01), grid, inputs, S)
    assert cov.rule == posts.RULE_EXACT_COVER and np.all(cov.z == -1.0)   # no stationary dimension with z > 0
    np.testing.assert_allclose(cov.radius, gb(np.full(3, 0.11), inputs, 0.3) + 0.01)
    # the source radius grows by a bound on the rounding of the stored grid points (tiny, positive)
    grown = cov.r0 - 0.11
    assert np.all(grown > 0) and np.all(grown < 1e-13)
    cov = covering(GrowthBoundConstruction(gb, "scots"), grid, inputs, S)
    assert cov.rule == posts.RULE_SCOTS
    np.testing.assert_allclose(cov.z, 0.2 / 1e10)
    np.testing.assert_array_equal(cov.radius, gb(np.full(3, 0.1 + 0.2 / 1e10), inputs, 0.3))


def test_constructions_need_their_objects():
    q = sc.Quantization(tau=0.3, eta=0.2, mu=0.3)
    with pytest.raises(sc.ArgumentTypeError, match="bound must be a DeltaFCBound"):
        PaperConstruction(lambda r, t: r, q)
    with pytest.raises(sc.ArgumentTypeError, match=r"wrap a function r\(r0, inputs, tau\) as GrowthBound"):
        GrowthBoundConstruction(lambda r0, u, t: r0)
    gb = GrowthBoundConstruction(vehicle.growth_bound(), measurement_error=[0.1, 0.1])
    with pytest.raises(sc.BoundError, match="one per dimension"):
        gb.measurement(np.full(3, 0.2))
    with pytest.raises(sc.BoundError, match="finite and >= 0"):
        GrowthBoundConstruction(vehicle.growth_bound(), measurement_error=float("nan")).measurement(np.ones(3))
