"""Reading ``.scs`` files: SCOTS controllers, winning domains and grids, checked line by line."""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from symcontrol.control.controller import TableController
from symcontrol.core.errors import ArgumentTypeError, FileFormatError, InvalidSetError
from symcontrol.io.scs.format import SCOTS_VERSION, _VERSION_LINE, _c_order, _input_grid, _state_grid
from symcontrol.space.grid import Grid
from symcontrol.space.sets import Box

__all__ = ["read_scs", "read_grid"]

#: How far (in units of eta) a corner read from a file may lie from SCOTS's own grid point ``k eta``:
#: a file written by SCOTS holds the exact points (17 digits); a hand-written one rounded decimals.
_CORNER_TOLERANCE = 1e-9

_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
_BEGIN_MATRIX = re.compile(r"#BEGIN:([0-9]+) ([0-9]+)", re.ASCII)
_ROW = re.compile(r"[ \t]*[0-9]{1,18}(?:[ \t]+[0-9]{1,18})*[ \t]*", re.ASCII)
_ROWS = re.compile(r"[0-9 \t\n]*", re.ASCII)
_LONG_NUMBER = re.compile(r"[0-9]{19}", re.ASCII)


def _rebuilt_grid(source: "_Lines", eta: np.ndarray, lower: np.ndarray, upper: np.ndarray, where: int) -> Grid:
    """The grid SCOTS's ``read_from_file`` rebuilds (``UniformGrid(lb - eta/4, ub + eta/4, eta)``), as a
    symcontrol :class:`Grid` with SCOTS's rounding; its corners must be the file's, within rounding.
    A first point written ``0`` keeps 0 as the domain's lower bound (SCOTS's ``lb - eta/4`` would make
    it ``-0.0``, written back as ``-0``), so that a file read and written again is the same file."""
    for d, (step, low, high) in enumerate(zip(eta.tolist(), lower.tolist(), upper.tolist())):
        if not (math.isfinite(step) and step > 0):
            raise source.error(f"ETA must be positive and finite, got {step!r} in dimension {d}", where)
        if not low <= high:
            raise source.error(f"LOWER_LEFT {low!r} lies above UPPER_RIGHT {high!r} in dimension {d}", where)
        steps = (high - low) / step
        if abs(steps - round(steps)) > 1e-6:
            raise source.error(f"UPPER_RIGHT - LOWER_LEFT = {high - low!r} is not a multiple of "
                               f"ETA = {step!r} in dimension {d}", where)
    try:
        positive_zero = (lower == 0) & ~np.signbit(lower)
        grid = Grid(Box(np.where(positive_zero, 0.0, lower - eta / 4), upper + eta / 4), eta, scots_rounding=True)
    except InvalidSetError as exc:
        raise source.error(f"the grid cannot be built: {exc}", where) from None
    for name, got, written in (("LOWER_LEFT", grid.first, lower), ("UPPER_RIGHT", grid.last, upper)):
        off = np.flatnonzero(np.abs(got - written) > _CORNER_TOLERANCE * eta)
        if off.size:
            d = int(off[0])
            raise source.error(
                f"{name} {float(written[d])!r} (dimension {d}) is not a point k eta of SCOTS's grid of spacing "
                f"{float(eta[d])!r} (SCOTS's grids contain the origin; the nearest is {float(got[d])!r})", where)
    return grid


# -- writing ------------------------------------------------------------------------------------------


class _Lines:
    """The lines of a text file, taken one by one, with errors naming the file and the line."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        try:
            text = self.path.read_text(encoding="ascii")
        except UnicodeDecodeError as exc:
            raise FileFormatError(f"{self.path}: not a SCOTS file (byte {exc.start} is not ASCII text)") from None
        self.lines = [line[:-1] if line.endswith("\r") else line for line in text.split("\n")]
        if self.lines and self.lines[-1] == "":
            self.lines.pop()
        self.position = 0  # lines taken so far = the 1-based number of the last one

    def error(self, message: str, line: int | None = None) -> FileFormatError:
        return FileFormatError(f"{self.path}, line {self.position if line is None else line}: {message}")

    def peek(self) -> str | None:
        return self.lines[self.position].rstrip() if self.position < len(self.lines) else None

    def take(self, expected: str) -> str:
        if self.position >= len(self.lines):
            raise FileFormatError(f"{self.path}: the file ends after line {len(self.lines)}, where {expected} "
                                  "should follow")
        self.position += 1
        return self.lines[self.position - 1]

    def expect(self, text: str) -> None:
        line = self.take(repr(text))
        if line.rstrip() != text:
            raise self.error(f"expected {text!r}, found {line!r}")

    def number(self, what: str) -> float:
        line = self.take(what).strip()
        if not _NUMBER.fullmatch(line):
            raise self.error(f"expected {what} (a number), found {line!r}")
        return float(line)

    def count(self, what: str) -> int:
        line = self.take(what).strip()
        if not line.isascii() or not line.isdigit() or len(line) > 18 or int(line) == 0:
            raise self.error(f"expected {what} (a positive integer), found {line!r}")
        return int(line)


def _read_uniform_grid(source: _Lines) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """A ``#TYPE:UNIFORMGRID`` block: eta, lower left, upper right, and the line it began at."""
    source.expect("#TYPE:UNIFORMGRID")
    where = source.position
    source.expect("#MEMBER:DIM")
    dim = source.count("the dimension")
    vectors = []
    for name in ("ETA", "LOWER_LEFT", "UPPER_RIGHT"):
        source.expect(f"#VECTOR:{name}")
        begin = source.take(f"'#BEGIN:{dim}'")
        if begin.rstrip() != f"#BEGIN:{dim}":
            raise source.error(f"expected '#BEGIN:{dim}' ({name} has one entry per dimension), found {begin!r}")
        vectors.append(np.array([source.number(f"{name}[{d}]") for d in range(dim)]))
        source.expect("#END")
    return vectors[0], vectors[1], vectors[2], where


def _read_winning_domain(source: _Lines, n_states: int, n_inputs: int) -> tuple[np.ndarray, np.ndarray,
                                                                                np.ndarray]:
    """The winning domain: per listed state (SCOTS's index) the number of its inputs, and the
    inputs (SCOTS's indices) one row after another."""
    source.expect("#TYPE:WINNINGDOMAIN")
    if (source.peek() or "").startswith("#SCOTS:"):
        source.take("a comment")
    source.expect("#MATRIX:DATA")
    header = source.take("'#BEGIN:N M'").rstrip()
    match = _BEGIN_MATRIX.fullmatch(header)
    if not match:
        raise source.error(f"expected '#BEGIN:N M' (states, inputs), found {header!r}")
    rows_n, columns = int(match[1]), int(match[2])
    if rows_n != n_states:
        raise source.error(f"the winning domain is over {rows_n} states, but the state grid has {n_states}")
    if columns == 0 or (columns > 1 and columns != n_inputs):
        raise source.error(f"the winning domain is over {columns} inputs, but the input grid has {n_inputs}")
    first = source.position  # data lines are source.lines[first:end]
    try:
        end = source.lines.index("#END", first)
    except ValueError:
        raise FileFormatError(f"{source.path}: no '#END' closes the winning domain begun at line {first}") from None
    for k in range(end + 1, len(source.lines)):
        if source.lines[k].strip():
            raise source.error(f"unexpected content after the winning domain's '#END': {source.lines[k]!r}", k + 1)
    data = source.lines[first:end]
    block = "\n".join(data)
    if not _ROWS.fullmatch(block) or _LONG_NUMBER.search(block):
        bad = next(k for k, line in enumerate(data) if not _ROW.fullmatch(line))
        raise source.error(f"expected a state index and input indices, found {data[bad]!r}", first + bad + 1)
    counts = np.fromiter((len(line.split()) for line in data), dtype=np.int64, count=len(data))
    values = np.fromstring(block, dtype=np.int64, sep=" ") if block else np.empty(0, dtype=np.int64)
    starts = np.cumsum(counts) - counts
    n_listed = counts - 1

    def fail(rows: np.ndarray, message) -> None:
        if rows.size:
            k = int(rows[0])
            raise source.error(message(k), first + k + 1)

    fail(np.flatnonzero(counts == 0), lambda k: "empty line in the winning domain")
    fail(np.flatnonzero(n_listed == 0), lambda k: f"state {values[starts[k]]} lists no input")
    if columns == 1:  # SCOTS's one-input form, "i j" (also its matrix form when there is one input)
        fail(np.flatnonzero(n_listed > 1), lambda k: f"expected one input per state ('#BEGIN:{rows_n} 1'), "
                                                     f"found {data[k]!r}")
    states = values[starts]
    fail(np.flatnonzero(states >= n_states), lambda k: f"state index {states[k]} is outside the {n_states} states")
    order = np.argsort(states, kind="stable")
    repeated = order[1:][states[order[1:]] == states[order[:-1]]]
    fail(np.sort(repeated), lambda k: f"state {states[k]} is listed twice")
    is_input = np.ones(values.size, dtype=bool)
    is_input[starts] = False
    inputs = values[is_input]
    row_of = np.repeat(np.arange(len(data)), n_listed)
    fail(row_of[inputs >= n_inputs], lambda k: f"an input index of state {states[k]} is outside the "
                                               f"{n_inputs} inputs")
    by_row = np.lexsort((inputs, row_of))
    twice = (row_of[by_row[1:]] == row_of[by_row[:-1]]) & (inputs[by_row[1:]] == inputs[by_row[:-1]])
    fail(np.sort(row_of[by_row[1:]][twice]), lambda k: f"state {states[k]} lists an input twice")
    return states, n_listed, inputs


def read_scs(path: str | os.PathLike, *, tau: float | None = None, choose="least-value",
             grid: Grid | None = None, inputs: np.ndarray | None = None):
    """Read a SCOTS v0.2 controller file as a :class:`~symcontrol.control.controller.TableController`.

    The state grid is rebuilt as SCOTS's ``read_from_file`` rebuilds it, as a
    symcontrol :class:`~symcontrol.space.grid.Grid` (SCOTS's rounding): its points are
    ``k eta``, equal to the file's corners (within ``1e-9 eta`` for a hand-written
    file that rounds them). The inputs are the input grid's points in symcontrol's
    order (C order: the same as :func:`~symcontrol.space.sets.lattice_points` of the box),
    and the table's indices are converted from SCOTS's (first dimension fastest).
    Both of SCOTS's forms are read: every valid input per state (``#BEGIN:N M``)
    and one input per state (``#BEGIN:N 1``, SCOTS's reachability controllers).

    Parameters
    ----------
    path
        A file written by SCOTS's ``write_to_file`` (or :func:`write_scs`).
    tau
        The sampling time the controller was synthesized for (the file does not
        say); :func:`~symcontrol.control.simulation.simulate` needs it.
    choose
        Which listed input the controller applies (see
        :class:`~symcontrol.control.controller.TableController`).
    grid, inputs
        For a file holding a winning domain alone (``write_scs(...,
        kind="winning-domain")``, SCOTS's ``write_to_file(const WinningDomain&,
        ...)``): the state grid and the input points it was written for.

    Raises
    ------
    FileFormatError
        If the file is not such a file, naming the file and the line: another
        version or type, a malformed or missing line, counts that do not match
        the grids, an index out of range, a state or input listed twice, no
        ``#END``.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> import symcontrol as sc
    >>> from symcontrol.control.controller import TableController
    >>> from symcontrol.io.scs import write_scs
    >>> inputs = sc.lattice_points(sc.Box([-1, 0], [0, 0.5]), [1, 0.5])      # 2 x 2 inputs, C order
    >>> grid = sc.Grid(sc.Box([0, 0], [1, 0.5]), 0.5)
    >>> table = TableController(grid, inputs, [0, 1, 1, 1, 1, 1, 3], [1, 0, 3])
    >>> path = write_scs(table, pathlib.Path(tempfile.mkdtemp()) / "c.scs")
    >>> path.read_text().splitlines()[-4:]              # SCOTS's indices: state 0 and 5, inputs 2 and 0, 3
    ['#BEGIN:6 4', '0 2 ', '5 0 3 ', '#END']
    >>> again = read_scs(path, tau=0.1)
    >>> again.admissible_inputs(0).tolist(), again.admissible_inputs(5).tolist()
    ([1], [0, 3])
    >>> bool(np.array_equal(again.inputs, inputs)), again.grid.shape
    (True, (3, 2))
    """
    source = _Lines(path)
    first_line = source.peek()
    if first_line == "#TYPE:WINNINGDOMAIN":
        if grid is None or inputs is None:
            raise ArgumentTypeError(f"{source.path} holds a winning domain without its grids: pass the state grid "
                                    "and the inputs it was written for (grid=, inputs=)")
        state_shape, n_inputs = grid.shape, np.atleast_2d(inputs).shape[0]
        _state_grid(grid)
        _, scots_input = _input_grid(inputs)
        symcontrol_input = np.argsort(scots_input)
        points = np.atleast_2d(np.asarray(inputs, dtype=float))
    else:
        if grid is not None or inputs is not None:
            raise ArgumentTypeError(f"{source.path} holds its grids: grid= and inputs= are for a winning domain "
                                    "alone")
        _expect_header(source, "#TYPE:STATICCONTROLLER")
        source.expect("#SCOTS:STATE_SPACE")
        eta, lower, upper, where = _read_uniform_grid(source)
        grid = _rebuilt_grid(source, eta, lower, upper, where)
        source.expect("#SCOTS:INPUT_SPACE")
        eta, lower, upper, where = _read_uniform_grid(source)
        input_lattice = _rebuilt_grid(source, eta, lower, upper, where)
        points = input_lattice.all_points()
        state_shape, n_inputs = grid.shape, input_lattice.n_cells
        symcontrol_input = _c_order(np.arange(n_inputs), input_lattice.shape)
    states, n_listed, listed = _read_winning_domain(source, math.prod(state_shape), n_inputs)
    cells = _c_order(states, state_shape)
    row_of = np.repeat(np.arange(states.size), n_listed)
    entries = symcontrol_input[listed]
    order = np.lexsort((entries, cells[row_of]))
    offsets = np.zeros(math.prod(state_shape) + 1, dtype=np.int64)
    np.cumsum(np.bincount(cells, weights=n_listed, minlength=math.prod(state_shape)).astype(np.int64),
              out=offsets[1:])
    return TableController(grid, points, offsets, entries[order], tau=tau, choose=choose)


def read_grid(path: str | os.PathLike) -> Grid:
    """Read a SCOTS v0.2 grid file (``write_to_file(const UniformGrid&, ...)``, :func:`write_grid`), or
    the state grid of a controller file, as a :class:`~symcontrol.space.grid.Grid` with SCOTS's rounding.

    Raises
    ------
    FileFormatError
        As :func:`read_scs`.

    Examples
    --------
    See :func:`write_grid`.
    """
    source = _Lines(path)
    kind = _expect_header(source, "#TYPE:UNIFORMGRID", "#TYPE:STATICCONTROLLER")
    if kind == "#TYPE:UNIFORMGRID":
        source.position -= 1  # the block starts with its type line
    else:
        source.expect("#SCOTS:STATE_SPACE")
    eta, lower, upper, where = _read_uniform_grid(source)
    following = source.peek()
    if kind == "#TYPE:UNIFORMGRID" and following is not None and following != "#TYPE:SET_OF_GRIDPOINTS":
        raise source.error(f"unexpected content after the grid: {following!r}", source.position + 1)
    return _rebuilt_grid(source, eta, lower, upper, where)


def _expect_header(source: _Lines, *types: str) -> str:
    """The version line, then one of ``types``: the type found."""
    version = source.take(f"{_VERSION_LINE!r}").rstrip()
    if version != _VERSION_LINE:
        if version.startswith("#SCOTS:v"):
            raise source.error(f"this is a SCOTS {version[7:]} file; only {SCOTS_VERSION} files are read")
        raise source.error(f"not a SCOTS {SCOTS_VERSION} file: expected {_VERSION_LINE!r}, found {version!r}")
    found = source.take(" or ".join(map(repr, types))).rstrip()
    if found not in types:
        hint = {"#TYPE:UNIFORMGRID": " (a grid: read it with read_grid)",
                "#TYPE:STATICCONTROLLER": " (a controller: read it with read_scs)"}.get(found, "")
        raise source.error(f"expected {' or '.join(map(repr, types))}, found {found!r}{hint}")
    return found
