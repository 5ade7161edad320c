"""The cart-pole of Barto, Sutton and Anderson (8,622,315 states x 16 inputs = 1.38e8 pairs).

Builds the growth-bound abstraction of :mod:`symcontrol.systems.cartpole` (automatic
interval-Jacobian growth bound, RK4 with a step-doubling margin, flows integrated once
per (v, theta, omega) since f does not read the cart position), solves the safety game
"keep |theta| <= 12 deg and |x| <= 2.4 m forever", simulates the closed loop from X0
and audits the model and the controller against an accurate integration. Prints one
JSON line: n_states, n_inputs, n_enabled_pairs, n_transitions, n_winning,
abstraction_seconds, synthesis_seconds, peak_memory_mb, the build path, whether the
origin and X0 are winning, the run from X0 and the audit's violations.
``--coarsen k`` multiplies eta by k (a quick check: at k = 2 the game is lost everywhere,
at k = 1.6667 it is won from the origin and X0).

    python benchmarks/cartpole.py [--coarsen 2] [--no-simulate] [--audit-pairs 5000] [--audit-runs 5]
    python benchmarks/cartpole.py --scheduler local --workers 2      # the same on a Dask LocalCluster
"""

from __future__ import annotations

import argparse
import json
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--coarsen", type=float, default=1.0, help="multiply eta by this factor")
    parser.add_argument("--no-simulate", action="store_true", help="skip the run from X0 and the audit")
    parser.add_argument("--steps", type=int, default=300, help="sampling periods of the run from X0")
    parser.add_argument("--audit-pairs", type=int, default=5000, help="(cell, input) pairs whose posts are audited")
    parser.add_argument("--audit-runs", type=int, default=5, help="closed-loop runs from random winning states")
    parser.add_argument("--audit-steps", type=int, default=200, help="sampling periods of each audited run")
    parser.add_argument("--scheduler", default=None,
                        help="a Dask scheduler address (tcp://host:port), or 'local' for a LocalCluster")
    parser.add_argument("--workers", type=int, default=2, help="LocalCluster workers (with --scheduler local)")
    parser.add_argument("--worker-memory", default="6GB", help="LocalCluster memory_limit per worker")
    args = parser.parse_args()

    import hashlib

    import numpy as np

    import symcontrol as sc
    from symcontrol.core.resources import peak_memory_mb
    from symcontrol.systems import cartpole

    system = cartpole.system()
    eta = [e * args.coarsen for e in cartpole.ETA]
    client = None if args.scheduler is None else \
        sc.distributed.connect(args.scheduler, n_workers=args.workers, memory_limit=args.worker_memory)
    start = time.perf_counter()
    model = sc.SymbolicModel.growth_bound(system, cartpole.growth_bound(), cartpole.DOMAIN, eta=eta, inputs=cartpole.INPUTS,
                                          tau=cartpole.TAU,
                                          executor=client)
    abstraction = time.perf_counter() - start
    start = time.perf_counter()
    result = sc.synthesize(model, sc.Safety(safe=cartpole.SAFE))
    synthesis = time.perf_counter() - start
    record = {
        "n_states": model.n_states, "n_inputs": model.n_inputs, "n_pairs": model.n_states * model.n_inputs,
        "n_enabled_pairs": model.n_enabled_pairs, "n_transitions": model.n_transitions,
        "n_winning": result.n_winning, "status": str(getattr(result.status, "value", result.status)),
        "abstraction_seconds": round(abstraction, 2), "synthesis_seconds": round(synthesis, 2),
        "peak_memory_mb": round(peak_memory_mb(), 1), "grid_shape": list(model.grid.shape), "eta": eta,
        "tau": cartpole.TAU, "growth_bound": model.parameters.get("growth_bound"),
        "build_path": model.provenance.get("build_path"),
        "origin_winning": bool(result.is_winning((0.0, 0.0, 0.0, 0.0))),
        "x0": list(cartpole.X0), "x0_winning": bool(result.is_winning(cartpole.X0)),
        "post_storage": result.statistics["post_storage"], "synthesis_kernel": result.statistics["synthesis_kernel"],
        "synthesis_iterations": result.statistics["iterations"],
        **{f"{name}_sha256": hashlib.sha256(np.ascontiguousarray(getattr(result, name))).hexdigest()[:16]
           for name in ("winning", "value", "control")},
    }
    if client is not None:
        record.update({key: result.statistics[key] for key in ("rounds_on_workers", "bytes_sent", "bytes_received",
                                                                "seconds_in_rounds")})
        record["worker_peak_memory_mb"] = [round(v / 2**20, 1) for v in sc.distributed.worker_peak_memory(client)]
    if not args.no_simulate and record["x0_winning"]:
        start = time.perf_counter()
        traj = sc.simulate(system, result, cartpole.X0, max_steps=args.steps)
        states = traj.states
        record.update({
            "run_status": traj.status, "run_steps": traj.n_steps,
            "run_max_abs_x": round(float(np.abs(states[:, 0]).max()), 4),
            "run_max_abs_theta_deg": round(float(np.degrees(np.abs(states[:, 2]).max())), 4),
            "run_inside_safe": bool(traj.inside(cartpole.SAFE).all()),
            "run_final_state": np.round(states[-1], 4).tolist(),
        })
        report = sc.audit(result, system, n_pairs=args.audit_pairs, n_runs=args.audit_runs,
                          max_steps=args.audit_steps)
        record.update({"audit_pairs": report.n_pairs, "audit_post_violations": report.post_violations,
                       "audit_worst_post_margin": report.worst_post_margin, "audit_runs": report.n_runs,
                       "audit_run_violations": report.run_violations,
                       "simulate_audit_seconds": round(time.perf_counter() - start, 2)})
    print(json.dumps(record))


if __name__ == "__main__":
    main()
