"""Problems as files: a TOML file describes a whole problem, ``symcontrol solve`` runs it.

A problem file names the states and inputs, gives ``f`` as expressions
(:mod:`symcontrol.lang.expressions`: a whitelist over Python's ``ast``, never ``eval``),
the domain and its grid, the input grid, tau, the growth bound, labelled regions,
the specification, x0 and output options::

    [problem]
    name = "vehicle"
    source = "Zamani et al., IEEE TAC 2012, Section 5"   # where the model comes from (optional)

    [parameters]                     # constants the expressions may use: numbers, or expressions
    a = 0.5                          # of the parameters above them
    deg = "pi / 180"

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
    mu = 0.3                         # the input grid: its lattice points k mu in the box

    [dynamics]
    f = ["v * cos(atan(a * tan(delta)) + theta) / cos(atan(a * tan(delta)))", "...", "..."]
    tau = 0.3
    translation_invariant = ["x", "y"]   # optional hint (f does not read them)
    flow = ["x + ...", "...", "..."]     # optional closed-form solution xi(t) of f for constant inputs:
                                         # expressions of the states at t = 0, the inputs and t; taken as
                                         # exact (checked against f), else f is integrated by RK4

    [growth_bound]
    kind = "metzler"                 # or "automatic" (from f by interval arithmetic; local = true per cell)
    L = [[0, 0, "abs(v)"], [0, 0, "abs(v)"], [0, 0, 0]]  # metzler: L(u), in the inputs and parameters
    w = [0, 0, 0]                    # metzler: disturbance bound (optional)
    radius_substeps = 1              # metzler: r' = L r + w by RK4 with this many steps (SCOTS's
                                     # radius_post) instead of the matrix exponential's upper bound
    profile = "scots"                # optional: SCOTS v0.2's cover, grid and RK4 of f ...
    substeps = 10                    # ... with this many steps (default 10; also radius_substeps' default)

    [regions]                        # name -> a region:
    W = { lower = [9, 0], upper = [9.5, 0.5], dims = ["x", "y"] }     # a box (dims by state name)
    obstacles = { union = [ { lower = [1, 0], upper = [1.2, 9], dims = ["x", "y"] } ] }
    slow = { inequality = "v_h - 2" }                                 # the set g(x) <= 0
    landing = { intersection = ["W", { inequality = "x - 9.2" }] }    # regions, or names of regions

    [specification]
    kind = "reach-and-stay"          # safety, reach, reach-avoid, reach-and-stay, sequence, patrol, ltl
    target = "W"                     # a region name (reach, reach-avoid: any region; else boxes)
    obstacles = "obstacles"          # optional, boxes
    safe = "..."                     # optional, boxes
    # sequence / patrol: labels = ["A", "B"]; ltl: formula = "F (A & F B)" (co-safe) or "GF A & GF B"

    [simulation]
    x0 = [0.4, 0.4, 0]
    max_steps = 5000
    steps_after_arrival = 100        # reach-and-stay

    [output]
    choose = "smooth"                # least-value, least-norm, smooth
    audit_pairs = 2000
    audit_runs = 10
    plot = ["x", "y"]                # the two states Figure 1 draws
    figures = true

A region may also be a table of its own (``[regions.touchdown]`` with
``intersection = [...]`` on the lines below). Errors name the file, the field and,
for expressions, the position; the errors of the library calls made for a field
(an empty box, a matrix that is not Metzler, a flow that does not solve ``f``) are
reported at that field. Unknown keys are errors too (a misspelt key must not be
silently ignored), and so are keys of another kind of growth bound or
specification. A reach or reach-avoid target that is not a box or a union of boxes
(an inequality or an intersection) is solved as the mission "visit the target"
(:class:`~symcontrol.specs.missions.Mission`), which reads such regions cell by cell. An
``ltl`` formula is read on finite words when it is syntactically co-safe
(``F (A & F B)``: met once a prefix is), else as a recurrence formula on infinite
words (``G F A & G F B``, a Büchi automaton). The matrix exponential is a rigorous
upper bound, an ulp above ``r0`` even where ``L(u) = 0``: a stationary input then
no longer keeps a cell to itself. For a nilpotent ``L`` (the vehicle's, the double
integrator's) one RK4 step, ``radius_substeps = 1``, is exact in exact arithmetic.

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
>>> Problem.from_text('[states]\\nnames = ["x"]\\n[dynamic]\\n', "bad.toml")
Traceback (most recent call last):
...
symcontrol.core.errors.SpecificationError: bad.toml: unknown section [dynamic] (known: problem, parameters, states, inputs, dynamics, growth_bound, regions, specification, simulation, output)
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from symcontrol.core.errors import SpecificationError, SymcontrolError

__all__ = ["Problem", "Solution", "load_problem", "solve"]

_SECTIONS = {
    "problem": {"name", "description", "source"},
    "parameters": None,
    "states": {"names", "lower", "upper", "eta", "periodic", "measurement_error"},
    "inputs": {"names", "lower", "upper", "mu"},
    "dynamics": {"f", "tau", "translation_invariant", "flow"},
    "growth_bound": {"kind", "L", "w", "radius_substeps", "profile", "substeps", "local"},
    "regions": None,
    "specification": {"kind", "target", "obstacles", "safe", "labels", "formula"},
    "simulation": {"x0", "max_steps", "steps_after_arrival"},
    "output": {"choose", "audit_pairs", "audit_runs", "plot", "figures"},
}
_REQUIRED = ("states", "inputs", "dynamics", "growth_bound", "specification")
_GROWTH_KEYS = {"automatic": {"local"}, "metzler": {"L", "w", "radius_substeps"}}
_SPEC_KEYS = {"safety": {"safe", "obstacles"}, "reach": {"target", "safe"},
              "reach-avoid": {"target", "safe", "obstacles"}, "reach-and-stay": {"target", "safe", "obstacles"},
              "sequence": {"labels", "safe", "obstacles"}, "patrol": {"labels", "safe", "obstacles"},
              "ltl": {"formula", "safe", "obstacles"}}
#: The name of time in closed-form flows.
TIME = "t"


class _Reader:
    """Typed access to the parsed TOML, with errors naming the file and the field."""

    def __init__(self, data: dict, source: str) -> None:
        self.data, self.source = data, source

    def fail(self, where: str, message: str):
        raise SpecificationError(f"{self.source}: {where}: {message}")

    @contextmanager
    def about(self, where: str):
        """Errors of the library calls made for ``where`` become errors of the file, at ``where``."""
        try:
            yield
        except SymcontrolError as error:
            if isinstance(error, SpecificationError) and str(error).startswith(f"{self.source}: "):
                raise
            raise SpecificationError(f"{self.source}: {where}: {error}") from None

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
        if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool and kind is not object):
            names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
            self.fail(f"[{section}] {key}", f"must be a {_TOML_NAMES.get(names, names)}, got {value!r}")
        return value


_TOML_NAMES = {"str": "string", "list": "list", "bool": "boolean (true or false)", "int": "integer",
               "dict": "table"}


@dataclass
class Problem:
    """A problem read from a file: everything needed to build, solve, simulate and report.

    ``kind`` is the specification as the file names it; ``spec`` the object solved
    (a :class:`~symcontrol.specs.missions.Mission` for a reach target that is not made of boxes).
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
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as error:
            raise SpecificationError(f"{source}: not valid TOML: {error}") from None
        return _parse(_Reader(data, source), Path(source).stem)

    # -- solving -------------------------------------------------------------------------------
    def build(self, progress: Callable | None = None, *, avoid: bool = True, storage=None, executor=None):
        """The symbolic model: growth-bound construction, SCOTS's profile when the file asks.

        ``avoid``: the cells the specification's obstacles make unsafe get no transitions and
        are never integrated (as SCOTS does); ``False`` builds every cell. ``storage``: where the
        post boxes live (see :mod:`symcontrol.abstraction.poststore`); ``executor``: who computes the chunks
        (see :mod:`symcontrol.scale.dask`).
        """
        from symcontrol.abstraction.model import SymbolicModel

        skip = self.spec if avoid and self.spec.obstacles is not None else None
        return SymbolicModel.growth_bound(self.system, self.growth_bound, self.domain, self.eta, self.inputs,
                                          self.tau, profile=self.profile, measurement_error=self.measurement_error,
                                          periodic=self.periodic, avoid=skip, progress=progress, storage=storage,
                                          executor=executor)

    def synthesize(self, model, progress: Callable | None = None):
        """The controller for the specification on ``model`` (with x0, the status says whether x0 wins)."""
        from symcontrol.synthesis.solve import synthesize

        return synthesize(model, self.spec, x0=self.x0, progress=progress)


def load_problem(path: str | Path) -> Problem:
    """Read a problem file (:class:`Problem`); a :class:`~symcontrol.core.errors.SpecificationError`
    naming the file and the field otherwise."""
    return Problem.from_file(path)


def _parse(r: _Reader, default_name: str) -> Problem:
    from symcontrol.lang.expressions import CONSTANTS, dynamics_function, parse_expression
    from symcontrol.space.grid import Grid
    from symcontrol.space.sets import Box, lattice_points
    from symcontrol.dynamics.system import ControlSystem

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

    parameters: dict[str, float] = {}

    def number(where: str, value) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            r.fail(where, f"must be a number or an expression, got {value!r}")
        if isinstance(value, str):
            expression = parse_expression(value, names={k: "parameter" for k in parameters},
                                          what=f"{r.source}: {where}")
            with r.about(where):
                value = expression.evaluate(parameters)
        if not math.isfinite(float(value)):
            r.fail(where, f"must be finite, got {value!r}")
        return float(value)

    for key, value in r.section("parameters").items():
        parameters[key] = number(f"[parameters] {key}", value)

    def numbers(section: str, key: str, length: int, default: Any = ...) -> list[float] | None:
        value = r.get(section, key, default)
        if value is None:
            return None
        if not isinstance(value, list):
            value = [value] * length
        if len(value) != length:
            r.fail(f"[{section}] {key}", f"needs {length} values (one per name), got {len(value)}")
        return [number(f"[{section}] {key}[{i}]", v) for i, v in enumerate(value)]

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
        where = "[states] names" if name in state_names else "[inputs] names"
        if name in state_names and name in input_names:
            r.fail(where, f"{name!r} names a state and an input")
        if name in parameters or name in CONSTANTS:
            r.fail(where, f"{name!r} is also the name of a parameter or a constant")

    def state_indices(where: str, values) -> list[int]:
        if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
            r.fail(where, f"must be a list of state names, got {values!r}")
        for v in values:
            if v not in state_names:
                r.fail(where, f"{v!r} is not a state (states: {', '.join(state_names)})")
        if len(set(values)) != len(values):
            r.fail(where, f"names a state twice: {values!r}")
        return [state_names.index(v) for v in values]

    lower, upper = numbers("states", "lower", n), numbers("states", "upper", n)
    eta = numbers("states", "eta", n)
    periodic = state_indices("[states] periodic", r.get("states", "periodic", []))
    error = numbers("states", "measurement_error", n, None)
    with r.about("[states] lower, upper"):
        domain = Box(lower, upper)
    input_lower, input_upper = numbers("inputs", "lower", m), numbers("inputs", "upper", m)
    mu = numbers("inputs", "mu", m)
    with r.about("[inputs] lower, upper"):
        input_box = Box(input_lower, input_upper)
    with r.about("[inputs] mu"):
        inputs = lattice_points(input_box, mu)

    def expressions(key: str, what: str) -> list[str]:
        texts = r.get("dynamics", key, kind=list)
        if len(texts) != n or not all(isinstance(v, str) for v in texts):
            r.fail(f"[dynamics] {key}", f"must be a list of {n} expressions ({what}, one per state: "
                                        f"{', '.join(state_names)}), got {texts!r}")
        return texts

    f_text = expressions("f", "x' = f(x, u)")
    f = _distinct(dynamics_function(f_text, state_names, input_names, parameters, f"{r.source}: [dynamics] f"),
                  "f", f_text, state_names, input_names, parameters)
    tau = number("[dynamics] tau", r.get("dynamics", "tau"))
    invariant = state_indices("[dynamics] translation_invariant", r.get("dynamics", "translation_invariant", []))
    flow = None
    if "flow" in r.section("dynamics"):
        flow = _flow(r, expressions("flow", "the state at time t"), state_names, input_names, parameters)
    name = r.get("problem", "name", default_name, kind=str)
    with r.about("[dynamics]"):
        system = ControlSystem(f, n, m, input_set=input_box, translation_invariant=invariant, name=name, flow=flow)

    growth, profile = _growth(r, system, domain, state_names, input_names, parameters, number, inputs, tau)
    with r.about("[states]"):   # the grid the model will use: eta, the domain and the periodic extents
        Grid(domain, eta, scots_rounding=profile is not None, periodic=periodic)
    regions = _regions(r, state_names, input_names, parameters, number)
    kind, spec = _specification(r, regions)
    x0 = numbers("simulation", "x0", n, None)
    dims = r.get("output", "plot", None)
    plot_dims = None
    if dims is not None:
        indices = state_indices("[output] plot", dims)
        if len(indices) != 2:
            r.fail("[output] plot", f"must name two distinct states, got {dims!r}")
        plot_dims = (indices[0], indices[1])
    elif n >= 2:
        plot_dims = (0, 1)
    choose = r.get("output", "choose", "least-value", kind=str)
    if choose not in ("least-value", "least-norm", "smooth"):
        r.fail("[output] choose", f"must be least-value, least-norm or smooth, got {choose!r}")

    def integer(section: str, key: str, default: int, least: int = 0) -> int:
        value = r.get(section, key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            r.fail(f"[{section}] {key}", f"must be an integer >= {least}, got {value!r}")
        return value

    return Problem(
        source=r.source, name=name, state_names=state_names, input_names=input_names, parameters=parameters,
        system=system, domain=domain, eta=eta, periodic=periodic, inputs=inputs, tau=tau, growth_bound=growth,
        profile=profile, measurement_error=error, regions=regions, spec=spec, kind=kind,
        x0=None if x0 is None else np.asarray(x0), max_steps=integer("simulation", "max_steps", 5000, 1),
        steps_after_arrival=integer("simulation", "steps_after_arrival", 100), choose=choose,
        audit_pairs=integer("output", "audit_pairs", 2000), audit_runs=integer("output", "audit_runs", 10),
        plot_dims=plot_dims, figures=r.get("output", "figures", True, kind=bool),
        description=r.get("problem", "description", "", kind=str), citation=r.get("problem", "source", "", kind=str),
    )


def _distinct(function: Callable, kind: str, *identity) -> Callable:
    """``function`` (made by :func:`~symcontrol.lang.expressions.dynamics_function`) named after what it computes.

    numba names compiled functions by module, qualified name and a counter that restarts in every
    process, and its disk cache keeps those names: two text functions compiled (and cached) by two
    processes share a name, and a process loading both links the second to the first one's code.
    A name derived from the expressions keeps different functions apart.
    """
    digest = hashlib.sha256(repr((kind, *identity)).encode()).hexdigest()[:20]
    function.__name__ = function.__qualname__ = f"{kind}_{digest}"
    function.__module__ = __name__
    return function


def _flow(r: _Reader, texts: list[str], state_names, input_names, parameters) -> Callable:
    """The closed-form flow ``phi(x, u, t)`` over arrays, from expressions in the states, inputs and ``t``
    (compiled once, like ``f``)."""
    from symcontrol.lang.expressions import dynamics_function
    from symcontrol.dynamics.system import _CompiledBatch

    if TIME in state_names or TIME in input_names or TIME in parameters:
        r.fail("[dynamics] flow", f"the flow's time is named {TIME!r}, which is also a state, input or parameter "
                                  "name: rename that one")
    post = _distinct(dynamics_function(texts, state_names, [*input_names, TIME], parameters,
                                       f"{r.source}: [dynamics] flow"), "flow", texts, state_names, input_names,
                     parameters)
    batch = _CompiledBatch(post, len(state_names), len(input_names) + 1)

    def flow(x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        u = np.atleast_2d(np.asarray(u, dtype=float))
        return batch(x, np.column_stack([u, np.full(u.shape[0], float(t))]))

    return flow


def _growth(r: _Reader, system, domain, state_names, input_names, parameters, number, inputs, tau):
    from symcontrol.abstraction.constructions import ScotsProfile
    from symcontrol.lang.expressions import matrix_function
    from symcontrol.dynamics.growth import GrowthBound

    kind = r.get("growth_bound", "kind", kind=str)
    if kind not in _GROWTH_KEYS:
        r.fail("[growth_bound] kind", f"must be \"automatic\" or \"metzler\", got {kind!r}")
    table = r.section("growth_bound")
    for key in set(table) & (set().union(*_GROWTH_KEYS.values()) - _GROWTH_KEYS[kind]):
        r.fail(f"[growth_bound] {key}", f"is not a key of kind = {kind!r} (its keys: "
                                        f"{', '.join(sorted(_GROWTH_KEYS[kind]))})")
    profile = None
    if "profile" in table:
        if r.get("growth_bound", "profile", kind=str) != "scots":
            r.fail("[growth_bound] profile", "must be \"scots\" (SCOTS v0.2's cover, grid and RK4) when given")
        substeps = r.get("growth_bound", "substeps", 10, kind=int)
        if substeps < 1:
            r.fail("[growth_bound] substeps", f"must be an integer >= 1, got {substeps}")
        profile = ScotsProfile(substeps=substeps)
    elif "substeps" in table:
        r.fail("[growth_bound] substeps", "are the RK4 steps of SCOTS's profile: give profile = \"scots\" too "
                                          "(radius_substeps integrates a Metzler bound by RK4)")
    n = len(state_names)
    if kind == "automatic":
        with r.about("[growth_bound]"):
            return GrowthBound.automatic(system, domain, local=r.get("growth_bound", "local", False, kind=bool)), \
                profile
    rows = r.get("growth_bound", "L", kind=list)
    if len(rows) != n or not all(isinstance(row, list) and len(row) == n for row in rows):
        r.fail("[growth_bound] L", f"must be {n} rows of {n} entries (numbers or expressions of the inputs)")
    L = matrix_function(rows, input_names, parameters, f"{r.source}: [growth_bound] L", state_names=state_names)
    w = r.get("growth_bound", "w", None, kind=list)
    if w is not None:
        if len(w) != n:
            r.fail("[growth_bound] w", f"needs {n} values, got {len(w)}")
        w = np.array([number(f"[growth_bound] w[{i}]", v) for i, v in enumerate(w)])
        if np.any(w < 0):
            r.fail("[growth_bound] w", f"must be >= 0 (a bound on |disturbance|), got {w.tolist()}")
    default = None if profile is None else profile.substeps   # SCOTS's examples integrate r by RK4 too
    substeps = r.get("growth_bound", "radius_substeps", default)
    if substeps is not None and (isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1):
        r.fail("[growth_bound] radius_substeps", f"must be an integer >= 1, got {substeps!r}")
    with r.about("[growth_bound] L"):
        bound = GrowthBound.metzler(L, w, substeps=substeps)
        bound(np.zeros(n), inputs, tau)   # L(u) Metzler and finite at every input, before anything is built
    return bound, profile


def _is_boxes(region) -> bool:
    from symcontrol.space.sets import Box, BoxUnion

    return isinstance(region, (Box, BoxUnion))


def _regions(r: _Reader, state_names, input_names, parameters, number) -> dict[str, Any]:
    from symcontrol.lang.expressions import parse_expression
    from symcontrol.space.regions import Inequality, Intersection
    from symcontrol.space.sets import Box, BoxUnion

    forms = ("a region is a box { lower = [...], upper = [...], dims = [state names] }, "
             "{ union = [box, ...] }, { inequality = \"g(x)\" } (the set g(x) <= 0), "
             "{ intersection = [region, ...] } or the name of another region")

    def box(where: str, table) -> Box:
        if not isinstance(table, dict) or not {"lower", "upper"} <= set(table) <= {"lower", "upper", "dims"}:
            r.fail(where, f"{forms}; got {table!r}")
        dims = table.get("dims")
        if dims is not None:
            if not isinstance(dims, list) or not dims or any(not isinstance(d, str) or d not in state_names
                                                             for d in dims):
                r.fail(f"{where} dims", f"must be a list of state names (states: {', '.join(state_names)}), "
                                        f"got {dims!r}")
            if len(set(dims)) != len(dims):
                r.fail(f"{where} dims", f"names a state twice: {dims!r}")
            dims = [state_names.index(d) for d in dims]
        size = len(state_names) if dims is None else len(dims)
        bounds = []
        for key in ("lower", "upper"):
            values = table[key]
            if not isinstance(values, list) or len(values) != size:
                r.fail(f"{where} {key}", f"needs {size} values (one per {'state' if dims is None else 'dim'}), "
                                         f"got {values!r}")
            bounds.append([number(f"{where} {key}[{i}]", v) for i, v in enumerate(values)])
        with r.about(where):
            return Box(bounds[0], bounds[1], dims=dims)

    tables = r.section("regions")
    regions: dict[str, Any] = {}
    pending: list[str] = []

    def region(where: str, value):
        if isinstance(value, str):
            if value not in tables:
                r.fail(where, f"{value!r} is not a region of [regions] ({', '.join(tables) or 'none'})")
            return named(value)
        if isinstance(value, dict) and "union" in value:
            parts = value["union"]
            if set(value) != {"union"} or not isinstance(parts, list) or not parts:
                r.fail(where, "a union is { union = [ box, box, ... ] }")
            boxes = [box(f"{where} union[{i}]", b) for i, b in enumerate(parts)]
            with r.about(where):
                return BoxUnion(boxes)
        if isinstance(value, dict) and "intersection" in value:
            parts = value["intersection"]
            if set(value) != {"intersection"} or not isinstance(parts, list) or not parts:
                r.fail(where, "an intersection is { intersection = [ region, region, ... ] }")
            with r.about(where):
                return Intersection(*[region(f"{where} intersection[{i}]", p) for i, p in enumerate(parts)])
        if isinstance(value, dict) and "inequality" in value:
            if set(value) != {"inequality"} or not isinstance(value["inequality"], str):
                r.fail(where, "an inequality region is { inequality = \"g(x)\" } (the set g(x) <= 0)")
            what = f"{r.source}: {where} inequality"
            # read once with the inputs declared, so that an input is refused as such, not as an unknown name
            parse_expression(value["inequality"], what=what, names={
                **{k: "parameter" for k in parameters}, **{k: "input" for k in input_names},
                **{k: "state" for k in state_names}}).refuse_kinds(["input"], "a region is a set of states")
            with r.about(where):
                return Inequality.from_expression(value["inequality"], state_names, parameters, what=what)
        return box(where, value)

    def named(name: str):
        if name not in regions:
            if name in pending:
                r.fail(f"[regions] {name}", f"is defined through itself ({' -> '.join(pending + [name])})")
            pending.append(name)
            regions[name] = region(f"[regions] {name}", tables[name])
            pending.pop()
        return regions[name]

    for name in tables:
        named(name)
    return {name: regions[name] for name in tables}


def _specification(r: _Reader, regions: dict[str, Any]):
    from symcontrol.specs.automata import patrol, sequence
    from symcontrol.specs.ltl import _is_cosafe, _nnf, ltl_buchi_automaton, ltlf_automaton, parse_ltl
    from symcontrol.specs.missions import Mission
    from symcontrol.specs.spec import Reach, ReachAndStay, ReachAvoid, Safety

    kind = r.get("specification", "kind", kind=str)
    if kind not in _SPEC_KEYS:
        r.fail("[specification] kind", f"must be one of {', '.join(_SPEC_KEYS)}, got {kind!r}")
    for key in set(r.section("specification")) - {"kind"} - _SPEC_KEYS[kind]:
        r.fail(f"[specification] {key}", f"is not a key of kind = {kind!r} (its keys: "
                                         f"{', '.join(sorted(_SPEC_KEYS[kind]))})")

    def region(key: str, required: bool, boxes: bool):
        name = r.get("specification", key, ... if required else None)
        if name is None:
            return None, None
        if not isinstance(name, str) or name not in regions:
            r.fail(f"[specification] {key}", f"must name a region of [regions] ({', '.join(regions) or 'none'}), "
                                             f"got {name!r}")
        if boxes and not _is_boxes(regions[name]):
            r.fail(f"[specification] {key}", f"region {name!r} must be a box or a union of boxes for {kind} "
                                             f"(inequalities and intersections can be reach targets and labels)")
        return name, regions[name]

    where = "[specification]"
    _, obstacles = region("obstacles", False, True)
    _, safe = region("safe", False, True)
    with r.about(where):
        if kind == "safety":
            return kind, Safety(safe=safe, obstacles=obstacles)
        if kind in ("reach", "reach-avoid", "reach-and-stay"):
            name, target = region("target", True, kind == "reach-and-stay")
            if not _is_boxes(target):   # a region decided cell by cell: the mission "visit it"
                return kind, Mission(sequence(name), {name: target}, obstacles=obstacles, safe=safe)
            if kind == "reach":
                return kind, Reach(target, safe=safe)
            return kind, (ReachAvoid if kind == "reach-avoid" else ReachAndStay)(target, safe=safe,
                                                                              obstacles=obstacles)
    if kind in ("sequence", "patrol"):
        labels = r.get("specification", "labels", kind=list)
        if not labels or not all(isinstance(v, str) and v in regions for v in labels):
            r.fail("[specification] labels", f"must be a list of region names of [regions] "
                                             f"({', '.join(regions) or 'none'}), got {labels!r}")
        with r.about(where):
            automaton = (sequence if kind == "sequence" else patrol)(*labels)
            return kind, Mission(automaton, {k: regions[k] for k in labels}, obstacles=obstacles, safe=safe)
    formula = r.get("specification", "formula", kind=str)
    with r.about("[specification] formula"):
        # co-safe formulas are met by a finite prefix (LTLf); others are read on infinite words (Büchi):
        # "GF A" read as LTLf would only ask the run to end in A
        cosafe = _is_cosafe(_nnf(parse_ltl(formula)))
        automaton = ltlf_automaton(formula) if cosafe else ltl_buchi_automaton(formula)
    missing = sorted(k for k in automaton.labels if k not in regions)
    if missing:
        r.fail("[specification] formula", f"reads labels {missing} that [regions] does not define")
    with r.about(where):
        return kind, Mission(automaton, {k: regions[k] for k in automaton.labels}, obstacles=obstacles, safe=safe)


# -- solving a problem, with files ------------------------------------------------------------------

@dataclass
class Solution:
    """What :func:`solve` made: the model, the synthesis result, the closed loop from x0 (``None``
    when x0 is not given or loses), the summary written to ``summary.json`` and the files."""

    problem: Problem
    model: Any
    result: Any
    trajectory: Any
    summary: dict
    files: list[Path] = field(default_factory=list)


def solve(problem: Problem, out_dir: str | Path | None = None, *, progress: Callable | None = None,
          executor=None, storage=None) -> Solution:
    """Build, synthesize, simulate from x0 (when given and winning), audit, and write
    ``summary.json``, ``trajectory.csv``, ``controller.scz`` and the figures into ``out_dir``.

    ``executor`` and ``storage``: who computes the chunks and where the post boxes live
    (:mod:`symcontrol.scale.dask`, :mod:`symcontrol.abstraction.poststore`); a model kept on Dask workers is
    gathered here (on disk if it must) for the files.

    The summary says whether the closed loop met the specification at its sampling instants
    (``closed_loop_meets_spec``: reached the target, stayed there, stayed safe, visited the
    labels), beside the abstraction's sizes, the times, the audit and the peak memory.
    """
    from symcontrol.control.auditing import audit
    from symcontrol.specs.missions import MissionResult
    from symcontrol.core.resources import Stopwatch, peak_memory_mb
    from symcontrol.control.simulation import simulate

    watch = Stopwatch()
    with watch("abstraction"):
        model = problem.build(progress, executor=executor, storage=storage)
    with watch("synthesis"):
        result = problem.synthesize(model, progress)
    if getattr(model, "distributed", False) and out_dir is not None:
        import dataclasses

        model = model.gather(storage=storage)
        result = dataclasses.replace(result, model=model)
    mission = isinstance(result, MissionResult)
    has_winning = bool(np.any(result.winning))
    controller = result.concrete_controller(choose=problem.choose) if has_winning else None
    trajectory = None
    target = getattr(problem.spec, "target_set", None)
    if problem.x0 is not None and result.realizable:
        after = problem.steps_after_arrival if problem.spec.kind == "reach-and-stay" else None
        with watch("simulation"):
            trajectory = simulate(problem.system, controller, problem.x0, max_steps=problem.max_steps,
                                  target=target, steps_after_arrival=after)
    summary: dict[str, Any] = {
        "problem": problem.name, "file": problem.source, "source": problem.citation, "spec": problem.kind,
        "solved_as": problem.spec.kind, **model.summary(), "abstraction_seconds": watch.seconds["abstraction"],
        "synthesis_seconds": watch.seconds["synthesis"], "status": result.status.value, "message": result.message,
        "n_winning": result.n_winning, "x0": None if problem.x0 is None else problem.x0.tolist(),
        "x0_winning": bool(problem.x0 is not None and result.realizable), "input_choice": problem.choose,
    }
    if mission:
        summary["automaton_states"] = list(result.automaton.states)
        summary["n_winning_per_automaton_state"] = dict(result.statistics["n_winning_per_automaton_state"])
    if trajectory is not None:
        summary["simulation_seconds"] = watch.seconds["simulation"]
        summary.update(_closed_loop(problem, result, trajectory))
    if problem.audit_pairs or problem.audit_runs:
        with watch("audit"):
            report = audit(result, problem.system, n_pairs=problem.audit_pairs, n_runs=problem.audit_runs,
                           max_steps=problem.max_steps)
        summary["audit"] = {**report.summary(), "seconds": round(watch.seconds["audit"], 3)}
    files: list[Path] = []
    if out_dir is not None:
        files = _write(Path(out_dir), problem, model, result, trajectory, summary, controller)
    summary["peak_memory_mb"] = peak_memory_mb()
    if out_dir is not None:
        (Path(out_dir) / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    return Solution(problem, model, result, trajectory, summary, files)


def _closed_loop(problem: Problem, result, trajectory) -> dict[str, Any]:
    """What the simulated run shows at its sampling instants, per kind of specification."""
    from symcontrol.specs.missions import MissionResult, _point_labels

    spec = problem.spec
    states, period = trajectory.states, trajectory.period
    out: dict[str, Any] = {"closed_loop_status": trajectory.status, "steps_simulated": trajectory.n_steps,
                           "arrival_step": trajectory.arrival_index}
    safe = np.ones(len(states), dtype=bool)
    if spec.obstacles is not None:
        safe &= ~trajectory.inside(spec.obstacles)
        out["collision_free"] = not trajectory.collides(spec.obstacles)
    if spec.safe is not None:
        safe &= trajectory.inside(spec.safe)
    out["closed_loop_safe"] = bool(safe.all())
    if isinstance(result, MissionResult):
        visits = {name: np.flatnonzero(_point_labels(region, states, period)) for name, region in spec.labels.items()}
        out["visit_steps"] = {name: steps.tolist()[:50] for name, steps in visits.items()}
        accepting = np.asarray(result.automaton.accepting_mask)[np.maximum(trajectory.automaton_states, 0)]
        entered = int(np.sum(accepting[1:] & ~accepting[:-1]) + accepting[0])
        out["accepting_visits"] = entered
        met = trajectory.status == "target-reached" if result.automaton.acceptance.value == "finite" else (
            trajectory.status == "max-steps" and entered >= 2)
    elif spec.kind == "safety":
        met = trajectory.status == "max-steps"
    elif spec.kind == "reach-and-stay":
        met = trajectory.status == "stayed-after-arrival" and bool(trajectory.inside(spec.target_set)[
            trajectory.arrival_index:].all())
    else:
        met = trajectory.status == "target-reached"
    out["closed_loop_meets_spec"] = bool(met and safe.all())
    return out


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON")


def _drawable(region, domain, dims: tuple[int, int]):
    """The boxes of ``region`` a figure can draw, projected on the figure's ``dims`` and cut to the domain
    box (an intersection: the intersection of its box parts), or ``None`` (an inequality)."""
    from symcontrol.space.regions import Intersection
    from symcontrol.space.sets import Box, BoxUnion, as_union

    n = len(domain.lower)
    pick = list(dims)
    lo_d, hi_d = np.asarray(domain.lower)[pick], np.asarray(domain.upper)[pick]
    if isinstance(region, Intersection):
        parts = [part for part in (_drawable(q, domain, dims) for q in region.parts) if part is not None]
        if not parts:
            return None
        boxes = list(parts[0])
        for part in parts[1:]:   # pairwise intersections of the parts' boxes
            boxes = [Box(np.maximum(a.lower, b.lower), np.minimum(a.upper, b.upper), dims=dims) for a in boxes
                     for b in part if np.all(np.maximum(a.lower, b.lower) < np.minimum(a.upper, b.upper))]
        return BoxUnion(boxes) if boxes else None
    if not _is_boxes(region):
        return None
    boxes = []
    for box in as_union(region):
        lo, hi = box.bounds_in(n)
        lo, hi = np.maximum(lo[pick], lo_d), np.minimum(hi[pick], hi_d)
        if np.all(lo < hi):
            boxes.append(Box(lo, hi, dims=dims))
    return BoxUnion(boxes) if boxes else None


def _write(out: Path, problem: Problem, model, result, trajectory, summary, controller=None) -> list[Path]:
    """Write the controller, the run and the figures into ``out``; lists them in ``summary["files"]``
    (``summary.json`` itself is the caller's). ``model`` is ``result.model``."""
    from symcontrol.specs.missions import MissionResult

    out.mkdir(parents=True, exist_ok=True)
    if controller is None and np.any(result.winning):
        controller = result.concrete_controller(choose=problem.choose)
    files = [out / "summary.json"]
    if controller is not None:
        files.append(controller.save(out / "controller.scz"))
    if trajectory is not None:
        files.append(out / "trajectory.csv")
        trajectory.write_csv(files[-1], problem.state_names, problem.input_names)
    if problem.figures and problem.plot_dims is not None:
        from symcontrol.io.plotting import plot_inputs, plot_winning_set, plot_workspace, save_figure

        dims = problem.plot_dims
        names = [problem.state_names[d] for d in dims]
        lo, hi = problem.domain.bounds_in(len(problem.state_names))
        limits = ((lo[dims[0]], hi[dims[0]]), (lo[dims[1]], hi[dims[1]]))
        mission = isinstance(result, MissionResult)
        obstacles = None if problem.spec.obstacles is None else _drawable(problem.spec.obstacles, problem.domain, dims)
        target = getattr(problem.spec, "target_set", None)
        labels = automaton_states = None
        if mission and problem.kind in ("reach", "reach-avoid"):   # the mission "visit the target": draw a target
            target = next(iter(problem.spec.labels.values()))
        elif mission:
            labels = {k: v for k, v in ((k, _drawable(v, problem.domain, dims)) for k, v in problem.spec.labels.items())
                      if v is not None}
            automaton_states = list(result.automaton.states)
        target = None if target is None else _drawable(target, problem.domain, dims)
        square = math.isclose(limits[0][1] - limits[0][0], limits[1][1] - limits[1][0], rel_tol=0.5)
        if trajectory is not None:
            fig = plot_workspace(trajectory, obstacles=obstacles, target=target, labels=labels,
                                 automaton_states=automaton_states, limits=limits, dims=dims,
                                 title=f"{problem.name}: closed loop from x0 ({problem.kind})")
            _label_axes(fig, names, square)
            files += save_figure(fig, out / "figure1_states")
            files += save_figure(plot_inputs(trajectory, problem.input_names, title=f"{problem.name}: inputs"),
                                 out / "figure2_inputs")
        fig = plot_winning_set(result, dims=dims, obstacles=obstacles, target=target)
        _label_axes(fig, names, square)
        files += save_figure(fig, out / "winning_set")
    summary["files"] = [p.name for p in files]
    return files


def _label_axes(fig, names: list[str], square: bool) -> None:
    ax = fig.axes[0]
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    if not square:
        ax.set_aspect("auto")
