"""symcontrol: correct-by-construction control through symbolic models.

The pipeline follows Zamani, Pola, Mazo and Tabuada, "Symbolic models for
nonlinear control systems without stability assumptions" (IEEE TAC 2012):

    ControlSystem -> DeltaFCBound / GrowthBound -> Grid + Quantization
        -> SymbolicModel -> specification -> synthesize() -> ConcreteController
        -> simulate() -> plotting

This module is the package's face: it names the public API and imports the layers
below lazily (PEP 562), so ``import symcontrol`` loads nothing heavy. Nothing in the
package imports it. The layers are described in ``docs/design.md``; what each former
name became is in ``docs/api.md``.
"""

import importlib
import warnings
from typing import TYPE_CHECKING, Any

from symcontrol.core.version import __version__

# Names resolve on first use (PEP 562), so `import symcontrol` and the CLI's `--help` stay fast:
# numpy, numba and scipy load only when something needs them. Name -> module (below symcontrol).
_EXPORTS = {
    # errors
    "SymcontrolError": "core.errors",
    "ArgumentTypeError": "core.errors",
    "BoundError": "core.errors",
    "ControllerDomainError": "core.errors",
    "DynamicsError": "core.errors",
    "FileFormatError": "core.errors",
    "InvalidSetError": "core.errors",
    "ModelSizeError": "core.errors",
    "QuantizationError": "core.errors",
    "SpecificationError": "core.errors",
    "NotVerifiedError": "core.errors",
    # resources
    "memory_budget": "core.resources",
    "set_memory_budget": "core.resources",
    # sets, grids, regions
    "Box": "space.sets",
    "BoxUnion": "space.sets",
    "lattice_points": "space.sets",
    "min_width": "space.sets",
    "Grid": "space.grid",
    "Inequality": "space.regions",
    "Intersection": "space.regions",
    "Quantization": "space.quantization",
    # systems and bounds
    "ControlSystem": "dynamics.system",
    "SampledSystem": "dynamics.system",
    "Vectorized": "dynamics.system",
    "RK4": "dynamics.integrators",
    "ClosedForm": "dynamics.integrators",
    "SolveIVP": "dynamics.integrators",
    "CompiledFlow": "dynamics.integrators",
    "Taylor": "dynamics.taylor",
    "DeltaFCBound": "dynamics.deltafc",
    "GrowthBound": "dynamics.growth",
    "PointwiseGrowthBound": "dynamics.growth",
    "NoMargin": "dynamics.margins",
    "AbsoluteMargin": "dynamics.margins",
    "StepDoublingMargin": "dynamics.margins",
    "ToleranceMargin": "dynamics.margins",
    "falsify": "dynamics.falsification",
    "FalsificationReport": "dynamics.falsification",
    # specifications
    "Semantics": "specs.semantics",
    "Safety": "specs.spec",
    "Reach": "specs.spec",
    "ReachAvoid": "specs.spec",
    "ReachAndStay": "specs.spec",
    "Mission": "specs.mission",
    "Automaton": "specs.automata",
    "Acceptance": "specs.automata",
    "sequence": "specs.automata",
    "patrol": "specs.automata",
    "recurrence": "specs.automata",
    "ltlf_automaton": "specs.ltl",
    "ltl_buchi_automaton": "specs.ltl",
    # models
    "SymbolicModel": "abstraction.model",
    "SCOTS": "abstraction.constructions",
    # synthesis
    "synthesize": "synthesis.solve",
    "SynthesisKernel": "synthesis.kernel",
    "Status": "synthesis.results",
    "SynthesisResult": "synthesis.results",
    "MissionResult": "synthesis.results",
    # control
    "ConcreteController": "control.controller",
    "Choice": "control.controller",
    "simulate": "control.simulation",
    "Trajectory": "control.simulation",
    "Contact": "control.contacts",
    "audit": "control.auditing",
    "AuditReport": "control.auditing",
    # files
    "load": "io.files",
}

# Submodules offered as attributes: sc.plotting, sc.export, sc.io, sc.distributed (Dask).
_SUBMODULES = {
    "plotting": "io.plotting",
    "export": "io.export",
    "io": "io",
    "distributed": "scale.dask",
}

# Former names, for one release: each warns and gives what replaces it (see docs/api.md).
_DEPRECATED = {
    "ScotsProfile": ("abstraction.constructions", "ScotsProfile", "sc.SCOTS, or sc.SCOTS(substeps=k)"),
    "Cover": ("abstraction.constructions", "Cover", "profile=sc.SCOTS (SCOTS's cover) or no profile (the exact cover)"),
    "GrowthBoundConstruction": ("abstraction.constructions", "GrowthBoundConstruction",
                                "sc.SymbolicModel.growth_bound(...), or SymbolicModel.build with "
                                "symcontrol.abstraction.constructions.GrowthBoundConstruction"),
    "PaperConstruction": ("abstraction.constructions", "PaperConstruction",
                          "sc.SymbolicModel.paper(...), or SymbolicModel.build with "
                          "symcontrol.abstraction.constructions.PaperConstruction"),
    "build_symbolic_model": ("abstraction.model", "SymbolicModel.build",
                             "sc.SymbolicModel.build(sampled, grid, inputs, construction, ...)"),
    "MissionController": ("control.mission", "MissionController",
                          "sc.ConcreteController(mission_result) (it gives the mission's controller)"),
    "save": ("io.files", "save", "obj.save(path)"),
    "scots": ("io.scs", None, "symcontrol.io.scs (SCOTS v0.2's .scs files)"),
    "poststore": ("abstraction.poststore", None, "symcontrol.abstraction.poststore (internal)"),
}

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from symcontrol import io
    from symcontrol.scale import dask as distributed
    from symcontrol.abstraction.constructions import SCOTS
    from symcontrol.abstraction.model import SymbolicModel
    from symcontrol.control.auditing import AuditReport, audit
    from symcontrol.control.controller import Choice, ConcreteController
    from symcontrol.control.contacts import Contact
    from symcontrol.control.simulation import Trajectory, simulate
    from symcontrol.core.errors import (
        ArgumentTypeError,
        BoundError,
        ControllerDomainError,
        DynamicsError,
        FileFormatError,
        InvalidSetError,
        ModelSizeError,
        QuantizationError,
        SpecificationError,
        SymcontrolError,
    )
    from symcontrol.core.resources import memory_budget, set_memory_budget
    from symcontrol.dynamics.deltafc import DeltaFCBound
    from symcontrol.dynamics.falsification import FalsificationReport, falsify
    from symcontrol.dynamics.growth import GrowthBound, PointwiseGrowthBound
    from symcontrol.dynamics.integrators import RK4, ClosedForm, CompiledFlow, SolveIVP
    from symcontrol.dynamics.taylor import Taylor
    from symcontrol.dynamics.margins import AbsoluteMargin, NoMargin, StepDoublingMargin, ToleranceMargin
    from symcontrol.dynamics.system import ControlSystem, SampledSystem, Vectorized
    from symcontrol.io import export, plotting
    from symcontrol.io.files import load
    from symcontrol.space.grid import Grid
    from symcontrol.space.quantization import Quantization
    from symcontrol.space.regions import Inequality, Intersection
    from symcontrol.space.sets import Box, BoxUnion, lattice_points, min_width
    from symcontrol.specs.automata import Acceptance, Automaton, patrol, recurrence, sequence
    from symcontrol.specs.ltl import ltl_buchi_automaton, ltlf_automaton
    from symcontrol.specs.mission import Mission
    from symcontrol.specs.semantics import Semantics
    from symcontrol.specs.spec import Reach, ReachAndStay, ReachAvoid, Safety
    from symcontrol.synthesis.kernel import SynthesisKernel
    from symcontrol.synthesis.results import MissionResult, Status, SynthesisResult
    from symcontrol.synthesis.solve import synthesize


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module("." + _EXPORTS[name], __name__), name)
    elif name in _SUBMODULES:    # a submodule itself (matplotlib loads only when a figure is drawn)
        value = importlib.import_module("." + _SUBMODULES[name], __name__)
    elif name in _DEPRECATED:
        module, attribute, replacement = _DEPRECATED[name]
        warnings.warn(f"symcontrol.{name} is deprecated and will be removed: use {replacement}",
                      DeprecationWarning, stacklevel=2)
        value = importlib.import_module("." + module, __name__)
        for part in (attribute or "").split(".") if attribute else ():
            value = getattr(value, part)
        return value             # not cached: every use warns
    else:
        raise AttributeError(f"module 'symcontrol' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    # the public API and the module's own dunders; not the helpers this file imports for itself
    return sorted([name for name in globals() if name.startswith("__")] + list(_EXPORTS) + list(_SUBMODULES))


__all__ = sorted(_EXPORTS) + sorted(_SUBMODULES)
