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

from symcontrol.io.scs.format import SCOTS_VERSION
from symcontrol.io.scs.read import read_grid, read_scs
from symcontrol.io.scs.write import write_grid, write_scs

__all__ = ["SCOTS_VERSION", "write_scs", "write_grid", "read_scs", "read_grid"]
