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
    "ArgumentTypeError": "errors",
    "BoundError": "errors",
    "Box": "sets",
    "BoxUnion": "sets",
    "ClosedForm": "system",
    "CompiledFlow": "system",
    "ControlSystem": "system",
    "ControllerDomainError": "errors",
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
    from .abstraction import SymbolicModel, build_symbolic_model
    from .solvers import SynthesisKernel
    from .construction import SCOTS, Cover, GrowthBoundConstruction, PaperConstruction, ScotsProfile
    from .bounds import DeltaFCBound, FalsificationReport, falsify
    from .errors import (
        ArgumentTypeError,
        BoundError,
        ControllerDomainError,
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
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'symcontrol' has no attribute {name!r}")
    value = getattr(importlib.import_module("." + module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_EXPORTS))


__version__ = "0.1.0"

__all__ = [
    "AbsoluteMargin",
    "ArgumentTypeError",
    "Box",
    "BoxUnion",
    "BoundError",
    "ClosedForm",
    "CompiledFlow",
    "ControlSystem",
    "ControllerDomainError",
    "Cover",
    "DeltaFCBound",
    "FalsificationReport",
    "Grid",
    "GrowthBound",
    "GrowthBoundConstruction",
    "InvalidSetError",
    "ModelSizeError",
    "NoMargin",
    "PaperConstruction",
    "PointwiseGrowthBound",
    "Quantization",
    "QuantizationError",
    "RK4",
    "SCOTS",
    "SampledSystem",
    "ScotsProfile",
    "SolveIVP",
    "SpecificationError",
    "StepDoublingMargin",
    "SymbolicModel",
    "SymcontrolError",
    "SynthesisKernel",
    "ToleranceMargin",
    "Vectorized",
    "build_symbolic_model",
    "falsify",
    "lattice_points",
    "min_width",
]
