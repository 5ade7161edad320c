"""symcontrol: correct-by-construction control through symbolic models.

The pipeline follows Zamani, Pola, Mazo and Tabuada, "Symbolic models for
nonlinear control systems without stability assumptions" (IEEE TAC 2012):

    ControlSystem -> DeltaFCBound / GrowthBound -> Grid + Quantization
        -> SymbolicModel -> specification -> synthesize() -> ConcreteController
        -> simulate() -> plotting
"""

import importlib
from typing import TYPE_CHECKING, Any

# Names resolve on first use (PEP 562), so `import symcontrol` and the CLI's `--help` stay fast:
# numpy, numba and scipy load only when something needs them.
_EXPORTS = {
    "AbsoluteMargin": "dynamics.growth",
    "Acceptance": "specs.automata",
    "Automaton": "specs.automata",
    "Inequality": "space.regions",
    "Intersection": "space.regions",
    "Mission": "specs.missions",
    "audit": "control.auditing",
    "AuditReport": "control.auditing",
    "ltlf_automaton": "specs.ltl",
    "ltl_buchi_automaton": "specs.ltl",
    "MissionResult": "specs.missions",
    "patrol": "specs.automata",
    "recurrence": "specs.automata",
    "sequence": "specs.automata",
    "ArgumentTypeError": "core.errors",
    "BoundError": "core.errors",
    "Box": "space.sets",
    "BoxUnion": "space.sets",
    "ClosedForm": "dynamics.system",
    "CompiledFlow": "dynamics.system",
    "ControlSystem": "dynamics.system",
    "ControllerDomainError": "core.errors",
    "DynamicsError": "core.errors",
    "FileFormatError": "core.errors",
    "MissionController": "specs.missions",
    "load": "io.storage",
    "save": "io.storage",
    "Cover": "abstraction.constructions",
    "DeltaFCBound": "dynamics.bounds",
    "FalsificationReport": "dynamics.bounds",
    "Grid": "space.grid",
    "GrowthBound": "dynamics.growth",
    "GrowthBoundConstruction": "abstraction.constructions",
    "InvalidSetError": "core.errors",
    "ModelSizeError": "core.errors",
    "NoMargin": "dynamics.growth",
    "PaperConstruction": "abstraction.constructions",
    "PointwiseGrowthBound": "dynamics.growth",
    "Quantization": "space.quantization",
    "QuantizationError": "core.errors",
    "RK4": "dynamics.system",
    "SCOTS": "abstraction.constructions",
    "SampledSystem": "dynamics.system",
    "ScotsProfile": "abstraction.constructions",
    "SolveIVP": "dynamics.system",
    "SpecificationError": "core.errors",
    "StepDoublingMargin": "dynamics.growth",
    "SymbolicModel": "abstraction.model",
    "Safety": "specs.spec",
    "Reach": "specs.spec",
    "ReachAvoid": "specs.spec",
    "ReachAndStay": "specs.spec",
    "Semantics": "specs.spec",
    "Status": "synthesis.solve",
    "memory_budget": "core.resources",
    "set_memory_budget": "core.resources",
    "SynthesisResult": "synthesis.solve",
    "synthesize": "synthesis.solve",
    "ConcreteController": "control.controller",
    "Choice": "control.controller",
    "Trajectory": "control.simulation",
    "Contact": "control.simulation",
    "simulate": "control.simulation",
    "plotting": "io.plotting",
    "scots": "io.scs",
    "export": "io.export",
    "distributed": "scale.dask",
    "poststore": "abstraction.poststore",
    "SynthesisKernel": "synthesis.solvers",
    "SymcontrolError": "core.errors",
    "ToleranceMargin": "dynamics.growth",
    "Vectorized": "dynamics.system",
    "build_symbolic_model": "abstraction.model",
    "falsify": "dynamics.bounds",
    "lattice_points": "space.sets",
    "min_width": "space.sets"
}

_SUBMODULES = {"plotting", "scots", "export", "distributed", "poststore"}

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from symcontrol.scale import dask as distributed
    from symcontrol.io import plotting
    from symcontrol.abstraction import poststore
    from symcontrol.abstraction.model import SymbolicModel, build_symbolic_model
    from symcontrol.control.controller import Choice, ConcreteController
    from symcontrol.control.simulation import Contact, Trajectory, simulate
    from symcontrol.specs.spec import Reach, ReachAndStay, ReachAvoid, Safety, Semantics
    from symcontrol.synthesis.solve import Status, SynthesisResult, synthesize
    from symcontrol.synthesis.solvers import SynthesisKernel
    from symcontrol.specs.automata import Acceptance, Automaton, patrol, recurrence, sequence
    from symcontrol.control.auditing import AuditReport, audit
    from symcontrol.specs.ltl import ltl_buchi_automaton, ltlf_automaton
    from symcontrol.specs.missions import Mission, MissionController, MissionResult
    from symcontrol.io.storage import load, save
    from symcontrol.space.regions import Inequality, Intersection
    from symcontrol.core.resources import memory_budget, set_memory_budget
    from symcontrol.abstraction.constructions import SCOTS, Cover, GrowthBoundConstruction, PaperConstruction, ScotsProfile
    from symcontrol.dynamics.bounds import DeltaFCBound, FalsificationReport, falsify
    from symcontrol.core.errors import (
        ArgumentTypeError,
        BoundError,
        ControllerDomainError,
        DynamicsError,
        InvalidSetError,
        ModelSizeError,
        QuantizationError,
        SpecificationError,
        SymcontrolError,
    )
    from symcontrol.space.grid import Grid
    from symcontrol.dynamics.growth import (
        AbsoluteMargin,
        GrowthBound,
        NoMargin,
        PointwiseGrowthBound,
        StepDoublingMargin,
        ToleranceMargin,
    )
    from symcontrol.space.quantization import Quantization
    from symcontrol.space.sets import Box, BoxUnion, lattice_points, min_width
    from symcontrol.dynamics.system import RK4, ClosedForm, CompiledFlow, ControlSystem, SampledSystem, SolveIVP, Vectorized


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'symcontrol' has no attribute {name!r}")
    module = _EXPORTS[name]
    if module.rsplit(".", 1)[-1] == name or name in _SUBMODULES:  # a submodule itself (matplotlib loads only then)
        value = importlib.import_module("." + module, __name__)
    else:
        value = getattr(importlib.import_module("." + module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_EXPORTS))


from symcontrol.core.version import __version__  # noqa: E402

__all__ = sorted(_EXPORTS)
