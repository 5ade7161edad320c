"""The C export: compiled with the system C compiler, against Python's decisions."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.control.controller import TableController
from symcontrol.core.errors import SpecificationError
from symcontrol.io.export import export_c
from symcontrol.systems import vehicle

COMPILER = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(COMPILER is None, reason="needs a C compiler (cc or gcc) on PATH")

HARNESS = r"""
#include <stdio.h>
#include "symcontrol_controller.h"
int main(int argc, char **argv) {
    FILE *in = fopen(argv[1], "rb"), *out = fopen(argv[2], "wb");
    double x[SYMCONTROL_STATE_DIM], u[SYMCONTROL_INPUT_DIM];
    (void)argc;
    while (fread(x, sizeof(double), SYMCONTROL_STATE_DIM, in) == SYMCONTROL_STATE_DIM) {
        int status, k;
        long long cell = symcontrol_cell(x, &status);
        for (k = 0; k < SYMCONTROL_INPUT_DIM; k++) u[k] = -99.0;
        if (symcontrol_control(x, u) != status) return 3;
        fwrite(&cell, sizeof cell, 1, out);
        fwrite(&status, sizeof status, 1, out);
        fwrite(u, sizeof(double), SYMCONTROL_INPUT_DIM, out);
    }
    fclose(in);
    fclose(out);
    return 0;
}
"""


def run_c(controller, states, tmp_path):
    """The exported controller's (cell, status, u) on ``states``, compiled with -Wall -Werror."""
    report = export_c(controller, tmp_path)
    (tmp_path / "main.c").write_text(HARNESS)
    subprocess.run([COMPILER, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-o", str(tmp_path / "run"),
                    str(tmp_path / "main.c"), str(tmp_path / "symcontrol_controller.c"), "-lm"], check=True)
    np.ascontiguousarray(states, dtype="<f8").tofile(tmp_path / "in.bin")
    subprocess.run([str(tmp_path / "run"), str(tmp_path / "in.bin"), str(tmp_path / "out.bin")], check=True)
    n_inputs = controller.model.inputs.shape[1] if controller.model is not None else controller.inputs.shape[1]
    record = np.dtype([("cell", "<i8"), ("status", "<i4"), ("u", "<f8", (n_inputs,))])
    return report, np.fromfile(tmp_path / "out.bin", dtype=record)


def sample_states(grid, rng, count=100_000):
    """Uniform states around the grid, a fifth exactly on cell faces, some whole turns away."""
    states = rng.uniform(grid.first - grid.eta, grid.last + grid.eta, size=(count, grid.ndim))
    faces = count // 5
    states[:faces] = (np.round(states[:faces] / grid.eta) + 0.5) * grid.eta
    for d in grid.periodic:
        states[faces:2 * faces, d] += rng.integers(-5, 6, faces) * grid.period[d]
    return states


def python_decisions(controller, states):
    cells, inputs = controller.decide_many(states)
    status = np.where(cells < 0, 1, np.where(inputs < 0, 2, 0))
    return cells, status, inputs


def check_against_python(controller, inputs_table, states, tmp_path):
    report, c = run_c(controller, states, tmp_path)
    cells, status, inputs = python_decisions(controller, states)
    assert np.array_equal(c["cell"], cells) and np.array_equal(c["status"], status)
    ok = status == 0
    assert np.array_equal(c["u"][ok], inputs_table[inputs[ok]])
    assert np.all(c["u"][~ok] == -99.0)
    return report, status


@pytest.mark.slow
@needs_cc
def test_the_periodic_vehicle_controller_in_c_decides_as_python(tmp_path, vehicle_inputs):
    model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.PAPER_DOMAIN, eta=0.2,
                                          inputs=vehicle_inputs, tau=0.3, periodic=[2])
    result = sc.synthesize(model, sc.ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    states = sample_states(model.grid, np.random.default_rng(1))
    report, status = check_against_python(sc.ConcreteController(result), model.inputs, states, tmp_path)
    assert (status == 0).sum() > 30_000 and (status == 1).sum() > 10_000
    assert report.compressed_table_bytes < 0.6 * report.raw_table_bytes


@pytest.mark.slow
@needs_cc
def test_least_norm_reach_avoid_with_targets_in_c(tmp_path, vehicle_inputs):
    """SCOTS's box domain (not periodic), reach without obstacles, the least-norm choice, states in W
    (no input needed)."""
    model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.25,
                                          inputs=vehicle_inputs, tau=0.3)
    target = sc.Box([6.0, 0.0], [10.0, 4.0], dims=(0, 1))
    result = sc.synthesize(model, sc.Reach(target))
    states = sample_states(model.grid, np.random.default_rng(2), 30_000)
    states[:500, :2] = np.random.default_rng(3).uniform([6.5, 0.5], [9.5, 3.5], size=(500, 2))   # in the target
    _, status = check_against_python(sc.ConcreteController(result, choose="least-norm"), model.inputs, states,
                                     tmp_path)
    assert (status == 2).sum() > 100 and (status == 0).sum() > 5000


@needs_cc
def test_a_table_controller_in_c(tmp_path):
    grid = sc.Grid(sc.Box([0.0, -np.pi], [3.0, np.pi]), [0.5, 0.3], periodic=[1])
    rng = np.random.default_rng(4)
    counts = rng.integers(0, 3, grid.n_cells)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    entries = rng.integers(0, 4, offsets[-1])
    inputs = np.array([[-1.0], [0.0], [0.5], [1.0]])
    controller = TableController(grid, inputs, offsets, entries, tau=0.1)
    check_against_python(controller, inputs, sample_states(grid, rng, 20_000), tmp_path)


def test_controllers_with_memory_are_not_exported(tmp_path, exact_model):
    result = sc.synthesize(exact_model, sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    with pytest.raises(SpecificationError, match="depends on the run"):
        export_c(sc.ConcreteController(result, choose="smooth"), tmp_path)
