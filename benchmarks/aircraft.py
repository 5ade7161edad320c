"""The aircraft landing of SCOTS v0.2 (8,125,090 states x 16 inputs), with no structure hint.

Builds the model from the pointwise f (the builder detects that f never reads the
altitude and integrates once per (V, gamma)), solves reachability of the target with
the sink-rate condition decided soundly, and prints one JSON line: n_states, n_inputs,
n_transitions, n_winning, abstraction_seconds, synthesis_seconds, peak_memory_mb, the
target counts (sound against SCOTS's own reading), where the post boxes lived and
hashes of the winning set, values and inputs (equal hashes: the same controller).
``--scots-rk4`` uses SCOTS's RK4 growth bound instead of the rigorous matrix
exponential, ``--scots-profile`` builds with SCOTS's whole profile and prints the
sizes only, ``--coarsen k`` multiplies eta by k (a quick check), ``--budget`` sets the
memory budget (post boxes go to disk above it), ``--fine`` halves the spacing (8 GB
budget), ``--scheduler`` builds and solves on a Dask cluster.

    python benchmarks/aircraft.py [--scots-rk4] [--coarsen 2] [--simulate] [--budget 0.5GB] [--fine --budget 8GB]
    python benchmarks/aircraft.py --fine --scheduler local --workers 2 --worker-memory 6GB
    python benchmarks/aircraft.py --compare coarse.npz fine.npz      # winning sets saved by --winning-out
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time


def compare(coarse_file: str, fine_file: str) -> dict:
    """Winning volumes of two grids, and which share of each grid's winning cells has its centre
    in a winning cell of the other."""
    import numpy as np

    def load(path):
        data = np.load(path)
        shape = tuple(int(v) for v in data["shape"])
        winning = np.unpackbits(data["winning"])[: int(np.prod(shape))].astype(bool).reshape(shape)
        return winning, data["first"], data["eta"]

    def centres_won(a, b):
        """Share of a's winning cells whose centre lies in a winning cell of b (or outside b's grid: no)."""
        wa, fa, ea = a
        wb, fb, eb = b
        idx = np.argwhere(wa)
        j = np.rint((fa + idx * ea - fb) / eb).astype(np.int64)
        inside = np.all((j >= 0) & (j < np.asarray(wb.shape)), axis=1)
        hit = np.zeros(len(idx), dtype=bool)
        hit[inside] = wb[tuple(j[inside].T)]
        return float(hit.mean())

    c, f = load(coarse_file), load(fine_file)
    volume = lambda run: float(run[0].sum() * np.prod(run[2]))
    return {"coarse_winning": int(c[0].sum()), "fine_winning": int(f[0].sum()),
            "coarse_volume": volume(c), "fine_volume": volume(f), "volume_ratio": volume(f) / volume(c),
            "coarse_centres_in_fine_winning": centres_won(c, f), "fine_centres_in_coarse_winning": centres_won(f, c)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scots-rk4", action="store_true", help="SCOTS's RK4 growth bound (5 substeps)")
    parser.add_argument("--coarsen", type=float, default=1.0, help="multiply eta by this factor")
    parser.add_argument("--substeps", type=int, default=5,
                        help="RK4 substeps of the nominal successors (SCOTS: 5), with a step-doubling margin")
    parser.add_argument("--simulate", action="store_true", help="simulate, audit and plot a landing from X0")
    parser.add_argument("--fine", action="store_true",
                        help="half the grid spacing in every axis (64e6 states; an 8 GB budget unless given)")
    parser.add_argument("--budget", help="memory budget, e.g. 0.5GB or 8GB (symcontrol.set_memory_budget)")
    parser.add_argument("--storage", default=None,
                        help="'memory', or a directory for the post boxes (default: memory if they fit the budget)")
    parser.add_argument("--scheduler", default=None,
                        help="a Dask scheduler address (tcp://host:port), or 'local' for a LocalCluster")
    parser.add_argument("--workers", type=int, default=2, help="LocalCluster workers (with --scheduler local)")
    parser.add_argument("--worker-memory", default="6GB", help="LocalCluster memory_limit per worker")
    parser.add_argument("--winning-out", default=None, help="save the winning mask here (.npz, with the grid)")
    parser.add_argument("--scots-profile", action="store_true",
                        help="build with SCOTS's whole profile (its cover, RK4 growth bound, no invariance "
                             "detection) and print the sizes only")
    parser.add_argument("--compare", nargs=2, metavar=("COARSE.npz", "FINE.npz"),
                        help="compare two runs' winning sets (saved with --winning-out) and exit")
    args = parser.parse_args()
    if args.compare:
        print(json.dumps(compare(*args.compare)))
        return
    if args.fine:
        args.coarsen *= 0.5
        if args.budget is None and args.scheduler is None:
            args.budget = "8GB"           # the budget for the fine grid (its boxes alone take 6.2 GB)

    import numpy as np

    import symcontrol as sc
    from symcontrol.core.resources import peak_memory_mb
    from symcontrol.systems import aircraft

    if args.budget:
        sc.set_memory_budget(args.budget)
    eta = [e * args.coarsen for e in aircraft.ETA]
    client = None if args.scheduler is None else \
        sc.distributed.connect(args.scheduler, n_workers=args.workers, memory_limit=args.worker_memory)
    if args.scots_profile:
        start = time.perf_counter()
        model = sc.SymbolicModel.growth_bound(aircraft.system(), aircraft.growth_bound(scots_rk4=True),
                                              aircraft.DOMAIN, eta=eta, inputs=aircraft.INPUTS, tau=aircraft.TAU,
                                              measurement_error=aircraft.MEASUREMENT_ERROR,
                                              profile=sc.SCOTS(substeps=5), storage=args.storage)
        print(json.dumps({"profile": "scots", "n_states": model.n_states, "n_inputs": model.n_inputs,
                          "n_enabled_pairs": model.n_enabled_pairs, "n_transitions": model.n_transitions,
                          "abstraction_seconds": round(time.perf_counter() - start, 2),
                          "build_path": model.provenance.get("build_path"),
                          "peak_memory_mb": round(peak_memory_mb(), 1)}))
        return
    start = time.perf_counter()
    model = sc.SymbolicModel.growth_bound(aircraft.system(), aircraft.growth_bound(scots_rk4=args.scots_rk4),
                                          aircraft.DOMAIN, eta=eta, inputs=aircraft.INPUTS, tau=aircraft.TAU,
                                          measurement_error=aircraft.MEASUREMENT_ERROR,
                                          integrator=sc.RK4(args.substeps), storage=args.storage,
                                          executor=client)
    abstraction = time.perf_counter() - start
    start = time.perf_counter()
    result = sc.synthesize(model, sc.Reach(aircraft.TARGET))
    synthesis = time.perf_counter() - start
    sound_target = int(result.cells.target.sum())
    scots_target = int(aircraft.scots_target_mask(model.grid).sum())
    x0_winning = bool(result.is_winning(aircraft.X0))
    record = {
        "n_states": model.n_states, "n_inputs": model.n_inputs, "n_enabled_pairs": model.n_enabled_pairs,
        "n_transitions": model.n_transitions, "n_winning": result.n_winning,
        "abstraction_seconds": round(abstraction, 2), "synthesis_seconds": round(synthesis, 2),
        "peak_memory_mb": round(peak_memory_mb(), 1), "growth_bound": model.parameters["growth_bound"],
        "build_path": model.provenance.get("build_path"), "target_cells_sound": sound_target,
        "target_cells_scots_reading": scots_target, "x0_winning": x0_winning, "eta": eta, "substeps": args.substeps,
        "post_storage": result.statistics["post_storage"], "memory_budget_mb": round(sc.memory_budget() / 1e6, 1),
        "synthesis_iterations": result.statistics["iterations"],
        "synthesis_kernel": result.statistics["synthesis_kernel"],
        **{f"{name}_sha256": hashlib.sha256(np.ascontiguousarray(getattr(result, name))).hexdigest()[:16]
           for name in ("winning", "value", "control")},
    }
    if client is not None:
        record.update({key: result.statistics[key] for key in ("rounds_on_workers", "bytes_sent", "bytes_received",
                                                                "seconds_in_rounds")})
        record["workers"] = len(model.chunks)
        record["worker_peak_memory_mb"] = [round(v / 2**20, 1) for v in sc.distributed.worker_peak_memory(client)]
    if args.winning_out:
        np.savez_compressed(args.winning_out, winning=np.packbits(result.winning), shape=model.grid.shape,
                            first=model.grid.first, eta=model.grid.eta)
    if args.simulate and record["x0_winning"]:
        traj = sc.simulate(aircraft.system(), result, aircraft.X0, max_steps=2000)
        report = sc.audit(result, aircraft.system(), n_pairs=5000, n_runs=5)
        record.update({"landing_status": traj.status, "landing_seconds": float(traj.times[-1]),
                       "landing_final_state": np.round(traj.states[-1], 4).tolist(),
                       "audit_post_violations": report.post_violations, "audit_run_violations": report.run_violations})
        from symcontrol.io.plotting import plot_states, save_figure

        save_figure(plot_states(traj, ("V (m/s)", "gamma (rad)", "h (m)"), dims=(2, 0),
                                title="aircraft landing: h and V against t"), "aircraft_landing")
    print(json.dumps(record))


if __name__ == "__main__":
    main()
