"""Problems as files: a TOML file describes a whole problem, ``symcontrol solve`` runs it.

A problem file names the states and inputs, gives ``f`` as expressions
(:mod:`symcontrol.expressions`: a whitelist over Python's ``ast``, never ``eval``),
the domain and its grid, the input grid, tau, the growth bound, labelled regions,
the specification, x0 and output options::

    [problem]
    name = "vehicle"

    [parameters]                     # constants the expressions may use
    a = 0.5

    [states]
    names = ["x", "y", "theta"]
    lower = [0, 0, "-pi"]            # numbers, or expressions of parameters
    upper = [10, 10, "pi"]
    eta = 0.2                        # one value, or one per state
    periodic = ["theta"]             # angles (optional)
    measurement_error = [0, 0, 0]    # optional

    [inputs]
    names = ["v", "delta"]
    lower = [-1, -1]
    upper = [1, 1]
    mu = 0.3                         # the input grid: its lattice points in the box

    [dynamics]
    f = ["v * cos(atan(a * tan(delta)) + theta) / cos(atan(a * tan(delta)))", "...", "..."]
    tau = 0.3
    translation_invariant = ["x", "y"]   # optional hint (f does not read them)

    [growth_bound]
    kind = "automatic"               # or "metzler" (L = [[...]], w = [...]), or "none" (exact f)
    profile = "scots"                # optional: SCOTS v0.2's cover, grid and RK4 (substeps = 10)

    [regions]                        # name -> box (dims by state name), union of boxes, or inequality
    W = { lower = [9, 0], upper = [9.5, 0.5], dims = ["x", "y"] }
    obstacles = { union = [ { lower = [1, 0], upper = [1.2, 9], dims = ["x", "y"] } ] }
    slow = { inequality = "v_h - 2" }   # g(x) <= 0

    [specification]
    kind = "reach-and-stay"          # safety, reach, reach-avoid, reach-and-stay, sequence, patrol, ltl
    target = "W"                     # a region name
    obstacles = "obstacles"          # optional
    # sequence / patrol: labels = ["A", "B"]; ltl: formula = "F (A & F B)" (co-safe) or "GF A & GF B"

    [simulation]
    x0 = [0.4, 0.4, 0]
    max_steps = 5000
    steps_after_arrival = 100

    [output]
    choose = "smooth"                # least-value, least-norm, smooth
    audit_pairs = 2000
    audit_runs = 10
    plot = ["x", "y"]                # the two states Figure 1 draws

Errors name the file, the field and, for expressions, the position. Unknown keys
are errors too (a misspelt key must not be silently ignored).

Examples
--------
>>> problem = Problem.from_text('''
... [states]
... names = ["x"]
... lower = [0]
... upper = [6]
... eta = 1.0
... [inputs]
... names = ["u"]
... lower = [-1]
... upper = [1]
... mu = 1.0
... [dynamics]
... f = ["u"]
... tau = 1.5
... [growth_bound]
... kind = "metzler"
... L = [["0"]]
... [regions]
... W = { lower = [2.5], upper = [5.5] }
... [specification]
... kind = "reach-and-stay"
... target = "W"
... [simulation]
... x0 = [0.2]
... ''', "line.toml")
>>> result = problem.synthesize(problem.build())
>>> result.status.value, result.n_winning
('realizable', 4)
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .errors import SpecificationError

__all__ = ["Problem", "load_problem", "solve"]

_SECTIONS = {
    "problem": {"name", "description", "source"},
    "parameters": None,
    "states": {"names", "lower", "upper", "eta", "periodic", "measurement_error"},
    "inputs": {"names", "lower", "upper", "mu"},
    "dynamics": {"f", "tau", "translation_invariant"},
    "growth_bound": {"kind", "L", "w", "profile", "substeps", "local"},
    "regions": None,
    "specification": {"kind", "target", "obstacles", "safe", "labels", "formula"},
    "simulation": {"x0", "max_steps", "steps_after_arrival"},
    "output": {"choose", "audit_pairs", "audit_runs", "plot", "figures"},
}
_REQUIRED = ("states", "inputs", "dynamics", "growth_bound", "specification")
_SPECS = ("safety", "reach", "reach-avoid", "reach-and-stay", "sequence", "patrol", "ltl")


class _Reader:
    """Typed access to the parsed TOML, with errors naming the file and the field."""

    def __init__(self, data: dict, source: str) -> None:
        self.data, self.source = data, source

    def fail(self, field_name: str, message: str):
        raise SpecificationError(f"{self.source}: {field_name}: {message}")

    def section(self, name: str, required: bool = False) -> dict:
        value = self.data.get(name)
        if value is None:
            if required:
                raise SpecificationError(f"{self.source}: the section [{name}] is missing")
            return {}
        if not isinstance(value, dict):
            raise SpecificationError(f"{self.source}: [{name}] must be a table, got {value!r}")
        return value

    def get(self, section: str, key: str, default: Any = ..., kind: type | tuple = object) -> Any:
        table = self.section(section)
        if key not in table:
            if default is ...:
                self.fail(f"[{section}] {key}", "is required")
            return default
        value = table[key]
        if not isinstance(value, kind) or (isinstance(value, bool) and kind in (int, float, (int, float))):
            names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
            self.fail(f"[{section}] {key}", f"must be a {names}, got {value!r}")
        return value


@dataclass
class Problem:
    """A problem read from a file: everything needed to build, solve, simulate and report."""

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
    max_steps: int = 5000
    steps_after_arrival: int | None = 100
    choose: str = "least-value"
    audit_pairs: int = 2000
    audit_runs: int = 10
    plot_dims: tuple[int, int] | None = None
    figures: bool = True
    description: str = ""
    citation: str = ""

    # -- reading -----------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path) -> "Problem":
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as error:
            raise SpecificationError(f"{path}: cannot be read ({error.strerror})") from None
        return cls.from_text(text, str(path), base=path.parent)

    @classmethod
    def from_text(cls, text: str, source: str = "problem.toml", *, base: Path | None = None) -> "Problem":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as error:
            raise SpecificationError(f"{source}: not valid TOML: {error}") from None
        return _parse(_Reader(data, source))

    # -- solving -------------------------------------------------------------------------------
    def build(self, progress: Callable | None = None):
        """The symbolic model (growth-bound construction; SCOTS's profile when the file asks)."""
        from .abstraction import SymbolicModel

        return SymbolicModel.growth_bound(self.system, self.growth_bound, self.domain, self.eta, self.inputs,
                                          self.tau, profile=self.profile, measurement_error=self.measurement_error,
                                          periodic=self.periodic, progress=progress)

    def synthesize(self, model, progress: Callable | None = None):
        from .synthesis import synthesize

        return synthesize(model, self.spec, x0=self.x0, progress=progress)


def load_problem(path: str | Path) -> Problem:
    """Read a problem file (:class:`Problem`); a :class:`~symcontrol.errors.SpecificationError`
    naming the file and the field otherwise."""
    return Problem.from_file(path)


def _parse(r: _Reader) -> Problem:
    from .expressions import CONSTANTS, dynamics_function, matrix_function, parse_expression
    from .sets import Box, lattice_points
    from .system import ControlSystem

    for name, value in r.data.items():
        if name not in _SECTIONS:
            raise SpecificationError(f"{r.source}: unknown section [{name}] (known: {', '.join(_SECTIONS)})")
        allowed = _SECTIONS[name]
        if allowed is not None and isinstance(value, dict):
            for key in value:
                if key not in allowed:
                    r.fail(f"[{name}] {key}", f"is not a key of [{name}] (known: {', '.join(sorted(allowed))})")
    for name in _REQUIRED:
        r.section(name, required=True)

    parameters = {}
    for key, value in r.section("parameters").items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            r.fail(f"[parameters] {key}", f"must be a number, got {value!r}")
        parameters[key] = float(value)

    def number(section: str, key: str, value, index: int | None = None) -> float:
        where = f"[{section}] {key}" + ("" if index is None else f"[{index}]")
        if isinstance(value, bool):
            r.fail(where, f"must be a number or an expression, got {value!r}")
        if isinstance(value, (int, float)):
            return float(value)
        if isinstance(value, str):
            expression = parse_expression(value, names=list(parameters), what=f"{r.source}: {where}")
            return float(expression.evaluate(parameters))
        r.fail(where, f"must be a number or an expression, got {value!r}")

    def numbers(section: str, key: str, length: int | None = None, default: Any = ...) -> list[float] | None:
        value = r.get(section, key, default)
        if value is None or value is default and default is not ...:
            return value
        if not isinstance(value, list):
            value = [value] if length is None else [value] * length
        if length is not None and len(value) != length:
            r.fail(f"[{section}] {key}", f"needs {length} values, got {len(value)}")
        return [number(section, key, v, i) for i, v in enumerate(value)]

    def names(section: str) -> list[str]:
        value = r.get(section, "names", kind=list)
        if not value or not all(isinstance(v, str) for v in value):
            r.fail(f"[{section}] names", f"must be a non-empty list of names, got {value!r}")
        if len(set(value)) != len(value):
            r.fail(f"[{section}] names", f"must be distinct, got {value!r}")
        return value

    state_names, input_names = names("states"), names("inputs")
    n, m = len(state_names), len(input_names)
    for name in state_names + input_names:
        if name in parameters or name in CONSTANTS:
            r.fail("[states] names" if name in state_names else "[inputs] names",
                   f"{name!r} is also a parameter or a constant")

    def state_indices(section: str, key: str, values) -> list[int]:
        if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
            r.fail(f"[{section}] {key}", f"must be a list of state names, got {values!r}")
        for v in values:
            if v not in state_names:
                r.fail(f"[{section}] {key}", f"{v!r} is not a state (states: {state_names})")
        return [state_names.index(v) for v in values]

    lower, upper = numbers("states", "lower", n), numbers("states", "upper", n)
    eta = numbers("states", "eta", n)
    periodic = state_indices("states", "periodic", r.get("states", "periodic", []))
    error = numbers("states", "measurement_error", n, None)
    domain = Box(lower, upper)
    input_lower, input_upper = numbers("inputs", "lower", m), numbers("inputs", "upper", m)
    mu = numbers("inputs", "mu", m)
    input_box = Box(input_lower, input_upper)
    inputs = lattice_points(input_box, mu)

    f_text = r.get("dynamics", "f", kind=list)
    if len(f_text) != n or not all(isinstance(v, str) for v in f_text):
        r.fail("[dynamics] f", f"must be a list of {n} expressions (one per state), got {f_text!r}")
    f = dynamics_function(f_text, state_names, input_names, parameters, f"{r.source}: [dynamics] f")
    tau = number("dynamics", "tau", r.get("dynamics", "tau"))
    invariant = state_indices("dynamics", "translation_invariant", r.get("dynamics", "translation_invariant", []))
    name = r.get("problem", "name", "problem", kind=str)
    system = ControlSystem(f, n, m, input_set=input_box, translation_invariant=invariant, name=name)

    growth, profile = _growth(r, system, domain, state_names, input_names, parameters, matrix_function, number)
    regions = _regions(r, state_names, parameters, number)
    spec = _specification(r, regions)
    x0 = numbers("simulation", "x0", n, None)
    dims = r.get("output", "plot", None)
    plot_dims = None
    if dims is not None:
        indices = state_indices("output", "plot", dims)
        if len(indices) != 2 or indices[0] == indices[1]:
            r.fail("[output] plot", f"must name two distinct states, got {dims!r}")
        plot_dims = (indices[0], indices[1])
    elif n >= 2:
        plot_dims = (0, 1)
    choose = r.get("output", "choose", "least-value", kind=str)
    if choose not in ("least-value", "least-norm", "smooth"):
        r.fail("[output] choose", f"must be least-value, least-norm or smooth, got {choose!r}")

    def integer(section: str, key: str, default: int | None) -> int | None:
        value = r.get(section, key, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            r.fail(f"[{section}] {key}", f"must be an integer >= 0, got {value!r}")
        return value

    return Problem(
        source=r.source, name=name, state_names=state_names, input_names=input_names, parameters=parameters,
        system=system, domain=domain, eta=eta, periodic=periodic, inputs=inputs, tau=tau, growth_bound=growth,
        profile=profile, measurement_error=error, regions=regions, spec=spec,
        x0=None if x0 is None else np.asarray(x0), max_steps=integer("simulation", "max_steps", 5000),
        steps_after_arrival=integer("simulation", "steps_after_arrival", 100), choose=choose,
        audit_pairs=integer("output", "audit_pairs", 2000), audit_runs=integer("output", "audit_runs", 10),
        plot_dims=plot_dims, figures=bool(r.get("output", "figures", True, kind=bool)),
        description=r.get("problem", "description", "", kind=str), citation=r.get("problem", "source", "", kind=str),
    )


def _growth(r: _Reader, system, domain, state_names, input_names, parameters, matrix_function, number):
    from .construction import ScotsProfile
    from .growth import GrowthBound

    kind = r.get("growth_bound", "kind", kind=str)
    profile = None
    if "profile" in r.section("growth_bound"):
        if r.get("growth_bound", "profile", kind=str) != "scots":
            r.fail("[growth_bound] profile", "must be \"scots\" (SCOTS v0.2's cover, grid and RK4) when given")
        substeps = r.get("growth_bound", "substeps", 10, kind=int)
        profile = ScotsProfile(substeps=substeps)
    n = len(state_names)
    if kind == "automatic":
        return GrowthBound.automatic(system, domain, local=bool(r.get("growth_bound", "local", False, kind=bool))), \
            profile
    if kind == "metzler":
        rows = r.get("growth_bound", "L", kind=list)
        if len(rows) != n or not all(isinstance(row, list) and len(row) == n for row in rows):
            r.fail("[growth_bound] L", f"must be {n} rows of {n} entries (numbers or expressions of the inputs)")
        L = matrix_function(rows, input_names, parameters, f"{r.source}: [growth_bound] L", state_names=state_names)
        w = r.get("growth_bound", "w", None, kind=list)
        if w is not None:
            if len(w) != n:
                r.fail("[growth_bound] w", f"needs {n} values, got {len(w)}")
            w = np.array([number("growth_bound", "w", v, i) for i, v in enumerate(w)])
        return GrowthBound.metzler(L, w), profile
    r.fail("[growth_bound] kind", f"must be \"automatic\" or \"metzler\", got {kind!r}")


def _regions(r: _Reader, state_names, parameters, number) -> dict[str, Any]:
    from .regions import Inequality
    from .sets import Box, BoxUnion

    def box(where: str, table) -> Box:
        if not isinstance(table, dict) or set(table) - {"lower", "upper", "dims"} or not {"lower", "upper"} <= set(table):
            r.fail(where, f"a box is {{ lower = [...], upper = [...], dims = [state names] }}, got {table!r}")
        dims = table.get("dims")
        if dims is not None:
            if not isinstance(dims, list) or any(d not in state_names for d in dims):
                r.fail(f"{where} dims", f"must be a list of state names (states: {state_names}), got {dims!r}")
            dims = [state_names.index(d) for d in dims]
        size = len(state_names) if dims is None else len(dims)
        bounds = []
        for key in ("lower", "upper"):
            values = table[key]
            if not isinstance(values, list) or len(values) != size:
                r.fail(f"{where} {key}", f"needs {size} values, got {values!r}")
            bounds.append([number("regions", where.split()[-1], v, i) for i, v in enumerate(values)])
        return Box(bounds[0], bounds[1], dims=dims)

    regions = {}
    for name, table in r.section("regions").items():
        where = f"[regions] {name}"
        if isinstance(table, dict) and "union" in table:
            if set(table) != {"union"} or not isinstance(table["union"], list) or not table["union"]:
                r.fail(where, "a union is { union = [ box, box, ... ] }")
            regions[name] = BoxUnion([box(f"{where} union[{i}]", b) for i, b in enumerate(table["union"])])
        elif isinstance(table, dict) and "inequality" in table:
            if set(table) != {"inequality"} or not isinstance(table["inequality"], str):
                r.fail(where, "an inequality region is { inequality = \"g(x)\" } (the set g(x) <= 0)")
            regions[name] = Inequality.from_expression(table["inequality"], state_names, parameters,
                                                       what=f"{r.source}: {where}")
        else:
            regions[name] = box(where, table)
    return regions


def _specification(r: _Reader, regions: dict[str, Any]):
    from .automata import patrol, sequence
    from .ltl import ltl_buchi_automaton, ltlf_automaton
    from .missions import Mission
    from .spec import Reach, ReachAndStay, ReachAvoid, Safety

    kind = r.get("specification", "kind", kind=str)
    if kind not in _SPECS:
        r.fail("[specification] kind", f"must be one of {', '.join(_SPECS)}, got {kind!r}")

    def region(key: str, required: bool):
        name = r.get("specification", key, ... if required else None)
        if name is None:
            return None
        if not isinstance(name, str) or name not in regions:
            r.fail(f"[specification] {key}", f"must name a region of [regions] ({', '.join(regions) or 'none'}), "
                                             f"got {name!r}")
        return regions[name]

    obstacles, safe = region("obstacles", False), region("safe", False)
    if kind == "safety":
        return Safety(safe=safe, obstacles=obstacles)
    if kind == "reach":
        return Reach(region("target", True), safe=safe)
    if kind in ("reach-avoid", "reach-and-stay"):
        cls = ReachAvoid if kind == "reach-avoid" else ReachAndStay
        return cls(region("target", True), safe=safe, obstacles=obstacles)
    if kind in ("sequence", "patrol"):
        labels = r.get("specification", "labels", kind=list)
        if not labels or not all(isinstance(v, str) and v in regions for v in labels):
            r.fail("[specification] labels", f"must be a list of region names of [regions], got {labels!r}")
        automaton = (sequence if kind == "sequence" else patrol)(*labels)
        return Mission(automaton, {k: regions[k] for k in labels}, obstacles=obstacles, safe=safe)
    formula = r.get("specification", "formula", kind=str)
    try:
        automaton = ltlf_automaton(formula)
    except SpecificationError:
        automaton = ltl_buchi_automaton(formula)
    missing = [k for k in automaton.labels if k not in regions]
    if missing:
        r.fail("[specification] formula", f"reads labels {missing} that [regions] does not define")
    return Mission(automaton, {k: regions[k] for k in automaton.labels}, obstacles=obstacles, safe=safe)


# -- solving a problem, with files ------------------------------------------------------------------

@dataclass
class Solution:
    problem: Problem
    model: Any
    result: Any
    trajectory: Any
    summary: dict
    files: list[Path] = field(default_factory=list)


def solve(problem: Problem, out_dir: str | Path | None = None, *, progress: Callable | None = None) -> Solution:
    """Build, synthesize, simulate from x0 (when given and winning), audit, and write
    ``summary.json``, ``trajectory.csv``, ``controller.scz`` and the figures into ``out_dir``."""
    from .auditing import audit
    from .missions import MissionResult, _point_labels
    from .resources import Stopwatch, peak_memory_mb
    from .simulation import simulate

    watch = Stopwatch()
    with watch("abstraction"):
        model = problem.build(progress)
    with watch("synthesis"):
        result = problem.synthesize(model, progress)
    trajectory = None
    target = getattr(problem.spec, "target_set", None)
    if problem.x0 is not None and result.realizable:
        after = problem.steps_after_arrival if problem.spec.kind == "reach-and-stay" else None
        trajectory = simulate(problem.system, result.concrete_controller(choose=problem.choose), problem.x0,
                              max_steps=problem.max_steps, target=target, steps_after_arrival=after)
    summary: dict[str, Any] = {
        "problem": problem.name, "source": problem.source, "spec": problem.spec.kind,
        **model.summary(), "abstraction_seconds": watch.seconds["abstraction"],
        "synthesis_seconds": watch.seconds["synthesis"], "status": result.status.value, "message": result.message,
        "n_winning": result.n_winning, "x0": None if problem.x0 is None else problem.x0.tolist(),
        "x0_winning": bool(problem.x0 is not None and result.realizable), "input_choice": problem.choose,
    }
    if isinstance(result, MissionResult):
        summary["automaton_states"] = list(result.automaton.states)
        summary["n_winning_per_automaton_state"] = dict(result.statistics["n_winning_per_automaton_state"])
    if trajectory is not None:
        summary.update({"closed_loop_status": trajectory.status, "steps_simulated": trajectory.n_steps,
                        "arrival_step": trajectory.arrival_index})
        obstacles = problem.spec.obstacles
        summary["collision_free"] = None if obstacles is None else not trajectory.collides(obstacles)
        if isinstance(result, MissionResult):
            summary["visit_steps"] = {name: np.flatnonzero(_point_labels(region, trajectory.states,
                                                                         trajectory.period)).tolist()[:50]
                                      for name, region in problem.spec.labels.items()}
    if problem.audit_pairs or problem.audit_runs:
        with watch("audit"):
            report = audit(result, problem.system, n_pairs=problem.audit_pairs, n_runs=problem.audit_runs,
                           max_steps=problem.max_steps)
        summary["audit"] = {**report.summary(), "seconds": round(watch.seconds["audit"], 3)}
    files: list[Path] = []
    if out_dir is not None:
        files = _write(Path(out_dir), problem, model, result, trajectory, summary)
    summary["peak_memory_mb"] = peak_memory_mb()
    if out_dir is not None:
        (Path(out_dir) / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    return Solution(problem, model, result, trajectory, summary, files)


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON")


def _write(out: Path, problem: Problem, model, result, trajectory, summary) -> list[Path]:
    from .missions import MissionResult

    out.mkdir(parents=True, exist_ok=True)
    files = [out / "summary.json"]
    controller = result.concrete_controller(choose=problem.choose)
    files.append(controller.save(out / "controller.scz"))
    if trajectory is not None:
        files.append(out / "trajectory.csv")
        trajectory.write_csv(files[-1], problem.state_names, problem.input_names)
    if problem.figures and problem.plot_dims is not None and trajectory is not None:
        from .plotting import plot_inputs, plot_workspace, save_figure

        dims = problem.plot_dims
        lo, hi = problem.domain.bounds_in(len(problem.state_names))
        limits = ((lo[dims[0]], hi[dims[0]]), (lo[dims[1]], hi[dims[1]]))
        labels = dict(problem.spec.labels) if isinstance(result, MissionResult) else None
        target = getattr(problem.spec, "target_set", None)
        fig = plot_workspace(trajectory, obstacles=problem.spec.obstacles, target=target, labels=labels,
                             automaton_states=list(result.automaton.states) if isinstance(result, MissionResult)
                             else None, limits=limits, dims=dims,
                             title=f"{problem.name}: closed loop from x0 ({problem.spec.kind})")
        ax = fig.axes[0]
        ax.set_xlabel(problem.state_names[dims[0]])
        ax.set_ylabel(problem.state_names[dims[1]])
        if not math.isclose(limits[0][1] - limits[0][0], limits[1][1] - limits[1][0], rel_tol=0.5):
            ax.set_aspect("auto")
        files += save_figure(fig, out / "figure1_states")
        files += save_figure(plot_inputs(trajectory, problem.input_names, title=f"{problem.name}: inputs"),
                             out / "figure2_inputs")
    summary["files"] = [p.name for p in files]
    return files
