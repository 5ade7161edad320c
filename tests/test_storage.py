"""Models, results and controllers as files: round trips, and damaged files as clear errors."""

from __future__ import annotations

import hashlib
import json
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import symcontrol as sc
from symcontrol.core.errors import ControllerDomainError, FileFormatError, SpecificationError
from symcontrol.core.archive import FORMAT_VERSION, read_manifest
from symcontrol.systems import vehicle


def line_problem():
    """x' = u on [0, 6] with three inputs (small: its files are a few kB)."""
    system = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    model = sc.SymbolicModel.growth_bound(system, same, sc.Box([0], [6]), eta=0.5, inputs=np.array([[-1.0], [0.0], [1.0]]), tau=0.75)
    return system, model


def same_model(a: sc.SymbolicModel, b: sc.SymbolicModel) -> None:
    for name in ("inputs", "post", "active", "measurement_error", "reach_lower", "reach_upper"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert (a.tau, a.construction, a.n_transitions, a.n_enabled_pairs) == (b.tau, b.construction, b.n_transitions,
                                                                             b.n_enabled_pairs)
    assert a.parameters == b.parameters and a.provenance == b.provenance
    assert a.grid.shape == b.grid.shape and np.array_equal(a.grid.eta, b.grid.eta)
    assert np.array_equal(a.grid.first, b.grid.first) and a.grid.periodic == b.grid.periodic


def same_result(a, b) -> None:
    for name in ("winning", "value", "control"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.status == b.status and a.message == b.message and a.spec.kind == b.spec.kind
    assert np.array_equal(a.cells.safe, b.cells.safe)


def decisions(controller, states):
    """(abstract state, input index) per state, or None where it is not winning."""
    out = []
    for x in states:
        try:
            d = controller.decide(x)
            out.append((d.abstract_state, d.input_index))
        except ControllerDomainError:
            out.append(None)
    return out


@pytest.mark.parametrize("mmap", [False, True])
def test_a_model_round_trips_and_solves_the_same(tmp_path, mmap, exact_model):
    path = exact_model.save(tmp_path / "vehicle.scz")
    loaded = sc.SymbolicModel.load(path, mmap=mmap)
    same_model(exact_model, loaded)
    if mmap:
        assert isinstance(loaded.post, np.memmap)
    spec = sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    same_result(sc.synthesize(exact_model, spec), sc.synthesize(loaded, spec))
    manifest = read_manifest(path)
    assert manifest["format_version"] == FORMAT_VERSION and manifest["kind"] == "model"
    assert manifest["arrays"]["model/post"]["shape"] == list(exact_model.post.shape)


def test_a_periodic_model_round_trips(tmp_path, vehicle_inputs):
    model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.PAPER_DOMAIN, eta=0.4,
                                          inputs=vehicle_inputs, tau=0.3, periodic=[2])
    loaded = sc.SymbolicModel.load(model.save(tmp_path / "periodic.scz"))
    same_model(model, loaded)


def test_a_loaded_controller_decides_as_the_original_on_many_states(tmp_path, exact_model):
    """10^5 sampled states, cell faces included (vectorized decisions), and 3,000 in a row with
    the smooth choice and its memory."""
    result = sc.synthesize(exact_model, sc.ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    rng = np.random.default_rng(0)
    grid = exact_model.grid
    states = rng.uniform(grid.first - grid.eta, grid.last + grid.eta, size=(100_000, 3))
    states[:2000] = (np.round(states[:2000] / grid.eta) + 0.5) * grid.eta            # on cell faces
    controller = sc.ConcreteController(result)
    loaded = sc.ConcreteController.load(controller.save(tmp_path / "controller.scz"))
    same_result(result, loaded.result)
    ours, theirs = controller.decide_many(states), loaded.decide_many(states)
    assert np.array_equal(ours[0], theirs[0]) and np.array_equal(ours[1], theirs[1])
    assert (ours[0] >= 0).sum() > 20_000
    smooth = sc.ConcreteController(result, choose="smooth")
    reloaded = sc.ConcreteController.load(smooth.save(tmp_path / "smooth.scz"))
    assert reloaded.choose == smooth.choose
    assert decisions(smooth, states[:3000]) == decisions(reloaded, states[:3000])


def test_a_mission_result_and_its_controller_round_trip(tmp_path, exact_model):
    labels = {"A": sc.Box([1.4, 5.0], [2.0, 5.6], dims=(0, 1)), "W": vehicle.TARGET}
    mission = sc.Mission(sc.sequence("A", "W"), labels, obstacles=vehicle.OBSTACLES)
    result = sc.synthesize(exact_model, mission, x0=vehicle.X0)
    loaded = sc.MissionResult.load(result.save(tmp_path / "mission.scz"))
    same_result(result, loaded)
    assert loaded.automaton.states == result.automaton.states
    assert [(s, str(g), t) for s, g, t in loaded.automaton.transitions] == \
        [(s, str(g), t) for s, g, t in result.automaton.transitions]
    assert all(np.array_equal(result.truth[k], loaded.truth[k]) for k in result.truth)
    runs = [sc.simulate(vehicle.system(), sc.ConcreteController(r), vehicle.X0, max_steps=400) for r in (result, loaded)]
    assert np.array_equal(runs[0].states, runs[1].states)
    assert np.array_equal(runs[0].automaton_states, runs[1].automaton_states)


def test_kinds_versions_and_missing_files_are_clear_errors(tmp_path):
    _, model = line_problem()
    result = sc.synthesize(model, sc.Reach(sc.Box([2.5], [4.5])))
    path = result.save(tmp_path / "result.scz")
    with pytest.raises(FileFormatError, match="holds a result, not a model"):
        sc.SymbolicModel.load(path)
    with pytest.raises(FileFormatError, match="no such file"):
        sc.load(tmp_path / "missing.scz")
    (tmp_path / "text.scz").write_text("not a zip")
    with pytest.raises(FileFormatError, match="not a readable symcontrol file"):
        sc.load(tmp_path / "text.scz")
    # the same file claiming another format version (with a consistent checksum)
    newer = tmp_path / "newer.scz"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(newer, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "manifest.json":
                manifest = json.loads(data)
                manifest["format_version"] = FORMAT_VERSION + 1
                data = json.dumps(manifest).encode()
                dst.writestr("manifest.sha256", hashlib.sha256(data).hexdigest())
            if item.filename != "manifest.sha256":
                dst.writestr(item, data)
    with pytest.raises(FileFormatError, match=f"format version {FORMAT_VERSION + 1}.*reads version {FORMAT_VERSION}"):
        sc.load(newer)


def test_truncated_files_are_errors(tmp_path):
    _, model = line_problem()
    data = model.save(tmp_path / "model.scz").read_bytes()
    for cut in np.linspace(1, len(data) - 1, 40).astype(int):
        (tmp_path / "cut.scz").write_bytes(data[:cut])
        with pytest.raises(FileFormatError):
            sc.load(tmp_path / "cut.scz")


def test_what_cannot_be_saved_is_refused_and_nothing_is_left_behind(tmp_path):
    _, model = line_problem()
    result = sc.synthesize(model, sc.Reach(sc.Box([2.5], [4.5])))
    target = tmp_path / "controller.scz"
    target.write_bytes(b"an earlier file")
    with pytest.raises(SpecificationError, match="Python function"):
        sc.ConcreteController(result, choose=lambda x, inputs: 0).save(target)
    assert target.read_bytes() == b"an earlier file" and sorted(p.name for p in tmp_path.iterdir()) == [target.name]
    region = sc.Inequality(lambda x: x[0] - 3.0, 1)
    mission = sc.Mission(sc.sequence("A"), {"A": region})
    with pytest.raises(SpecificationError, match="Python function"):
        sc.synthesize(model, mission).save(tmp_path / "mission.scz")


_FLIP_FILE: dict = {}


def _flip_fixture(tmp_path_factory):
    if not _FLIP_FILE:
        system, model = line_problem()
        result = sc.synthesize(model, sc.ReachAndStay(sc.Box([2.5], [4.5])))
        controller = sc.ConcreteController(result)
        path = controller.save(tmp_path_factory.mktemp("flip") / "controller.scz")
        states = np.linspace(-0.5, 6.5, 301)[:, None]
        _FLIP_FILE.update(data=path.read_bytes(), expected=decisions(controller, states), states=states,
                          directory=path.parent)
    return _FLIP_FILE


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(position=st.floats(0.0, 1.0, exclude_max=True), xor=st.integers(1, 255))
def test_a_flipped_byte_never_loads_as_a_different_controller(tmp_path_factory, position, xor):
    fixture = _flip_fixture(tmp_path_factory)
    data = bytearray(fixture["data"])
    index = int(position * len(data))
    data[index] ^= xor
    path = fixture["directory"] / "flipped.scz"
    path.write_bytes(bytes(data))
    try:
        loaded = sc.load(path)
    except FileFormatError:
        return
    assert decisions(loaded, fixture["states"]) == fixture["expected"]
