"""Command-line interface: ``symcontrol demo vehicle`` and friends."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from .errors import SymcontrolError

app = typer.Typer(help="symcontrol: correct-by-construction control through symbolic models.", no_args_is_help=True)
demo_app = typer.Typer(help="Run the built-in examples.", no_args_is_help=True)
app.add_typer(demo_app, name="demo")

console = Console()


def _print_version(value: bool) -> None:
    if value:
        from . import __version__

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


@demo_app.command("vehicle")
def demo_vehicle(
    out: Path = typer.Option(Path("symcontrol-demo"), "--out", help="Directory for figures, trajectory.csv, summary.json."),
    construction: Construction = typer.Option(Construction.growth_bound, help="growth-bound: cells + growth bound (exact cover); paper: S_qD of Section 4."),
    spec: SpecKind = typer.Option(SpecKind.reach_and_stay, help="reach-and-stay: the paper's full specification; reach-avoid: its first part."),
    eta: Optional[float] = typer.Option(None, help="State quantization (default 0.2 for growth-bound, 0.05 for paper)."),
    theta: Optional[float] = typer.Option(None, help="Design parameter theta (paper construction; default epsilon)."),
    epsilon: Optional[float] = typer.Option(None, help="Precision epsilon (paper construction; default eta)."),
    tau: float = typer.Option(0.3, help="Sampling time."),
    semantics: SemanticsChoice = typer.Option(SemanticsChoice.guaranteed, help="guaranteed: for the real system; epsilon-close: the paper's reading."),
    steps_after_arrival: int = typer.Option(100, help="Sampling instants simulated after reaching W (reach-and-stay)."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bars."),
) -> None:
    """The vehicle of Section 5: reach W avoiding the obstacles, then stay in W.

    Exits with 0 when the demo ran and wrote its files, whether or not x0 wins
    (summary.json says); with 2 on invalid options.
    """
    from .demo import VehicleDemoConfig, run_vehicle_demo

    try:
        config = VehicleDemoConfig(
            construction=construction.value, spec=spec.value, eta=eta, theta=theta, epsilon=epsilon,
            tau=tau, semantics=semantics.value, steps_after_arrival=steps_after_arrival,
        )
        console.print(f"[bold]symcontrol demo vehicle[/]: {config.construction} construction, eta={config.eta}, "
                      f"tau={config.tau}, {config.spec}, {config.semantics} semantics")
        with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                      TimeElapsedColumn(), console=console, disable=quiet, transient=False) as bars:
            result = run_vehicle_demo(config, out, progress=_Bars(bars))
    except SymcontrolError as exc:
        console.print(f"[red]error:[/] {escape(str(exc))}")
        raise typer.Exit(2) from None
    _print_summary(result.summary, out)


def _print_summary(summary: dict, out: Path) -> None:
    table = Table(title="vehicle demo", show_header=False)
    keys = ["n_states", "n_inputs", "n_enabled_pairs", "n_transitions", "stored_abstraction_mb",
            "abstraction_seconds", "synthesis_seconds", "peak_memory_mb", "status", "x0_winning",
            "simulated_spec", "value_at_x0", "reached_target", "arrival_time", "steps_in_target_after_arrival",
            "collision_free", "collision_free_between_samples"]
    for key in keys:
        value = summary.get(key)
        if isinstance(value, float):
            value = f"{value:.4g}"
        table.add_row(key, str(value))
    console.print(table)
    console.print(escape(summary["message"]))
    if summary.get("fallback_reason"):
        console.print(f"[yellow]note:[/] {escape(summary['fallback_reason'])}")
    if not summary.get("simulated_x0_winning"):
        console.print("[yellow]x0 is not winning: the closed loop carries no guarantee and was not run[/]")
    console.print(f"wrote {', '.join(summary.get('files', []))} to {out}/")


@app.command("info")
def info() -> None:
    """Versions and the number of threads the kernels use."""
    import numba
    import numpy

    from . import __version__

    console.print(json.dumps({"symcontrol": __version__, "numpy": numpy.__version__, "numba": numba.__version__,
                              "threads": numba.config.NUMBA_NUM_THREADS}, indent=2))


def main() -> None:
    app()


if __name__ == "__main__":
    main()
