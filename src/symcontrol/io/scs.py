"""SCOTS v0.2 files: controllers, winning domains and grids, written and read as SCOTS does.

SCOTS v0.2 (Rungger and Zamani) stores a static controller as text (``.scs``):
its state grid and input grid (each a ``UniformGrid``: spacing ``eta``, first and
last grid point), then its winning domain, one line per winning abstract state
with the state's index and its valid input indices. MATLAB's ``StaticController``
of SCOTS, SCOTS's own ``read_from_file`` and dtControl read these files; dtControl
reads them by line position, so the layout below is kept line for line. It is the
one of SCOTS's ``InputOutput.hh`` (``write_to_file`` for a ``StaticController``, a
``WinningDomain`` and a ``UniformGrid``) and ``FileHandler.hh`` (``FileWriter``)::

    #SCOTS:v0.2
    #TYPE:STATICCONTROLLER
    #SCOTS:STATE_SPACE
    #TYPE:UNIFORMGRID
    #MEMBER:DIM
    n
    #VECTOR:ETA
    #BEGIN:n
    eta_1                      (one number a line, "%.17g": setprecision(max_digits10))
    ...
    #END
    #VECTOR:LOWER_LEFT         (the first grid point)
    ...
    #VECTOR:UPPER_RIGHT        (the last grid point, first + eta (N_i - 1))
    ...
    #SCOTS:INPUT_SPACE
    (the input grid, the same way)
    #TYPE:WINNINGDOMAIN
    #SCOTS:i (state) j_0 ... j_n (valid inputs)
    #MATRIX:DATA
    #BEGIN:N M                 (N states, M inputs of the grids)
    i j_0 j_1 ... j_k          (each index followed by a space; states and inputs ascending)
    ...
    #END

Indices are SCOTS's: the *first* dimension varies fastest (``i = i_1 + N_1 i_2 +
N_1 N_2 i_3 + ...``), where symcontrol's flat indices are C-ordered (the last
fastest); this module converts both ways, for states and for inputs. SCOTS's
grids contain the origin (points ``k eta``), as symcontrol's do; SCOTS has no
periodic dimensions, and its input space is a grid: a model whose inputs are not
all the points of a lattice box (or whose grid is periodic) cannot be written.

What is written for each winning state is every admissible input
(:func:`~symcontrol.control.controller.permissive_table`), in the matrix form SCOTS writes for its invariance
games (``#BEGIN:N M``); the target cells of reach specifications are left out, as
SCOTS's reachability solver leaves its target states out of its winning domain.
That solver stores one input per state and writes ``#BEGIN:N 1`` and ``i j``
lines; :func:`read_scs` reads both forms. Numbers are printed as SCOTS's stream
prints them (``%.17g``), and the upper-right corners as SCOTS computes them on
x86-64, or with ``fma=True`` as on arm64 (see :func:`write_scs`).

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> import symcontrol as sc
>>> from symcontrol.io.scs import read_scs, write_scs
>>> grid = sc.Grid(sc.Box([0], [4]), 1.0)
>>> idx = np.arange(5)[:, None, None]                 # input 0 stays, input 1 moves right
>>> model = sc.SymbolicModel.from_boxes(grid, np.array([[0.0], [1.0]]), idx + [[0], [1]], idx + [[0], [1]])
>>> result = sc.synthesize(model, sc.ReachAndStay(sc.Box([3], [4])), semantics="epsilon-close")
>>> path = write_scs(result, pathlib.Path(tempfile.mkdtemp()) / "controller.scs")
>>> print(path.read_text().split("#MATRIX:DATA\\n")[1], end="")
#BEGIN:5 2
0 1 
1 1 
2 1 
3 0 1 
4 0 
#END
>>> controller = read_scs(path, tau=0.5)
>>> controller.admissible_inputs(3).tolist(), controller(np.array([1.2])).tolist()
([0, 1], [1.0])
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from symcontrol.control.controller import ConcreteController, TableController, permissive_table
from symcontrol.control.mission import MissionController
from symcontrol.core.errors import ArgumentTypeError, FileFormatError, InvalidSetError, SpecificationError
from symcontrol.space.grid import Grid
from symcontrol.space.sets import Box
from symcontrol.synthesis.results import MissionResult, SynthesisResult

__all__ = ["SCOTS_VERSION", "write_scs", "write_grid", "read_scs", "read_grid"]

#: The SCOTS file version this module writes and reads (``#SCOTS:v0.2``).
SCOTS_VERSION = "v0.2"

_VERSION_LINE = "#SCOTS:" + SCOTS_VERSION
_WD_TEXT = "#SCOTS:i (state) j_0 ... j_n (valid inputs)"
#: How far (in units of eta) a corner read from a file may lie from SCOTS's own grid point ``k eta``:
#: a file written by SCOTS holds the exact points (17 digits); a hand-written one rounded decimals.
_CORNER_TOLERANCE = 1e-9

_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
_BEGIN_MATRIX = re.compile(r"#BEGIN:([0-9]+) ([0-9]+)", re.ASCII)
_ROW = re.compile(r"[ \t]*[0-9]{1,18}(?:[ \t]+[0-9]{1,18})*[ \t]*", re.ASCII)
_ROWS = re.compile(r"[0-9 \t\n]*", re.ASCII)
_LONG_NUMBER = re.compile(r"[0-9]{19}", re.ASCII)


# -- the permissive table -------------------------------------------------------------------------

# -- SCOTS's uniform grids ------------------------------------------------------------------------

@dataclass(frozen=True)
class _UniformGrid:
    """A SCOTS ``UniformGrid`` as written: spacing, first grid point and number of points per
    dimension. ``negative_zero[d]``: SCOTS's first point is ``-0.0`` there (printed ``-0``)."""

    eta: np.ndarray
    lower_left: np.ndarray
    n_points: np.ndarray
    negative_zero: np.ndarray

    def upper_right(self, fma: bool) -> list[float]:
        """SCOTS's ``get_upper_right``, ``m_first[i]+m_eta[i]*(m_no_grid_points[i]-1)``: rounded twice,
        or once where the compiler fuses it into a multiply-add (``fma``)."""
        if fma:
            return [float(Fraction(first) + Fraction(eta) * int(n - 1))
                    for first, eta, n in zip(self.lower_left, self.eta, self.n_points)]
        return (self.lower_left + self.eta * (self.n_points - 1)).tolist()

    def lines(self, fma: bool) -> list[str]:
        """The lines SCOTS's ``FileWriter`` writes for it (``add_MEMBER``, ``add_VECTOR``)."""
        n = self.eta.size
        lower = ["-0" if neg else _double(v) for v, neg in zip(self.lower_left, self.negative_zero)]
        out = ["#TYPE:UNIFORMGRID", "#MEMBER:DIM", str(n)]
        for name, values in (("ETA", [_double(v) for v in self.eta]), ("LOWER_LEFT", lower),
                             ("UPPER_RIGHT", [_double(v) for v in self.upper_right(fma)])):
            out += [f"#VECTOR:{name}", f"#BEGIN:{n}", *values, "#END"]
        return out


def _double(value: float) -> str:
    """A double as SCOTS's stream prints it: ``std::setprecision(max_digits10)`` (17) in the default
    float field, which is C's ``%.17g``."""
    return "%.17g" % value


def _state_grid(grid: Grid) -> _UniformGrid:
    if not isinstance(grid, Grid):
        raise ArgumentTypeError(f"expected a Grid, got {type(grid).__name__}")
    if grid.periodic:
        raise SpecificationError(
            f"SCOTS v0.2 has no periodic dimensions, and this grid's dimensions {list(grid.periodic)} are "
            "periodic: a SCOTS file cannot hold it (build the model without periodic=, as SCOTS would, to export)")
    lower, _ = grid.domain.bounding_box(grid.ndim)
    # SCOTS computes the first point as sign(lb) * no_l * eta: -0.0 for a lower bound in (-eta, 0)
    negative_zero = (grid.first_index == 0) & (lower < 0)
    return _UniformGrid(np.array(grid.eta), np.array(grid.first), np.asarray(grid.shape, dtype=np.int64),
                        negative_zero)


def _input_grid(inputs: np.ndarray) -> tuple[_UniformGrid, np.ndarray]:
    """The SCOTS input grid whose points are exactly ``inputs`` (``(M, m)``, any order), and each
    input's SCOTS index; a :class:`SpecificationError` when the inputs are not such a lattice. (The
    input set's bounds are not known here: a first point 0 is written ``0``, where SCOTS prints ``-0``
    for a negative lower bound.)"""
    inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
    n_inputs, m = inputs.shape
    if not np.all(np.isfinite(inputs)):
        raise SpecificationError("the inputs must be finite to be written as SCOTS's input grid")
    axes = [np.unique(inputs[:, d]) for d in range(m)]
    shape = [axis.size for axis in axes]
    multi = np.stack([np.searchsorted(axes[d], inputs[:, d]) for d in range(m)], axis=1)
    strides = np.cumprod([1] + shape[:-1]).astype(np.int64)       # SCOTS: the first dimension fastest
    scots_index = multi @ strides
    if math.prod(shape) != n_inputs or np.unique(scots_index).size != n_inputs:
        raise SpecificationError(
            f"SCOTS's input space is a grid, but these {n_inputs} inputs are not all the points of a lattice box "
            f"(their coordinates take {' x '.join(map(str, shape))} values per dimension): a SCOTS file cannot hold "
            "them; quantize the input set with lattice_points(box, mu)")
    eta, first = np.empty(m), np.empty(m)
    for d, axis in enumerate(axes):
        spacing = _lattice_spacing(axis)
        if spacing is None:
            raise SpecificationError(
                f"input coordinate {d} takes the values {axis.tolist()}, which are not the points k mu, "
                "k = k0 .. k1, of a lattice through 0 (SCOTS's grids contain the origin): a SCOTS file cannot "
                "hold them")
        eta[d], first[d] = spacing
    return _UniformGrid(eta, first, np.asarray(shape, dtype=np.int64), np.zeros(m, dtype=bool)), scots_index


def _lattice_spacing(values: np.ndarray) -> tuple[float, float] | None:
    """``(mu, k0 mu)`` with ``k0 mu + i mu == values[i]`` exactly (how SCOTS and :func:`lattice_points`
    compute grid points), or ``None``. Tried: the mean and the first step, and their roundings to
    1 .. 17 significant digits (the shortest first: most likely the mu a user wrote). A single value
    ``v`` is its own spacing (1 for 0)."""
    if values.size == 1:
        v = float(values[0])
        return (abs(v), v) if v != 0 else (1.0, 0.0)
    steps = np.arange(values.size)
    raw = [(values[-1] - values[0]) / (values.size - 1), values[1] - values[0]]
    candidates = [float(f"{c:.{p}g}") for p in range(1, 18) for c in raw] + [float(c) for c in raw]
    for mu in dict.fromkeys(candidates):
        if not mu > 0:
            continue
        k0 = round(values[0] / mu)
        if np.array_equal(k0 * mu + steps * mu, values):
            return mu, k0 * mu
    return None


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

def write_scs(controller, path: str | os.PathLike, *,
              kind: Literal["controller", "winning-domain"] = "controller", fma: bool = False) -> Path:
    """Write a controller as SCOTS v0.2 writes its ``StaticController`` (or its ``WinningDomain``).

    Parameters
    ----------
    controller
        A :class:`~symcontrol.synthesis.solve.SynthesisResult` (or its
        :class:`~symcontrol.control.controller.ConcreteController`): every admissible input of
        every winning cell is written (:func:`~symcontrol.control.controller.permissive_table`); or a
        :class:`~symcontrol.control.controller.TableController`: its table.
    path
        The file, used as given (SCOTS appends ``.scs`` to the name it is given).
    kind
        ``"controller"``: the whole file (version, state grid, input grid, winning
        domain), as SCOTS's ``write_to_file(const StaticController&, ...)``;
        ``"winning-domain"``: the winning domain alone, as SCOTS's
        ``write_to_file(const WinningDomain&, ...)`` (no version line and no grids:
        SCOTS appends it to a controller file; :func:`read_scs` reads it given the grid
        and the inputs).
    fma
        Print ``UPPER_RIGHT`` as a SCOTS built with fused multiply-adds computes it.
        SCOTS computes it as ``first + eta (N_i - 1)``, which its compiler rounds twice
        (x86-64, SCOTS's makefiles' ``clang++ -O3``: the default here, and
        :attr:`~symcontrol.space.grid.Grid.last`) or once where it fuses the expression
        into a multiply-add (clang on arm64, e.g. Apple silicon; builds with
        ``-mfma``): ``fma=True``. The two differ in the last digit at most (the
        vehicle's 3.4000000000000004 or 3.3999999999999999); SCOTS's reader, dtControl
        and :func:`read_scs` read both as the same grid.

    Returns
    -------
    pathlib.Path
        ``path``, written atomically.

    Raises
    ------
    SpecificationError
        If the grid is periodic, or the inputs are not all the points of a lattice
        box (SCOTS's input space is a ``UniformGrid``).

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> import symcontrol as sc
    >>> from symcontrol.control.controller import TableController
    >>> grid = sc.Grid(sc.Box([0, 0], [1, 0.5]), 0.5)                 # 3 x 2 cells
    >>> table = TableController(grid, np.array([[0.0], [1.0]]), [0, 1, 2, 4, 4, 4, 4], [0, 1, 0, 1])
    >>> path = write_scs(table, pathlib.Path(tempfile.mkdtemp()) / "table.scs", kind="winning-domain")
    >>> print(path.read_text(), end="")     # cells 0, 1, 2 (C order) are SCOTS's states 0, 3, 1
    #TYPE:WINNINGDOMAIN
    #SCOTS:i (state) j_0 ... j_n (valid inputs)
    #MATRIX:DATA
    #BEGIN:6 2
    0 0 
    1 0 1 
    3 1 
    #END
    """
    if kind not in ("controller", "winning-domain"):
        raise ArgumentTypeError(f"kind must be 'controller' or 'winning-domain', got {kind!r}")
    grid, inputs = _grids_of(controller)
    state_grid = _state_grid(grid)
    input_grid, scots_input = _input_grid(inputs)
    offsets, entries = _table_of(controller)
    lines = []
    if kind == "controller":
        lines += [_VERSION_LINE, "#TYPE:STATICCONTROLLER", "#SCOTS:STATE_SPACE", *state_grid.lines(fma),
                  "#SCOTS:INPUT_SPACE", *input_grid.lines(fma)]
    lines += ["#TYPE:WINNINGDOMAIN", _WD_TEXT, "#MATRIX:DATA", f"#BEGIN:{grid.n_cells} {inputs.shape[0]}"]
    text = "\n".join(lines) + "\n" + _rows_text(grid, offsets, entries, scots_input) + "#END\n"
    return _write_atomically(Path(path), text)


def write_grid(grid: Grid, path: str | os.PathLike, *, fma: bool = False) -> Path:
    """Write a grid alone, as SCOTS v0.2's ``write_to_file(const UniformGrid&, ...)`` (``fma``: see
    :func:`write_scs`).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import symcontrol as sc
    >>> path = write_grid(sc.Grid(sc.Box([0], [0.2]), 0.1), pathlib.Path(tempfile.mkdtemp()) / "grid.scs")
    >>> print(path.read_text(), end="")
    #SCOTS:v0.2
    #TYPE:UNIFORMGRID
    #MEMBER:DIM
    1
    #VECTOR:ETA
    #BEGIN:1
    0.10000000000000001
    #END
    #VECTOR:LOWER_LEFT
    #BEGIN:1
    0
    #END
    #VECTOR:UPPER_RIGHT
    #BEGIN:1
    0.20000000000000001
    #END
    >>> read_grid(path).shape
    (3,)
    """
    return _write_atomically(Path(path), "\n".join([_VERSION_LINE, *_state_grid(grid).lines(fma)]) + "\n")


def _grids_of(controller) -> tuple[Grid, np.ndarray]:
    """The state grid and the inputs of what :func:`write_scs` writes."""
    if isinstance(controller, (MissionController, MissionResult)):
        raise SpecificationError("SCOTS's StaticController has no automaton state: a mission's controller cannot be "
                                 "written as a .scs file")
    if isinstance(controller, (ConcreteController, SynthesisResult)):
        model = controller.model
        return model.grid, model.inputs
    if isinstance(controller, TableController):
        return controller.grid, controller.inputs
    raise ArgumentTypeError(f"write_scs needs a SynthesisResult, a ConcreteController or a TableController, got "
                            f"{type(controller).__name__}")


def _table_of(controller) -> tuple[np.ndarray, np.ndarray]:
    """The CSR table (symcontrol's orders) written for ``controller``: a table controller's own, or
    the permissive table of a result."""
    if isinstance(controller, TableController):
        return controller.offsets, controller.entries
    if isinstance(controller, ConcreteController):
        controller = controller.result
    return permissive_table(controller)


def _rows_text(grid: Grid, offsets: np.ndarray, entries: np.ndarray, scots_input: np.ndarray) -> str:
    """The winning domain's lines, as SCOTS's ``add_WINNINGDOMAIN`` writes its matrix: by SCOTS state
    index, ``i j_0 j_1 ... `` with the inputs ascending, each number followed by a space."""
    counts = np.diff(offsets)
    cells = np.flatnonzero(counts)
    scots_state = _scots_order(cells, grid.shape)
    order = np.argsort(scots_state, kind="stable")
    rows = []
    for c, s in zip(cells[order].tolist(), scots_state[order].tolist()):
        inputs = np.sort(scots_input[entries[offsets[c]:offsets[c + 1]]]).tolist()
        rows.append(f"{s} " + "".join(f"{j} " for j in inputs) + "\n")
    return "".join(rows)


def _scots_order(flat: np.ndarray, shape: Sequence[int]) -> np.ndarray:
    """SCOTS's flat indices (first dimension fastest) of C-ordered flat indices."""
    return np.ravel_multi_index(np.unravel_index(flat, shape), shape, order="F").astype(np.int64)


def _c_order(flat: np.ndarray, shape: Sequence[int]) -> np.ndarray:
    """C-ordered flat indices of SCOTS's flat indices."""
    return np.ravel_multi_index(np.unravel_index(flat, shape, order="F"), shape).astype(np.int64)


def _write_atomically(path: Path, text: str) -> Path:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="ascii", newline="\n") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


# -- reading ------------------------------------------------------------------------------------------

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
