"""The one progress callback of every long step (abstraction, synthesis).

A caller passes ``progress=callback``; symcontrol calls ``callback(stage, done, total)``
after each chunk of the abstraction (``stage="abstraction"``, ``done`` and ``total``
states) and after each iteration of synthesis (``stage="synthesis"``, ``done`` the
iteration, ``total`` ``None``: the number of iterations is not known in advance).
The CLI turns the same callback into progress bars.
"""

from __future__ import annotations

from typing import Protocol

__all__ = ["Progress"]


class Progress(Protocol):
    """``progress(stage, done, total)``: ``total`` is ``None`` where it is not known."""

    def __call__(self, stage: str, done: float, total: float | None, /) -> None: ...
