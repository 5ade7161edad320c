"""The problem file's schema: every section and key, with its type, default, meaning and an example.

One source of truth: the reader (:mod:`.reader`) takes its known sections and keys, its required
sections and the keys of each kind of growth bound and specification from :data:`SECTIONS`, and
``docs/problem-files.md`` is :func:`markdown`'s output (``tests/test_schema.py`` checks both, and
that the reader accepts every example). Regenerate the page after editing this table::

    python -m symcontrol.app.problems > docs/problem-files.md

The examples are one problem, the unicycle of ``examples/unicycle_patrol.toml`` (states ``x``,
``y``, ``theta``; inputs ``v``, ``omega``), so each reads in that file's context.

Examples
--------
>>> sorted(known_keys()["simulation"])
['max_steps', 'steps_after_arrival', 'x0']
>>> sorted(keys_of_kind("growth_bound", "metzler", shared=False))
['L', 'radius_substeps', 'w']
>>> section("output").key("choose").default
'"least-value"'
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass

from symcontrol.lang.expressions.language import CONSTANTS, FUNCTIONS

__all__ = ["Key", "Entry", "Section", "SECTIONS", "REQUIRED", "section", "known_keys", "required_sections",
           "kinds", "keys_of_kind", "example_file", "markdown"]

#: The default of a key a file must give.
REQUIRED = "required"


@dataclass(frozen=True)
class Key:
    """One key of a section.

    ``type`` says what the reader accepts, ``default`` is TOML text (or :data:`REQUIRED`, or words
    for a default computed from the rest of the file), ``example`` is TOML text the reader accepts
    in the unicycle's file. ``kinds``: the kinds of growth bound or specification the key belongs to
    (empty: every kind; a required key with kinds is required for those kinds). ``requires``: other
    keys of the section it needs beside it. ``choices``: the strings a ``kind`` key may take.
    ``excludes``: keys of other sections (``"states.periodic"``) it cannot be given with.
    """

    name: str
    type: str
    default: str
    description: str
    example: str
    kinds: tuple[str, ...] = ()
    requires: tuple[str, ...] = ()
    choices: tuple[str, ...] = ()
    excludes: tuple[str, ...] = ()

    @property
    def required(self) -> bool:
        return self.default == REQUIRED


@dataclass(frozen=True)
class Entry:
    """One form of entry in a section whose keys the file names (``[parameters]``, ``[regions]``):
    ``example`` is a whole TOML line."""

    form: str
    description: str
    example: str


@dataclass(frozen=True)
class Section:
    """One section (TOML table) of a problem file: fixed ``keys``, or ``entries`` under names of the
    file's choosing (then ``keys`` is empty and any name is known)."""

    name: str
    description: str
    required: bool = False
    keys: tuple[Key, ...] = ()
    entries: tuple[Entry, ...] = ()

    @property
    def open(self) -> bool:
        """Whether the file chooses the names of this section's keys."""
        return bool(self.entries)

    def key(self, name: str) -> Key:
        for key in self.keys:
            if key.name == name:
                return key
        raise KeyError(f"[{self.name}] has no key {name!r}")


_NUMBERS = "number or expression, or a list of them (one per state)"
_INPUT_NUMBERS = "number or expression, or a list of them (one per input)"
_GROWTH_KINDS = ("automatic", "metzler")
_SPEC_KINDS = ("safety", "reach", "reach-avoid", "reach-and-stay", "sequence", "patrol", "ltl")
_REACH = ("reach", "reach-avoid", "reach-and-stay")
_AVOIDING = ("safety", "reach-avoid", "reach-and-stay", "sequence", "patrol", "ltl")

SECTIONS: tuple[Section, ...] = (
    Section("problem", "What the problem is called and where it comes from.", keys=(
        Key("name", "string", "the file's name without `.toml`", "The problem's name in messages, the summary "
            "and the figures' titles.", '"unicycle patrol"'),
        Key("description", "string", '""', "One sentence on what is asked.",
            '"Visit A and B infinitely often, never touching the wall."'),
        Key("source", "string", '""', "Where the model comes from (a citation); copied into `summary.json`.",
            '"S. M. LaValle, Planning Algorithms, 2006, Section 13.1.2"'),
        Key("verified", "boolean", "false", "Every ingredient of the model must be proven (the integrator, the "
            "growth bound): an estimate is an error instead of a line in `summary.json`'s `unverified`.",
            "true"),
    )),
    Section("parameters", "Constants the expressions may use, under names of the file's choosing (not a state, "
            "an input or a constant such as `pi`).", entries=(
                Entry("number", "A constant.", "a = 0.5"),
                Entry("expression", "An expression of the constants and of the parameters above it.",
                      'deg = "pi / 180"'),
            )),
    Section("states", "The state space: names, the domain D (a box) and its grid of cells of width eta.",
            required=True, keys=(
                Key("names", "non-empty list of distinct strings", REQUIRED, "The states, in order; the "
                    "expressions use these names.", '["x", "y", "theta"]'),
                Key("units", "list of strings, one per state", "none", "The states' units, for the figures "
                    "and tables (`\"\"` for none).", '["m", "m", "rad"]'),
                Key("lower", _NUMBERS, REQUIRED, "The domain's lower corner; one value stands for every state.",
                    '[0, 0, "-pi"]'),
                Key("upper", _NUMBERS, REQUIRED, "The domain's upper corner.", '[5, 5, "pi"]'),
                Key("eta", _NUMBERS, REQUIRED, "The grid's cell widths (refined where a periodic state's "
                    "cells must tile one period).", "0.2"),
                Key("periodic", "list of state names", "[]", "The states that are angles: their cells tile "
                    "[lower, upper) and wrap around.", '["theta"]'),
                Key("measurement_error", _NUMBERS, "none (0)", "A bound on the error of measuring each state; "
                    "the controller stays correct for measurements this far off.", "[0.01, 0.01, 0]"),
            )),
    Section("inputs", "The input set U (a box) and the inputs the model uses: its lattice points k mu.",
            required=True, keys=(
                Key("names", "non-empty list of distinct strings", REQUIRED, "The inputs, in order.",
                    '["v", "omega"]'),
                Key("units", "list of strings, one per input", "none", "The inputs' units (`\"\"` for none).",
                    '["m/s", "rad/s"]'),
                Key("lower", _INPUT_NUMBERS, REQUIRED, "The input box's lower corner.", "[-0.5, -1]"),
                Key("upper", _INPUT_NUMBERS, REQUIRED, "The input box's upper corner.", "[1, 1]"),
                Key("mu", _INPUT_NUMBERS, REQUIRED, "The input grid's spacing: the inputs are the points "
                    "k mu inside the box.", "[0.25, 0.5]"),
            )),
    Section("dynamics", "The system x' = f(x, u) and its sampling time tau.", required=True, keys=(
        Key("f", "list of expressions, one per state", REQUIRED, "The right-hand side, in the states, the "
            "inputs and the parameters (an `a if condition else b` on the inputs switches modes).",
            '["v * cos(theta)", "v * sin(theta)", "omega"]'),
        Key("tau", "number or expression", REQUIRED, "The sampling time: each input is held for tau.", "0.5"),
        Key("translation_invariant", "list of state names", "[]", "A hint: states that `f` does not read "
            "(it integrates once per value of the others).", '["x", "y"]'),
        Key("flow", "list of expressions, one per state", "none (f is integrated)", "The closed-form solution "
            "for a constant input, in the states at t = 0, the inputs, the parameters and `t`; checked against "
            "`f`, then taken as exact.", '["x + v * t * cos(theta + omega * t / 2) * (sin(omega * t / 2) / '
            '(omega * t / 2) if omega * t != 0 else 1)", "y + v * t * sin(theta + omega * t / 2) * '
            '(sin(omega * t / 2) / (omega * t / 2) if omega * t != 0 else 1)", "theta + omega * t"]'),
        Key("nonfinite", 'string: "error" or "unsafe"', '"error"', "What a successor that is not finite "
            "(a NaN, an infinity: sqrt or log outside their domain) means: `\"error\"` stops there, "
            "`\"unsafe\"` disables that (state, input) pair (no transitions).", '"unsafe"'),
    )),
    Section("growth_bound", "The growth bound beta of the cell construction: how far the successors of a "
            "cell spread around the successor of its centre.", required=True, keys=(
                Key("kind", 'string: "automatic" or "metzler"', REQUIRED, "`automatic`: from `f` by interval "
                    "arithmetic on its Jacobian; `metzler`: r' = L(u) r + w with the matrix L given.",
                    '"metzler"', choices=_GROWTH_KINDS),
                Key("local", "boolean", "false", "Bound the Jacobian over each cell's own reachable box instead "
                    "of the whole domain (tighter for nonlinear f; the fix when a global bound is too loose).",
                    "true", kinds=("automatic",)),
                Key("L", "n rows of n entries: numbers or expressions of the inputs and parameters", REQUIRED,
                    "The Metzler matrix L(u) bounding the Jacobian of f (|.| off the diagonal).",
                    '[[0, 0, "abs(v)"], [0, 0, "abs(v)"], [0, 0, 0]]', kinds=("metzler",)),
                Key("w", "list of n numbers or expressions, each >= 0", "none (0)", "A bound on |disturbance|, "
                    "one per state.", "[0.01, 0.01, 0]", kinds=("metzler",)),
                Key("radius_substeps", "integer >= 1", "none (the matrix exponential); `substeps` with "
                    '`profile = "scots"`', "Integrate r' = L r + w by RK4 with this many steps (SCOTS's "
                    "radius_post, an estimate) instead of the matrix exponential's proven bound.", "1",
                    kinds=("metzler",)),
                Key("profile", 'string: "scots"', "none", "SCOTS v0.2's grid rounding, cover and RK4 of f.",
                    '"scots"', excludes=("states.periodic",)),
                Key("substeps", "integer >= 1", "10", "The RK4 steps of SCOTS's profile.", "5",
                    requires=("profile",), excludes=("states.periodic",)),
                Key("cell_enclosure", "boolean", "false", "Cut each post by a validated enclosure of its cell's "
                    "reachable set (never larger).", "true"),
            )),
    Section("regions", "Labelled sets of states, under names of the file's choosing; the specification "
            "refers to them by name. A region may also be a table of its own (`[regions.landing]`).",
            entries=(
                Entry("box", "`{ lower = [...], upper = [...] }`, one bound per state, or with `dims` (state "
                      "names) a box over those states only (a cylinder over the others).",
                      'A = { lower = [0.4, 0.4], upper = [1.4, 1.4], dims = ["x", "y"] }'),
                Entry("union", "`{ union = [box, ...] }`: a union of boxes.",
                      'wall = { union = [{ lower = [2.2, 0], upper = [2.8, 3.4], dims = ["x", "y"] }] }'),
                Entry("inequality", "`{ inequality = \"g\" }`: the set g(x) <= 0, g an expression of the states "
                      "and parameters (decided cell by cell).", 'near = { inequality = "(x - 1)**2 + (y - 1)**2 '
                      '- 0.25" }'),
                Entry("intersection", "`{ intersection = [region, ...] }`: regions or names of regions.",
                      'landing = { intersection = ["A", "near"] }'),
                Entry("name", "Another region's name: the same set.", 'goal = "B"'),
            )),
    Section("specification", "What the controller must achieve, in the regions' names.", required=True, keys=(
        Key("kind", "string: " + ", ".join(f'"{k}"' for k in _SPEC_KINDS), REQUIRED, "The kind of "
            "specification: stay in `safe` forever; reach `target`; reach it avoiding `obstacles`; reach it "
            "and stay; visit `labels` in sequence; visit them all infinitely often; an LTL `formula`.",
            '"reach-avoid"', choices=_SPEC_KINDS),
        Key("target", "region name (boxes for reach-and-stay)", REQUIRED, "The set to reach; a target that "
            "is not boxes is solved as the mission \"visit the target\".", '"B"', kinds=_REACH),
        Key("obstacles", "region name (boxes)", "none", "The set never to touch.", '"wall"', kinds=_AVOIDING),
        Key("safe", "region name (boxes)", "none (the domain)", "The set to stay in.", '"arena"'),
        Key("labels", "non-empty list of region names", REQUIRED, "The regions to visit, in order (sequence) "
            "or each infinitely often (patrol).", '["A", "B"]', kinds=("sequence", "patrol")),
        Key("formula", "string: an LTL formula over region names", REQUIRED, "Read on finite words when "
            "syntactically co-safe (`F (A & F B)`), else on infinite words (`G F A & G F B`).",
            '"G F A & G F B"', kinds=("ltl",)),
        Key("between_instants", "boolean", "false", "The paths between sampling instants avoid the obstacles "
            "too (the model is built with tubes); a target must then be boxes.", "true",
            kinds=("safety",) + _REACH),
    )),
    Section("simulation", "The closed loop that `symcontrol solve` simulates.", keys=(
        Key("x0", _NUMBERS, "none (no simulation)", "The initial state; the summary says whether it wins.",
            "[0.6, 4.4, 0]"),
        Key("max_steps", "integer >= 1", "5000", "Sampling instants simulated at most.", "300"),
        Key("steps_after_arrival", "integer >= 0", "100", "Instants simulated after the target is reached "
            "(reach-and-stay).", "50"),
    )),
    Section("output", "What `symcontrol solve` writes.", keys=(
        Key("choose", 'string: "least-value", "least-norm" or "smooth"', '"least-value"', "Which admissible "
            "input the controller applies: the synthesized one, the smallest, or the closest to the previous.",
            '"smooth"'),
        Key("audit_pairs", "integer >= 0", "2000", "Sampled (state, input) posts checked against an accurate "
            "integrator.", "200"),
        Key("audit_runs", "integer >= 0", "10", "Closed loops from random winning states checked against the "
            "specification.", "2"),
        Key("plot", "list of two distinct state names", "the first two states", "The states the figures draw.",
            '["x", "y"]'),
        Key("figures", "boolean", "true", "Write the figures (PNG and SVG).", "false"),
    )),
)


#: The optional keys :func:`example_file` gives too.
_EXAMPLE_KEYS = {"periodic", "translation_invariant", "obstacles", "x0"}
#: Regions the examples name beside those of [regions]' own examples.
_MORE_REGIONS = {"B": '{ lower = [3.6, 3.6], upper = [4.6, 4.6], dims = ["x", "y"] }',
                 "arena": '{ lower = [0.2, 0.2], upper = [4.8, 4.8], dims = ["x", "y"] }'}


def section(name: str) -> Section:
    """The section named ``name``."""
    for candidate in SECTIONS:
        if candidate.name == name:
            return candidate
    raise KeyError(f"no section [{name}]")


def known_keys() -> dict[str, set[str] | None]:
    """Section -> its keys, in the file's order of sections; ``None`` for a section whose keys the file names."""
    return {s.name: None if s.open else {k.name for k in s.keys} for s in SECTIONS}


def required_sections() -> tuple[str, ...]:
    """The sections every problem file has."""
    return tuple(s.name for s in SECTIONS if s.required)


def kinds(section_name: str) -> tuple[str, ...]:
    """The kinds a section's ``kind`` key may take (growth bounds, specifications)."""
    return section(section_name).key("kind").choices


def keys_of_kind(section_name: str, kind: str, *, shared: bool = True) -> set[str]:
    """The keys of a section (``kind`` aside) that a file of this kind may give; ``shared=False``: only
    those that belong to some kinds, not to every one."""
    return {k.name for k in section(section_name).keys
            if k.name != "kind" and (kind in k.kinds or (shared and not k.kinds))}


def example_file() -> str:
    """A complete problem file: the required keys' examples and a few optional ones, and every form of
    region (the unicycle reaching B around the wall)."""
    lines: list[str] = []
    for s in SECTIONS:
        if s.name == "regions":   # every form, and the regions the other examples name
            body = [s.entries[0].example] + [f"{name} = {region}" for name, region in _MORE_REGIONS.items()]
            body += [e.example for e in s.entries[1:]]
        else:
            kind = s.key("kind").example.strip('"') if any(k.name == "kind" for k in s.keys) else None
            body = [f"{k.name} = {k.example}" for k in s.keys if k.name == "kind" or k.name in _EXAMPLE_KEYS or (
                k.required and (not k.kinds or kind in k.kinds))]
        if body:
            lines += [f"[{s.name}]", *body, ""]
    return "\n".join(lines)


def _is_toml(text: str) -> bool:
    """Whether a default is TOML text (set as code) rather than words."""
    try:
        tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        return False
    return True


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def markdown() -> str:
    """``docs/problem-files.md``: every section and key, with its type, default, meaning and example."""
    out = [
        "# Problem files",
        "",
        "<!-- Generated by `python -m symcontrol.app.problems > docs/problem-files.md` from",
        "     src/symcontrol/app/problems/schema.py: edit the schema, not this page. -->",
        "",
        "A problem file is a TOML file that describes a whole problem: the system, its grid, the growth",
        "bound, labelled regions, the specification, the initial state and what to write.",
        "`symcontrol solve FILE.toml --out DIR` builds the symbolic model, synthesizes the controller,",
        "simulates the closed loop from x0, audits it and writes `summary.json`, `controller.scz`,",
        "`trajectory.csv` and the figures; `symcontrol.app.problems.load_problem(path)` reads it in Python.",
        "See [your first problem](first-problem.md) for a walkthrough.",
        "",
        "Unknown sections and keys are errors (a misspelt key is never silently ignored), and so are",
        "keys of another kind of growth bound or specification. Errors name the file, the field and, for",
        "expressions, the position.",
        "",
        "**Expressions.** Numbers may be written as expressions of the parameters, and `f`, `flow`, `L`",
        "and inequalities are expressions of the states, inputs and parameters: Python syntax read through",
        "a whitelist over Python's `ast`, never `eval`. Operators `+ - * / **`, comparisons, `and`,",
        "`or`, `not` and `a if condition else b`; the constants " + ", ".join(f"`{c}`" for c in CONSTANTS)
        + "; the functions " + ", ".join(f"`{f}`" for f in FUNCTIONS) + " (`log` is the natural logarithm).",
        "",
        "The examples below are one problem, the unicycle of `examples/unicycle_patrol.toml` (states `x`,",
        "`y`, `theta`; inputs `v`, `omega`). Its required keys, with the regions the examples name, make",
        "this complete file:",
        "",
        "```toml",
        example_file().rstrip("\n"),
        "```",
        "",
        "In the tables, *kinds* lists the kinds of growth bound or specification a key belongs to",
        "(blank: every kind); a required key with kinds is required for those kinds only.",
        "",
    ]
    for s in SECTIONS:
        out += [f"## [{s.name}]", "", s.description + (" Required." if s.required else " Optional."), ""]
        if s.open:
            out += ["| form | meaning | example |", "| --- | --- | --- |"]
            out += [f"| {e.form} | {_cell(e.description)} | `{_cell(e.example)}` |" for e in s.entries]
        else:
            out += ["| key | type | default | kinds | meaning | example |",
                    "| --- | --- | --- | --- | --- | --- |"]
            for k in s.keys:
                default = "**required**" if k.required else f"`{k.default}`" if _is_toml(k.default) else _cell(
                    k.default)
                meaning = k.description + "".join(
                    f" {word} {', '.join(names)}." for word, names in (
                        ("Needs", [f"`{r}`" for r in k.requires]),
                        ("Not with", [f"`[{r.split('.')[0]}] {r.split('.')[1]}`" for r in k.excludes])) if names)
                out.append(f"| `{k.name}` | {_cell(k.type)} | {default} | {', '.join(k.kinds)} | "
                           f"{_cell(meaning)} | `{_cell(k.example)}` |")
        out.append("")
    out += [
        "## Notes",
        "",
        "* A reach or reach-avoid target that is not a box or a union of boxes (an inequality or an",
        "  intersection) is solved as the mission \"visit the target\", which reads such regions cell by cell.",
        "* The matrix exponential of a `metzler` bound is a rigorous upper bound that keeps `r0` bit for bit",
        "  in every zero row of `L(u)` (a stationary coordinate, or every coordinate under a stationary input),",
        "  so such an input keeps a cell to itself; the automatic bound (`kind = \"automatic\"`) does the same.",
        "* An error met while solving a file names this file's keys (`[growth_bound] local = true`,",
        "  `[dynamics] nonfinite = \"unsafe\"`), and when x0 loses, `symcontrol solve` says why and what to",
        "  change (`result.explain`, in `summary.json` under `explanation`).",
        "* The files in `examples/` (`symcontrol solve examples/vehicle.toml`) are problem files of every kind.",
        "",
    ]
    return "\n".join(out)

