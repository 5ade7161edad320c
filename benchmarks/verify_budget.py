"""Issue 18, item 6: `symcontrol verify` within 5x the time of the solve that made the file.

For each problem file: solve it (abstraction + synthesis, the seconds the file records), then time
the audit as `symcontrol verify` runs it by default (10,000 posts, up to 100 runs, a budget of 5x the
recorded solve time) and without a budget; and 20 closed-loop runs of 300 periods made in lock step
(`simulate_many`, one solve_ivp call a period for all) against the same 20 made one by one
(`simulate`), at the audit's integrator and tolerances. One JSON line per problem: the times, the
ratio of verify's time to the solve's, the runs made, and the lock-step speed-up.

    python benchmarks/verify_budget.py [--runs 100] [examples/two_tanks.toml ...]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import symcontrol as sc
from symcontrol.app.problems import load_problem
from symcontrol.control.auditing import audit
from symcontrol.control.simulation import simulate_many
from symcontrol.dynamics.integrators import SolveIVP

EXAMPLES = Path(__file__).resolve().parents[1] / "src" / "symcontrol" / "examples"


def measure(path: Path, runs: int) -> dict:
    problem = load_problem(path)
    start = time.perf_counter()
    model = problem.build()
    result = problem.synthesize(model)
    solve_seconds = time.perf_counter() - start
    recorded = result.model.seconds + float(result.statistics.get("seconds", 0.0))
    start = time.perf_counter()
    budgeted = audit(result, problem.system, n_runs=runs, seconds=5 * recorded)
    verify_seconds = time.perf_counter() - start
    start = time.perf_counter()
    full = audit(result, problem.system, n_runs=min(runs, 20))
    full_seconds = time.perf_counter() - start
    winning = result.model.grid.point(np.flatnonzero(result.winning)[:: max(1, result.n_winning // 20)][:20])
    integ = SolveIVP(rtol=1e-10, atol=1e-12)
    start = time.perf_counter()
    simulate_many(problem.system, [sc.ConcreteController(result) for _ in winning], winning, max_steps=300,
                  integrator=integ)
    lock_step = time.perf_counter() - start
    start = time.perf_counter()
    for x0 in winning:
        sc.simulate(problem.system, sc.ConcreteController(result), x0, max_steps=300, integrator=integ)
    one_by_one = time.perf_counter() - start
    return {"problem": path.name, "solve_seconds": round(solve_seconds, 3), "recorded_solve_seconds": round(recorded, 3),
            "verify_seconds": round(verify_seconds, 3), "verify_over_solve": round(verify_seconds / recorded, 2),
            "runs_made": budgeted.n_runs, "runs_asked": runs, "unbudgeted_seconds_for_runs": round(full_seconds, 3),
            "unbudgeted_runs": full.n_runs, "runs_of_300_periods": len(winning),
            "lock_step_seconds": round(lock_step, 3), "one_by_one_seconds": round(one_by_one, 3),
            "lock_step_speedup": round(one_by_one / lock_step, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="*", type=Path,
                        default=[EXAMPLES / "two_tanks.toml", EXAMPLES / "pendulum_swingup.toml"])
    parser.add_argument("--runs", type=int, default=100)
    args = parser.parse_args()
    for path in args.problems:
        print(json.dumps(measure(path, args.runs)), flush=True)


if __name__ == "__main__":
    main()
