"""Writing ``.scs`` files: a controller's winning domain and grids, line for line as SCOTS writes them."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np

from symcontrol.control.controller import ConcreteController, TableController, permissive_table
from symcontrol.control.mission import MissionController
from symcontrol.core.errors import ArgumentTypeError, SpecificationError
from symcontrol.io.scs.format import _VERSION_LINE, _WD_TEXT, _input_grid, _scots_order, _state_grid
from symcontrol.space.grid import Grid
from symcontrol.synthesis.results import MissionResult, SynthesisResult

__all__ = ["write_scs", "write_grid"]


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
    >>> from symcontrol.io.scs import read_grid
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
