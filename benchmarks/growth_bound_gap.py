"""Issue 18, item 1: the automatic growth bound against a hand-written Metzler bound.

A Dubins car (x' = v cos theta, y' = v sin theta, theta' = omega, v = 1, omega in {-1, -0.5, 0, 0.5, 1})
between two walls, reach-avoid to a box C. The hand-written bound is the textbook Metzler matrix
``L = [[0, 0, |v|], [0, 0, |v|], [0, 0, 0]]``; the automatic one is derived from f alone by interval
Jacobians (``GrowthBound.automatic``, global and local). The trap the issue reports: a bound that
widens the heading's cell at omega = 0 (an ulp above r0 is enough) gives three heading cells per post
instead of one, and the car can no longer hold a heading. A second case turns at a rate that depends
on the heading (theta' = omega (1 + cos(theta) / 10)), stationary in theta at omega = 0 only through
the product 0 * (1 + cos(theta) / 10), which interval arithmetic must keep exactly 0.

One JSON line per (case, bound): transitions, winning states, successors of one pair at omega = 0,
seconds, and the ratio of winning states to the Metzler bound's of the same case (goal: >= 0.95).

    python benchmarks/growth_bound_gap.py [--eta 0.2]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import symcontrol as sc

WALLS = sc.BoxUnion([sc.Box([3, 0], [3.4, 6], dims=[0, 1]), sc.Box([6.6, 4], [7, 10], dims=[0, 1])])
TARGET = sc.Box([4.5, 8], [5.5, 9], dims=[0, 1])
DOMAIN = sc.Box([0, 0, -math.pi], [10, 10, math.pi])
INPUT_SET = sc.Box([1, -1], [1, 1])


def dubins(x, u):
    return (u[0] * math.cos(x[2]), u[0] * math.sin(x[2]), u[1])


def dubins_heading_rate(x, u):
    return (u[0] * math.cos(x[2]), u[0] * math.sin(x[2]), u[1] * (1 + math.cos(x[2]) / 10))


def hand_bound(turn_slope: float) -> sc.GrowthBound:
    """|d f_xy / d theta| <= |v|; |d f_theta / d theta| <= |omega| turn_slope (0 for the plain car)."""
    return sc.GrowthBound.metzler(lambda u: np.array([[0, 0, abs(u[0])], [0, 0, abs(u[0])],
                                                      [0, 0, abs(u[1]) * turn_slope]]))


def run(name: str, f, turn_slope: float, eta: float) -> None:
    system = sc.ControlSystem(f, 3, 2, input_set=INPUT_SET, name=name)
    inputs = sc.lattice_points(INPUT_SET, [1, 0.5])
    spec = sc.ReachAvoid(TARGET, obstacles=WALLS)
    bounds = {"metzler (by hand)": hand_bound(turn_slope),
              "automatic": sc.GrowthBound.automatic(system, DOMAIN),
              "automatic, local": sc.GrowthBound.automatic(system, DOMAIN, local=True)}
    baseline = None
    for label, bound in bounds.items():
        start = time.perf_counter()
        model = sc.SymbolicModel.growth_bound(system, bound, DOMAIN, eta=[eta, eta, eta], inputs=inputs, tau=0.3,
                                              periodic=[2], avoid=spec)
        result = sc.synthesize(model, spec)
        seconds = time.perf_counter() - start
        cell = int(model.grid.locate(np.array([[5.0, 5.0, 0.05]]))[0])
        straight = int(np.flatnonzero(inputs[:, 1] == 0)[0])
        if baseline is None:
            baseline = result.n_winning
        print(json.dumps({"case": name, "bound": label, "eta": eta, "n_transitions": model.n_transitions,
                          "n_winning": result.n_winning, "successors_at_omega_0": len(model.successors(cell, straight)),
                          "winning_ratio_to_metzler": round(result.n_winning / baseline, 4) if baseline else None,
                          "seconds": round(seconds, 3)}), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--eta", type=float, default=0.2)
    args = parser.parse_args()
    run("dubins", dubins, 0.0, args.eta)
    run("dubins, heading-dependent turn rate", dubins_heading_rate, 0.1, args.eta)


if __name__ == "__main__":
    main()
