"""SCOTS v0.2's vehicle example in symcontrol, against SCOTS's measured figures.

SCOTS profile (``profile=sc.SCOTS``): state grid [0,10]^2 x [-3.5,3.5] with eta
0.2, inputs [-1,1]^2 with eta 0.3, tau 0.3, RK4 with 10 substeps, SCOTS's cover
and padding, the 15 obstacles (cell avoided when its centre lies in an obstacle
grown by eta/2 + 1e-10), target [9,9.5] x [0,0.5], reach-avoid.

The headline figures use the vehicle as a user brings it: ``f`` written for one
state (``vehicle.f``), no structure hint, compiled into one fused kernel. Also
timed: the vectorized numpy rhs with the translation-invariance hint (integrated
once per heading) and without it; all three give the same model bit for bit.

Figures printed:
  * warm: abstraction + synthesis with compiled kernels loaded (best of --repeat);
  * first call in a fresh process, kernels loaded from the on-disk cache (numba's one-time
    JIT runtime start in a process, about 0.4 s whatever runs first, is shown apart);
  * first run ever: a fresh process with an empty kernel cache (compilation included);
  * stored abstraction size and the process's peak memory;
  * the exact cover on the same grid: reach-avoid and reach-and-stay.

The last line is one JSON object with the headline figures.

    python benchmarks/vehicle_scots.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

#: SCOTS v0.2 (C++, one thread) on this 2-core machine, as issue 6 reports it (runs interleaved).
SCOTS = {
    "abstraction_seconds": 2.14,
    "synthesis_seconds": 0.154,
    "peak_memory_mb": 260.0,
    "bytes_per_transition": 7.2,
    "n_states": 91_035,
    "n_transitions": 35_772_302,
    "n_winning_outside_target": 48_018,
    "value_at_0.6_0.6_0": 462,
}


def scots_run(kind: str = "generic") -> dict:
    """Build the SCOTS-profile model and solve reach-avoid; returns figures and timings.

    ``kind``: ``generic`` (pointwise f, no hint), ``invariant`` (numpy rhs, translation invariance
    declared) or ``numpy`` (numpy rhs, no hint).
    """
    import symcontrol as sc
    from symcontrol.specs.spec import ReachAvoid
    from symcontrol.synthesis.solve import synthesize
    from symcontrol.systems import vehicle

    if kind == "generic":
        system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    else:
        system = sc.ControlSystem(sc.Vectorized(vehicle.rhs), 3, 2, input_set=vehicle.INPUT_SET,
                                  translation_invariant=(0, 1) if kind == "invariant" else ())
    inputs = sc.lattice_points(vehicle.INPUT_SET, 0.3)
    start = time.perf_counter()
    model = sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2, inputs=inputs, tau=0.3,
                                          profile=sc.SCOTS, avoid=vehicle.OBSTACLES)
    abstraction = time.perf_counter() - start
    start = time.perf_counter()
    result = synthesize(model, ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))  # SCOTS's reading, by profile
    synthesis = time.perf_counter() - start
    cell = model.grid.containing_cells([0.6, 0.6, 0.0])
    return {
        "n_states": model.n_states,
        "n_inputs": model.n_inputs,
        "n_enabled_pairs": model.n_enabled_pairs,
        "n_transitions": model.n_transitions,
        "n_target_cells": result.statistics["n_target_cells"],
        "n_winning_outside_target": result.n_winning,
        "value_at_0.6_0.6_0": int(result.value[cell[0]]),
        "abstraction_seconds": abstraction,
        "synthesis_seconds": synthesis,
        "stored_abstraction_mb": model.nbytes / 2**20,
        "bytes_per_transition": model.nbytes / model.n_transitions,
        "synthesis_kernel": result.statistics.get("synthesis_kernel"),
        "post_checksum": int(model.post.astype("int64").sum() * 31 + model.post[:, :, 1].astype("int64").sum()),
    }


def exact_cover_run() -> dict:
    import symcontrol as sc
    from symcontrol.specs.spec import ReachAndStay, ReachAvoid
    from symcontrol.synthesis.solve import synthesize
    from symcontrol.systems import vehicle

    system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET)
    inputs = sc.lattice_points(vehicle.INPUT_SET, 0.3)
    start = time.perf_counter()
    # Same integrator as SCOTS (RK4, 10 substeps) and no margin, so only the cover differs.
    model = sc.SymbolicModel.growth_bound(system, vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, eta=0.2, inputs=inputs, tau=0.3,
                                          integrator=sc.RK4(10), integration_margin=sc.NoMargin(),
                                          avoid=vehicle.OBSTACLES)
    abstraction = time.perf_counter() - start
    start = time.perf_counter()
    reach = synthesize(model, ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    synthesis = time.perf_counter() - start
    stay = synthesize(model, ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    return {
        "n_transitions": model.n_transitions,
        "abstraction_seconds": abstraction,
        "synthesis_seconds": synthesis,
        "reach_avoid_n_winning_outside_target": reach.n_winning,
        "reach_and_stay_n_winning": stay.n_winning,
        "reach_and_stay_x0_winning": bool(stay.is_winning(vehicle.X0)),
    }


def child(mode: str) -> None:
    """Run in a fresh process; print the wall time of the first abstraction + synthesis."""
    import numpy as np

    start = time.perf_counter()
    import symcontrol  # noqa: F401
    from symcontrol.kernels import fixpoint

    imported = time.perf_counter()
    # numba starts its JIT runtime on the first compiled call of a process, whatever the function;
    # timing a trivial kernel first separates that fixed cost from symcontrol's own work.
    fixpoint.local_strides(np.array([2, 3], dtype=np.int64))
    runtime = time.perf_counter()
    figures = scots_run()
    done = time.perf_counter()
    print(json.dumps({"mode": mode, "import_seconds": imported - start, "runtime_start_seconds": runtime - imported,
                      "run_seconds": done - runtime, "abstraction_seconds": figures["abstraction_seconds"],
                      "synthesis_seconds": figures["synthesis_seconds"]}))


def fresh_process(cache_dir: str | None) -> dict:
    env = os.environ.copy()
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, __file__, "--child", "fresh"], capture_output=True, text=True, env=env)
    if out.returncode != 0:
        sys.stderr.write(out.stderr)
        raise SystemExit(out.returncode)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--skip-numpy", action="store_true", help="do not time the numpy paths")
    args = parser.parse_args()
    if args.child:
        child(args.child)
        return

    with tempfile.TemporaryDirectory(prefix="symcontrol-cold-cache-") as cold:
        first_ever = fresh_process(cold)
    first_cached = fresh_process(None)

    from symcontrol.core.resources import peak_memory_mb

    scots_run()  # load kernels in this process
    runs = [scots_run() for _ in range(args.repeat)]
    best = min(runs, key=lambda r: r["abstraction_seconds"] + r["synthesis_seconds"])
    totals = sorted(r["abstraction_seconds"] + r["synthesis_seconds"] for r in runs)
    peak = peak_memory_mb()
    numpy_runs = {} if args.skip_numpy else {kind: scots_run(kind) for kind in ("invariant", "numpy")}
    exact = exact_cover_run()

    total = best["abstraction_seconds"] + best["synthesis_seconds"]
    scots_total = SCOTS["abstraction_seconds"] + SCOTS["synthesis_seconds"]
    print("SCOTS profile (symcontrol) vs SCOTS v0.2 as measured on a 2-core machine")
    print(f"  states {best['n_states']:,} (SCOTS {SCOTS['n_states']:,}), inputs {best['n_inputs']}, "
          f"transitions {best['n_transitions']:,} (SCOTS {SCOTS['n_transitions']:,})")
    print(f"  winning outside the {best['n_target_cells']} target cells {best['n_winning_outside_target']:,} "
          f"(SCOTS {SCOTS['n_winning_outside_target']:,}); value at (0.6, 0.6, 0) {best['value_at_0.6_0.6_0']} (SCOTS 462)")
    print(f"  warm: abstraction {best['abstraction_seconds']:.3f} s + synthesis {best['synthesis_seconds']:.3f} s "
          f"= {total:.3f} s (SCOTS {scots_total:.2f} s, ratio {scots_total / total:.1f}x)")
    print(f"  first call in a fresh process (kernels from the disk cache): {first_cached['run_seconds']:.3f} s, "
          f"after {first_cached['import_seconds']:.2f} s of imports and {first_cached['runtime_start_seconds']:.2f} s "
          "for numba to start its JIT runtime")
    print(f"  first run with an empty kernel cache (compilation included): {first_ever['run_seconds']:.2f} s "
          f"(+ {first_ever['runtime_start_seconds']:.2f} s runtime start)")
    print(f"  stored abstraction {best['stored_abstraction_mb']:.1f} MB = {best['bytes_per_transition']:.2f} B per "
          f"transition (SCOTS about {SCOTS['bytes_per_transition'] * SCOTS['n_transitions'] / 2**20:.0f} MB, "
          f"{SCOTS['bytes_per_transition']} B per transition)")
    print(f"  peak memory of this process {peak:.0f} MB (SCOTS {SCOTS['peak_memory_mb']:.0f} MB)")
    for kind, run in numpy_runs.items():
        label = "numpy rhs with the translation-invariance hint" if kind == "invariant" else "numpy rhs, no hint"
        print(f"  {label}: abstraction {run['abstraction_seconds']:.2f} s, same model bit for bit: "
              f"{run['post_checksum'] == best['post_checksum']}")
    print("Exact cover, same grid and integrator")
    print(f"  reach-avoid: {exact['reach_avoid_n_winning_outside_target']:,} winning outside the target; "
          f"reach-and-stay: {exact['reach_and_stay_n_winning']:,} winning, x0 winning {exact['reach_and_stay_x0_winning']}")
    print(f"  abstraction {exact['abstraction_seconds']:.3f} s, synthesis {exact['synthesis_seconds']:.3f} s, "
          f"{exact['n_transitions']:,} transitions")
    print(json.dumps({
        "n_states": best["n_states"],
        "n_inputs": best["n_inputs"],
        "n_transitions": best["n_transitions"],
        "n_winning_outside_target": best["n_winning_outside_target"],
        "value_at_0.6_0.6_0": best["value_at_0.6_0.6_0"],
        "abstraction_seconds": round(best["abstraction_seconds"], 4),
        "synthesis_seconds": round(best["synthesis_seconds"], 4),
        "total_seconds": round(total, 4),
        "total_seconds_median": round(totals[len(totals) // 2], 4),
        "total_seconds_max": round(totals[-1], 4),
        "ratio_to_scots": round(scots_total / total, 2),
        "first_call_cached_seconds": round(first_cached["run_seconds"], 3),
        "numba_runtime_start_seconds": round(first_cached["runtime_start_seconds"], 3),
        "first_run_seconds": round(first_ever["run_seconds"] + first_ever["runtime_start_seconds"], 3),
        "stored_abstraction_mb": round(best["stored_abstraction_mb"], 2),
        "bytes_per_transition": round(best["bytes_per_transition"], 3),
        "peak_memory_mb": round(peak, 1),
        "synthesis_kernel": best["synthesis_kernel"],
        "invariant_hint_abstraction_seconds": round(numpy_runs["invariant"]["abstraction_seconds"], 3)
        if numpy_runs else None,
        "numpy_no_hint_abstraction_seconds": round(numpy_runs["numpy"]["abstraction_seconds"], 3)
        if numpy_runs else None,
        "exact_cover_n_winning_outside_target": exact["reach_avoid_n_winning_outside_target"],
        "exact_cover_reach_and_stay_x0_winning": exact["reach_and_stay_x0_winning"],
    }))


if __name__ == "__main__":
    main()
