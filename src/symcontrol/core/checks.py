"""Argument conversion with errors that name the argument (used by the public constructors).

Every public entry point converts its arguments through these helpers, so that
a malformed value gives a :mod:`symcontrol.core.errors` exception naming the argument
and the rule it breaks -- never a raw numpy or Python error from deep inside.

Examples
--------
>>> float_array([1, 2.5], "Box lower").tolist()
[1.0, 2.5]
>>> integer(2.5, "substeps", minimum=1)
Traceback (most recent call last):
...
symcontrol.ArgumentTypeError: substeps must be an integer >= 1, got 2.5
"""

from __future__ import annotations

import numbers
import operator
from typing import Literal

import numpy as np

from symcontrol.core.errors import ArgumentTypeError, QuantizationError, SymcontrolError

__all__ = ["show", "float_array", "integer", "number", "sampling_time", "member", "NonFinite", "NONFINITE_CHOICES",
           "check_nonfinite"]

#: What a pair whose nominal successor is not finite does: stop the build, or become unsafe (disabled).
NonFinite = Literal["error", "unsafe"]
NONFINITE_CHOICES: tuple[str, ...] = ("error", "unsafe")


def show(value, limit: int = 80) -> str:
    """A short ``repr`` of ``value`` for an error message."""
    try:
        text = repr(value.tolist() if isinstance(value, np.ndarray) else value)
    except Exception:  # noqa: BLE001 -- a repr that fails must not hide the real error
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def float_array(value, name: str, error: type[SymcontrolError] = ArgumentTypeError) -> np.ndarray:
    """``value`` as a float array; ``error`` naming ``name`` when it is not numbers (ragged, text, complex, huge)."""
    if isinstance(value, (str, bytes, dict, set)) or value is None:
        raise error(f"{name} must be a number or a sequence of numbers, got {show(value)}")
    try:
        with np.errstate(all="ignore"):
            array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise error(f"{name} must be a number or a sequence of numbers, got {show(value)}") from None
    return array


def integer(value, name: str, *, minimum: int | None = None,
            error: type[SymcontrolError] = ArgumentTypeError) -> int:
    """``value`` as an int (an integral number, not a bool), at least ``minimum``."""
    rule = "an integer" if minimum is None else f"an integer >= {minimum}"
    if isinstance(value, (bool, np.bool_)):
        raise error(f"{name} must be {rule}, got {show(value)}")
    try:
        result = operator.index(value)
    except TypeError:
        if not isinstance(value, numbers.Real) or not np.isfinite(value) or int(value) != value:
            raise error(f"{name} must be {rule}, got {show(value)}") from None
        result = int(value)
    if minimum is not None and result < minimum:
        raise error(f"{name} must be {rule}, got {show(value)}")
    return int(result)


def number(value, name: str, *, positive: bool = False, nonnegative: bool = False,
           error: type[SymcontrolError] = ArgumentTypeError) -> float:
    """``value`` as a finite float (positive or non-negative when asked)."""
    rule = "a finite positive number" if positive else "a finite number >= 0" if nonnegative else "a finite number"
    if isinstance(value, (bool, np.bool_, str, bytes)) or value is None:
        raise error(f"{name} must be {rule}, got {show(value)}")
    try:
        result = float(value)
    except (TypeError, ValueError, OverflowError):
        raise error(f"{name} must be {rule}, got {show(value)}") from None
    if not np.isfinite(result) or (positive and result <= 0) or (nonnegative and result < 0):
        raise error(f"{name} must be {rule}, got {show(value)}")
    return result


def sampling_time(tau, name: str = "tau") -> float:
    """The sampling time ``tau`` as a float; :class:`~symcontrol.core.errors.QuantizationError` (tau is
    the first quantization parameter of Section 4) unless it is a finite positive number. Every
    entry point that takes a sampling time checks it here, with this one error class."""
    return number(tau, f"the sampling time {name}", positive=True, error=QuantizationError)


def member(kind, value, error: type[SymcontrolError], message: str):
    """``kind(value)`` (an enum member, from itself or its value); ``error(message)`` otherwise, with
    ``{value}`` the value's repr and ``{names}`` the members' values in the message."""
    try:
        return kind(value)
    except ValueError:
        names = ", ".join(repr(m.value) for m in kind)
        raise error(message.format(value=repr(value), names=names)) from None


def check_nonfinite(value) -> str:
    """``nonfinite=`` if it is one of :data:`NONFINITE_CHOICES`, else :class:`ArgumentTypeError`."""
    if not isinstance(value, str) or value not in NONFINITE_CHOICES:
        raise ArgumentTypeError(
            f"nonfinite must be 'error' (stop at a successor that is not finite) or 'unsafe' (disable those "
            f"pairs), got {value!r}"
        )
    return value
