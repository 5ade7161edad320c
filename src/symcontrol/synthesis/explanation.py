"""What ``result.explain(x0)`` returns: findings, each measured, in the user's words.

An :class:`Explanation` holds :class:`Finding` values, causes first; each has a :class:`Code`, the
numbers it was measured from, a sentence and a suggestion in the language :class:`Keys` asks for
(Python arguments, or problem-file keys). :class:`Terms` is that language: the names of the state
dimensions and inputs, and each quantity as the user sets it. The findings themselves are made in
:mod:`symcontrol.synthesis.explain`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

from symcontrol.core.archive import plain
from symcontrol.core.checks import member
from symcontrol.core.errors import ArgumentTypeError
from symcontrol.specs.automata import Acceptance

__all__ = ["Code", "Keys", "Finding", "Explanation", "Terms", "value_meaning", "show_number", "show_numbers"]

class Code(str, enum.Enum):
    """What a finding is about."""

    WINS = "wins"
    OUTSIDE_DOMAIN = "outside-domain"
    IN_OBSTACLE = "in-obstacle"
    UNSAFE = "unsafe"
    NO_INPUT = "no-input"
    TARGET_NARROW = "target-narrow"
    SELF_COVERING = "self-covering"
    SLOW = "slow"
    WIDE_POSTS = "wide-posts"
    POSTS_LOSE = "posts-lose"
    LEAVES_DOMAIN = "leaves-domain"
    NONFINITE = "nonfinite"
    NO_TARGET = "no-target"
    NOTHING_WINS = "nothing-wins"
    AUTOMATON_STUCK = "automaton-stuck"

    def __str__(self) -> str:
        return self.value


class Keys(str, enum.Enum):
    """The language of suggestions: Python calls, or the keys of a problem file."""

    PYTHON = "python"
    FILE = "file"


@dataclass(frozen=True)
class Finding:
    """One measured reason: its :class:`Code`, the numbers, a sentence and what to try.

    ``fix`` is the advice in both languages, ``(python, file)`` (as
    :attr:`symcontrol.core.errors.SymcontrolError.fix`); ``suggestion`` is the one asked for.
    ``cause``: whether it explains the loss (``False``: context, such as a model-wide share).
    """

    code: Code
    sentence: str
    numbers: Mapping[str, object] = field(default_factory=dict)
    suggestion: str | None = None
    fix: tuple[str, str] | None = None
    cause: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "numbers", MappingProxyType(dict(self.numbers)))

    def __str__(self) -> str:
        text = f"- {self.sentence}"
        return text if self.suggestion is None else f"{text}\n  try: {self.suggestion}"

    def to_dict(self) -> dict:
        return {"code": self.code.value, "sentence": self.sentence, "numbers": plain(dict(self.numbers)),
                "suggestion": self.suggestion, "cause": self.cause}


@dataclass(frozen=True)
class Explanation:
    """Why ``x0`` wins or loses: findings, causes first. ``str()`` is the readable text."""

    x0: tuple[float, ...]
    wins: bool
    findings: tuple[Finding, ...]
    keys: Keys = Keys.PYTHON

    @property
    def codes(self) -> tuple[Code, ...]:
        return tuple(f.code for f in self.findings)

    def finding(self, code: Code | str) -> Finding | None:
        """The first finding of ``code``, or ``None``."""
        code = Code(code)
        return next((f for f in self.findings if f.code == code), None)

    def __str__(self) -> str:
        head = f"x0 = {list(self.x0)} {'wins' if self.wins else 'loses'}."
        return "\n".join([head] + [str(f) for f in self.findings])

    def to_dict(self) -> dict:
        """Plain values, for JSON (a run's summary)."""
        return {"x0": list(self.x0), "wins": self.wins, "findings": [f.to_dict() for f in self.findings]}


def value_meaning(kind: str, acceptance: Acceptance | None = None) -> str:
    """What a result's value counts, for a specification kind (a mission: by its acceptance)."""
    if kind in ("reach", "reach-avoid"):
        return "worst-case sampling periods to the target"
    if kind == "reach-and-stay":
        # the rank decreases strictly outside the sets Z_r kept in the target, and never increases
        return ("worst-case sampling periods spent outside the target, in all (a rank: it never increases along "
                "the closed loop)")
    if kind == "mission":
        return ("worst-case sampling periods until the mission is done" if acceptance == Acceptance.FINITE
                else "worst-case sampling periods to the next accepting visit, 0 there")
    return "0 on every winning state of a safety specification"


# -- the user's words --------------------------------------------------------------------------------

def show_number(v: float) -> str:
    """A number in a sentence: three significant digits."""
    return f"{float(v):.3g}"


def show_numbers(values) -> str:
    """One number, or a list of them where they differ (as a per-dimension ``eta`` is written)."""
    values = [float(v) for v in np.atleast_1d(values)]
    return show_number(values[0]) if len(set(values)) == 1 else "[" + ", ".join(show_number(v) for v in values) + "]"


@dataclass(frozen=True)
class Terms:
    """Names of dimensions and inputs, and each quantity as the user sets it (Python or file)."""

    keys: Keys
    state_names: tuple[str, ...]
    input_names: tuple[str, ...] | None

    @classmethod
    def make(cls, model, names, input_names, keys) -> "Terms":
        keys = member(Keys, keys, ArgumentTypeError, "keys must be one of {names}, got {value}")
        n, m = model.grid.ndim, model.inputs.shape[1]
        names = tuple(f"x[{d}]" for d in range(n)) if names is None else tuple(str(v) for v in names)
        if len(names) != n:
            raise ArgumentTypeError(f"names must name the {n} state dimensions, got {len(names)}: {list(names)}")
        if input_names is not None:
            input_names = tuple(str(v) for v in input_names)
            if len(input_names) != m:
                raise ArgumentTypeError(f"input_names must name the {m} inputs, got {len(input_names)}")
        return cls(keys, names, input_names)

    def say(self, python: str, file: str) -> tuple[str, tuple[str, str]]:
        """The suggestion in the chosen language, and the pair ``(python, file)``."""
        return (python if self.keys == Keys.PYTHON else file), (python, file)

    def dims(self, dims) -> str:
        return ", ".join(self.state_names[d] for d in dims)

    def input(self, u: np.ndarray) -> str:
        if self.input_names is None:
            return f"u = {show_numbers(u) if u.size == 1 else '(' + ', '.join(show_number(v) for v in u) + ')'}"
        return ", ".join(f"{name} = {show_number(v)}" for name, v in zip(self.input_names, u))

    def tau(self, value: float) -> str:
        return f"tau={show_number(value)}" if self.keys == Keys.PYTHON else f"[dynamics] tau = {show_number(value)}"

    def eta(self, values) -> str:
        return f"eta={show_numbers(values)}" if self.keys == Keys.PYTHON else f"[states] eta = {show_numbers(values)}"
