"""Missions on the vehicle (exact cover, eta = 0.2): the product with an automaton, per automaton state.

On the periodic vehicle (the paper's D = [0, 10]^2 x [-pi, pi], heading periodic) and,
for comparison, on SCOTS's box [0, 10]^2 x [-3.5, 3.5]: the plain reach-avoid to W,
reach-and-stay (the paper's full specification), the co-safe sequence "visit A, then
B, then W, avoiding the obstacles" and the Büchi patrol "visit A and W infinitely
often". One JSON line each with build and synthesis time, peak memory, the number
of automaton states, time and memory per automaton state, and a closed-loop run
from x0 (the controller with its automaton memory against the true dynamics).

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
    from symcontrol.core.resources import peak_memory_mb
    from symcontrol.systems import vehicle

    inputs = sc.lattice_points(vehicle.INPUT_SET, 0.3)
    labels = {"A": sc.Box(*A, dims=(0, 1)), "B": sc.Box(*B, dims=(0, 1)), "W": vehicle.TARGET}
    specs = {
        "reach-avoid W": sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES),
        "reach-and-stay W": sc.ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES),
        "sequence A, B, W": sc.Mission(sc.sequence("A", "B", "W"), labels, obstacles=vehicle.OBSTACLES),
        "patrol A, W": sc.Mission(sc.patrol("A", "W"), {"A": labels["A"], "W": labels["W"]},
                                  obstacles=vehicle.OBSTACLES),
    }
    for domain_name, domain, periodic in (("[0,10]^2 x [-pi,pi], heading periodic", vehicle.PAPER_DOMAIN, [2]),
                                          ("[0,10]^2 x [-3.5,3.5] (SCOTS), not periodic", vehicle.SCOTS_DOMAIN, [])):
        start = time.perf_counter()
        model = sc.SymbolicModel.growth_bound(vehicle.system(), vehicle.growth_bound(), domain, eta=0.2, inputs=inputs, tau=0.3,
                                              periodic=periodic)
        abstraction = time.perf_counter() - start
        run_specs(sc, vehicle, peak_memory_mb, model, domain_name, abstraction, specs, labels, args.repeat)


def run_specs(sc, vehicle, peak_memory_mb, model, domain_name, abstraction, specs, labels, repeat) -> None:
    for name, spec in specs.items():
        sc.synthesize(model, spec)                         # kernels compiled and loaded before timing
        memory_before = peak_memory_mb()
        best = float("inf")
        for _ in range(max(1, repeat)):
            start = time.perf_counter()
            result = sc.synthesize(model, spec, x0=vehicle.X0)
            best = min(best, time.perf_counter() - start)
        n_states = result.automaton.n_states if isinstance(spec, sc.Mission) else 1
        trajectory = sc.simulate(vehicle.system(), result, vehicle.X0, max_steps=2000) if result.realizable else None
        record = {
            "domain": domain_name,
            "spec": name,
            "n_cells": model.grid.n_cells,
            "n_transitions": model.n_transitions,
            "abstraction_seconds": round(abstraction, 3),
            "synthesis_seconds": round(best, 3),
            "automaton_states": n_states,
            "synthesis_seconds_per_automaton_state": round(best / n_states, 3),
            "peak_memory_mb": round(peak_memory_mb(), 1),
            "peak_memory_growth_mb": round(peak_memory_mb() - memory_before, 1),
            "status": result.status.value,
            "n_winning": result.n_winning,
            "closed_loop": None if trajectory is None else trajectory.status,
            "closed_loop_steps": None if trajectory is None else trajectory.n_steps,
        }
        if isinstance(spec, sc.Mission) and trajectory is not None:
            record["n_winning_per_automaton_state"] = result.statistics["n_winning_per_automaton_state"]
            visits = {}
            for label, region in spec.labels.items():
                inside = np.flatnonzero(region.contains(trajectory.states))
                visits[label] = None if inside.size == 0 else round(float(trajectory.times[inside[0]]), 3)
            record["first_visit_seconds"] = visits
        print(json.dumps(record))


if __name__ == "__main__":
    main()
