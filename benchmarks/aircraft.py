"""The aircraft landing of SCOTS v0.2 (8,125,090 states x 16 inputs), with no structure hint.

Builds the model from the pointwise f (compiled, every cell integrated), solves
reachability of the target with the sink-rate condition decided soundly, and
prints one JSON line: n_states, n_inputs, n_transitions, n_winning,
abstraction_seconds, synthesis_seconds, peak_memory_mb, and the target counts
(sound against SCOTS's own reading). ``--scots-rk4`` uses SCOTS's RK4 growth
bound instead of the rigorous matrix exponential (its transition count is the one
SCOTS's manual reports); ``--coarsen k`` multiplies eta by k (a quick check).

    python benchmarks/aircraft.py [--scots-rk4] [--coarsen 2] [--simulate]
"""

from __future__ import annotations

import argparse
import json
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scots-rk4", action="store_true", help="SCOTS's RK4 growth bound (5 substeps)")
    parser.add_argument("--coarsen", type=float, default=1.0, help="multiply eta by this factor")
    parser.add_argument("--substeps", type=int, default=5,
                        help="RK4 substeps of the nominal successors (SCOTS: 5), with a step-doubling margin")
    parser.add_argument("--simulate", action="store_true", help="simulate, audit and plot a landing from X0")
    args = parser.parse_args()

    import numpy as np

    import symcontrol as sc
    from symcontrol.resources import peak_memory_mb
    from symcontrol.systems import aircraft

    eta = [e * args.coarsen for e in aircraft.ETA]
    start = time.perf_counter()
    model = sc.SymbolicModel.growth_bound(aircraft.system(), aircraft.growth_bound(scots_rk4=args.scots_rk4),
                                          aircraft.DOMAIN, eta, aircraft.INPUTS, aircraft.TAU,
                                          measurement_error=aircraft.MEASUREMENT_ERROR,
                                          integrator=sc.RK4(args.substeps))
    abstraction = time.perf_counter() - start
    start = time.perf_counter()
    result = sc.synthesize(model, sc.Reach(aircraft.TARGET))
    synthesis = time.perf_counter() - start
    sound_target = int(result.cells.target.sum())
    record = {
        "n_states": model.n_states, "n_inputs": model.n_inputs, "n_enabled_pairs": model.n_enabled_pairs,
        "n_transitions": model.n_transitions, "n_winning": result.n_winning,
        "abstraction_seconds": round(abstraction, 2), "synthesis_seconds": round(synthesis, 2),
        "peak_memory_mb": round(peak_memory_mb(), 1), "growth_bound": model.parameters["growth_bound"],
        "build_path": model.provenance.get("build_path"), "target_cells_sound": sound_target,
        "target_cells_scots_reading": int(aircraft.scots_target_mask(model.grid).sum()),
        "x0_winning": bool(result.is_winning(aircraft.X0)), "eta": eta, "substeps": args.substeps,
    }
    if args.simulate and record["x0_winning"]:
        traj = sc.simulate(aircraft.system(), result, aircraft.X0, max_steps=2000)
        report = sc.audit(result, aircraft.system(), n_pairs=5000, n_runs=5)
        record.update({"landing_status": traj.status, "landing_seconds": float(traj.times[-1]),
                       "landing_final_state": np.round(traj.states[-1], 4).tolist(),
                       "audit_post_violations": report.post_violations, "audit_run_violations": report.run_violations})
        from symcontrol.plotting import plot_states, save_figure

        save_figure(plot_states(traj, ("V (m/s)", "gamma (rad)", "h (m)"), dims=(2, 0),
                                title="aircraft landing: h and V against t"), "aircraft_landing")
    print(json.dumps(record))


if __name__ == "__main__":
    main()
