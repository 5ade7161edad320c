"""Shared fixtures: the vehicle's models are expensive enough to build once per session."""

from __future__ import annotations

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.systems import vehicle


@pytest.fixture(scope="session")
def vehicle_inputs() -> np.ndarray:
    return sc.lattice_points(vehicle.INPUT_SET, 0.3)


@pytest.fixture(scope="session")
def scots_model(vehicle_inputs):
    """SCOTS v0.2's vehicle abstraction (RK4 with 10 substeps, SCOTS's cover and avoid rule), f pointwise."""
    system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    return sc.SymbolicModel.growth_bound(
        system, vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2, inputs=vehicle_inputs, tau=0.3,
        profile=sc.SCOTS, avoid=vehicle.OBSTACLES,
    )


@pytest.fixture(scope="session")
def exact_model(vehicle_inputs):
    """The growth-bound abstraction with the exact cover and the closed-form flow (the demo's model)."""
    return sc.SymbolicModel.growth_bound(
        vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2, inputs=vehicle_inputs, tau=0.3,
    )
