"""Missions on the vehicle (exact cover, eta = 0.2): the product with an automaton, per automaton state.

Runs the co-safe sequence "visit A, then B, then W, avoiding the obstacles" and,
for comparison, the plain reach-avoid to W on the same model, and prints one
JSON line each with synthesis time, peak memory, the number of automaton states,
and time and memory per automaton state. A closed-loop run from x0 checks the
controller (with its automaton memory) against the true dynamics.

    python benchmarks/missions.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

A = ([1.4, 5.0], [2.0, 5.6])
B = ([6.2, 8.0], [6.8, 8.6])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="synthesis runs; the best time is printed")
    args = parser.parse_args()

    import symcontrol as sc
    from symcontrol.resources import peak_memory_mb
    from symcontrol.systems import vehicle

    inputs = sc.lattice_points(vehicle.INPUT_SET, 0.3)
    start = time.perf_counter()
    model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), vehicle.SCOTS_DOMAIN, 0.2,
                                          inputs, 0.3)
    abstraction = time.perf_counter() - start
    labels = {"A": sc.Box(*A, dims=(0, 1)), "B": sc.Box(*B, dims=(0, 1)), "W": vehicle.TARGET}
    specs = {
        "reach-avoid W": sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES),
        "sequence A, B, W": sc.Mission(sc.sequence("A", "B", "W"), labels, obstacles=vehicle.OBSTACLES),
    }
    for name, spec in specs.items():
        sc.synthesize(model, spec)                         # kernels compiled and loaded before timing
        memory_before = peak_memory_mb()
        best = float("inf")
        for _ in range(max(1, args.repeat)):
            start = time.perf_counter()
            result = sc.synthesize(model, spec, x0=vehicle.X0)
            best = min(best, time.perf_counter() - start)
        n_states = result.automaton.n_states if isinstance(spec, sc.Mission) else 1
        trajectory = sc.simulate(vehicle.system(), result, vehicle.X0, max_steps=2000)
        record = {
            "spec": name,
            "n_cells": model.grid.n_cells,
            "abstraction_seconds": round(abstraction, 3),
            "synthesis_seconds": round(best, 3),
            "automaton_states": n_states,
            "synthesis_seconds_per_automaton_state": round(best / n_states, 3),
            "peak_memory_mb": round(peak_memory_mb(), 1),
            "peak_memory_growth_mb": round(peak_memory_mb() - memory_before, 1),
            "status": result.status.value,
            "n_winning": result.n_winning,
            "closed_loop": trajectory.status,
            "closed_loop_steps": trajectory.n_steps,
        }
        if isinstance(spec, sc.Mission):
            record["n_winning_per_automaton_state"] = result.statistics["n_winning_per_automaton_state"]
            visits = {}
            for label, region in labels.items():
                inside = np.flatnonzero(sc.BoxUnion([region]).contains(trajectory.states))
                visits[label] = None if inside.size == 0 else round(float(trajectory.times[inside[0]]), 3)
            record["first_visit_seconds"] = visits
        print(json.dumps(record))


if __name__ == "__main__":
    main()
