"""How the library's values show themselves: one short line of text (``__repr__``) and a small
HTML table (``_repr_html_``, what Jupyter draws), both from the same ``(name, value)`` rows, so
that a terminal and a notebook always show the same numbers.

Examples
--------
>>> text_repr("Model", [("n_states", 10), ("tau", 0.3), ("construction", "paper")])
"Model(n_states=10, tau=0.3, construction='paper')"
>>> print(html_table("Model", [("n_states", 12345)]))  # doctest: +NORMALIZE_WHITESPACE
<table class="symcontrol-repr"><caption style="text-align:left"><b>Model</b></caption><tbody>
<tr><th style="text-align:left">n_states</th><td style="text-align:right">12,345</td></tr>
</tbody></table>
"""

from __future__ import annotations

import html
import numbers
from typing import Any, Sequence

__all__ = ["text_repr", "html_table"]

Rows = Sequence[tuple[str, Any]]


def _text(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _cell(value: Any) -> str:
    """A value as a table cell: integers with thousands separators, floats to 6 digits."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, numbers.Integral):
        return f"{int(value):,}"
    if isinstance(value, numbers.Real):
        return f"{float(value):.6g}"
    return str(value)


def text_repr(name: str, rows: Rows) -> str:
    """``name(key=value, ...)``: strings quoted, floats to 6 significant digits."""
    return f"{name}(" + ", ".join(f"{key}={_text(value)}" for key, value in rows) + ")"


def html_table(name: str, rows: Rows) -> str:
    """A two-column HTML table of ``rows`` captioned ``name``, every text escaped."""
    body = "".join(f'<tr><th style="text-align:left">{html.escape(key)}</th>'
                   f'<td style="text-align:right">{html.escape(_cell(value))}</td></tr>\n' for key, value in rows)
    return (f'<table class="symcontrol-repr"><caption style="text-align:left"><b>{html.escape(name)}</b>'
            f"</caption><tbody>\n{body}</tbody></table>")
