"""Bad arguments get a symcontrol error that names the value and the rule (part of issue 7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

import symcontrol as sc
from symcontrol.cli import app


@pytest.mark.parametrize("tau", [math.inf, math.nan, 0.0, -1.0, "abc", None, True])
def test_sampling_time_must_be_finite_and_positive(tau):
    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1)
    with pytest.raises(sc.InvalidSetError, match="tau must be a finite positive number, got"):
        system.sampled(tau)


@pytest.mark.parametrize("substeps", [2.5, "a", 0, True])
def test_rk4_substeps_must_be_a_positive_integer(substeps):
    with pytest.raises(sc.InvalidSetError, match="integer number of substeps >= 1"):
        sc.RK4(substeps)


@pytest.mark.parametrize("args", [(math.nan,), (math.inf,), (-1.0,), ("x",), (1.0, math.nan)])
def test_lipschitz_constants_must_be_finite_and_nonnegative(args):
    with pytest.raises(sc.BoundError, match="Lipschitz constant"):
        sc.DeltaFCBound.lipschitz(*args)


def test_linear_bound_needs_finite_matrices():
    with pytest.raises(sc.BoundError, match="finite A and B"):
        sc.DeltaFCBound.linear([[math.nan]], [[1.0]])


def test_the_package_reaches_the_whole_pipeline():
    for name in ("ReachAvoid", "ReachAndStay", "Safety", "Reach", "synthesize", "simulate", "ConcreteController",
                 "SynthesisKernel", "plotting"):
        assert getattr(sc, name) is not None and name in sc.__all__


def test_cli_version():
    result = CliRunner().invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output.strip() == f"symcontrol {sc.__version__}"
