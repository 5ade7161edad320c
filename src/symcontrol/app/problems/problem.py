"""A problem read from a file: the value, with its model and its controller one call away."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from symcontrol.abstraction.model import SymbolicModel
from symcontrol.app.problems.reader import read_problem
from symcontrol.core.errors import NotVerifiedError, SpecificationError, SymcontrolError
from symcontrol.core.progress import Progress
from symcontrol.space.placement import RegionOutsideDomainWarning
from symcontrol.synthesis.solve import synthesize

__all__ = ["Problem", "load_problem"]


@dataclass
class Problem:
    """A problem read from a file: everything needed to build, solve, simulate and report.

    ``kind`` is the specification as the file names it; ``spec`` the object solved
    (a :class:`~symcontrol.specs.mission.Mission` for a reach target that is not made of boxes).
    """

    source: str
    name: str
    state_names: list[str]
    input_names: list[str]
    parameters: dict[str, float]
    system: Any
    domain: Any
    eta: list[float]
    periodic: list[int]
    inputs: np.ndarray
    tau: float
    growth_bound: Any
    profile: Any
    measurement_error: list[float] | None
    regions: dict[str, Any]
    spec: Any
    x0: np.ndarray | None
    kind: str = ""
    max_steps: int = 5000
    steps_after_arrival: int | None = 100
    choose: str = "least-value"
    audit_pairs: int = 2000
    audit_runs: int = 10
    plot_dims: tuple[int, int] | None = None
    figures: bool = True
    description: str = ""
    citation: str = ""
    #: ``[problem] verified = true``: every ingredient of the model must be proven (an error otherwise).
    verified: bool = False
    #: ``[growth_bound] cell_enclosure = true``: posts cut by a validated enclosure of each cell.
    cell_enclosure: bool = False
    #: ``[states] units``, ``[inputs] units``: one string per name, for figures and tables.
    state_units: list[str] | None = None
    input_units: list[str] | None = None
    #: ``[dynamics] nonfinite``: "error" stops at a successor that is not finite, "unsafe" disables the pair.
    nonfinite: str = "error"

    # -- reading -----------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path) -> "Problem":
        """Read a problem file; a :class:`~symcontrol.core.errors.SpecificationError` starting with its name
        otherwise."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as error:
            raise SpecificationError(f"{path}: cannot be read ({error.strerror})") from None
        except UnicodeDecodeError as error:
            raise SpecificationError(f"{path}: is not UTF-8 text ({error.reason} at byte {error.start})") from None
        return cls.from_text(text, str(path), base=path.parent)

    @classmethod
    def from_text(cls, text: str, source: str = "problem.toml", *, base: Path | None = None) -> "Problem":
        """Read a problem from TOML text; ``source`` names it in messages (``base``, the folder of the
        file, is not read: a problem file refers to no other file)."""
        return cls(**read_problem(text, source, Path(source).stem))

    # -- solving -------------------------------------------------------------------------------
    def build(self, progress: Progress | None = None, *, avoid: bool = True, storage=None, executor=None,
              tubes: bool | None = None):
        """The symbolic model: growth-bound construction, SCOTS's profile when the file asks.

        ``avoid``: the cells the specification's obstacles make unsafe get no transitions and
        are never integrated (as SCOTS does); ``False`` builds every cell. ``storage``: where the
        post boxes live (see :mod:`symcontrol.abstraction.poststore`); ``executor``: who computes the chunks
        (see :mod:`symcontrol.abstraction.executors`).
        """
        skip = self.spec if avoid and self.spec.obstacles is not None else None
        if tubes is None:   # the specification's between_instants reads them
            tubes = bool(getattr(self.spec, "between_instants", False))
        try:
            return SymbolicModel.growth_bound(
                self.system, self.growth_bound, self.domain, eta=self.eta, inputs=self.inputs, tau=self.tau,
                profile=self.profile, measurement_error=self.measurement_error, periodic=self.periodic, avoid=skip,
                progress=progress, storage=storage, executor=executor, verified=self.verified, tubes=tubes,
                cell_enclosure=self.cell_enclosure, nonfinite=self.nonfinite)
        except NotVerifiedError as exc:
            reasons = "; ".join(exc.estimated)
            raise SpecificationError(
                f"{self.source}: [problem] verified = true, and these ingredients are estimates: {reasons}. "
                "Remove [growth_bound] profile = \"scots\" and [growth_bound] radius_substeps (the matrix exponential "
                "is proven), or use [growth_bound] kind = \"automatic\"; or set verified = false") from exc
        except SymcontrolError as exc:
            if exc.fix is None:
                raise
            # the advice in the file's keys, not in Python calls the file never makes
            raise _in_file_terms(exc, self.source) from exc

    def synthesize(self, model, progress: Progress | None = None):
        """The controller for the specification on ``model`` (with x0, the status says whether x0 wins)."""
        try:
            with warnings.catch_warnings():   # said once, when the file was read, in its keys
                warnings.simplefilter("ignore", RegionOutsideDomainWarning)
                return synthesize(model, self.spec, x0=self.x0, progress=progress)
        except SymcontrolError as exc:
            if exc.fix is None:
                raise
            raise _in_file_terms(exc, self.source) from exc


def _in_file_terms(error: SymcontrolError, source: str) -> SymcontrolError:
    """``error`` again, of its type, with the advice in the file's keys, not in Python calls the file never makes."""
    try:
        again = type(error)(f"{source}: {error.in_file_terms()}")
    except TypeError:   # a subclass with another signature
        return SpecificationError(f"{source}: {error.in_file_terms()}")
    again.__dict__.update({k: v for k, v in error.__dict__.items() if k != "fix"})   # .u, .estimated, ...
    again.fix = None
    return again


def load_problem(path: str | Path) -> Problem:
    """Read a problem file (:class:`Problem`); a :class:`~symcontrol.core.errors.SpecificationError`
    naming the file and the field otherwise."""
    return Problem.from_file(path)
