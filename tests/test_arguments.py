"""Bad arguments get a symcontrol error that names the value and the rule (part of issue 7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

import symcontrol as sc
from symcontrol.app.cli import app


@pytest.mark.parametrize("tau", [math.inf, math.nan, 0.0, -1.0, "abc", None, True])
def test_sampling_time_must_be_finite_and_positive(tau):
    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1)
    with pytest.raises(sc.QuantizationError, match="tau must be a finite positive number, got"):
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


def _linear_system():
    return sc.ControlSystem(lambda x, u: (x[0] + u[0],), 1, 1, input_set=sc.Box([-1], [1]),
                            flow=lambda x, u, t: (x + u) * np.exp(t) - u)


@pytest.mark.parametrize("kwargs, message", [
    ({"t_max": math.nan}, "t_max finite and > 0"),
    ({"t_max": 0.0}, "t_max finite and > 0"),
    ({"t_max": -1.0}, "t_max finite and > 0"),
    ({"n_samples": 0}, "integer n_samples >= 1"),
    ({"r_max": -0.5}, "r_max finite and > 0"),
])
def test_falsify_checks_its_arguments(kwargs, message):
    args = {"t_max": 1.0, **kwargs}
    t_max = args.pop("t_max")
    with pytest.raises(sc.BoundError, match=message):
        sc.falsify(_linear_system(), sc.DeltaFCBound.lipschitz(1.0), sc.Box([-1], [1]), t_max, **args)


def test_falsify_never_passes_a_bound_it_cannot_evaluate():
    nan_bound = sc.DeltaFCBound(lambda r, t: r * math.nan)
    with pytest.raises(sc.BoundError, match="could not evaluate"):
        sc.falsify(_linear_system(), nan_bound, sc.Box([-1], [1]), 1.0, n_samples=50)


def test_falsify_needs_a_region_bounded_in_every_dimension():
    system = sc.ControlSystem(lambda x, u: (u[0], x[0], 0.0), 3, 1, input_set=sc.Box([-1], [1]))
    with pytest.raises(sc.BoundError, match="bounded region in all 3 dimensions"):
        sc.falsify(system, sc.DeltaFCBound.lipschitz(1.0), sc.Box([0, 0], [1, 1], dims=(0, 1)), 1.0, n_samples=10)


def test_write_csv_needs_one_name_per_column(tmp_path):
    grid = sc.Grid(sc.Box([0], [4]), 1.0)
    idx = np.arange(5)[:, None, None]
    res = sc.synthesize(sc.SymbolicModel.from_boxes(grid, np.array([[1.0]]), idx + 1, idx + 1, tau=1.0),
                        sc.Reach(sc.Box([4], [4])), semantics="epsilon-close")
    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=lambda x, u, t: x + u * t)
    traj = sc.simulate(system, res, [0.0])
    with pytest.raises(sc.InvalidSetError, match="1 state names and 1 input names, got 2"):
        traj.write_csv(tmp_path / "t.csv", ["x", "y"], ["u"])


def test_a_nan_input_row_is_an_error_not_a_dropped_input():
    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    with pytest.raises(sc.InvalidSetError, match=r"inputs must be finite; row 1 is \[nan\]"):
        sc.SymbolicModel.growth_bound(system, same, sc.Box([0], [2]), eta=0.5, inputs=np.array([[0.0], [math.nan]]), tau=1.0)


def test_cli_errors_keep_bracketed_values(tmp_path):
    result = CliRunner().invoke(app, ["demo", "vehicle", "--out", str(tmp_path), "--eta", "nan", "--quiet"])
    assert result.exit_code != 0
    assert "eta must be positive, got [nan, nan, nan]" in result.output      # rich markup must not eat it


def test_specifications_mean_what_they_say():
    with pytest.raises(sc.SpecificationError, match="use ReachAvoid"):
        sc.Reach(sc.Box([0], [1]), obstacles=sc.Box([2], [3]))
    with pytest.raises(sc.SpecificationError, match="base class"):
        from symcontrol.specs.spec import Specification

        Specification(obstacles=sc.Box([2], [3]))
