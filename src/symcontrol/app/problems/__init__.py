"""Problems as files: a TOML file describes a whole problem, ``symcontrol solve`` runs it.

A problem file names the states and inputs, gives ``f`` as expressions
(:mod:`symcontrol.lang.expressions`: a whitelist over Python's ``ast``, never ``eval``),
the domain and its grid, the input grid, tau, the growth bound, labelled regions,
the specification, x0 and output options. Every key, its type, default and an example
is in :mod:`symcontrol.app.problems.schema` (the reader's one source of its keys), written
out as ``docs/problem-files.md`` (``python -m symcontrol.app.problems``); a sketch::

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
(:class:`~symcontrol.specs.mission.Mission`), which reads such regions cell by cell. An
``ltl`` formula is read on finite words when it is syntactically co-safe
(``F (A & F B)``: met once a prefix is), else as a recurrence formula on infinite
words (``G F A & G F B``, a Büchi automaton). The matrix exponential is a rigorous
upper bound that keeps ``r0`` bit for bit in every zero row of ``L(u)`` (a
stationary coordinate, or every coordinate under a stationary input), so such an
input keeps a cell to itself, with ``kind = "metzler"`` and ``kind = "automatic"`` alike.

The package has three modules: :mod:`.reader` (the file, checked, to a problem's
fields), :mod:`.problem` (:class:`Problem`, the value: build and synthesize) and
:mod:`.runner` (:func:`solve`: simulate, audit, and write the summary, the controller,
the run and the figures).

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
symcontrol.SpecificationError: bad.toml: unknown section [dynamic] (known: problem, parameters, states, inputs, dynamics, growth_bound, regions, specification, simulation, output)
"""

from __future__ import annotations

from symcontrol.app.problems.problem import Problem, load_problem
from symcontrol.app.problems.runner import Solution, solve

__all__ = ["Problem", "Solution", "load_problem", "solve"]
