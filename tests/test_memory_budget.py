"""Size before allocation: models, lattice points and domain masks are estimated against a budget."""

from __future__ import annotations

import re

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.abstraction.sizing import model_bytes
from symcontrol.core.mapped import on_disk
from symcontrol.core.resources import memory_budget, parse_bytes

SAME = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
PLANE = sc.ControlSystem(lambda x, u: (u[0], u[1]), 2, 2)


@pytest.fixture
def budget():
    """Set a budget for one test and restore the default afterwards."""
    yield sc.set_memory_budget
    sc.set_memory_budget(None)


def test_a_huge_model_is_refused_before_any_allocation():
    """growth_bound(eta=1e-4) on [0, 10]^2 needs ~480 GiB: refused at once, naming estimate, budget and a fitting eta."""
    with pytest.raises(sc.ModelSizeError) as info:
        sc.SymbolicModel.growth_bound(PLANE, SAME, sc.Box([0, 0], [10, 10]), eta=1e-4, inputs=np.array([[0.0, 1.0]]), tau=0.3)
    message = str(info.value)
    assert "10,000,200,001 cells x 1 inputs" in message and "GiB" in message
    assert "above the memory budget of" in message and "(now eta=0.0001)" in message
    assert isinstance(info.value, MemoryError)          # still a MemoryError for generic handlers


@pytest.mark.parametrize("storage", [None, "memory"])
def test_the_suggested_eta_fits_and_builds(budget, storage):
    """Refused with an eta that fits: in memory with storage='memory'; with the post boxes on disk
    (the default when they do not fit in memory) otherwise."""
    budget("2MB")
    domain = sc.Box([0, 0], [10, 10])
    inputs = sc.lattice_points(sc.Box([-1, -1], [1, 1]), 1.0)
    with pytest.raises(sc.ModelSizeError, match=r"eta=([0-9.e-]+) or coarser would fit") as info:
        sc.SymbolicModel.growth_bound(PLANE, SAME, domain, eta=0.02, inputs=inputs, tau=0.3, storage=storage)
    assert ("even with its post boxes on disk" in str(info.value)) == (storage is None)
    fit = float(re.search(r"eta=([0-9.e-]+) or coarser", str(info.value)).group(1))
    assert fit > 0.02
    model = sc.SymbolicModel.growth_bound(PLANE, SAME, domain, eta=fit, inputs=inputs, tau=0.3, storage=storage)
    if storage == "memory":
        assert not on_disk(model.post)
        assert model_bytes(model.grid, len(inputs)) <= memory_budget()
        # the estimate is not below what is really stored
        assert model.post.nbytes <= model_bytes(model.grid, len(inputs))
    else:
        assert on_disk(model.post)
        assert model_bytes(model.grid, len(inputs)) > memory_budget()        # it would not fit in memory
        assert sc.synthesize(model, sc.Reach(sc.Box([4, 4], [6, 6]))).n_winning > 0
    # the suggestion is the finest that fits, within its 5 % steps: 15 % finer is refused again
    with pytest.raises(sc.ModelSizeError, match="or coarser would fit"):
        sc.SymbolicModel.growth_bound(PLANE, SAME, domain, eta=fit / 1.15, inputs=inputs, tau=0.3, storage=storage)


def test_lattice_points_are_sized_first():
    with pytest.raises(sc.ModelSizeError, match=r"the 40,000,400,001 lattice points would need about 2.3 TiB"):
        sc.lattice_points(sc.Box([-1, -1], [1, 1]), 1e-5)


def test_paper_construction_and_unions_are_sized(budget):
    budget(10_000)
    system = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, input_set=sc.Box([-1], [1]))
    q = sc.Quantization(tau=0.5, eta=0.001, mu=0.5)
    with pytest.raises(sc.ModelSizeError, match="a model of 10,001 cells x 5 inputs"):
        sc.SymbolicModel.paper(system, sc.DeltaFCBound.lipschitz(0.0), q, sc.Box([0], [10]))
    with pytest.raises(sc.ModelSizeError, match="the domain mask of a grid"):
        sc.Grid(sc.BoxUnion([sc.Box([0, 0], [1, 1]), sc.Box([1, 0], [100, 1])]), 0.01)


def test_the_budget_is_settable_and_checked(budget, monkeypatch):
    assert parse_bytes("8GiB") == 8 * 2**30 and parse_bytes("500 MB") == 500 * 10**6 and parse_bytes(2e9) == 2 * 10**9
    monkeypatch.setenv("SYMCONTROL_MEMORY_BUDGET", "3GiB")
    assert memory_budget() == 3 * 2**30
    budget("1GiB")
    assert memory_budget() == 2**30                       # the call wins over the environment
    for bad in ("lots", "-5GB", float("nan"), 0):
        with pytest.raises(sc.ArgumentTypeError, match="memory budget must be"):
            sc.set_memory_budget(bad)
    monkeypatch.setenv("SYMCONTROL_MEMORY_BUDGET", "12 parsecs")
    budget(None)
    with pytest.raises(sc.ArgumentTypeError, match="SYMCONTROL_MEMORY_BUDGET must be"):
        memory_budget()


def test_widening_the_offsets_is_checked_against_the_budget(budget):
    """Offsets that need 2 bytes (a fast drift on a fine grid) widen the storage mid-build: that copy is
    checked too, so the model is refused with ModelSizeError instead of exceeding the budget."""
    system = sc.ControlSystem(lambda x, u: (u[0], u[1]), 2, 2)
    inputs = np.array([[300.0, 0.0], [-300.0, 0.0], [0.0, 0.0]])       # 300 cells per step: int16 offsets
    domain = sc.Box([0, 0], [1000, 20])
    estimate = model_bytes(sc.Grid(domain, 1.0), len(inputs))
    budget(int(estimate * 1.05))                                      # passes the up-front estimate
    with pytest.raises(sc.ModelSizeError, match="offsets need 2-byte integers"):
        sc.SymbolicModel.growth_bound(system, SAME, domain, eta=1.0, inputs=inputs, tau=1.0)
    budget(None)
    model = sc.SymbolicModel.growth_bound(system, SAME, domain, eta=1.0, inputs=inputs, tau=1.0)
    assert model.post.dtype == np.int16
