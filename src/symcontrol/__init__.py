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
    "AbsoluteMargin": "growth",
    "Acceptance": "automata",
    "Automaton": "automata",
    "Inequality": "regions",
    "Intersection": "regions",
    "Mission": "missions",
    "audit": "auditing",
    "AuditReport": "auditing",
    "ltlf_automaton": "ltl",
    "ltl_buchi_automaton": "ltl",
    "MissionResult": "missions",
    "patrol": "automata",
    "recurrence": "automata",
    "sequence": "automata",
    "ArgumentTypeError": "errors",
    "BoundError": "errors",
    "Box": "sets",
    "BoxUnion": "sets",
    "ClosedForm": "system",
    "CompiledFlow": "system",
    "ControlSystem": "system",
    "ControllerDomainError": "errors",
    "DynamicsError": "errors",
    "FileFormatError": "errors",
    "MissionController": "missions",
    "load": "storage",
    "save": "storage",
    "Cover": "construction",
    "DeltaFCBound": "bounds",
    "FalsificationReport": "bounds",
    "Grid": "grid",
    "GrowthBound": "growth",
    "GrowthBoundConstruction": "construction",
    "InvalidSetError": "errors",
    "ModelSizeError": "errors",
    "NoMargin": "growth",
    "PaperConstruction": "construction",
    "PointwiseGrowthBound": "growth",
    "Quantization": "quantization",
    "QuantizationError": "errors",
    "RK4": "system",
    "SCOTS": "construction",
    "SampledSystem": "system",
    "ScotsProfile": "construction",
    "SolveIVP": "system",
    "SpecificationError": "errors",
    "StepDoublingMargin": "growth",
    "SymbolicModel": "abstraction",
    "Safety": "spec",
    "Reach": "spec",
    "ReachAvoid": "spec",
    "ReachAndStay": "spec",
    "Semantics": "spec",
    "Status": "synthesis",
    "memory_budget": "resources",
    "set_memory_budget": "resources",
    "SynthesisResult": "synthesis",
    "synthesize": "synthesis",
    "ConcreteController": "controller",
    "Choice": "controller",
    "Trajectory": "simulation",
    "Contact": "simulation",
    "simulate": "simulation",
    "plotting": None,
    "scots": None,
    "export": None,
    "distributed": None,
    "poststore": None,
    "SynthesisKernel": "solvers",
    "SymcontrolError": "errors",
    "ToleranceMargin": "growth",
    "Vectorized": "system",
    "build_symbolic_model": "abstraction",
    "falsify": "bounds",
    "lattice_points": "sets",
    "min_width": "sets"
}

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from . import distributed, plotting, poststore
    from .abstraction import SymbolicModel, build_symbolic_model
    from .controller import Choice, ConcreteController
    from .simulation import Contact, Trajectory, simulate
    from .spec import Reach, ReachAndStay, ReachAvoid, Safety, Semantics
    from .synthesis import Status, SynthesisResult, synthesize
    from .solvers import SynthesisKernel
    from .automata import Acceptance, Automaton, patrol, recurrence, sequence
    from .auditing import AuditReport, audit
    from .ltl import ltl_buchi_automaton, ltlf_automaton
    from .missions import Mission, MissionController, MissionResult
    from .storage import load, save
    from .regions import Inequality, Intersection
    from .resources import memory_budget, set_memory_budget
    from .construction import SCOTS, Cover, GrowthBoundConstruction, PaperConstruction, ScotsProfile
    from .bounds import DeltaFCBound, FalsificationReport, falsify
    from .errors import (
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
    from .grid import Grid
    from .growth import (
        AbsoluteMargin,
        GrowthBound,
        NoMargin,
        PointwiseGrowthBound,
        StepDoublingMargin,
        ToleranceMargin,
    )
    from .quantization import Quantization
    from .sets import Box, BoxUnion, lattice_points, min_width
    from .system import RK4, ClosedForm, CompiledFlow, ControlSystem, SampledSystem, SolveIVP, Vectorized


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'symcontrol' has no attribute {name!r}")
    module = _EXPORTS[name]
    if module is None:  # a submodule itself (matplotlib loads only then)
        value = importlib.import_module("." + name, __name__)
    else:
        value = getattr(importlib.import_module("." + module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_EXPORTS))


__version__ = "0.1.0"

__all__ = sorted(_EXPORTS)
