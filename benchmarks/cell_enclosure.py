"""Issue 17, item 2: how much the intersection with a direct enclosure of each cell saves.

For each nonlinear system, the model is built twice in this process with the default validated
integrator: the growth-bound post boxes alone, and cut by a Taylor enclosure of the whole cell's
reachable set (``cell_enclosure=True``). Both are sound, so is the intersection. One JSON line
per case: transitions and seconds of both, and the fraction of transitions saved.

    python benchmarks/cell_enclosure.py
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

import symcontrol as sc
from symcontrol.app.problems import load_problem
from symcontrol.systems import aircraft, jet_engine, pendulum


EXAMPLES = Path(__file__).resolve().parents[1] / "src" / "symcontrol" / "examples"


def cases():
    unicycle = load_problem(EXAMPLES / "unicycle_patrol.toml")
    # f alone (no closed-form flow), so that the successors are the validated integrator's
    pointwise = sc.ControlSystem(unicycle.system.pointwise, 3, 2, input_set=unicycle.system.input_set,
                                 name="unicycle")
    return {
        "pendulum": (pendulum.system(), pendulum.growth_bound(), pendulum.DOMAIN, pendulum.ETA, pendulum.INPUTS,
                     pendulum.TAU, dict(periodic=pendulum.PERIODIC)),
        "jet-engine": (jet_engine.system(), jet_engine.growth_bound(), sc.Box([-1, -1], [1, 1]), 0.02,
                       np.linspace(-1, 1, 17)[:, None], 0.2, {}),
        "unicycle": (pointwise, sc.GrowthBound.automatic(pointwise, unicycle.domain), unicycle.domain, unicycle.eta,
                     unicycle.inputs, unicycle.tau, dict(periodic=unicycle.periodic)),
        "aircraft": (aircraft.system(), aircraft.growth_bound(), aircraft.DOMAIN, tuple(2 * e for e in aircraft.ETA),
                     aircraft.INPUTS, aircraft.TAU, dict(measurement_error=aircraft.MEASUREMENT_ERROR)),
    }


def main() -> None:
    for name, (system, bound, domain, eta, inputs, tau, options) in cases().items():
        out = {"case": name, "grid_eta": list(np.broadcast_to(eta, (len(domain.lower),)).tolist())}
        for cut in (False, True):
            start = time.perf_counter()
            model = sc.SymbolicModel.growth_bound(system, bound, domain, eta=eta, inputs=inputs, tau=tau,
                                                  cell_enclosure=cut, **options)
            key = "cell_enclosure" if cut else "growth_bound_only"
            out[f"{key}_seconds"] = round(time.perf_counter() - start, 3)
            out[f"{key}_transitions"] = model.n_transitions
            out[f"{key}_verified"] = model.provenance["verified"]
        out["transitions_saved"] = round(1 - out["cell_enclosure_transitions"] / out["growth_bound_only_transitions"], 4)
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
