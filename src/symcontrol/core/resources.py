"""What a run costs and may cost: wall time, peak memory, and the memory budget.

Before a large allocation symcontrol estimates its size and compares it with a
budget: by default 60 % of the memory available when the check runs
(``MemAvailable`` of ``/proc/meminfo``, or physical memory elsewhere). Set it with
the environment variable ``SYMCONTROL_MEMORY_BUDGET`` (``"8GiB"``, ``"500MB"``,
``"2e9"``) or :func:`set_memory_budget`; an estimate above the budget raises
:class:`~symcontrol.core.errors.ModelSizeError` naming the estimate, the budget and a
coarser quantization that would fit.
"""

from __future__ import annotations

import math
import os
import re
import resource
import sys
import time
from contextlib import contextmanager
from typing import Callable, Iterator, Sequence

from symcontrol.core.errors import ArgumentTypeError, ModelSizeError

__all__ = ["peak_memory_mb", "Stopwatch", "available_memory", "memory_budget", "set_memory_budget",
           "check_memory", "format_bytes"]

#: Share of the available memory a model may take by default.
DEFAULT_SHARE = 0.6

_budget_override: int | None = None

_UNITS = {"": 1, "b": 1, "k": 10**3, "kb": 10**3, "m": 10**6, "mb": 10**6, "g": 10**9, "gb": 10**9,
          "t": 10**12, "tb": 10**12, "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40}


def available_memory() -> int:
    """Bytes of memory available to a new allocation now (Linux ``MemAvailable``; else physical memory)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def parse_bytes(value: str | int | float, name: str = "memory budget") -> int:
    """``"8GiB"``, ``"500 MB"``, ``"2e9"`` or a number of bytes, as an int; a clear error otherwise."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        number, unit = float(value), ""
    else:
        match = re.fullmatch(r"\s*([0-9.]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*", str(value))
        if match is None or match.group(2).lower() not in _UNITS:
            raise ArgumentTypeError(f"{name} must be a number of bytes or like '8GiB' / '500MB', got {value!r}")
        number, unit = float(match.group(1)), match.group(2).lower()
    nbytes = number * _UNITS[unit]
    if not math.isfinite(nbytes) or nbytes <= 0:
        raise ArgumentTypeError(f"{name} must be a positive, finite size, got {value!r}")
    return int(nbytes)


def set_memory_budget(value: str | int | float | None) -> None:
    """Set the memory budget of model allocations for this process (``None``: back to the default)."""
    global _budget_override
    _budget_override = None if value is None else parse_bytes(value)


def memory_budget() -> int:
    """The budget in bytes: :func:`set_memory_budget`, else ``SYMCONTROL_MEMORY_BUDGET``, else 60 % available."""
    if _budget_override is not None:
        return _budget_override
    env = os.environ.get("SYMCONTROL_MEMORY_BUDGET")
    if env:
        return parse_bytes(env, "SYMCONTROL_MEMORY_BUDGET")
    return int(DEFAULT_SHARE * available_memory())


def format_bytes(nbytes: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if nbytes >= size:
            return f"{nbytes / size:.1f} {unit}"
    return f"{int(nbytes)} B"


def check_memory(what: str, nbytes: float, *, spacing_name: str, spacing: Sequence[float],
                 estimate: Callable[[list[float]], float]) -> None:
    """Raise :class:`~symcontrol.core.errors.ModelSizeError` when ``nbytes`` exceeds the budget.

    ``estimate(spacing)`` gives the bytes for another spacing; the message names the
    finest spacing (every component scaled by one factor) whose estimate fits.
    """
    budget = memory_budget()
    if nbytes <= budget:
        return
    factor = 1.0
    fit = list(spacing)
    while estimate(fit) > budget and factor < 1e12:
        factor *= 1.05
        fit = [float(f"{v * factor:.3g}") for v in spacing]
    fit_text = fit[0] if len(set(fit)) == 1 else fit
    raise ModelSizeError(
        f"{what} would need about {format_bytes(nbytes)}, above the memory budget of {format_bytes(budget)}; "
        f"{spacing_name}={fit_text} or coarser would fit (now {spacing_name}="
        f"{spacing[0] if len(set(spacing)) == 1 else list(spacing)}). Raise the budget with "
        "SYMCONTROL_MEMORY_BUDGET or symcontrol.set_memory_budget if the machine has the memory."
    )


def peak_memory_mb() -> float:
    """Peak resident set size of this process so far, in MiB (``getrusage``)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    # Linux reports KiB, macOS bytes.
    return peak / (2**20 if sys.platform == "darwin" else 2**10)


class Stopwatch:
    """Named wall-clock timings: ``with watch("abstraction"): ...``."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - start
