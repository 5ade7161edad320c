"""symcontrol: correct-by-construction control through symbolic models.

The pipeline follows Zamani, Pola, Mazo and Tabuada, "Symbolic models for
nonlinear control systems without stability assumptions" (IEEE TAC 2012):

    ControlSystem -> DeltaFCBound / GrowthBound -> Grid + Quantization
        -> SymbolicModel -> specification -> synthesize() -> ConcreteController
        -> simulate() -> plotting
"""

from .abstraction import SymbolicModel, build_symbolic_model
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
    "ToleranceMargin",
    "Vectorized",
    "build_symbolic_model",
    "falsify",
    "lattice_points",
    "min_width",
]
