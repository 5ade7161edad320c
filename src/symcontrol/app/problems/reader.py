"""Reading a problem file: TOML, checked key by key, to the fields of a :class:`~symcontrol.app.problems.problem.Problem`.

Errors name the file, the field and, for expressions, the position; errors of the library
calls made for a field are reported at that field; unknown keys are errors. The keys, their types and defaults are
:mod:`symcontrol.app.problems.schema`'s (``docs/problem-files.md`` is written from it).
"""

from __future__ import annotations

import math
import tomllib
from contextlib import contextmanager
from typing import Any, Callable

import numpy as np

from symcontrol.abstraction.constructions import ScotsProfile
from symcontrol.app.problems import schema
from symcontrol.core.checks import NONFINITE_CHOICES
from symcontrol.core.errors import SpecificationError, SymcontrolError
from symcontrol.dynamics.compiled import CompiledBatch
from symcontrol.dynamics.growth import GrowthBound
from symcontrol.dynamics.system import ControlSystem
from symcontrol.lang.expressions import CONSTANTS, dynamics_function, matrix_function, parse_expression
from symcontrol.lang.expressions.functions import distinct_name
from symcontrol.space.grid import Grid
from symcontrol.space.regions import Inequality, Intersection
from symcontrol.space.placement import check_region_in_domain, check_state
from symcontrol.space.sets import Box, BoxUnion, lattice_points
from symcontrol.specs.automata import patrol, sequence
from symcontrol.specs.ltl import _is_cosafe, _nnf, ltl_buchi_automaton, ltlf_automaton, parse_ltl
from symcontrol.specs.mission import Mission
from symcontrol.specs.spec import Reach, ReachAndStay, ReachAvoid, Safety

__all__ = ["read_problem", "TIME"]

# The known sections and keys come from the schema, which also writes docs/problem-files.md: one table.
_SECTIONS = schema.known_keys()   # None: a section whose keys the file names
_REQUIRED = schema.required_sections()
# The keys of one kind of growth bound only (a key of every kind is not listed), and every key a kind of
# specification may give
_GROWTH_KEYS = {kind: schema.keys_of_kind("growth_bound", kind, shared=False)
                for kind in schema.kinds("growth_bound")}
_SPEC_KEYS = {kind: schema.keys_of_kind("specification", kind) for kind in schema.kinds("specification")}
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
            raise SpecificationError(f"{self.source}: {where}: {error.in_file_terms()}") from None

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


def read_problem(text: str, source: str, default_name: str) -> dict[str, Any]:
    """The fields of a :class:`~symcontrol.app.problems.problem.Problem` from TOML ``text``; ``source``
    names the file in messages, ``default_name`` is the problem's name when ``[problem] name`` is not
    given. A :class:`~symcontrol.core.errors.SpecificationError` naming the file and the field otherwise."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SpecificationError(f"{source}: not valid TOML: {error}") from None
    return _parse(_Reader(data, source), default_name)


def _parse(r: _Reader, default_name: str) -> dict[str, Any]:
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

    def units(section: str, count: int) -> list[str] | None:
        value = r.get(section, "units", None, kind=list)
        if value is not None and (len(value) != count or not all(isinstance(v, str) for v in value)):
            r.fail(f"[{section}] units", f"must be {count} strings, one per name (\"\" for none), got {value!r}")
        return value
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
    cell_enclosure = r.get("growth_bound", "cell_enclosure", False, kind=bool)
    with r.about("[states]"):   # the grid the model will use: eta, the domain and the periodic extents
        grid = Grid(domain, eta, scots_rounding=profile is not None, periodic=periodic)
    regions = _regions(r, state_names, input_names, parameters, number)
    for region_name, region in regions.items():
        try:
            check_region_in_domain(region, grid, f"[regions] {region_name}", state_names, stacklevel=3)
        except SymcontrolError as error:
            raise SpecificationError(f"{r.source}: {error.in_file_terms()}") from None
    kind, spec = _specification(r, regions)
    x0 = numbers("simulation", "x0", n, None)
    if x0 is not None:
        with r.about("[simulation] x0"):
            check_state(x0, grid, names=state_names, periodic_fix=lambda name: f"[states] periodic = [\"{name}\"]")
    nonfinite = r.get("dynamics", "nonfinite", "error", kind=str)
    if nonfinite not in NONFINITE_CHOICES:
        r.fail("[dynamics] nonfinite", f"must be \"error\" (stop at a successor that is not finite) or \"unsafe\" "
                                       f"(disable those pairs), got {nonfinite!r}")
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

    return dict(
        source=r.source, name=name, state_names=state_names, input_names=input_names, parameters=parameters,
        system=system, domain=domain, eta=eta, periodic=periodic, inputs=inputs, tau=tau, growth_bound=growth,
        profile=profile, measurement_error=error, regions=regions, spec=spec, kind=kind,
        x0=None if x0 is None else np.asarray(x0), max_steps=integer("simulation", "max_steps", 5000, 1),
        steps_after_arrival=integer("simulation", "steps_after_arrival", 100), choose=choose,
        audit_pairs=integer("output", "audit_pairs", 2000), audit_runs=integer("output", "audit_runs", 10),
        plot_dims=plot_dims, figures=r.get("output", "figures", True, kind=bool),
        description=r.get("problem", "description", "", kind=str), citation=r.get("problem", "source", "", kind=str),
        verified=r.get("problem", "verified", False, kind=bool), cell_enclosure=cell_enclosure,
        state_units=units("states", n), input_units=units("inputs", m), nonfinite=nonfinite,
    )


def _distinct(function: Callable, kind: str, *identity) -> Callable:
    """``function`` (made by :func:`~symcontrol.lang.expressions.dynamics_function`) named after what it computes.

    numba names compiled functions by module, qualified name and a counter that restarts in every
    process, and its disk cache keeps those names: two text functions compiled (and cached) by two
    processes share a name, and a process loading both links the second to the first one's code.
    A name derived from the expressions keeps different functions apart.
    """
    distinct_name(function, kind, *identity)
    function.__module__ = __name__
    return function


def _flow(r: _Reader, texts: list[str], state_names, input_names, parameters) -> Callable:
    """The closed-form flow ``phi(x, u, t)`` over arrays, from expressions in the states, inputs and ``t``
    (compiled once, like ``f``)."""
    if TIME in state_names or TIME in input_names or TIME in parameters:
        r.fail("[dynamics] flow", f"the flow's time is named {TIME!r}, which is also a state, input or parameter "
                                  "name: rename that one")
    post = _distinct(dynamics_function(texts, state_names, [*input_names, TIME], parameters,
                                       f"{r.source}: [dynamics] flow"), "flow", texts, state_names, input_names,
                     parameters)
    batch = CompiledBatch(post, len(state_names), len(input_names) + 1)

    def flow(x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        u = np.atleast_2d(np.asarray(u, dtype=float))
        return batch(x, np.column_stack([u, np.full(u.shape[0], float(t))]))

    return flow


def _growth(r: _Reader, system, domain, state_names, input_names, parameters, number, inputs, tau):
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
    return region.as_boxes() is not None


def _regions(r: _Reader, state_names, input_names, parameters, number) -> dict[str, Any]:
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
    # the paths between sampling instants avoid the obstacles too (the model is built with tubes)
    between = r.get("specification", "between_instants", False, kind=bool)
    with r.about(where):
        if kind == "safety":
            return kind, Safety(safe, obstacles=obstacles, between_instants=between)
        if kind in ("reach", "reach-avoid", "reach-and-stay"):
            name, target = region("target", True, kind == "reach-and-stay")
            if not _is_boxes(target):   # a region decided cell by cell: the mission "visit it"
                if between:
                    r.fail("[specification] between_instants", f"needs a target of boxes; {name!r} is decided cell "
                                                               "by cell (a mission), which reads no tubes")
                return kind, Mission(sequence(name), {name: target}, obstacles=obstacles, safe=safe)
            if kind == "reach":
                return kind, Reach(target, safe=safe, between_instants=between)
            return kind, (ReachAvoid if kind == "reach-avoid" else ReachAndStay)(target, safe=safe,
                                                                              obstacles=obstacles,
                                                                              between_instants=between)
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
