"""Verified against unverified integration: the price of ``sc.Taylor()`` and what it buys.

For each case, in one fresh process, the model is built twice from the same system, growth
bound, grid, inputs and tau:

(a) verified: ``integrator=sc.Taylor()`` (validated interval Taylor series, default settings);
(b) unverified: ``integrator=sc.RK4(10)`` with the default step-doubling margin (an error
    estimate, not a proof).

Each abstraction is timed (the best of ``--repeat`` builds), its transitions counted and the
case's specification solved (guaranteed semantics), reporting whether ``x0`` wins. Then the
verified model goes through the independent certificate, ``symcontrol.app.certify.certify``
(its own mpmath interval Taylor integrator, no code shared with the builder's integration) on
``--certify-samples`` enabled pairs. One JSON line per case on stdout:

``case``, ``grid``, ``grid_note``, ``n_states``, ``n_inputs``, ``tau``, ``growth_bound``,
``verified`` (the verified model's ``provenance.get("verified")``), ``integrator`` and
``unverified_integrator``, ``abstraction_seconds`` and ``unverified_abstraction_seconds``,
``ratio`` (verified / unverified), ``n_transitions``, ``unverified_n_transitions``,
``transitions_ratio``, ``x0_winning``, ``unverified_x0_winning``, ``n_winning`` and
``unverified_n_winning``, ``synthesis_seconds``, ``certify_pairs``, ``certify_failures`` (the
number of failed checks), ``certify_undecided``, ``certify_seconds`` (null where the certificate
cannot be imported; ``certify_error`` where it raised), ``build_path``, ``peak_memory_mb`` (the
child's peak RSS, ``getrusage``; the two models are never alive together).

Cases (``--cases`` picks some, comma-separated):

``vehicle``
    SCOTS v0.2's vehicle, ``vehicle.f`` pointwise with no translation-invariance hint (the
    builder may still detect it), the growth bound computed from ``f`` alone, the exact cover
    (not the SCOTS profile, which forces RK4 without a margin); reach-avoid of W around the
    obstacles from ``vehicle.X0``, on SCOTS's grid (eta = 0.2, 49 inputs, tau = 0.3), quick or not.
``pendulum``
    :mod:`symcontrol.systems.pendulum`, the angle periodic: swing-up from the downward rest to the
    upright band with ``|u| <= 2``, tau = 0.5, on its own grid (256 x 201), quick or not.
``jet-engine``
    :mod:`symcontrol.systems.jet_engine` with its global Metzler bound, as in
    ``benchmarks/generic_systems.py``: reach the design point from (0.6, -0.6), quick or not.
``cartpole``
    :mod:`symcontrol.systems.cartpole` as shipped (declared translation invariant in the cart
    position, automatic growth bound): the safety game from ``cartpole.X0``; its own grid
    (8,622,315 states, 1.1 GB of post boxes per model), ``--quick``: eta times 2 (515,625 states,
    where the game is lost everywhere: x0 does not win).
``aircraft``
    :mod:`symcontrol.systems.aircraft` with its rigorous Metzler bound and measurement error:
    reach the target (sink rate decided soundly) from ``aircraft.X0``; SCOTS's grid (8,125,090
    states, 0.78 GB of post boxes per model), ``--quick``: eta times 2 (1,033,872 states, where x0
    does not win; on eta times 1.25 it does, but that build alone takes 40 s).

The full grids fit (measured on the shared 2-core machine, one model alive at a time): the
aircraft builds in 18-45 s per integrator and peaks at 1.1 GB without the certificate, 4.4 GB with
it (``certify`` lists all 1.1e8 enabled pairs as integers before it samples); the cart-pole builds
in 40-47 s, solves in 23 s and peaks at 3.6 GB with the certificate; each takes 2-4 minutes in all.
The certificate's mpmath integration takes about 0.1 s per pair on the vehicle and the jet engine
and 0.3-0.7 s on the aircraft and the cart-pole, so its sample (``--certify-samples``: 200 by
default, 10 with ``--quick``) sets much of a full run's time: ``certify``'s own default of 1000
would add 5-11 minutes to each of those two.

Each case runs in a fresh child process, which first builds it once with each integrator on a grid
4 times coarser, untimed (``warm_up_seconds``, ``unverified_warm_up_seconds``): numba compiles its
kernels there, or loads them from its on-disk cache, so the timed builds compare integrators, not
compilers (the kernels do not depend on the grid).

    python benchmarks/verified.py [--cases vehicle,pendulum] [--quick] [--repeat 3] [--certify-samples 200]
                                  [--order 12] [--tolerance 1e-6]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path

#: Pairs the certificate checks per case (see the module docstring for its cost).
FULL_CERTIFY_SAMPLES, QUICK_CERTIFY_SAMPLES = 200, 10
#: The untimed warm-up build of each integrator uses eta times this.
WARM_UP_COARSENING = 4.0


@dataclass
class Case:
    """One problem: the model's ingredients, the specification and the initial state."""

    system: object
    growth_bound: object
    growth_kind: str
    domain: object
    eta: object
    inputs: object
    tau: float
    spec: object
    x0: tuple
    grid_note: str
    options: dict = field(default_factory=dict)  # more keywords of SymbolicModel.growth_bound


# -- cases (built in the child: they import symcontrol) --------------------------------------------
def vehicle_case(quick: bool) -> Case:
    import symcontrol as sc
    from symcontrol.systems import vehicle

    # f pointwise, nothing declared; SCOTS's grid is quick already (91,035 states x 49 inputs).
    system = sc.ControlSystem(vehicle.f, 3, 2, input_set=vehicle.INPUT_SET, name="vehicle")
    spec = sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES)
    return Case(system, sc.GrowthBound.automatic(system, vehicle.SCOTS_DOMAIN), "automatic", vehicle.SCOTS_DOMAIN,
                0.2, sc.lattice_points(vehicle.INPUT_SET, 0.3), 0.3, spec, vehicle.X0,
                "SCOTS's grid (eta 0.2 on [0,10]^2 x [-3.5,3.5])", {"avoid": vehicle.OBSTACLES})


def pendulum_case(quick: bool) -> Case:
    from symcontrol.systems import pendulum

    # Its own grid is small (51,456 states x 5 inputs); on 180 x 144 the swing-up is lost.
    return Case(pendulum.system(), pendulum.growth_bound(), "automatic", pendulum.DOMAIN, pendulum.ETA,
                pendulum.INPUTS, pendulum.TAU, pendulum.SPECIFICATION, pendulum.X0,
                "its own grid (eta (2 pi/256, 0.07) on [-pi,pi) x [-7,7], angle periodic)",
                {"periodic": pendulum.PERIODIC})


def jet_engine_case(quick: bool) -> Case:
    import symcontrol as sc
    from symcontrol.systems import jet_engine as je

    return Case(je.system(), je.growth_bound(), "user (global Metzler)", sc.Box([-1.0, -1.0], [1.0, 1.0]), 0.02,
                sc.lattice_points(je.INPUT_SET, 0.125), 0.2, sc.Reach(sc.Box([-0.1, -0.1], [0.1, 0.1])), (0.6, -0.6),
                "generic_systems.py's grid (eta 0.02 on [-1,1]^2)")


def cartpole_case(quick: bool) -> Case:
    import symcontrol as sc
    from symcontrol.systems import cartpole

    # x2 eta: 33 x 25 x 25 x 25 states, where the safety game is lost everywhere (cartpole.py: eta x 1.67
    # still wins from X0, but builds 9e5 states and solves 2.3e8 transitions twice: a minute on 2 cores).
    coarsen = 2.0 if quick else 1.0
    eta = [e * coarsen for e in cartpole.ETA]
    note = "its own grid (Barto, Sutton and Anderson's box, 8.6 M states)" if not quick else "its own eta x 2"
    return Case(cartpole.system(), cartpole.growth_bound(), "automatic", cartpole.DOMAIN, eta, cartpole.INPUTS,
                cartpole.TAU, sc.Safety(safe=cartpole.SAFE), cartpole.X0, note)


def aircraft_case(quick: bool) -> Case:
    import symcontrol as sc
    from symcontrol.systems import aircraft

    coarsen = 2.0 if quick else 1.0
    eta = [e * coarsen for e in aircraft.ETA]
    note = "SCOTS's grid (8.1 M states)" if not quick else "SCOTS's eta x 2"
    return Case(aircraft.system(), aircraft.growth_bound(), "user (Metzler, matrix exponential)", aircraft.DOMAIN,
                eta, aircraft.INPUTS, aircraft.TAU, sc.Reach(aircraft.TARGET), aircraft.X0, note,
                {"measurement_error": aircraft.MEASUREMENT_ERROR})


CASES = {
    "vehicle": vehicle_case,
    "pendulum": pendulum_case,
    "jet-engine": jet_engine_case,
    "cartpole": cartpole_case,
    "aircraft": aircraft_case,
}


# -- the child: one case, both integrators, then the certificate ------------------------------------
def build(case: Case, integrator, repeat: int):
    """The model with ``integrator`` and the best of ``repeat`` build times (one model alive at a time)."""
    import symcontrol as sc

    best, model = math.inf, None
    for _ in range(max(1, repeat)):
        model = None
        start = time.perf_counter()
        model = sc.SymbolicModel.growth_bound(case.system, case.growth_bound, case.domain, eta=case.eta,
                                              inputs=case.inputs, tau=case.tau, integrator=integrator, **case.options)
        best = min(best, time.perf_counter() - start)
    return model, best


def warm_up(case: Case, integrator) -> float:
    """Seconds to build the case on a grid :data:`WARM_UP_COARSENING` times coarser (untimed figures
    follow): numba compiles or loads each kernel once per process, whatever the grid."""
    import numpy as np

    coarse = replace(case, eta=np.asarray(case.eta, dtype=float) * WARM_UP_COARSENING)
    return build(coarse, integrator, 1)[1]


def solve(model, case: Case) -> tuple[bool, int, float]:
    """``(x0 winning, n_winning, seconds)`` of the case's specification on ``model``."""
    import symcontrol as sc

    start = time.perf_counter()
    result = sc.synthesize(model, case.spec)
    return bool(result.is_winning(case.x0)), int(result.n_winning), time.perf_counter() - start


def run_certificate(model, system, samples: int, seed: int) -> dict:
    """The certificate's figures; nulls where it cannot be imported, and its error where it raised."""
    empty = {"certify_pairs": None, "certify_failures": None, "certify_undecided": None, "certify_seconds": None}
    if samples <= 0:
        return empty
    try:
        from symcontrol.app.certify import certify
    except ImportError as missing:
        return {**empty, "certify_error": f"ImportError: {missing}"}
    try:
        report = certify(model, system, samples=samples, seed=seed)
    except Exception as exc:  # the certificate is another engineer's work in progress: report, go on
        traceback.print_exc()
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return {**empty, "certify_error": f"{type(exc).__name__}: {exc} (at {Path(where.filename).name}:{where.lineno} "
                                          f"in {where.name})"}
    record = {"certify_pairs": int(report.pairs), "certify_failures": len(report.failures),
              "certify_undecided": len(getattr(report, "undecided", [])),
              "certify_seconds": round(float(getattr(report, "seconds", float("nan"))), 2)}
    if report.failures:
        record["certify_first_failure"] = {k: str(v) for k, v in report.failures[0].items() if k != "snippet"}
    return record


def ratio(a, b):
    return round(a / b, 3) if b else None


def child(name: str, quick: bool, repeat: int, certify_samples: int, seed: int, order=None, tolerance=None) -> dict:
    import symcontrol as sc
    from symcontrol.core.resources import peak_memory_mb

    case = CASES[name](quick)
    settings = {k: v for k, v in (("order", order), ("tolerance", tolerance)) if v is not None}
    verified_integrator, unverified_integrator = sc.Taylor(**settings), sc.RK4(10)
    warm = {"warm_up_seconds": round(warm_up(case, verified_integrator), 3),
            "unverified_warm_up_seconds": round(warm_up(case, unverified_integrator), 3)}

    model, verified_seconds = build(case, verified_integrator, repeat)
    x0_winning, n_winning, synthesis_seconds = solve(model, case)
    record = {
        "case": name,
        "grid": " x ".join(str(k) for k in model.grid.shape),
        "grid_note": case.grid_note,
        "n_states": model.n_states,
        "n_inputs": model.n_inputs,
        "tau": case.tau,
        "growth_bound": case.growth_kind,
        "verified": model.provenance.get("verified"),
        "integrator": model.provenance.get("integrator", repr(verified_integrator)),
        "build_path": model.provenance.get("build_path"),
    }
    n_transitions = model.n_transitions
    certificate = run_certificate(model, case.system, certify_samples, seed)
    model = None

    baseline, unverified_seconds = build(case, unverified_integrator, repeat)
    unverified_x0_winning, unverified_n_winning, _ = solve(baseline, case)
    record.update({
        "unverified_integrator": baseline.provenance.get("integrator", repr(unverified_integrator)),
        "unverified_build_path": baseline.provenance.get("build_path"),
        "abstraction_seconds": round(verified_seconds, 3),
        "unverified_abstraction_seconds": round(unverified_seconds, 3),
        "ratio": ratio(verified_seconds, unverified_seconds),
        "n_transitions": n_transitions,
        "unverified_n_transitions": baseline.n_transitions,
        "transitions_ratio": ratio(n_transitions, baseline.n_transitions),
        "x0_winning": x0_winning,
        "unverified_x0_winning": unverified_x0_winning,
        "n_winning": n_winning,
        "unverified_n_winning": unverified_n_winning,
        "synthesis_seconds": round(synthesis_seconds, 3),
        **certificate,
        **warm,
        "repeats": repeat,
        "peak_memory_mb": round(peak_memory_mb(), 1),
    })
    return record


# -- the parent -------------------------------------------------------------------------------------
def run_child(name: str, quick: bool, repeat: int, certify_samples: int, seed: int, order=None,
              tolerance=None) -> dict:
    args = [sys.executable, __file__, "--child", name, "--repeat", str(repeat), "--certify-samples",
            str(certify_samples), "--seed", str(seed)]
    if order is not None:
        args += ["--order", str(order)]
    if tolerance is not None:
        args += ["--tolerance", repr(tolerance)]
    if quick:
        args.append("--quick")
    out = subprocess.run(args, capture_output=True, text=True, check=False)
    lines = out.stdout.strip().splitlines()
    if out.returncode != 0 or not lines:
        tail = (out.stderr.strip().splitlines() or ["no output"])[-1]
        return {"case": name, "error": f"child exited with {out.returncode}: {tail}"}
    return json.loads(lines[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated, from: " + ", ".join(CASES))
    parser.add_argument("--quick", action="store_true",
                        help=f"coarser grids for the 8 M-state cases, {QUICK_CERTIFY_SAMPLES} certified pairs")
    parser.add_argument("--repeat", type=int, default=1, help="builds per integrator; the best time is reported")
    parser.add_argument("--certify-samples", type=int, default=None,
                        help=f"pairs the certificate checks (default {FULL_CERTIFY_SAMPLES}, "
                             f"{QUICK_CERTIFY_SAMPLES} with --quick; 0 skips it)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--order", type=int, default=None, help="the verified build's Taylor order (default: sc.Taylor's)")
    parser.add_argument("--tolerance", type=float, default=None, help="its step-control tolerance (default: sc.Taylor's)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    samples = args.certify_samples
    if samples is None:
        samples = QUICK_CERTIFY_SAMPLES if args.quick else FULL_CERTIFY_SAMPLES

    if args.child:
        try:
            record = child(args.child, args.quick, args.repeat, samples, args.seed, args.order, args.tolerance)
        except Exception as exc:  # a case that cannot run (e.g. the integrator not wired in yet) is reported
            traceback.print_exc()
            record = {"case": args.child, "error": f"{type(exc).__name__}: {exc}"}
        if args.quick:
            record["quick"] = True
        print(json.dumps(record))
        return

    names = [name.strip() for name in args.cases.split(",") if name.strip()]
    unknown = [name for name in names if name not in CASES]
    if unknown:
        parser.error(f"unknown case(s) {', '.join(unknown)}; known: {', '.join(CASES)}")
    for name in names:
        print(json.dumps(run_child(name, args.quick, args.repeat, samples, args.seed, args.order, args.tolerance)),
              flush=True)


if __name__ == "__main__":
    main()
