"""One obvious way: the public names, the former ones (deprecated, never silent), and the refusals.

docs/api.md lists every name and what replaced the former ones; these tests hold the code to it.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.control.controller import Controller
from symcontrol.control.mission import MissionController
from symcontrol.specs.automata import sequence
from symcontrol.specs.spec import Specification

API = Path(__file__).resolve().parents[1] / "docs" / "api.md"

LINE = sc.ControlSystem(lambda x, u: (u[0],), 1, 1, flow=lambda x, u, t: x + u * t, input_set=sc.Box([-1], [1]))
SAME = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
INPUTS = np.array([[-1.0], [0.0], [1.0]])


def line_model(**extra):
    return sc.SymbolicModel.growth_bound(LINE, SAME, sc.Box([0], [6]), eta=1.0, inputs=INPUTS, tau=1.5, **extra)


def test_every_public_name_resolves_and_docs_api_lists_it():
    text = API.read_text()
    for name in sc.__all__:
        with warnings.catch_warnings():
            warnings.simplefilter("error")           # a public name never warns
            assert getattr(sc, name) is not None
        assert f"`sc.{name}`" in text, name


@pytest.mark.parametrize("name", ["ScotsProfile", "Cover", "GrowthBoundConstruction", "PaperConstruction",
                                  "build_symbolic_model", "MissionController", "save", "scots", "poststore"])
def test_former_names_warn_say_what_replaces_them_and_still_work(name):
    with pytest.warns(DeprecationWarning, match=f"symcontrol.{name} is deprecated .* use "):
        value = getattr(sc, name)
    assert value is not None
    assert f"`sc.{name}`" in API.read_text()            # and docs/api.md says what replaced it


def test_the_scots_profile_is_one_word():
    assert sc.SCOTS.substeps == 10 and repr(sc.SCOTS) == "SCOTS"
    five = sc.SCOTS(substeps=5)
    with pytest.warns(DeprecationWarning):
        assert five == sc.ScotsProfile(substeps=5)
    assert repr(five) == "SCOTS(substeps=5)"


def test_growth_bound_takes_eta_inputs_and_tau_by_keyword_and_warns_for_the_old_positions():
    keywords = line_model()
    with pytest.warns(DeprecationWarning, match="pass eta=, inputs=, tau= by keyword"):
        positional = sc.SymbolicModel.growth_bound(LINE, SAME, sc.Box([0], [6]), 1.0, INPUTS, 1.5)
    assert np.array_equal(positional.post, keywords.post) and positional.tau == keywords.tau == 1.5
    with pytest.raises(sc.ArgumentTypeError, match="needs tau= \\(keyword arguments\\)"):
        sc.SymbolicModel.growth_bound(LINE, SAME, sc.Box([0], [6]), eta=1.0, inputs=INPUTS)
    with pytest.raises(sc.ArgumentTypeError, match="got eta both positionally and as eta="):
        with pytest.warns(DeprecationWarning):
            sc.SymbolicModel.growth_bound(LINE, SAME, sc.Box([0], [6]), 1.0, eta=1.0, inputs=INPUTS, tau=1.5)
    with pytest.raises(sc.ArgumentTypeError, match="avoid_relation='centre' was removed"):
        line_model(avoid_relation="centre")


def test_a_construction_of_ones_own_goes_through_symbolic_model_build():
    from symcontrol.abstraction.constructions import GrowthBoundConstruction

    grid = sc.Grid(sc.Box([0], [6]), 1.0)
    built = sc.SymbolicModel.build(LINE.sampled(1.5), grid, INPUTS, GrowthBoundConstruction(SAME))
    assert type(built) is sc.SymbolicModel and np.array_equal(built.post, line_model().post)


def test_the_controller_takes_the_result_for_every_kind_of_result():
    result = sc.synthesize(line_model(), sc.ReachAndStay(sc.Box([2.5], [5.5])))
    with pytest.raises(AttributeError, match=r"sc.ConcreteController\(result, choose=...\)"):
        result.concrete_controller()
    assert type(sc.ConcreteController(result)) is sc.ConcreteController
    mission = sc.Mission(sequence("A"), {"A": sc.Box([3.5], [6.5])})
    mission_result = sc.synthesize(line_model(), mission, x0=[0.5])
    assert mission_result.realizable
    controller = sc.ConcreteController(mission_result, choose="least-norm")
    assert type(controller) is MissionController and controller.choose == sc.Choice.LEAST_NORM
    assert isinstance(controller, Controller) and not isinstance(controller, sc.ConcreteController)
    assert sc.simulate(LINE, controller, [0.5]).status == "target-reached"
    with pytest.raises(sc.ArgumentTypeError, match="ConcreteController needs the result of synthesize"):
        sc.ConcreteController(line_model())
    with pytest.raises(sc.ArgumentTypeError, match="MissionController needs the result of a mission"):
        MissionController(result)


def test_a_controller_file_loads_as_its_own_class_and_refuses_another(tmp_path):
    static = sc.ConcreteController(sc.synthesize(line_model(), sc.ReachAndStay(sc.Box([2.5], [5.5]))))
    mission = sc.ConcreteController(sc.synthesize(line_model(), sc.Mission(sequence("A"), {"A": sc.Box([3.5], [6.5])})))
    static.save(tmp_path / "static.sc")
    mission.save(tmp_path / "mission.sc")
    loaded = sc.ConcreteController.load(tmp_path / "mission.sc")    # the entry point loads any controller
    assert type(loaded) is MissionController and type(sc.load(tmp_path / "static.sc")) is sc.ConcreteController
    assert loaded.decide([0.5]) == mission.decide([0.5])
    with pytest.raises(sc.FileFormatError, match="holds a ConcreteController, not a MissionController"):
        MissionController.load(tmp_path / "static.sc")


def test_registries_take_a_type_once():
    """A subclass that names no kind of its own inherits none; a second class for a taken key is refused."""
    from symcontrol.space.region import Region, region_from_record

    class Grown(sc.Box):                     # a Box subclass: not a new record key
        pass

    assert type(region_from_record(Grown([0], [1]).record())) is sc.Box     # Box's key is still Box's
    with pytest.raises(TypeError, match="already"):
        class Other(Region):                 # noqa: F841 -- the class statement is the test
            record_key = "box"
    with pytest.raises(TypeError, match="already"):
        class Again(Controller, result_type=sc.MissionResult):   # noqa: F841
            pass
    assert type(region_from_record(sc.Box([0], [1]).record())) is sc.Box


def test_a_result_type_of_ones_own_gets_its_controller_and_subclasses_their_bases():
    class Certified(sc.SynthesisResult):
        pass

    class CertifiedController(sc.ConcreteController, result_type=Certified):
        pass

    class Logged(sc.MissionResult):
        pass

    result = sc.synthesize(line_model(), sc.ReachAndStay(sc.Box([2.5], [5.5])))
    object.__setattr__(result, "__class__", Certified)     # a frozen dataclass: made one of ours
    controller = sc.ConcreteController(result, choose="least-norm")
    assert type(controller) is CertifiedController and controller.choose == sc.Choice.LEAST_NORM
    assert controller([1.3]).tolist() == [1.0]
    mission = sc.synthesize(line_model(), sc.Mission(sequence("A"), {"A": sc.Box([3.5], [6.5])}))
    object.__setattr__(mission, "__class__", Logged)
    assert type(sc.ConcreteController(mission)) is MissionController     # the nearest base's controller


def test_missions_honour_or_refuse_the_solver():
    mission = sc.Mission(sequence("A", "B"), {"A": sc.Box([4.5], [5.5]), "B": sc.Box([0.5], [1.5])})
    default = sc.synthesize(line_model(), mission)
    frontier = sc.synthesize(line_model(), mission, solver="frontier")
    assert np.array_equal(default.winning, frontier.winning) and default.statistics["synthesis_kernel"] == "frontier"
    with pytest.raises(sc.ArgumentTypeError, match="solver='counters' is not available for missions"):
        sc.synthesize(line_model(), mission, solver="counters")


def test_every_specification_takes_its_set_positionally():
    box = sc.Box([1], [5])
    assert sc.Safety(box) == sc.Safety(safe=box)
    assert sc.Safety(box).cells(sc.Grid(sc.Box([0], [6]), 1.0)).safe.tolist() == [False, False, True, True, True,
                                                                                  False, False]
    with pytest.raises(sc.SpecificationError, match="Specification is the base class"):
        Specification(box)


def test_avoid_reads_any_region_as_the_specification_reads_its_obstacles():
    wall = sc.Inequality(lambda x: abs(x[0] - 3.0) - 0.6, 1)                 # |x - 3| <= 0.6
    spec = sc.ReachAvoid(sc.Box([4.5], [6.5]), obstacles=wall)
    model = line_model(avoid=spec)
    skipped = ~model.active
    # the closed cells [k - 1/2, k + 1/2] that meet [2.4, 3.6]: k = 2, 3, 4
    assert np.array_equal(skipped, spec.avoided(model.grid).reshape(-1)) and skipped.tolist() == [
        False, False, True, True, True, False, False]
    assert np.array_equal(line_model(avoid=wall).active, model.active)     # a region alone: its cells, as obstacles
    # skipping the unsafe cells changes no decision
    assert np.array_equal(sc.synthesize(model, spec).winning, sc.synthesize(line_model(), spec).winning)
    with pytest.raises(sc.ArgumentTypeError, match="avoid= must be a specification"):
        line_model(avoid="the wall")
    # a region's own error is its own: a 2-D box on a 1-D grid says so, not "must be a region"
    with pytest.raises(sc.InvalidSetError, match="dimension") as raised:
        line_model(avoid=sc.Box([0, 0], [1, 1]))
    assert not isinstance(raised.value, sc.ArgumentTypeError)
    for build in (lambda: line_model(avoid_relation="touching"),
                  lambda: sc.SymbolicModel.paper(LINE, sc.DeltaFCBound.lipschitz(0.0),
                                                 sc.Quantization(tau=0.5, eta=0.25, mu=0.5), sc.Box([0], [2]),
                                                 avoid_relation="touching")):
        with pytest.raises(sc.ArgumentTypeError, match="avoid_relation='touching' was removed"):
            build()


def test_one_tau_check_one_error_class():
    from symcontrol.control.controller import TableController
    from symcontrol.dynamics.falsification import falsify_growth
    from symcontrol.dynamics.jacobian import metzler_exponential

    grid = sc.Grid(sc.Box([0], [6]), 1.0)
    calls = [
        lambda: sc.Quantization(tau=-1.0, eta=0.1, mu=0.5),
        lambda: LINE.sampled(-1.0),
        lambda: sc.SymbolicModel.growth_bound(LINE, SAME, sc.Box([0], [6]), eta=1.0, inputs=INPUTS, tau=-1.0),
        lambda: TableController(grid, INPUTS, np.zeros(grid.n_cells + 1, dtype=np.int64), np.zeros(0), tau=-1.0),
        lambda: metzler_exponential(np.zeros((1, 1, 1)), np.ones(1), -1.0),
        lambda: falsify_growth(LINE.rhs, SAME, sc.Box([0], [6]), [0.5], INPUTS, -1.0),
        lambda: SAME(np.ones(1), INPUTS, -1.0),
    ]
    for call in calls:
        with pytest.raises(sc.QuantizationError, match=re.escape("the sampling time tau must be a finite positive "
                                                                 "number, got -1")):
            call()
    with pytest.raises(sc.QuantizationError, match="the sampling time tau must be a finite positive number, got '1.5'"):
        LINE.sampled("1.5")                   # text is not a number: refused, not parsed


def test_load_names_the_kinds_it_accepts(tmp_path):
    path = sc.synthesize(line_model(), sc.Reach(sc.Box([5], [6]))).save(tmp_path / "result.scz")
    assert isinstance(sc.load(path), sc.SynthesisResult)
    with pytest.raises(sc.FileFormatError, match="holds a result, not a model"):
        sc.load(path, expect="model")
    with pytest.raises(sc.FileFormatError, match="holds a result, not a model"):
        sc.SymbolicModel.load(path)


def test_grid_cell_mask_is_deprecated_for_the_regions_own_reading():
    from symcontrol.space.region import Reading

    grid = sc.Grid(sc.Box([0, 0], [2, 2]), 0.5)
    with pytest.warns(DeprecationWarning, match="use region.cells"):
        old = grid.cell_mask(sc.Box([0, 0], [0.75, 0.75]), "inside")
    assert np.array_equal(old, sc.Box([0, 0], [0.75, 0.75]).cells(grid, Reading.INNER)) and old.sum() == 1
