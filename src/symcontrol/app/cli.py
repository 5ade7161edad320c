"""Command-line interface: ``symcontrol demo vehicle``, ``solve``, ``verify``, ``certify``, ``export``, ``info``."""

from __future__ import annotations

import importlib
import json
import os
from contextlib import contextmanager
from enum import Enum
from pathlib import Path
from typing import NoReturn, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table
from typer.core import TyperCommand, TyperGroup

from symcontrol.core.errors import ArgumentTypeError, SymcontrolError
from symcontrol.core.version import __version__


class _UntypedFlags:
    """A flag takes no value, so its help row shows no type: typer prints ``<bool>`` beside
    every flag, which invites ``--quiet true`` (an error)."""

    def get_params(self, ctx):
        params = super().get_params(ctx)
        for param in params:
            if getattr(param, "is_flag", False) and param.metavar is None:
                param.metavar = ""
        return params


class _Group(_UntypedFlags, TyperGroup):
    pass


class _Command(_UntypedFlags, TyperCommand):
    pass


app = typer.Typer(help="symcontrol: correct-by-construction control through symbolic models.", no_args_is_help=True,
                  cls=_Group)
demo_app = typer.Typer(help="Run the built-in examples.", no_args_is_help=True, cls=_Group)
app.add_typer(demo_app, name="demo")

console = Console()


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"symcontrol {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(False, "--version", callback=_print_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    """symcontrol: correct-by-construction control through symbolic models."""


class Construction(str, Enum):
    growth_bound = "growth-bound"
    paper = "paper"


class SpecKind(str, Enum):
    reach_and_stay = "reach-and-stay"
    reach_avoid = "reach-avoid"
    sequence = "sequence"
    patrol = "patrol"


class ChoiceKind(str, Enum):
    smooth = "smooth"
    least_value = "least-value"
    least_norm = "least-norm"


class SemanticsChoice(str, Enum):
    guaranteed = "guaranteed"
    epsilon_close = "epsilon-close"


class _Bars:
    """Adapter from the library's progress callback to rich progress bars."""

    def __init__(self, progress: Progress) -> None:
        self.progress = progress
        self.tasks: dict[str, int] = {}

    def __call__(self, name: str, done: float, total: float | None) -> None:
        if name not in self.tasks:
            label = "abstraction (states)" if name == "abstraction" else f"{name} (iterations)"
            self.tasks[name] = self.progress.add_task(label, total=total)
        self.progress.update(self.tasks[name], completed=done, total=total)


@contextmanager
def _progress_bars(quiet: bool):
    """The progress callback of long work, drawn as rich progress bars (none with ``--quiet``)."""
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console, disable=quiet, transient=False) as bars:
        yield _Bars(bars)


@demo_app.command("vehicle", cls=_Command)
def demo_vehicle(
    out: str = typer.Option("symcontrol-demo", "--out", metavar="DIR",
                            help="Directory for figures, trajectory.csv, summary.json (created if missing)."),
    construction: Construction = typer.Option(Construction.growth_bound, help="growth-bound: cells + growth bound (exact cover); paper: S_qD of Section 4."),
    spec: SpecKind = typer.Option(SpecKind.reach_and_stay, help="reach-and-stay: the paper's full specification; reach-avoid: its first part; sequence: visit A, then B, then W (a mission); patrol: visit A and W infinitely often (a Büchi mission)."),
    eta: Optional[float] = typer.Option(None, help="State quantization (default 0.2 for growth-bound, 0.05 for paper)."),
    theta: Optional[float] = typer.Option(None, help="Design parameter theta (paper construction; default epsilon)."),
    epsilon: Optional[float] = typer.Option(None, help="Precision epsilon (paper construction; default eta)."),
    tau: float = typer.Option(0.3, help="Sampling time."),
    semantics: SemanticsChoice = typer.Option(SemanticsChoice.guaranteed, help="guaranteed: for the real system; epsilon-close: the paper's reading."),
    steps_after_arrival: int = typer.Option(100, help="Sampling instants simulated after reaching W (reach-and-stay); >= 0."),
    choose: ChoiceKind = typer.Option(ChoiceKind.smooth, help="Which admissible input the controller applies: smooth (closest to the previous one), least-value (the synthesized one), least-norm."),
    audit_pairs: int = typer.Option(2000, help="sc.audit: (state, input) pairs whose real successors are checked against their posts; 0 skips."),
    audit_runs: int = typer.Option(10, help="sc.audit: closed-loop runs from random winning states checked against the specification; 0 skips."),
    between_instants: bool = typer.Option(False, "--between-instants", help="Avoid the obstacles at every time, not only at the sampling instants: pairs whose tube (every path from the cell over [0, tau], proven) meets an obstacle are not used."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bars."),
) -> None:
    """The vehicle of Section 5: reach W avoiding the obstacles, then stay in W.

    Exits with 0 when the demo ran and wrote its files, whether or not x0 wins
    (summary.json says); with 2 on invalid options, checked before any computation.
    """
    # lazy: `symcontrol --help` loads none of numpy, numba and the library
    from symcontrol.app.demo import VehicleDemoConfig, run_vehicle_demo

    out_dir = None
    existed = Path(out).is_dir() if out.strip() else True
    try:
        config = VehicleDemoConfig(
            construction=construction.value, spec=spec.value, eta=eta, theta=theta, epsilon=epsilon,
            tau=tau, semantics=semantics.value, steps_after_arrival=steps_after_arrival,
            audit_pairs=audit_pairs, audit_runs=audit_runs, choose=choose.value, between_instants=between_instants,
        )
        out_dir = _output_directory(out)
        console.print(f"[bold]symcontrol demo vehicle[/]: {config.spec}, {config.construction} construction, "
                      f"eta = {config.eta:g}, tau = {config.tau:g} s, {config.semantics} semantics", soft_wrap=True)
        with _progress_bars(quiet) as bars:
            result = run_vehicle_demo(config, out_dir, progress=bars)
    except (SymcontrolError, _OutputError) as exc:
        if out_dir is not None and not existed and not any(out_dir.iterdir()):
            out_dir.rmdir()  # created for this run, which wrote nothing: leave no trace
        _fail(str(exc))
    _print_summary(result.summary, out_dir)


def _fail(message: str) -> NoReturn:
    """Say what went wrong, in the user's terms (long lines wrap as the terminal does), and exit with 2."""
    console.print(f"[red]error:[/] {escape(message)}", soft_wrap=True)
    raise typer.Exit(2) from None


class _OutputError(Exception):
    """``--out`` names no directory the demo can write into."""


def _output_directory(out: str) -> Path:
    """The ``--out`` directory, created now so that a bad path fails before any computation."""
    if not out.strip():
        raise _OutputError(f"--out {out!r} names no directory: give the directory for the figures, "
                           "trajectory.csv and summary.json (e.g. --out symcontrol-demo)")
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise _OutputError(f"--out {out} is an existing file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        where = "" if exc.filename in (None, out, str(path)) else f": {exc.filename}"
        raise _OutputError(f"--out {out}: cannot create the directory ({exc.strerror}{where})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise _OutputError(f"--out {out}: the directory is not writable")
    return path


#: Rows of the summary table: (key in summary.json, label with its unit).
_TABLE_ROWS = (
    ("n_states", "abstract states"), ("n_inputs", "abstract inputs"), ("n_enabled_pairs", "enabled pairs"),
    ("n_transitions", "transitions"), ("stored_abstraction_mb", "stored abstraction (MiB)"),
    ("abstraction_seconds", "abstraction (s)"), ("synthesis_seconds", "synthesis (s)"),
    ("peak_memory_mb", "peak memory (MiB)"), ("status", "status (from x0)"),
    ("n_winning", "winning states outside W"), ("n_winning_in_target", "winning states in W"),
    ("x0_winning", "x0 winning"), ("simulated_spec", "simulated spec"), ("value_at_x0", "value at x0"),
    ("reached_target", "reached W"), ("arrival_step", "arrival (sampling periods)"),
    ("arrival_time_s", "arrival time (s)"), ("steps_in_target_after_arrival", "instants in W after arrival"),
    ("collision_free", "collision-free at sampling instants"),
)


def _print_summary(summary: dict, out: Path) -> None:
    table = Table(title="vehicle demo", show_header=False)
    mission = "automaton_states" in summary
    for key, label in _TABLE_ROWS:
        value = summary.get(key)
        if mission and key in ("n_winning_in_target", "steps_in_target_after_arrival"):
            continue  # a mission has no single target; its counts are per automaton state, below
        if mission and key == "n_winning":
            label = _product_label(summary)
        if isinstance(value, float):
            value = f"{value:.4g}"
        if key == "value_at_x0" and value is not None:
            # The full meaning is in summary.json (value_at_x0_meaning).
            short = {"reach-and-stay": "periods outside W, at most",
                     "mission": "worst-case periods to acceptance"}.get(
                summary["simulated_spec"], "worst-case periods to W")
            value = f"{value} ({short})"
        table.add_row(label, escape(str(value)))
    if mission:
        for state, count in summary["n_winning_per_automaton_state"].items():
            table.add_row(f"winning cells in automaton state {escape(state)!s}", str(count))
        for name, visit in summary["first_visits"].items():
            table.add_row(f"first visit of {escape(name)} (s)", "never" if visit is None else f"{visit['time_s']:g}")
    check = summary["check_between_instants"]
    table.add_row("between instants (check, not a guarantee)", escape(_describe_check(check)))
    if "audit" in summary:
        a = summary["audit"]
        table.add_row("audit (sc.audit, true dynamics)",
                      f"{a['post_violations']} of {a['n_pairs']} sampled posts unsound; "
                      f"{a['run_violations']} of {a['n_runs']} runs violate the spec")
    console.print(table)
    console.print(escape(summary["message"]))
    if summary.get("fallback_reason"):
        console.print(f"[yellow]note:[/] {escape(summary['fallback_reason'])}")
    if not summary.get("simulated_x0_winning"):
        console.print("[yellow]x0 is not winning: the closed loop carries no guarantee and was not run; "
                      "the figures say so[/]")
    if check["contact_free"] is False:
        console.print(f"[yellow]note:[/] {escape(check['note'])}")
    console.print(f"wrote {', '.join(summary.get('files', []))} to {escape(str(out))}/")


def _runs_made(report, budget: float | None, seconds: float | None) -> str:
    """The closed-loop runs an audit made, and why fewer than asked when it made fewer."""
    made, asked = report.n_runs, report.n_runs_asked
    if report.stop_reason is None:
        return str(made)
    if report.stop_reason == "no winning cell":
        return f"0 of {asked} (no winning cell to start a run from)"
    if report.stop_reason == "winning starts":
        return f"{made} of {asked} (only {made} winning initial states were found by sampling)"
    if seconds is None and budget is not None:
        return (f"{made} of {asked} (the time budget of {budget:.3g} s, 5 x the solve, ran out: "
                "--seconds 0 runs them all)")
    return f"{made} of {asked} (the --seconds {seconds:g} budget ran out)"


def _product_label(summary: dict) -> str:
    """What a mission's winning count counts: a co-safe mission's leaves out the accepted states (its
    targets), a Büchi mission's counts them all."""
    if summary.get("acceptance") == "finite":
        return "winning product states (not yet accepted)"
    return "winning product states"


def _describe_check(check: dict) -> str:
    if check["contact_free"] is None:
        return "not run (no closed loop)"
    if check["contact_free"]:
        return "no contact with an obstacle"
    n = check["n_contacts"]
    return f"{n} contact{'s' if n != 1 else ''} with obstacles, deepest {check['max_depth']:.3g}"


@app.command("info", cls=_Command)
def info(
    file: Optional[Path] = typer.Argument(None, help="A symcontrol file (.scz): what it holds, its sizes."),
) -> None:
    """Versions and the number of threads the kernels use; with a file, what the file holds."""
    if file is not None:
        # lazy: `symcontrol --help` loads none of numpy, numba and the library
        from symcontrol.core.archive import read_manifest

        try:
            manifest = read_manifest(file)
        except SymcontrolError as exc:
            _fail(str(exc))
        model = manifest["model"]
        grid = model["grid"]
        console.print(json.dumps({
            "file": str(file), "bytes": file.stat().st_size, "kind": manifest["kind"],
            "format_version": manifest["format_version"], "written_by": manifest["symcontrol_version"],
            "construction": model["construction"], "tau": model["tau"], "grid_shape": grid["shape"],
            "eta": grid["eta"], "periodic": grid["periodic"],
            "n_inputs": manifest["arrays"]["model/inputs"]["shape"][0], "n_transitions": model["n_transitions"],
            "spec": manifest.get("spec", {}).get("kind"), "status": manifest.get("status"),
            "choose": manifest.get("choose"),
            "verified": model.get("provenance", {}).get("verified", False),
            "unverified": model.get("provenance", {}).get("unverified", ["not recorded (an earlier symcontrol)"]),
            "assumed": model.get("provenance", {}).get("assumed", []),
            "arrays": {k: f"{v['dtype']} {v['shape']}" for k, v in manifest["arrays"].items()},
        }, indent=2))
        return
    import numba  # lazy: `symcontrol --help` loads neither numba nor numpy
    import numpy

    console.print(json.dumps({"symcontrol": __version__, "numpy": numpy.__version__, "numba": numba.__version__,
                              "threads": numba.config.NUMBA_NUM_THREADS}, indent=2))


@app.command("verify", cls=_Command)
def verify(
    file: Path = typer.Argument(..., metavar="CONTROLLER.scz", help="A saved result, mission result or controller (.scz)."),
    system: str = typer.Option(..., "--system", metavar="PROBLEM.toml|MODULE:NAME",
                               help="The true dynamics: a problem file (problem.toml), or a ControlSystem or "
                                    "a function returning one as module:name (e.g. symcontrol.systems.vehicle:system)."),
    pairs: int = typer.Option(10_000, help="(state in a cell, input) pairs whose real successors are checked."),
    runs: int = typer.Option(100, help="Closed-loop runs from random winning states checked against the spec."),
    max_steps: int = typer.Option(2000, help="Sampling periods per run, at most."),
    seed: int = typer.Option(0, help="Seed of the sampling."),
    seconds: Optional[float] = typer.Option(None, help="Time budget of the whole check in seconds: every post is "
                                                       "checked, then runs are made while it lasts (one at least). "
                                                       "Default 5 times the solve time recorded in the file; 0 for "
                                                       "no limit."),
    json_out: Optional[Path] = typer.Option(None, "--json", metavar="FILE", help="Also write the report as JSON."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bars."),
) -> None:
    """Audit a saved controller against the true dynamics (sc.audit): unsound posts, violating runs.

    Exits with 0 when nothing was violated, 1 when something was (reproducers are printed),
    2 on invalid input.
    """
    # lazy: `symcontrol --help` loads none of numpy, numba and the library
    from symcontrol.control.auditing import audit
    from symcontrol.io.files import load

    try:
        true_system = _import_system(system) if not system.endswith(".toml") else _problem_system(system)
        saved = load(file, expect=("result", "mission-result", "controller"))
        result = getattr(saved, "result", saved)
        solved_in = result.model.seconds + float(result.statistics.get("seconds", 0.0))
        budget = (5.0 * solved_in if solved_in > 0 else None) if seconds is None else (seconds or None)
        with _progress_bars(quiet) as bars:
            report = audit(result, true_system, n_pairs=pairs, n_runs=runs, max_steps=max_steps, seed=seed,
                           seconds=budget, progress=bars)
    except SymcontrolError as exc:
        _fail(str(exc))
    table = Table(title=f"symcontrol verify {escape(str(file))}", show_header=False)
    table.add_row("integrator", escape(report.integrator))
    table.add_row("posts checked", f"{report.n_pairs:,}")
    table.add_row("unsound posts", str(report.post_violations))
    table.add_row("worst post margin (state units outside)", f"{report.worst_post_margin:.3g}")
    table.add_row("closed-loop runs", _runs_made(report, budget, seconds))
    table.add_row("runs violating the specification (sampling instants)", str(report.run_violations))
    table.add_row("runs touching an obstacle between instants (a check)", str(report.runs_with_contacts_between_instants))
    table.add_row("deepest contact between instants", f"{report.worst_contact_depth:.3g}")
    console.print(table)
    for item in report.reproducers[:5]:
        console.print(f"[red]violation ({item['kind']}):[/] {escape(item.get('violation', ''))}")
        console.print(escape(item["snippet"]))
    if json_out is not None:
        json_out.write_text(json.dumps(report.summary(), indent=2) + "\n")
    violated = report.post_violations or report.run_violations
    console.print("[red]violations found[/]" if violated else "[green]no violation found[/]")
    raise typer.Exit(1 if violated else 0)


@app.command("certify", cls=_Command)
def certify_command(
    file: Path = typer.Argument(..., help="A saved model, result or controller (.scz)."),
    system: str = typer.Option(..., "--system", metavar="PROBLEM.toml",
                               help="The problem file the model was built from (its f is the dynamics "
                                    "certified), or a ControlSystem as module:name."),
    samples: int = typer.Option(1000, help="Pairs checked, drawn uniformly, when the model has more than 2,000 "
                                           "enabled pairs (all are checked otherwise)."),
    seed: int = typer.Option(0, help="Seed of the sampled pairs and of the random points in each cell."),
    json_out: bool = typer.Option(False, "--json", help="Print the report as one JSON object, nothing else."),
) -> None:
    """Re-check the posts of a saved model against certified enclosures of the true successors.

    The successors of each checked cell's centre, corners and two random points are enclosed by
    interval Taylor series in mpmath at 60 digits (no code shared with the model's integrator) and
    must lie in the post's cells; a model built with the Taylor integrator must also hold them in
    its own enclosure. Exits with 0 when every check passed, 1 when one failed (reproducers are
    printed), 2 on invalid input.
    """
    # lazy: `symcontrol --help` loads none of numpy, numba, mpmath and the library
    from symcontrol.app.certify import certify, load_model

    try:
        true_system = _problem_system(system) if system.endswith(".toml") else _import_system(system)
        model = load_model(file)
        with console.status("certifying", spinner="dots") as status:
            def progress(stage: str, done: float, total: float | None) -> None:
                status.update(f"certifying: {done:,} of {total:,} pairs")

            report = certify(model, true_system, samples=samples, seed=seed, progress=None if json_out else progress,
                             files=(str(file), system))
    except SymcontrolError as exc:
        _fail(str(exc))
    except ImportError as exc:           # mpmath missing from an install without the dependency
        _fail(f"certify needs mpmath: {exc}")
    summary = report.summary()
    if json_out:
        typer.echo(json.dumps(summary))
        raise typer.Exit(1 if report.failures else 0)
    scope = "all enabled pairs" if report.exhaustive else f"a uniform sample (seed {seed}) of {report.enabled_pairs:,}"
    table = Table(title=f"symcontrol certify {escape(str(file))}", show_header=False)
    table.add_row("pairs checked", f"{report.pairs:,} ({scope})")
    table.add_row("starts per pair", f"{report.starts_per_pair} (centre, corners, 2 random points)")
    table.add_row("arithmetic", f"mpmath intervals, {summary['digits']} digits; Taylor order {summary['taylor_order']}")
    table.add_row("builder's enclosure", escape(report.builder))
    table.add_row("failed checks", f"{len(report.failures):,} in {summary['failed_pairs']:,} pairs")
    table.add_row("undecided pairs (no enclosure found)", f"{len(report.undecided):,}")
    table.add_row("seconds", f"{report.seconds:.3g} ({summary['pairs_per_second'] or 0:.3g} pairs/s)")
    console.print(table)
    for note in report.notes:
        console.print(f"note: {escape(note)}")
    by_pair: dict[tuple[int, int], list[dict]] = {}
    for item in report.failures:
        by_pair.setdefault((item["state"], item["input_index"]), []).append(item)
    for items in list(by_pair.values())[:5]:          # the first pairs, each with its reproducer once
        for item in items:
            console.print(f"[red]failure ({item['kind']}):[/] {escape(_describe_certify_failure(item))}",
                          soft_wrap=True)
        console.print(escape(items[0]["snippet"]), soft_wrap=True)   # unbroken: it is to be copied and run
    for item in report.undecided[:3]:
        console.print(f"[yellow]undecided:[/] state {item['state']}, input {item['input_index']}: "
                      f"{escape(item['reason'])}", soft_wrap=True)
    if report.failures:
        console.print(f"[red]{len(report.failures):,} failed checks[/]")
        raise typer.Exit(1)
    console.print("[green]every checked post holds the certified enclosures[/]" + (
        f" ([yellow]{len(report.undecided):,} pairs undecided[/])" if report.undecided else ""))
    raise typer.Exit(0)


def _describe_certify_failure(item: dict) -> str:
    where = (f"state {item['state']} (centre {item['centre']}), input {item['input_index']} ({item['input']}), "
             f"tau {item['tau']}, from the {item['start']}")
    if "start_point" in item:
        where += f" {item['start_point']}"
    if item.get("reason"):
        return f"{where}: {item['reason']}"
    against = ("the post box " + str(item["post_box"])) if item["kind"] == "post" else \
        ("the builder's enclosure " + str(item["builder_enclosure"]))
    verdict = "proven outside" if item["proven"] else "across a face"
    return (f"{where}: certified enclosure {item['enclosure']} not in {against} (dimensions "
            f"{item['dimensions']}, {verdict})")


@app.command("solve", cls=_Command)
def solve_command(
    problem_file: Path = typer.Argument(..., metavar="PROBLEM.toml", help="A problem file (see symcontrol.app.problems)."),
    out: str = typer.Option("symcontrol-out", "--out", metavar="DIR",
                            help="Directory for summary.json, controller.scz, trajectory.csv and figures."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bars."),
    scheduler: str = typer.Option(None, "--scheduler", metavar="ADDRESS",
                                  help="Compute and keep the model on a Dask cluster: tcp://host:port, or 'local' "
                                       "for a LocalCluster of 2 workers (needs the dask extra: "
                                       "pip install 'symcontrol\\[dask]')."),
    budget: str = typer.Option(None, "--budget", metavar="SIZE",
                               help="Memory budget, e.g. 8GB (default: 60% of the available memory)."),
    storage: str = typer.Option(None, "--storage", metavar="DIR|memory",
                                help="Where the post boxes live: 'memory', or a directory (default: memory when "
                                     "they fit the budget, else a temporary file)."),
) -> None:
    """Solve a problem file: model, synthesis, closed loop from x0, audit, files.

    Exits with 0 when it ran (summary.json says whether x0 wins), 2 on an invalid file.
    """
    # lazy: `symcontrol --help` loads none of numpy, numba and the library
    from symcontrol.app.problems import load_problem, solve
    from symcontrol.core.resources import set_memory_budget

    client = None
    try:
        if budget is not None:
            set_memory_budget(budget)
        problem = load_problem(problem_file)
        out_dir = _output_directory(out)
        if scheduler is not None:
            # lazy: `symcontrol --help` loads none of numpy, numba and the library
            from symcontrol.scale import connect, workers_info

            client = connect(scheduler)
            console.print(f"Dask cluster {escape(str(client.scheduler.address))}: "
                          f"{len(workers_info(client))} workers")
        console.print(f"[bold]symcontrol solve[/] {escape(str(problem_file))}: {escape(problem.name)}, "
                      f"{problem.spec.kind}")
        with _progress_bars(quiet) as bars:
            solution = solve(problem, out_dir, progress=bars, executor=client,
                             storage=storage)
    except (SymcontrolError, _OutputError) as exc:
        _fail(str(exc))
    except (ImportError, OSError) as exc:   # no dask, or a scheduler that does not answer
        _fail(str(exc))
    finally:
        if budget is not None:
            set_memory_budget(None)          # the option is this command's, not the process's
        if client is not None:
            client.close()                   # and the local cluster it started, if any
    summary = solution.summary
    table = Table(title=f"{escape(problem.name)}", show_header=False)
    mission = "automaton_states" in summary
    for key, label in _SOLVE_ROWS:
        if key in summary:
            value = summary[key]
            if key == "n_winning":
                label = (_product_label(summary) if mission else
                         "winning abstract states" + (" outside the target" if summary.get("solved_as") in
                                                      ("reach", "reach-avoid", "reach-and-stay") else ""))
            table.add_row(label, escape(f"{value:.4g}" if isinstance(value, float) else str(value)))
    if "audit" in summary:
        a = summary["audit"]
        table.add_row("audit", f"{a['post_violations']} of {a['n_pairs']} sampled posts unsound; "
                               f"{a['run_violations']} of {a['n_runs']} runs violate the spec")
    console.print(table)
    console.print(escape(summary["message"]))
    if "explanation" in summary:
        console.print(f"[yellow]why, and what to try[/] (result.explain):\n{escape(summary['explanation']['text'])}")
    console.print(f"wrote {', '.join(summary.get('files', []))} to {escape(str(out_dir))}/")


#: The rows of `symcontrol solve`'s table: summary key, and what its value counts.
_SOLVE_ROWS = (
    ("n_states", "abstract states (cells)"), ("n_inputs", "abstract inputs"),
    ("n_transitions", "transitions"), ("abstraction_seconds", "abstraction (s)"),
    ("synthesis_seconds", "synthesis (s)"), ("peak_memory_mb", "peak memory (MiB)"), ("status", "status"),
    ("n_winning", "winning abstract states"), ("x0_winning", "x0 wins"), ("closed_loop", "closed loop from x0"),
    ("collision_free", "collision-free at sampling instants"),
)


@app.command("simulate", cls=_Command)
def simulate_command(
    controller_file: Path = typer.Argument(..., metavar="CONTROLLER.scz", help="A saved controller or result."),
    system: Optional[Path] = typer.Option(None, "--system", metavar="PROBLEM.toml",
                                          help="The problem file (its f is the true dynamics, its x0 the default)."),
    legacy: Optional[Path] = typer.Argument(None, hidden=True),
    x0: Optional[str] = typer.Option(None, help="Initial state, comma-separated numbers or expressions "
                                                "(-pi/2, 0.5; default: the problem's x0)."),
    max_steps: Optional[int] = typer.Option(None, help="Sampling periods at most (default: the problem's)."),
    out: str = typer.Option("symcontrol-sim", "--out", metavar="DIR", help="Directory for trajectory.csv, figures."),
) -> None:
    """Run a saved controller in closed loop with a problem's true dynamics; write the run and figures."""
    # lazy: `symcontrol --help` loads none of numpy, numba and the library
    from symcontrol.app.problems import load_problem
    from symcontrol.app.problems.runner import closed_loop, write_outputs
    from symcontrol.control.controller import ConcreteController
    from symcontrol.control.simulation import simulate
    from symcontrol.io.files import load

    problem_file = system
    if legacy is not None:   # the order before 0.18: simulate PROBLEM.toml CONTROLLER.scz
        if system is not None:
            _fail(f"give the problem once: --system {system} or a second argument {legacy}, not both")
        problem_file, controller_file = (legacy, controller_file) if controller_file.suffix == ".scz" else (
            controller_file, legacy)
        console.print("[yellow]note:[/] the order is now `symcontrol simulate CONTROLLER.scz --system "
                      "PROBLEM.toml`, as for verify and certify; the old order is read for now")
    if problem_file is None:
        _fail("say which problem's dynamics to run: --system PROBLEM.toml")
    try:
        problem = load_problem(problem_file)
        saved = load(controller_file, expect=("result", "mission-result", "controller"))
        result = getattr(saved, "result", saved)
        start = problem.x0 if x0 is None else _state_option(x0, len(problem.state_names), problem.state_names)
        if start is None:
            raise SymcontrolError("no initial state: give --x0 or [simulation] x0 in the problem file")
        problem.x0 = start
        target = getattr(problem.spec, "target_set", None)
        after = problem.steps_after_arrival if result.spec.kind == "reach-and-stay" else None
        trajectory = simulate(problem.system, ConcreteController(result, choose=problem.choose), start,
                              max_steps=max_steps or problem.max_steps, target=target, steps_after_arrival=after)
        out_dir = _output_directory(out)
        summary = {"problem": problem.name, "x0": start.tolist(), **closed_loop(problem, result, trajectory)}
        write_outputs(out_dir, problem, result.model, result, trajectory, summary)
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    except (SymcontrolError, _OutputError, ValueError) as exc:
        _fail(str(exc))
    console.print(f"closed loop: {escape(summary['closed_loop'])}; wrote "
                  f"{', '.join(summary['files'])} to {escape(str(out_dir))}/")


@app.command("plot", cls=_Command)
def plot_command(
    file: Path = typer.Argument(..., help="A saved result or controller (.scz)."),
    dims: str = typer.Option("0,1", help="The two state dimensions to project on, comma-separated indices."),
    out: str = typer.Option("symcontrol-plot", "--out", metavar="DIR", help="Directory for the figure."),
) -> None:
    """The winning set of a saved result, projected on two state dimensions (share of winning cells)."""
    # lazy: `symcontrol --help` loads none of numpy, numba and the library
    from symcontrol.io.plotting import plot_winning_set, save_figure
    from symcontrol.io.files import load

    try:
        saved = load(file, expect=("result", "controller"))
        result = getattr(saved, "result", saved)
        pair = tuple(int(v) for v in dims.split(","))
        out_dir = _output_directory(out)
        figure = plot_winning_set(result, dims=pair, obstacles=result.spec.obstacles,
                                  target=getattr(result.spec, "target_set", None),
                                  title=f"winning set of {file.name} ({result.spec.kind})")
        files = save_figure(figure, out_dir / "winning_set")
    except (SymcontrolError, _OutputError, ValueError) as exc:
        _fail(str(exc))
    console.print(f"wrote {', '.join(p.name for p in files)} to {escape(str(out_dir))}/")


@app.command("export", cls=_Command)
def export(
    file: Path = typer.Argument(..., help="A saved controller or result (.scz)."),
    c: Optional[Path] = typer.Option(None, "--c", metavar="DIR",
                                     help="Write a self-contained C99 controller (header and source) into DIR."),
    prefix: str = typer.Option("symcontrol", help="Prefix of the C file and function names."),
    choose: Optional[ChoiceKind] = typer.Option(None, help="Input choice per cell (least-value or least-norm); "
                                                "default: the saved controller's."),
) -> None:
    """Export a saved controller: C99 (--c DIR). Prints the table's size, raw against compressed."""
    # lazy: `symcontrol --help` loads none of numpy, numba and the library
    from symcontrol.control.controller import ConcreteController
    from symcontrol.io.export import export_c
    from symcontrol.io.files import load

    if c is None:
        _fail("say what to export: --c DIR (C99 source)")
    try:
        saved = load(file, expect=("result", "controller"))
        result = getattr(saved, "result", saved)
        choice = choose.value if choose is not None else getattr(saved, "choose", None) or "least-value"
        report = export_c(ConcreteController(result, choose=choice), c, prefix=prefix)
    except SymcontrolError as exc:
        _fail(str(exc))
    console.print(json.dumps(report.summary(), indent=2))


def _state_option(text: str, n: int, names):
    """``--x0``: ``n`` comma-separated numbers or expressions of constants (``-pi/2``, ``2 * pi / 3``)."""
    import numpy as np  # lazy: `symcontrol --help` loads none of numpy, numba and the library

    from symcontrol.lang.expressions import parse_expression  # lazy: as above

    parts, depth, current = [], 0, ""
    for char in text:   # commas inside parentheses (atan2(1, 2)) belong to the expression
        depth += (char == "(") - (char == ")")
        if char == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    parts.append(current)
    if len(parts) != n:
        raise ArgumentTypeError(f"--x0 needs {n} values ({', '.join(names)}), comma-separated; got {text!r}")
    return np.array([parse_expression(p.strip(), names={}, what=f"--x0 value {i + 1} ({names[i]})").evaluate({})
                     for i, p in enumerate(parts)], dtype=float)


def _problem_system(path: str):
    """The true dynamics of a problem file (its f, compiled as `symcontrol solve` does)."""
    # lazy: `symcontrol --help` loads none of numpy, numba and the library
    from symcontrol.app.problems import load_problem

    return load_problem(path).system


def _import_system(reference: str):
    """The ControlSystem named ``module:name`` (a ControlSystem, or a function of no arguments returning one)."""
    from symcontrol.dynamics.system import ControlSystem  # lazy: numpy

    module_name, _, attribute = reference.partition(":")
    if not module_name or not attribute:
        raise ArgumentTypeError(f"--system must be module:name (e.g. symcontrol.systems.vehicle:system), "
                                f"got {reference!r}")
    try:
        obj = getattr(importlib.import_module(module_name), attribute)
    except (ImportError, AttributeError) as exc:
        raise ArgumentTypeError(f"--system {reference}: {exc}") from None
    if not isinstance(obj, ControlSystem) and callable(obj):
        obj = obj()
    if not isinstance(obj, ControlSystem):
        raise ArgumentTypeError(f"--system {reference} is a {type(obj).__name__}, not a ControlSystem")
    return obj


def main() -> None:
    app()


if __name__ == "__main__":
    main()
