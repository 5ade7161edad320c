"""The paper's S_qD on the vehicle at eta = theta = epsilon = 0.2, 0.1 and 0.05.

Each resolution runs in its own process so that ``peak_memory_mb`` is that
run's own peak (resident set size of the process, imports included). Compiled
kernels are loaded once on a tiny model before timing; the time to load them
is printed as ``kernel_load_seconds``.

Prints one JSON line per resolution:

    python benchmarks/vehicle_paper.py [--eta 0.2 0.1 0.05]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def run_one(eta: float) -> dict:
    import symcontrol as sc
    from symcontrol.core.resources import peak_memory_mb
    from symcontrol.specs.spec import ReachAndStay, ReachAvoid
    from symcontrol.synthesis.solve import synthesize
    from symcontrol.systems import vehicle

    system = vehicle.system()
    bound = vehicle.delta_fc_bound()
    spec = ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES)

    start = time.perf_counter()
    warm_q = sc.Quantization(tau=0.3, eta=0.5, mu=0.3)
    warm = sc.SymbolicModel.paper(system, bound, warm_q, sc.Box([0, 0, -1], [2, 2, 1]))
    synthesize(warm, spec)
    synthesize(warm, ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    kernel_load = time.perf_counter() - start

    q = sc.Quantization(tau=0.3, eta=eta, mu=0.3, theta=eta, epsilon=eta)
    start = time.perf_counter()
    model = sc.SymbolicModel.paper(system, bound, q, vehicle.PAPER_DOMAIN)
    abstraction = time.perf_counter() - start
    start = time.perf_counter()
    result = synthesize(model, spec)
    synthesis = time.perf_counter() - start
    stay = synthesize(model, ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    return {
        "eta": eta,
        "theta": q.theta,
        "epsilon": q.epsilon,
        "n_states": model.n_states,
        "n_inputs": model.n_inputs,
        "n_enabled_pairs": model.n_enabled_pairs,
        "n_transitions": model.n_transitions,
        "stored_abstraction_mb": round(model.nbytes / 2**20, 1),
        "abstraction_seconds": round(abstraction, 3),
        "synthesis_seconds": round(synthesis, 3),
        "total_seconds": round(abstraction + synthesis, 3),
        "kernel_load_seconds": round(kernel_load, 3),
        "peak_memory_mb": round(peak_memory_mb(), 1),
        "spec": "reach-avoid",
        "semantics": "guaranteed",
        "status": result.status,
        "n_winning": result.n_winning,
        "iterations": result.statistics["iterations"],
        "x0_winning": bool(result.is_winning(vehicle.X0)),
        "reach_and_stay_status": stay.status,
        "reach_and_stay_x0_winning": bool(stay.is_winning(vehicle.X0)),
        "threads": _threads(),
    }


def _threads() -> int:
    import numba

    return int(numba.config.NUMBA_NUM_THREADS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--eta", type=float, nargs="+", default=[0.2, 0.1, 0.05])
    parser.add_argument("--one", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(run_one(args.one)))
        return
    for eta in args.eta:
        out = subprocess.run([sys.executable, __file__, "--one", str(eta)], capture_output=True, text=True,
                             env=os.environ.copy())
        if out.returncode != 0:
            sys.stderr.write(out.stderr)
            raise SystemExit(out.returncode)
        print(out.stdout.strip().splitlines()[-1], flush=True)


if __name__ == "__main__":
    main()
