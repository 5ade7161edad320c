"""Why x0 wins or loses, measured on the model and the fixed point, and what to try.

``result.explain(x0)`` (:meth:`SynthesisResult.explain <symcontrol.synthesis.results.SynthesisResult.explain>`,
:meth:`MissionResult.explain <symcontrol.synthesis.results.MissionResult.explain>`) returns an
:class:`~symcontrol.synthesis.explanation.Explanation`: a list of
:class:`~symcontrol.synthesis.explanation.Finding`, each a :class:`~symcontrol.synthesis.explanation.Code`,
the numbers it was measured from, a sentence, and a suggestion in the user's terms (Python calls, or
problem-file keys with ``keys="file"``); the measuring itself is :mod:`symcontrol.synthesis.measures`. Nothing here is guessed: every finding is read off the post boxes, the specification
read on the grid, the winning set, or (given ``system=``) nominal successors computed at sampled pairs.

What is measured, and how:

* **where x0 is**: outside the grid, in a cell its obstacles make unsafe, outside the safe set, in
  a cell with no enabled input (every post leaves the domain);
* **self-covering and slow posts**: a pair's post box contains its own cell (the offset 0 in every
  dimension, a turn in a periodic one); such a pair never brings a reach closer (its post holds the
  cell, not won yet). Counted over the model and at x0's cell, with the cells of sure progress of
  x0's best post (the distance from the cell to the post's near face). The *move* per period is
  ``max_d |xi_d - x_d| / eta_d`` in cells, from the nominal successor ``xi`` of the system's default
  integrator at the grid point (``system=`` given), best over a cell's enabled inputs; a post's
  centre says that only within half a cell, and a self-covering post not at all, so without
  ``system=`` no number is suggested. The aim is a move longer than x0's posts are wide (median,
  widest dimension) plus half a cell, and at least
  :data:`~symcontrol.synthesis.measures.CLEARING_MOVE` = 2.5 cells (past 1.5 a rigidly moved cell's
  post clears its own cell, past 2.5 its neighbour too): otherwise the environment's pick in the
  post undoes a period's progress. The move in cells is exactly ``1/eta``, so the suggested eta is
  eta times (move / aim) -- first, as the posts keep their width in cells; the suggested tau grows
  like the move for small tau (``xi - x = tau f + O(tau^2)``), measured again with the system at the
  value suggested, cheaper but with posts the growth bound widens;
* **a narrow target**: in some dimension the target holds fewer cells in a row than the narrowest
  post is wide, so no post fits in it;
* **wide posts**: the median post width in cells per dimension; a cell moved rigidly covers 1 or 2
  cells per dimension (3 when it lands on cell faces), so more points at the growth bound;
* **disabled pairs**: of the active cells' pairs, the share without successors (the post leaves
  the domain; or the successor is not finite, ``parameters["n_nonfinite_pairs"]``);
* **the posts from x0**: for the best input at x0's cell, how many cells of its post lose;
* **missions**: winning product states per automaton state, and the automaton state that stops
  the run: the deepest one, from the initial state, with no winning product state and an edge
  into a state that has some; the labels that edge reads, on how many cells they hold, and how
  many of those win after the move.

Model-wide figures scan every active cell's post boxes, a chunk of states at a time; above
``pair_limit`` pairs they are taken on a uniform sample of cells (seeded, so repeatable), and the
finding says so.

Examples
--------
>>> import numpy as np
>>> import symcontrol as sc
>>> g = sc.Grid(sc.Box([0], [4]), 1.0)                   # states 0..4, one input: move right
>>> idx = np.arange(5)[:, None, None]
>>> model = sc.SymbolicModel.from_boxes(g, np.zeros((1, 1)), idx + 1, idx + 1)
>>> result = sc.synthesize(model, sc.Reach(sc.Box([4], [4])), semantics="epsilon-close")
>>> print(result.explain([1.0]))
x0 = [1.0] wins.
- x0 wins with value 3 (worst-case sampling periods to the target); 4 abstract states win outside the target.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from symcontrol.core.checks import float_array
from symcontrol.core.errors import ArgumentTypeError
from symcontrol.space.region import Truth
from symcontrol.synthesis.explanation import (Code, Explanation, Finding, Keys, Terms, show_number, show_numbers,
                                              value_meaning)
from symcontrol.synthesis.measures import (CLEARING_MOVE, PAIR_LIMIT, PostScan, clearing_tau, longest_runs, motion_cells,
                                           post_rows, post_widths, round_down, scan_posts, sure_progress)

__all__ = ["explain_result", "explain_mission", "positive_labels"]

#: Widths from this many cells on point at the growth bound (a moved cell covers at most 2, 3 on faces).
WIDE = 3


# -- the findings ------------------------------------------------------------------------------------

@dataclass
class _Case:
    """What every finding reads: the result, x0 and its cells, the user's words, the options."""

    result: object
    x0: np.ndarray
    cells: np.ndarray
    terms: Terms
    system: object
    pair_limit: int
    _scan: PostScan | None = None

    @property
    def model(self):
        return self.result.model

    @property
    def scan(self) -> PostScan:
        if self._scan is None:
            self._scan = scan_posts(self.model, self.pair_limit)
        return self._scan

    def x0_rows(self):
        return post_rows(self.model, self.cells)

    def say(self, python: str, file: str) -> dict:
        suggestion, fix = self.terms.say(python, file)
        return {"suggestion": suggestion, "fix": fix}


def _cells(count: int, what: str = "cell") -> str:
    return f"{count} {what}" + ("" if count == 1 else "s")


def _percent(part: int, whole: int) -> str:
    return f"{100.0 * part / whole:.3g}%" if whole else "0%"


def _box_gap(region, x: np.ndarray, grid) -> float | None:
    """The sup-norm distance from ``x`` to ``region`` when it is given as boxes (periodic coordinates
    read a turn away where nearer), else ``None``."""
    boxes = region.as_boxes()
    if boxes is None:
        return None
    n, gaps = grid.ndim, []
    for box in boxes:
        lo, hi = box.bounds_in(n)
        centre = np.where(np.isfinite(lo + hi), (lo + hi) / 2, x)
        near = grid.nearest_turn(x, centre)
        gaps.append(float(np.max(np.maximum(np.maximum(lo - near, near - hi), 0.0))))
    return min(gaps)


def _outside(case: _Case) -> Finding:
    grid, x0, names = case.model.grid, case.x0, case.terms.state_names
    lo, hi = grid.domain.bounding_box(grid.ndim)
    half = grid.eta / 2
    parts = []
    for d in range(grid.ndim):
        if d in grid.periodic:
            continue
        if x0[d] < lo[d] - half[d]:
            parts.append(f"{names[d]} = {show_number(x0[d])} is below {show_number(lo[d])}")
        elif x0[d] > hi[d] + half[d]:
            parts.append(f"{names[d]} = {show_number(x0[d])} is above {show_number(hi[d])}")
    where = "; ".join(parts) if parts else f"it lies between the {len(grid.domain)} boxes of D"
    return Finding(Code.OUTSIDE_DOMAIN, f"x0 is outside the domain ({where}): no cell of the grid holds it.",
                   {"domain_lower": lo.tolist(), "domain_upper": hi.tolist()},
                   **case.say("an x0= inside the domain, or a domain (the Box given to the model) that holds x0",
                              "[simulation] x0 inside [states] lower / upper, or move [states] lower / upper"))


def _in_obstacle(case: _Case) -> Finding | None:
    spec, grid, model = case.result.spec, case.model.grid, case.model
    if spec.obstacles is None:
        return None
    avoided = spec.avoided(grid, case.result.cells.semantics, model.measurement_error).reshape(-1)
    if not avoided[case.cells].all():
        return None
    if bool(np.asarray(spec.obstacles.contains(case.x0[None, :], grid.period)).reshape(-1)[0]):
        return Finding(Code.IN_OBSTACLE, "x0 is inside an obstacle.", {},
                       **case.say("an x0= outside the obstacles", "[simulation] x0 outside the obstacles"))
    gap = _box_gap(spec.obstacles, case.x0, grid)
    numbers = {"distance": gap, "cell_half_width": (grid.eta / 2 + model.measurement_error).tolist()}
    sentence = (f"x0's cell touches an obstacle{'' if gap is None else f' (x0 is {show_number(gap)} from it, sup-norm)'}: "
                f"under {case.result.cells.semantics.value} semantics a cell that meets an obstacle is unsafe.")
    limit = None if gap is None else gap - float(np.max(model.measurement_error))
    if limit is not None and limit > 0:
        eta = np.minimum(grid.eta, round_down(0.95 * limit))
        numbers["eta_limit"] = limit
        return Finding(Code.IN_OBSTACLE, sentence + f" A cell holding x0 misses it once eta < {show_number(limit)}.",
                       numbers, **case.say(case.terms.eta(eta) + " (or x0= further from the obstacle)",
                                           case.terms.eta(eta) + " (or [simulation] x0 further from the obstacle)"))
    return Finding(Code.IN_OBSTACLE, sentence, numbers,
                   **case.say("an x0= further from the obstacles, or a smaller eta=",
                              "[simulation] x0 further from the obstacles, or a smaller [states] eta"))


def _unsafe(case: _Case) -> Finding | None:
    if case.result.cells.safe[case.cells].any():
        return None
    spec = case.result.spec
    semantics = case.result.cells.semantics.value
    if getattr(spec, "safe", None) is not None:
        sentence = f"x0's cell is unsafe: it does not lie inside the safe set (read under {semantics} semantics)."
    else:
        sentence = f"x0's cell is unsafe: it sticks out of the domain D (read under {semantics} semantics)."
    return Finding(Code.UNSAFE, sentence, {"cells": case.cells.tolist()},
                   **case.say("an x0= further inside the safe set, or a smaller eta=",
                              "[simulation] x0 further inside the safe set, or a smaller [states] eta"))


def _no_input(case: _Case) -> Finding | None:
    _, _, enabled = case.x0_rows()
    if enabled.any():
        return None
    M = case.model.n_inputs
    nonfinite = int(case.model.parameters.get("n_nonfinite_pairs", 0) or 0)
    why = "every post leaves the domain" + (" or has a successor that is not finite" if nonfinite else "")
    return Finding(Code.NO_INPUT, f"x0's cell has no enabled input: of its {M} inputs, 0 are enabled ({why}).",
                   {"n_inputs": M, "n_enabled": 0},
                   **case.say(f"a domain that reaches further past x0, or a smaller tau than {show_number(case.model.tau or 0)}",
                              "[states] lower / upper further out past x0, or a smaller [dynamics] tau"))


def _too_slow(case: _Case) -> Finding | None:
    """Posts of x0's cell that all hold the cell itself (or such cells the most of the model), or that
    gain at most one cell a period for sure; with ``system=``, the tau and eta that move far enough."""
    lo, hi, enabled = case.x0_rows()
    progress = sure_progress(lo, hi, np.asarray(case.model.grid.period_cells, dtype=np.int32))
    own, scan = (progress == 0) & enabled, case.scan
    all_own = bool(enabled.any() and (own == enabled).all())
    mostly = bool(scan.n_cells_moving and scan.n_cells_self / scan.n_cells_moving >= 0.5)
    best = int(progress[enabled].max()) if enabled.any() else 0
    if not (all_own or mostly or best <= 1):
        return None
    code = Code.SELF_COVERING if all_own or mostly else Code.SLOW
    n_x0, n_own = int(enabled.sum()), int(own.sum())
    numbers = {"x0_enabled_pairs": n_x0, "x0_self_covering_pairs": n_own, "x0_sure_progress": best,
               "model_enabled_pairs": scan.n_enabled, "model_self_covering_pairs": scan.n_self,
               "model_cells": scan.n_cells_moving, "model_self_covering_cells": scan.n_cells_self, "sampled": scan.sampled}
    if all_own:
        head = (f"under every input the post of x0's cell covers the cell itself ({n_own} of {n_x0} enabled pairs): "
                "one period moves less than a cell out of it")
    elif mostly:
        head = f"at {_percent(scan.n_cells_self, scan.n_cells_moving)} of the cells every post covers the cell itself"
    else:
        head = (f"the posts of x0's cell gain at most {_cells(best)} a period for sure (the nearest cell of the best "
                f"input's post is {_cells(best)} away; {n_own} of its {n_x0} enabled posts cover the cell itself)")
    share = (f"over the model {_percent(scan.n_self, scan.n_enabled)} of the enabled pairs cover their own cell, "
             f"and at {_percent(scan.n_cells_self, scan.n_cells_moving)} of the cells every one does ({scan.note()})")
    model = case.model
    if case.system is None or model.tau is None:
        why = "the model has no tau" if model.tau is None else "pass system= to measure it"
        return Finding(code, f"{head}. {share[0].upper() + share[1:]}. How far a period moves is not in the posts "
                       f"({why}).", numbers,
                       **case.say("a larger tau= or a smaller eta= (explain(x0, system=...) says how much)",
                                  "a larger [dynamics] tau or a smaller [states] eta"))
    widths = np.median(post_widths(lo, hi, np.asarray(model.grid.period_cells))[enabled], axis=0)
    widest = int(np.argmax(widths))
    aim = max(CLEARING_MOVE, float(widths[widest]) + 0.5)
    found = clearing_tau(model, case.system, motion_cells(model), case.cells[enabled.any(axis=1)], aim)
    numbers.update(found, x0_median_width=widths.tolist())
    moves = (f"Measured with the system (nominal successors at tau = {show_number(found['tau'])}, best input per cell): "
             f"x0's cell moves {show_number(found['x0_move'])} cells a period, the median cell "
             f"{show_number(found['median_move'])} ({found['sample_cells']} sampled cells)")
    if "suggested_tau" not in found:
        return Finding(code, f"{head}. {moves}: no input moves x0's cell, so no tau helps.", numbers)
    if found["eta_factor"] >= 1:
        if code == Code.SLOW:
            return None          # it moves far enough: the posts are wide (another finding says so)
        return Finding(code, f"{head}. {moves}: far enough, so the posts are wide.", numbers)
    tau = found["suggested_tau"]
    eta = np.array([round_down(e) for e in model.grid.eta * found["eta_factor"]])
    growth = float(np.prod(model.grid.eta / eta))
    why_aim = (f"A period should carry a cell further than its post is wide, or the environment's pick in the post "
               f"undoes the progress: x0's posts span {show_number(widths[widest])} cells in "
               f"{case.terms.state_names[widest]} (median), so the aim is {show_number(aim)} cells (at least "
               f"{CLEARING_MOVE}: past 1.5 a rigidly moved cell's post clears its own cell, past 2.5 its neighbour too)")
    how = (f"The move in cells is exactly 1/eta: eta times {show_number(found['eta_factor'])} moves that far at "
           f"tau = {show_number(found['tau'])}, with {show_number(growth)} times the cells and posts about as many cells "
           f"wide as now. At tau = {show_number(tau)} they move {show_number(found['x0_move_there'])} and "
           f"{show_number(found['median_move_there'])} cells (measured): cheaper, but the growth bound widens the posts "
           "with tau")
    numbers["suggested_eta"] = eta.tolist()
    return Finding(code, f"{head}. {share[0].upper() + share[1:]}. {moves}. {why_aim}. {how}.", numbers,
                   suggestion=f"{case.terms.eta(eta)}, or {case.terms.tau(tau)}",
                   fix=(f"eta={show_numbers(eta)}, or tau={show_number(tau)}",
                        f"[states] eta = {show_numbers(eta)}, or [dynamics] tau = {show_number(tau)}"))


def _growth_advice(case: _Case, shrink_tau: bool) -> dict:
    model, python, file = case.model, [], []
    bound = str(model.parameters.get("growth_bound", ""))
    if "automatic global" in bound:
        python.append("GrowthBound.automatic(system, domain, local=True) (a bound per cell)")
        file.append("[growth_bound] local = true")
    elif "Metzler" in bound:
        python.append("a tighter L in GrowthBound.metzler(L) (it needs only L_ii >= df_i/dx_i, L_ij >= |df_i/dx_j|), "
                      "or GrowthBound.automatic(system, domain, local=True)")
        file.append('smaller entries of [growth_bound] L, or [growth_bound] kind = "automatic" with local = true')
    if model.construction == "growth-bound" and not model.parameters.get("cell_enclosure"):
        python.append("cell_enclosure=True (each post cut by a validated enclosure of its cell)")
        file.append("[growth_bound] cell_enclosure = true")
    if shrink_tau and model.tau is not None:
        python.append(f"a smaller tau than {show_number(model.tau)} (the bound grows with tau)")
        file.append(f"a smaller [dynamics] tau than {show_number(model.tau)}")
    return case.say("; or ".join(python) or "a tighter growth bound", "; or ".join(file) or "a tighter growth bound")


def _wide_posts(case: _Case, self_covering: bool) -> Finding | None:
    lo, hi, enabled = case.x0_rows()
    period = np.asarray(case.model.grid.period_cells, dtype=np.int32)
    at_x0 = post_widths(lo, hi, period)[enabled]
    x0_median = np.median(at_x0, axis=0) if at_x0.size else np.zeros(case.model.grid.ndim)
    scan = case.scan
    wide = [d for d in range(case.model.grid.ndim) if scan.width_median[d] > WIDE or x0_median[d] > WIDE]
    if not wide:
        return None
    parts = [f"{scan.width_median[d]} cells wide in {case.terms.state_names[d]} ({100 * scan.wider_than_2[d]:.3g}% "
             f"wider than 2; {show_number(x0_median[d])} at x0's cell)" for d in wide]
    sentence = (f"the posts are {'; '.join(parts)} (median {scan.note()}), where a cell moved rigidly covers "
                "1 or 2 cells per dimension (3 when it lands on cell faces): the growth bound widens them")
    numbers = {"median_width": list(scan.width_median), "x0_median_width": x0_median.tolist(),
               "share_wider_than_2": list(scan.wider_than_2), "wide_dims": wide,
               "growth_bound": str(case.model.parameters.get("growth_bound", ""))}
    return Finding(Code.WIDE_POSTS, sentence + ".", numbers, **_growth_advice(case, not self_covering))


def _posts_lose(case: _Case) -> Finding | None:
    result, model = case.result, case.model
    best = None
    for cell in case.cells:
        for j in model.enabled_inputs(int(cell)):
            succ = model.successors(int(cell), int(j))
            n_lose = int((~result.winning[succ]).sum())
            key = (n_lose / succ.size, n_lose, succ.size)   # the least losing share: a post of x0's own cell is no help
            if best is None or key < best[0]:
                best = (key, int(j), int((~result.cells.safe[succ]).sum()))
    if best is None:
        return None
    (_, n_lose, size), j, n_unsafe = best
    need = "win" if result.spec.kind == "safety" else "win (or be target cells)"
    return Finding(Code.POSTS_LOSE,
                   f"the best input at x0's cell, {case.terms.input(model.inputs[j])}, has a post of {_cells(size)}, "
                   f"{n_lose} of which lose ({n_unsafe} unsafe); all cells of a post must {need}.",
                   {"input": model.inputs[j].tolist(), "post_cells": size, "losing_cells": n_lose,
                    "unsafe_cells": n_unsafe, "n_winning": result.n_winning})


def _disabled(case: _Case) -> list[Finding]:
    scan, model, out = case.scan, case.model, []
    disabled = scan.n_pairs - scan.n_enabled
    nonfinite = int(model.parameters.get("n_nonfinite_pairs", 0) or 0)
    if scan.n_pairs and disabled / scan.n_pairs >= 0.1:
        local = "local" in str(model.parameters.get("growth_bound", ""))
        why = "the post leaves the domain" + (" (or, for a local bound, has no enclosure)" if local else "")
        leaving = disabled - (0 if scan.sampled else nonfinite)
        out.append(Finding(Code.LEAVES_DOMAIN,
                           f"{_percent(leaving, scan.n_pairs)} of the pairs of active cells are disabled because {why} "
                           f"({leaving:,} of {scan.n_pairs:,}{', on a sample' if scan.sampled else ''}).",
                           {"disabled_pairs": leaving, "pairs": scan.n_pairs, "sampled": scan.sampled}, cause=False))
    if nonfinite:
        total = model.n_states * model.n_inputs
        out.append(Finding(Code.NONFINITE,
                           f"{nonfinite:,} pairs ({_percent(nonfinite, total)}) are disabled because their successor is "
                           "not finite (nonfinite='unsafe').", {"nonfinite_pairs": nonfinite}, cause=False))
    return out


def _no_target(case: _Case) -> Finding | None:
    result = case.result
    if result.statistics.get("n_target_cells", None) != 0:
        return None
    grid, numbers = case.model.grid, {"n_target_cells": 0}
    boxes = result.spec.target_set.as_boxes()
    if boxes is not None:
        widths = np.max([hi - lo for lo, hi in (b.bounds_in(grid.ndim) for b in boxes)], axis=0)
        eta = np.minimum(grid.eta, [round_down(w / 2) if np.isfinite(w) and w > 0 else e
                                    for w, e in zip(widths, grid.eta)])
        numbers["target_widths"] = widths.tolist()
        return Finding(Code.NO_TARGET, f"no cell counts as target under {result.cells.semantics.value} semantics: "
                       "the target holds no whole safe cell of this grid (a cell of width eta fits in any interval "
                       "twice as wide).", numbers, **case.say(case.terms.eta(eta), case.terms.eta(eta)))
    return Finding(Code.NO_TARGET, "no cell counts as target: the target holds no whole safe cell of this grid.",
                   numbers, **case.say("a smaller eta=", "a smaller [states] eta"))


def _target_narrow(case: _Case) -> Finding | None:
    """A target fewer cells across, in some dimension, than the narrowest post: no post fits in it."""
    result, grid = case.result, case.model.grid
    if result.cells.target is None:
        return None
    target = (result.cells.target & result.cells.safe).reshape(grid.shape)
    if not target.any():
        return None
    runs, narrowest = longest_runs(target, grid.period_cells), case.scan.width_min
    tight = [d for d in range(grid.ndim) if narrowest[d] > runs[d]]
    if not tight:
        return None
    names = case.terms.state_names
    parts = "; ".join(f"at most {_cells(runs[d])} across in {names[d]}, where no post is narrower than {narrowest[d]}"
                      for d in tight)
    # a post's width in cells stays about the same on a finer grid, the target's grows like 1/eta
    eta = grid.eta.copy()
    for d in tight:
        eta[d] = round_down(grid.eta[d] * runs[d] / (narrowest[d] + 1))
    return Finding(Code.TARGET_NARROW,
                   f"the target is {parts} ({case.scan.note()}): no post fits in it, so nothing outside it can be "
                   f"steered in. A post's width in cells stays about the same on a finer grid while the target's "
                   f"grows like 1/eta, so eta {show_numbers(eta)} gives it {', '.join(str(narrowest[d] + 1) for d in tight)} "
                   "cells or so.",
                   {"target_runs": list(runs), "narrowest_post": list(narrowest), "dims": tight},
                   **case.say(case.terms.eta(eta) + " (or a larger target)",
                              case.terms.eta(eta) + " (or a larger target region)"))


def _nothing_wins(case: _Case) -> Finding | None:
    result = case.result
    if result.n_winning:
        return None
    stats = result.statistics
    numbers = {"n_winning": 0, "n_target_cells": stats.get("n_target_cells"), "n_safe_cells": stats.get("n_safe_cells")}
    if result.cells.target is None:
        return Finding(Code.NOTHING_WINS, f"no abstract state can be kept safe ({stats.get('n_safe_cells')} safe "
                       "cells).", numbers)
    return Finding(Code.NOTHING_WINS, f"no abstract state wins outside the target ({stats.get('n_target_cells')} "
                   f"target cells, {stats.get('n_safe_cells')} safe cells).", numbers)


# -- missions -------------------------------------------------------------------------------------------

def positive_labels(node: tuple, negated: bool = False) -> list[str]:
    """The labels a guard's tree asks to hold (those under an even number of negations), in order."""
    if node[0] == "var":
        return [] if negated else [node[1]]
    if node[0] == "not":
        return positive_labels(node[1], not negated)
    found: list[str] = []
    for child in node[1:]:
        if isinstance(child, tuple):
            found += [name for name in positive_labels(child, negated) if name not in found]
    return found


def _graph(automaton):
    """Edges as ``(source, guard, target)`` indices, the depth of each state from the initial one
    (``None``: unreachable) and whether an accepting state is reachable from it."""
    Q = automaton.n_states
    edges = [(automaton.index(s), g, automaton.index(t)) for s, g, t in automaton.transitions]
    depth: list[int | None] = [None] * Q
    depth[automaton.index(automaton.initial)] = 0
    queue = [automaton.index(automaton.initial)]
    while queue:
        s = queue.pop(0)
        for a, _, t in edges:
            if a == s and depth[t] is None:
                depth[t] = depth[s] + 1
                queue.append(t)
    alive = automaton.accepting_mask.copy()
    changed = True
    while changed:
        changed = False
        for a, _, t in edges:
            if alive[t] and not alive[a]:
                alive[a] = changed = True
    return edges, depth, alive


def _stuck(case: _Case) -> Finding | None:
    result = case.result
    automaton, winning = result.automaton, result.winning
    names, Q = automaton.states, automaton.n_states
    counts = winning.reshape(Q, -1).sum(axis=1)
    edges, depth, alive = _graph(automaton)
    per_state = ", ".join(f"{names[s]}: {int(counts[s])}" for s in range(Q))
    numbers: dict = {"n_winning_per_automaton_state": {names[s]: int(counts[s]) for s in range(Q)}}
    starts = sorted({s for _, s in result.initial_states(case.x0)})
    numbers["x0_automaton_states"] = [names[s] for s in starts]
    if starts and not any(alive[s] for s in starts):
        return Finding(Code.AUTOMATON_STUCK, f"x0's labels send the automaton to {names[starts[0]]!r} at once, "
                       "from which no accepting state can be reached.", numbers,
                       **case.say("an x0= outside the labels the mission forbids",
                                  "[simulation] x0 outside the labels the mission forbids"))
    candidates = [s for s in range(Q) if counts[s] == 0 and depth[s] is not None and alive[s]
                  and not automaton.accepting_mask[s] and any(a == s and t != s and counts[t] for a, _, t in edges)]
    start = f"x0 starts in {', '.join(repr(names[s]) for s in starts)}"
    if not candidates:
        safe = result.cells.safe
        nowhere = [name for name, values in result.truth.items()
                   if not np.any((np.asarray(values).reshape(-1) == Truth.INSIDE) & safe)]
        if not nowhere:
            return Finding(Code.AUTOMATON_STUCK, f"{start}; winning product states per automaton state: "
                           f"{per_state}.", numbers)
        shown = ", ".join(nowhere)
        numbers["labels_on_no_safe_cell"] = nowhere
        return Finding(Code.AUTOMATON_STUCK,
                       f"{start}; winning product states per automaton state: {per_state}. {shown} holds on no safe "
                       "cell of the grid (it lies in an obstacle, outside the domain, or is thinner than a cell), so "
                       "the mission can never read it.", numbers,
                       **case.say(f"move or widen the region of {shown}, or a smaller eta=",
                                  f"move or widen [regions] {shown}, or a smaller [states] eta"))
    stuck = max(candidates, key=lambda s: (depth[s], -s))
    moves = automaton.successor_sets(result.truth)[stuck]
    safe = result.cells.safe
    ways = []
    for a, guard, t in edges:
        if a != stuck or t == stuck or not counts[t]:
            continue
        entry = ((moves >> np.uint64(t)) & np.uint64(1)).astype(bool) & safe
        ways.append((depth[t] if depth[t] is not None else Q, t, guard, int(entry.sum()),
                     int((entry & winning[t]).sum())))
    ways.sort(key=lambda w: (w[0], w[1]))
    _, target, guard, n_entry, n_entry_win = ways[0]
    labels = " & ".join(positive_labels(guard.tree)) or str(guard)
    numbers.update(stuck_state=names[stuck], next_state=names[target], guard=str(guard), labels=labels,
                   entry_cells=n_entry, entry_cells_winning=n_entry_win)
    head = (f"{start}; the automaton is stuck in {names[stuck]!r}: 0 winning product states there (per automaton "
            f"state: {per_state}). Its way on reads {labels} (to {names[target]!r}, guard {str(guard)!r})")
    if n_entry == 0:
        return Finding(Code.AUTOMATON_STUCK, f"{head}, which holds on no safe cell of the grid.", numbers,
                       **case.say(f"a smaller eta=, or a larger region for {labels}",
                                  f"a smaller [states] eta, or a larger [regions] {labels}"))
    if n_entry_win == 0:
        after = [text for a, g, t in edges if a == target and t != target and alive[t]
                 for text in [" & ".join(positive_labels(g.tree))] if text]
        rest = after[0] if after else "the rest of the mission"
        numbers["after"] = rest
        n_safe = int(safe.sum())
        return Finding(Code.AUTOMATON_STUCK,
                       f"{head}: {labels} holds on {_cells(n_entry, 'safe cell')}, none of which wins in {names[target]!r} "
                       f"(it wins on {int(counts[target]):,} of the {n_safe:,} safe cells): the run is stuck between "
                       f"{labels} and {rest} (from {labels}, {rest} cannot be forced on this model).",
                       numbers, **case.say(f"a finer eta= (see the posts' findings), fewer obstacles= between {labels} "
                                           f"and {rest}, or other regions for them",
                                           f"a finer [states] eta (see the posts' findings), fewer [specification] "
                                           f"obstacles between {labels} and {rest}, or other [regions] {labels} / {rest}"))
    return Finding(Code.AUTOMATON_STUCK,
                   f"{head}: {n_entry_win} of the {n_entry} safe cells where {labels} holds win in {names[target]!r}, "
                   f"but no cell can be steered into them while in {names[stuck]!r}: {labels} cannot be reached.",
                   numbers, **case.say(f"a finer eta= (see the posts' findings), fewer obstacles= on the way to "
                                       f"{labels}, or another region for it",
                                       f"a finer [states] eta (see the posts' findings), fewer [specification] obstacles "
                                       f"on the way to {labels}, or another [regions] {labels}"))


# -- the two kinds of result ---------------------------------------------------------------------------

def _case(result, x0, system, names, input_names, keys, pair_limit) -> _Case:
    if x0 is None:
        x0 = result.x0
    if x0 is None:
        raise ArgumentTypeError("explain needs x0 (the result has none): result.explain(x0)")
    grid = result.model.grid
    x = float_array(x0, f"x0 (a state of {grid.ndim} numbers)")
    if x.shape != (grid.ndim,) or not np.all(np.isfinite(x)):
        raise ArgumentTypeError(f"x0 must be a finite state of {grid.ndim} numbers, got {np.ravel(x).tolist()}")
    terms = Terms.make(result.model, names, input_names, keys)
    return _Case(result, x, grid.containing_cells(x), terms, system, int(pair_limit))


def _where(case: _Case) -> list[Finding] | None:
    """The findings that say x0 cannot even start (outside, in an obstacle, unsafe, stuck in place)."""
    if case.cells.size == 0:
        return [_outside(case)]
    for check in (_in_obstacle, _unsafe, _no_input):
        found = check(case)
        if found is not None:
            return [found] + (_disabled(case) if found.code == Code.NO_INPUT else [])
    return None


def _losing(case: _Case, first=(), then=()) -> list[Finding]:
    """The findings of a losing x0: where it is, or else ``first`` (the kind of result's own), the
    posts (too short, too wide), ``then`` and the disabled pairs; causes before context."""
    early = _where(case)
    if early is not None:
        return early
    reaching = case.result.cells.kind != "safety"     # staying in one's cell is what safety wants
    own = _too_slow(case) if reaching else None
    found = [check(case) for check in first] + [own, _wide_posts(case, own is not None)]
    found += [check(case) for check in then] + _disabled(case)
    return [f for f in found if f is not None]


def _explanation(case: _Case, value, findings) -> "Explanation":
    return Explanation(tuple(float(v) for v in case.x0), value is not None, tuple(findings), case.terms.keys)


def explain_result(result, x0=None, *, system=None, names: Sequence[str] | None = None,
                   input_names: Sequence[str] | None = None, keys: Keys | str = Keys.PYTHON,
                   pair_limit: int = PAIR_LIMIT) -> Explanation:
    """Why ``x0`` wins or loses for a :class:`~symcontrol.synthesis.results.SynthesisResult`
    (:meth:`~symcontrol.synthesis.results.SynthesisResult.explain`)."""
    case = _case(result, x0, system, names, input_names, keys, pair_limit)
    value = result.value_at(case.x0) if case.cells.size else None
    if value is not None:
        meaning = value_meaning(result.spec.kind)
        target = " outside the target" if result.cells.target is not None else ""
        return _explanation(case, value, [Finding(
            Code.WINS, f"x0 wins with value {value} ({meaning}); {result.n_winning} abstract states win{target}.",
            {"value": value, "n_winning": result.n_winning}, cause=False)])
    return _explanation(case, None, _losing(case, (_no_target, _target_narrow), (_posts_lose, _nothing_wins)))


def explain_mission(result, x0=None, *, system=None, names: Sequence[str] | None = None,
                    input_names: Sequence[str] | None = None, keys: Keys | str = Keys.PYTHON,
                    pair_limit: int = PAIR_LIMIT) -> Explanation:
    """Why ``x0`` wins or loses for a :class:`~symcontrol.synthesis.results.MissionResult`
    (:meth:`~symcontrol.synthesis.results.MissionResult.explain`)."""
    case = _case(result, x0, system, names, input_names, keys, pair_limit)
    value = result.value_at(case.x0) if case.cells.size else None
    if value is not None:
        meaning = value_meaning("mission", result.automaton.acceptance)
        starts = sorted({result.automaton.states[s] for _, s in result.initial_states(case.x0)})
        return _explanation(case, value, [Finding(
            Code.WINS, f"x0 wins with value {value} ({meaning}), starting in automaton state "
                       f"{', '.join(map(repr, starts))}; {result.n_winning} product states win.",
            {"value": value, "n_winning": result.n_winning}, cause=False)])
    return _explanation(case, None, _losing(case, then=(_stuck,)))
