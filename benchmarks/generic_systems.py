"""Generic systems: a pointwise f(x, u), no structure hints, each case in a fresh process.

Cases (``--cases`` picks some, comma-separated):

``vehicle-scots-generic``
    SCOTS v0.2's vehicle with the SCOTS profile, ``vehicle.f`` pointwise and no
    translation-invariance hint; parity with SCOTS's model and winning set is
    checked, and SCOTS's measured figures are printed beside ours.
``vehicle-automatic``
    The same with the growth bound computed from ``f`` alone
    (:func:`symcontrol.dynamics.growth.automatic_growth_bound`); reports whether
    ``vehicle.X0`` wins and the hand-written bound's winning count.
``switched-foci``
    Liberzon and Morse's two stable foci (:mod:`symcontrol.systems.switched_foci`),
    two modes, tau = 3.7: every post box spans more than 100 cells per axis.
``double-integrator-4d``
    A point mass in the plane (:mod:`symcontrol.systems.double_integrator`),
    reach a corner around an obstacle.
``jet-engine``
    The Moore-Greitzer compressor (:mod:`symcontrol.systems.jet_engine`), whose
    dynamics depend on both states; reach the design point.

The three new systems use the exact cover with symcontrol's default RK4
integration margin and guaranteed semantics; the vehicle cases use the SCOTS
profile (no integration margin, SCOTS semantics).

Each case runs once in a child process to fill numba's on-disk kernel cache,
then once more in a fresh child, which is the one timed:

* ``fresh_process_seconds``: from just before the child is launched to the end of
  synthesis (interpreter start and imports included; ``import_seconds`` is the
  import of symcontrol, ``runtime_start_seconds`` numba's one-time JIT runtime
  start, timed on a trivial kernel as in ``vehicle_scots.py``);
* ``abstraction_seconds``, ``synthesis_seconds``: the best of ``--repeat`` builds and
  solves in that process (the machine is a shared VM; the first run's own figures
  are ``first_abstraction_seconds`` and ``first_synthesis_seconds``);
* ``peak_memory_mb``: the child's peak resident set size at the end of the first
  synthesis (before the repeats).

After the figures are taken, the child audits the model (not timed): random
enabled (cell, input) pairs, a random point of the cell (radius eta/2 + z, z the
model's measurement error), integrated by ``solve_ivp`` (DOP853, rtol 1e-10,
atol 1e-12, many pairs stacked into one ODE) with a numpy right-hand side
written apart from ``f``; a successor counts as a violation when it lies
outside the union of the cells of its post box, grown by z.

One JSON line per case on stdout.

    python benchmarks/generic_systems.py [--cases vehicle-scots-generic,jet-engine] [--samples 100000] [--quick]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass, field

#: SCOTS v0.2 on the vehicle example, measured on this machine.
SCOTS = {"abstraction_seconds": 2.14, "synthesis_seconds": 0.154, "peak_memory_mb": 260.0}
#: SCOTS v0.2's vehicle model and winning set.
PARITY = {"n_states": 91_035, "n_transitions": 35_772_302, "n_winning_outside_target": 48_018}

AUDIT_BATCH = 2000
QUICK_SAMPLES = 2000


@dataclass
class Case:
    """One benchmark problem: the model's ingredients, the specification and the audit's rhs."""

    system: object
    growth_bound: object
    growth_kind: str  # "user" or "automatic"
    domain: object
    eta: object
    inputs: object
    tau: float
    spec: object
    semantics: str | None      # None: the model's own reading (SCOTS's, for the SCOTS profile)
    audit_rhs: object  # numpy rhs(x (P, n), u (P, m)), written apart from the pointwise f
    options: dict = field(default_factory=dict)  # more keywords of SymbolicModel.growth_bound
    x0: tuple | None = None


# -- cases (built in the child: they import symcontrol) --------------------------------------------
def vehicle_case(growth_bound, growth_kind: str) -> Case:
    import symcontrol as sc
    from symcontrol.specs.spec import ReachAvoid
    from symcontrol.systems import vehicle

    system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    return Case(system, growth_bound, growth_kind, vehicle.SCOTS_DOMAIN, 0.2,
                sc.lattice_points(vehicle.INPUT_SET, 0.3), 0.3,
                ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES), None, vehicle.rhs,
                {"profile": sc.SCOTS, "avoid": vehicle.OBSTACLES}, vehicle.X0)


def vehicle_scots_generic() -> Case:
    from symcontrol.systems import vehicle

    return vehicle_case(vehicle.growth_bound(), "user")


def vehicle_automatic() -> Case:
    from symcontrol.dynamics.growth import automatic_growth_bound
    from symcontrol.systems import vehicle

    return vehicle_case(automatic_growth_bound(vehicle.f, 3, vehicle.SCOTS_DOMAIN), "automatic")


def switched_foci() -> Case:
    import symcontrol as sc
    from symcontrol.specs.spec import Reach
    from symcontrol.systems import switched_foci as sf

    # tau = 3.7 makes e^{L_p tau} ~ 130: a cell's post box spans 111 x 158 (or 158 x 111) cells.
    # The target is wider than two boxes, so the winning set grows step by step.
    return Case(sf.system(), sf.growth_bound(), "user", sc.Box([-4.0, -4.0], [4.0, 4.0]), 0.0125,
                sf.MODES, 3.7, Reach(sc.Box([-2.25, -2.25], [2.25, 2.25])), "guaranteed", sf.rhs,
                x0=(3.5, -3.5))


def double_integrator_4d() -> Case:
    import symcontrol as sc
    from symcontrol.specs.spec import ReachAvoid
    from symcontrol.systems import double_integrator as di

    wall = sc.Box([2.4, 1.2], [3.6, 4.8], dims=(0, 1))
    domain = sc.Box([0.0, 0.0, -1.0, -1.0], [6.0, 6.0, 1.0, 1.0])       # 31 x 31 x 11 x 11 states
    return Case(di.system(), di.growth_bound(), "user", domain, 0.2, sc.lattice_points(di.INPUT_SET, 0.5), 0.5,
                ReachAvoid(sc.Box([4.2, 4.2], [6.0, 6.0], dims=(0, 1)), obstacles=wall), "guaranteed", di.rhs,
                {"avoid": wall}, x0=(0.5, 0.5, 0.0, 0.0))


def jet_engine() -> Case:
    import symcontrol as sc
    from symcontrol.specs.spec import Reach
    from symcontrol.systems import jet_engine as je

    return Case(je.system(), je.growth_bound(), "user", sc.Box([-1.0, -1.0], [1.0, 1.0]), 0.02,
                sc.lattice_points(je.INPUT_SET, 0.125), 0.2, Reach(sc.Box([-0.1, -0.1], [0.1, 0.1])), "guaranteed",
                je.rhs, x0=(0.6, -0.6))


CASES = {
    "vehicle-scots-generic": vehicle_scots_generic,
    "vehicle-automatic": vehicle_automatic,
    "switched-foci": switched_foci,
    "double-integrator-4d": double_integrator_4d,
    "jet-engine": jet_engine,
}


# -- the child: one case, timed, then audited ------------------------------------------------------
def child(name: str, launched_at: float, samples: int, warm_only: bool, seed: int, repeat: int = 3) -> dict:
    start = time.perf_counter()
    import numpy as np

    import symcontrol as sc
    from symcontrol.kernels import fixpoint
    from symcontrol.core.resources import peak_memory_mb
    from symcontrol.synthesis.solve import synthesize

    imported = time.perf_counter()
    # numba starts its JIT runtime on the first compiled call of a process, whatever the function.
    fixpoint.local_strides(np.array([2, 3], dtype=np.int64))
    runtime = time.perf_counter()
    case = CASES[name]()
    a0 = time.perf_counter()
    model = sc.SymbolicModel.growth_bound(case.system, case.growth_bound, case.domain, eta=case.eta, inputs=case.inputs,
                                          tau=case.tau, **case.options)
    a1 = time.perf_counter()
    result = synthesize(model, case.spec, semantics=case.semantics)
    s1 = time.perf_counter()
    fresh = time.time() - launched_at
    peak = peak_memory_mb()
    # The machine is a shared VM: the first run is the fresh-process figure, the best of `repeat`
    # runs (same process, same model) the abstraction and synthesis figures.
    first = (a1 - a0, s1 - a1)
    best = first
    for _ in range(repeat - 1):
        t0 = time.perf_counter()
        again = sc.SymbolicModel.growth_bound(case.system, case.growth_bound, case.domain, eta=case.eta, inputs=case.inputs,
                                              tau=case.tau, **case.options)
        t1 = time.perf_counter()
        synthesize(again, case.spec, semantics=case.semantics)
        t2 = time.perf_counter()
        del again
        if (t2 - t0) < sum(best):
            best = (t1 - t0, t2 - t1)

    record = {
        "case": name,
        "n_states": model.n_states,
        "n_inputs": model.n_inputs,
        "n_transitions": model.n_transitions,
        "n_winning_in_target": result.statistics["n_winning_in_target"],
        "abstraction_seconds": round(best[0], 4),
        "synthesis_seconds": round(best[1], 4),
        "first_abstraction_seconds": round(first[0], 4),
        "first_synthesis_seconds": round(first[1], 4),
        "repeats": repeat,
        "fresh_process_seconds": round(fresh, 3),
        "import_seconds": round(imported - start, 3),
        "runtime_start_seconds": round(runtime - imported, 3),
        "peak_memory_mb": round(peak, 1),
        "structure_hints": [f"translation_invariant={list(case.system.translation_invariant)}"]
        if case.system.translation_invariant else [],
        "growth_bound": case.growth_kind,
        "synthesis_kernel": kernel_name(result.statistics.get("synthesis_kernel", "frontier")),
        "status": result.status,
        "n_winning_outside_target": result.n_winning,
        "iterations": result.statistics["iterations"],
        "max_box_cells_per_axis": max_box_cells(model).tolist(),
    }
    if case.x0 is not None:
        record["x0_winning"] = bool(result.is_winning(case.x0))
    if warm_only:
        return record
    record.update(case_extras(name, record, model, result))
    audit_start = time.perf_counter()
    violations, slack = audit(model, case.audit_rhs, samples, np.random.default_rng(seed))
    record["monte_carlo_samples"] = samples
    record["monte_carlo_violations"] = violations
    record["monte_carlo_min_slack_cells"] = float(f"{slack:.3g}")
    record["monte_carlo_seconds"] = round(time.perf_counter() - audit_start, 2)
    return record


def kernel_name(kernel) -> str:
    """The kernel as its name (statistics may hold the enum or its value)."""
    return str(getattr(kernel, "value", kernel))


def max_box_cells(model):
    """The largest post box over the enabled pairs, in cells per axis."""
    import numpy as np

    enabled = model.enabled_mask()
    width = model.post[:, :, 1, :].astype(np.int64) - model.post[:, :, 0, :] + 1
    return width[enabled].max(axis=0) if enabled.any() else np.zeros(model.grid.ndim, dtype=np.int64)


def case_extras(name: str, record: dict, model, result) -> dict:
    """Parity, SCOTS's figures and goals; for the automatic bound, the hand-written bound's winning set."""
    total = record["abstraction_seconds"] + record["synthesis_seconds"]
    if name == "vehicle-scots-generic":
        scots_total = SCOTS["abstraction_seconds"] + SCOTS["synthesis_seconds"]
        return {
            "parity_ok": (model.n_states, model.n_transitions, result.n_winning)
            == (PARITY["n_states"], PARITY["n_transitions"], PARITY["n_winning_outside_target"]),
            "scots_abstraction_seconds": SCOTS["abstraction_seconds"],
            "scots_synthesis_seconds": SCOTS["synthesis_seconds"],
            "scots_peak_memory_mb": SCOTS["peak_memory_mb"],
            "speedup_vs_scots": round(scots_total / total, 2),
            "memory_ratio_vs_scots": round(record["peak_memory_mb"] / SCOTS["peak_memory_mb"], 3),
            "goals": {"abstraction_plus_synthesis_le_1.15s": total <= 1.15,
                      "peak_memory_lt_260mb": record["peak_memory_mb"] < 260.0,
                      "fresh_process_lt_2.3s": record["fresh_process_seconds"] < 2.3},
        }
    if name == "vehicle-automatic":
        hand = hand_written_vehicle()
        return {"n_winning_hand_written": hand.n_winning,
                "n_winning_outside_target_hand_written": hand.n_winning}
    goals = {"synthesis_lt_abstraction": record["synthesis_seconds"] < record["abstraction_seconds"]}
    if model.n_transitions < 10**6:
        goals["fresh_process_lt_1s"] = record["fresh_process_seconds"] < 1.0
    return {"goals": goals}


def hand_written_vehicle():
    import symcontrol as sc
    from symcontrol.synthesis.solve import synthesize

    case = vehicle_scots_generic()
    model = sc.SymbolicModel.growth_bound(case.system, case.growth_bound, case.domain, eta=case.eta, inputs=case.inputs,
                                          tau=case.tau, **case.options)
    return synthesize(model, case.spec, semantics=case.semantics)


def audit(model, rhs, samples: int, rng) -> tuple[int, float]:
    """Successors of random concrete states outside their post boxes: ``(count, least slack in cells)``.

    Pairs: a random active cell with an enabled input, then a random enabled input of it;
    the state uniform in the cell of radius eta/2 + z. The slack is the distance of the
    successor to the nearest face of the grown cell union, in grid spacings (negative
    when outside).
    """
    import numpy as np
    from scipy.integrate import solve_ivp

    grid = model.grid
    n, eta, z = grid.ndim, grid.eta, model.measurement_error
    enabled = model.enabled_mask()
    cells = np.flatnonzero(model.active & enabled.any(axis=1))
    violations, least = 0, np.inf
    for begin in range(0, samples, AUDIT_BATCH):
        p = min(AUDIT_BATCH, samples - begin)
        state = cells[rng.integers(cells.size, size=p)]
        choices = enabled[state]
        pick = np.floor(rng.random(p) * choices.sum(axis=1)).astype(np.int64)
        j = np.argmax(np.cumsum(choices, axis=1) > pick[:, None], axis=1)
        x = grid.point(state) + rng.uniform(-1.0, 1.0, size=(p, n)) * (eta / 2 + z)
        u = model.inputs[j]

        def stacked(_t, y, u=u, p=p):
            return rhs(y.reshape(p, n), u).ravel()

        sol = solve_ivp(stacked, (0.0, model.tau), x.ravel(), method="DOP853", rtol=1e-10, atol=1e-12)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        successor = sol.y[:, -1].reshape(p, n)
        multi = grid.multi_index(state)
        box = model.post[state, j].astype(np.int64)
        lower = grid.first + (multi + box[:, 0]) * eta - eta / 2 - z
        upper = grid.first + (multi + box[:, 1]) * eta + eta / 2 + z
        slack = np.minimum(successor - lower, upper - successor) / eta
        violations += int(np.count_nonzero(np.any(slack < 0, axis=1)))
        least = min(least, float(slack.min()))
    return violations, least


# -- the parent -------------------------------------------------------------------------------------
def run_child(name: str, samples: int, warm_only: bool, seed: int, repeat: int = 3) -> dict:
    args = [sys.executable, __file__, "--child", name, "--samples", str(samples), "--seed", str(seed),
            "--repeat", str(repeat)]
    if warm_only:
        args.append("--warm-only")
    launched = time.time()
    out = subprocess.run(args + ["--launched-at", repr(launched)], capture_output=True, text=True)
    lines = out.stdout.strip().splitlines()
    if out.returncode != 0 or not lines:
        tail = (out.stderr.strip().splitlines() or ["no output"])[-1]
        return {"case": name, "error": f"child exited with {out.returncode}: {tail}"}
    return json.loads(lines[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated, from: " + ", ".join(CASES))
    parser.add_argument("--samples", type=int, default=100_000, help="Monte Carlo pairs per case")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3,
                        help="abstraction + synthesis runs per fresh process; the best is reported")
    parser.add_argument("--quick", action="store_true",
                        help=f"smoke run: {QUICK_SAMPLES} samples, no cache-warming run first")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--launched-at", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--warm-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()

    if args.child:
        try:
            record = child(args.child, args.launched_at, args.samples, args.warm_only, args.seed, args.repeat)
        except Exception as exc:  # a case that cannot run (e.g. a module not written yet) is reported, not fatal
            record = {"case": args.child, "error": f"{type(exc).__name__}: {exc}"}
            traceback.print_exc()
        print(json.dumps(record))
        return

    names = [name.strip() for name in args.cases.split(",") if name.strip()]
    unknown = [name for name in names if name not in CASES]
    if unknown:
        parser.error(f"unknown case(s) {', '.join(unknown)}; known: {', '.join(CASES)}")
    samples = QUICK_SAMPLES if args.quick and args.samples == parser.get_default("samples") else args.samples
    for name in names:
        if not args.quick:
            warm = run_child(name, samples, True, args.seed, 1)
            if "error" in warm:
                print(json.dumps(warm), flush=True)
                continue
        record = run_child(name, samples, False, args.seed, args.repeat)
        if args.quick:
            record["quick"] = True
        print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
