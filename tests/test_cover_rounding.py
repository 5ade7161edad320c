"""The exact cover rounds box ends outward: checked against exact rational successors.

Issue 7: with x' = u, u = 0.1, tau = 2.5 and eta = 0.25, 0.1 * 2.5 rounds to exactly 0.25, so the
computed post of the cell centred at 1.0 lands exactly on cell faces; the true successor of its top
face (with the float 0.1, a rational slightly above 1/10) lies 1.4e-17 beyond. The cells here are the
lattice cells [(k - 1/2) eta, (k + 1/2) eta] in exact arithmetic (see Grid.containing_cells).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

import symcontrol as sc

SAME = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))      # x' = u: the cell is translated


def drift_system(pointwise: bool):
    if pointwise:        # RK4 on the pointwise f, through the generated kernel
        return sc.ControlSystem(lambda x, u: (u[0],), 1, 1)
    return sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=lambda x, u, t: x + u * t)


def uncovered(model, u_values, tau):
    """Pairs whose exact successor set is not inside the union of their covering cells (exact rationals)."""
    grid = model.grid
    eta = Fraction(float(grid.eta[0]))
    k0 = int(grid.first_index[0])
    misses = []
    for s in range(grid.n_cells):
        k = k0 + s
        for j, u in enumerate(u_values):
            lo, hi = model.post[s, j, 0, 0], model.post[s, j, 1, 0]
            if lo > hi:          # disabled: the box left the grid, nothing is claimed
                continue
            shift = Fraction(u) * Fraction(tau)
            true_lo = (k - Fraction(1, 2)) * eta + shift
            true_hi = (k + Fraction(1, 2)) * eta + shift
            cover_lo = (k + int(lo) - Fraction(1, 2)) * eta
            cover_hi = (k + int(hi) + Fraction(1, 2)) * eta
            if not (cover_lo <= true_lo and true_hi <= cover_hi):
                misses.append((s, u, float(true_hi - cover_hi), float(cover_lo - true_lo)))
    return misses


@pytest.mark.parametrize("pointwise", [False, True])
def test_the_issue_case_gets_the_cell_beyond_the_face(pointwise):
    u_values = [0.1]
    model = sc.SymbolicModel.growth_bound(drift_system(pointwise), SAME, sc.Box([0], [3]), eta=0.25,
                                          inputs=np.array([u_values]).T, tau=2.5, integration_margin=sc.NoMargin())
    s = int(model.grid.containing_cells([1.0])[0])
    # the top face 1.125 + 0.25000000000000001387 lies beyond the face 1.375 of the cell centred at 1.25
    assert model.post[s, 0, 1, 0] == 2 and model.post[s, 0, 0, 0] <= 1
    assert uncovered(model, u_values, 2.5) == []


@pytest.mark.parametrize("pointwise", [False, True])
def test_random_drifts_are_covered_in_exact_arithmetic(pointwise):
    rng = np.random.default_rng(11)
    for trial in range(6):
        eta = float(rng.choice([0.1, 0.2, 0.25, 0.3, 1 / 3]))
        tau = float(rng.choice([0.5, 1.0, 2.5, 0.3]))
        # drifts that move by whole cells in decimal terms: the computed faces land on (or next to) faces
        u_values = sorted({round(m * eta / tau, 12) for m in rng.integers(-3, 4, size=5)} | {0.1, -0.7})
        model = sc.SymbolicModel.growth_bound(drift_system(pointwise), SAME, sc.Box([0], [6]), eta=eta,
                                              inputs=np.array([u_values]).T, tau=tau, integration_margin=sc.NoMargin())
        assert uncovered(model, u_values, tau) == [], (eta, tau)


def test_a_stationary_input_keeps_its_cell_exactly():
    """u = 0 gives successors equal to the centres bit for bit: trusted as exact, one cell each."""
    model = sc.SymbolicModel.growth_bound(drift_system(False), SAME, sc.Box([0], [6]), eta=0.2,
                                          inputs=np.array([[0.0]]), tau=0.7)
    assert (model.post[:, 0, 0, 0] == 0).all() and (model.post[:, 0, 1, 0] == 0).all()
