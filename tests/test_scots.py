"""SCOTS v0.2 files (symcontrol.io.scs): the permissive table, writing and reading.

Ground truth, independent of the writer:

* ``tests/data/scots_tiny.scs`` (and its one-input form ``scots_tiny_reach.scs``) is written by
  hand from SCOTS's ``FileWriter`` (FileHandler.hh: ``add_VECTOR`` prints with
  ``setprecision(max_digits10)``, ``add_WINNINGDOMAIN`` prints ``i j_0 j_1 ... `` with a space after
  each number) and ``write_to_file`` (InputOutput.hh) for a 3 x 2 grid and 2 x 2 inputs;
* the header of a controller file SCOTS wrote for its vehicle example, and its first rows
  (``helodincao/SCOTSV0.2_control_implementation``, ``examples/vehicle/controller.scs``);
* admissible inputs by their definition, successor by successor, for the permissive table.
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

import symcontrol as sc
from symcontrol.control.controller import ConcreteController, TableController
from symcontrol.core.errors import ArgumentTypeError, ControllerDomainError, FileFormatError, SpecificationError
from symcontrol.control.controller import permissive_table
from symcontrol.io.scs import read_grid, read_scs, write_grid, write_scs
from symcontrol.systems import vehicle

DATA = pathlib.Path(__file__).parent / "data"
TINY = DATA / "scots_tiny.scs"
TINY_REACH = DATA / "scots_tiny_reach.scs"

# The tiny problem, by hand. States: x in {0, 0.1, 0.2} (eta 0.1), y in {-0.5, 0} (eta 0.5);
# SCOTS's index s = i_x + 3 i_y, symcontrol's c = 2 i_x + i_y. Inputs: u1 in {-1, 0} (mu 1),
# u2 in {0, 0.5} (mu 0.5); SCOTS's j = i_1 + 2 i_2, symcontrol's (C order) k = 2 i_1 + i_2, so
# SCOTS's 0, 1, 2, 3 are symcontrol's 0, 2, 1, 3. The file lists (SCOTS's indices)
#   s0 (0, -0.5): 1 2    s2 (0.2, -0.5): 3    s3 (0, 0): 0 1 2 3    s4 (0.1, 0): 2
# and s1, s5 lose. In symcontrol's indices: cell 0 (s0): 1 2, cell 1 (s3): 0 1 2 3,
# cell 3 (s4): 1, cell 4 (s2): 3.
TINY_INPUTS = np.array([[-1.0, 0.0], [-1.0, 0.5], [0.0, 0.0], [0.0, 0.5]])
TINY_TABLE = {0: [1, 2], 1: [0, 1, 2, 3], 2: [], 3: [1], 4: [3], 5: []}
TINY_REACH_TABLE = {0: [2], 1: [0], 2: [], 3: [1], 4: [3], 5: []}   # rows "0 1", "2 3", "3 0", "4 2"


def tiny_grid() -> sc.Grid:
    return sc.Grid(sc.Box([0.0, -0.5], [0.2, 0.0]), [0.1, 0.5])


def csr(table: dict[int, list[int]]) -> tuple[np.ndarray, np.ndarray]:
    counts = [len(table[c]) for c in sorted(table)]
    return np.concatenate([[0], np.cumsum(counts)]), np.array([j for c in sorted(table) for j in table[c]])


def rows(controller) -> dict[int, list[int]]:
    return {c: controller.admissible_inputs(c).tolist() for c in range(controller.grid.n_cells)}


# -- the hand-written fixture -----------------------------------------------------------------------

def test_fixture_keeps_scots_layout():
    text = TINY.read_bytes()
    assert b"\r" not in text and text.endswith(b"#END\n")
    lines = text.decode().split("\n")
    assert lines[43] == "#BEGIN:6 4" and lines[44] == "0 1 2 "     # dtControl: data at line 32 + 3 (n + m) + 1


def test_reading_the_fixture_gives_the_hand_derived_controller():
    controller = read_scs(TINY, tau=0.5)
    assert isinstance(controller, TableController) and controller.tau == 0.5
    assert controller.grid.shape == (3, 2)
    assert controller.grid.eta.tolist() == [0.1, 0.5]
    assert controller.grid.first.tolist() == [0.0, -0.5] and controller.grid.last.tolist() == [0.2, 0.0]
    assert controller.inputs.tolist() == TINY_INPUTS.tolist()
    assert rows(controller) == TINY_TABLE
    # least-value on a table: the first listed input of the cell holding the state
    for x, u in [((0.02, -0.45), (-1.0, 0.5)), ((0.19, -0.3), (0.0, 0.5)), ((0.0, 0.1), (-1.0, 0.0)),
                 ((0.1, 0.2), (-1.0, 0.5))]:
        assert controller(np.array(x)).tolist() == list(u)
    with pytest.raises(ControllerDomainError):
        controller(np.array([0.1, -0.5]))                          # s1 is not in the winning domain
    with pytest.raises(ControllerDomainError):
        controller(np.array([0.4, 0.0]))                           # outside the grid


def test_reading_scots_one_input_form():
    assert rows(read_scs(TINY_REACH)) == TINY_REACH_TABLE


def test_writing_the_tiny_table_gives_the_fixture_byte_for_byte(tmp_path):
    inputs = sc.lattice_points(sc.Box([-1, 0], [0, 0.5]), [1, 0.5])
    assert inputs.tolist() == TINY_INPUTS.tolist()
    table = TableController(tiny_grid(), inputs, *csr(TINY_TABLE))
    assert write_scs(table, tmp_path / "tiny.scs").read_bytes() == TINY.read_bytes()
    again = write_scs(read_scs(TINY), tmp_path / "again.scs")             # read, then written back
    assert again.read_bytes() == TINY.read_bytes()


def test_winning_domain_alone(tmp_path):
    """SCOTS's write_to_file(const WinningDomain&): no version line, no grids."""
    table = TableController(tiny_grid(), TINY_INPUTS, *csr(TINY_TABLE))
    path = write_scs(table, tmp_path / "wd.scs", kind="winning-domain")
    fixture = TINY.read_text().split("\n")
    assert path.read_text().split("\n") == fixture[40:]
    assert rows(read_scs(path, grid=tiny_grid(), inputs=TINY_INPUTS)) == TINY_TABLE
    with pytest.raises(ArgumentTypeError, match="grid=, inputs="):
        read_scs(path)
    with pytest.raises(ArgumentTypeError, match="holds its grids"):
        read_scs(TINY, grid=tiny_grid(), inputs=TINY_INPUTS)


def test_grid_alone(tmp_path):
    path = write_grid(tiny_grid(), tmp_path / "grid.scs")
    fixture = TINY.read_text().split("\n")
    assert path.read_text().split("\n") == ["#SCOTS:v0.2", *fixture[3:21], ""]
    for grid in (read_grid(path), read_grid(TINY)):                # a grid file, a controller's state space
        assert grid.shape == (3, 2) and grid.first.tolist() == [0.0, -0.5] and grid.last.tolist() == [0.2, 0.0]
    with pytest.raises(FileFormatError, match="read it with read_grid"):
        read_scs(path)


def test_negative_zero_lower_left(tmp_path):
    """SCOTS's first point is sign(lb) llround(|lb| / eta - 1/2) eta: for lb = -0.2, eta = 0.5,
    (-1.0) * 0 * 0.5 = -0.0, which its stream prints as -0."""
    for scots_rounding in (False, True):
        grid = sc.Grid(sc.Box([-0.2], [1.0]), 0.5, scots_rounding=scots_rounding)
        lines = write_grid(grid, tmp_path / "g.scs").read_text().split("\n")
        assert lines[8:13] == ["#VECTOR:LOWER_LEFT", "#BEGIN:1", "-0", "#END", "#VECTOR:UPPER_RIGHT"]
        assert lines[14] == "1"
        again = read_grid(tmp_path / "g.scs")
        assert again.shape == (3,) and again.first.tolist() == [0.0]
        assert write_grid(again, tmp_path / "h.scs").read_text() == (tmp_path / "g.scs").read_text()


# -- a controller file SCOTS wrote ----------------------------------------------------------------

#: The first 47 lines of examples/vehicle/controller.scs in helodincao/SCOTSV0.2_control_implementation,
#: SCOTS v0.2's vehicle example (domain [0, 10]^2 x [-3.5, 3.5], eta 0.2; inputs [-1, 1]^2, mu 0.3).
SCOTS_VEHICLE_HEADER = """#SCOTS:v0.2
#TYPE:STATICCONTROLLER
#SCOTS:STATE_SPACE
#TYPE:UNIFORMGRID
#MEMBER:DIM
3
#VECTOR:ETA
#BEGIN:3
0.20000000000000001
0.20000000000000001
0.20000000000000001
#END
#VECTOR:LOWER_LEFT
#BEGIN:3
0
0
-3.4000000000000004
#END
#VECTOR:UPPER_RIGHT
#BEGIN:3
10
10
3.3999999999999999
#END
#SCOTS:INPUT_SPACE
#TYPE:UNIFORMGRID
#MEMBER:DIM
2
#VECTOR:ETA
#BEGIN:2
0.29999999999999999
0.29999999999999999
#END
#VECTOR:LOWER_LEFT
#BEGIN:2
-0.89999999999999991
-0.89999999999999991
#END
#VECTOR:UPPER_RIGHT
#BEGIN:2
0.90000000000000002
0.90000000000000002
#END
#TYPE:WINNINGDOMAIN
#SCOTS:i (state) j_0 ... j_n (valid inputs)
#MATRIX:DATA
#BEGIN:91035 1""".split("\n")

#: Its rows for the states 0 .. 560 (SCOTS's indices; its reachability solver keeps one input per state).
SCOTS_VEHICLE_ROWS = dict(zip(
    [147, 150, 151, 196, 197, 198, 199, 200, 201, 202, 203, 247, 248, 249, 250, 251, 252, 253, 254, 298, 299, 300,
     301, 302, 303, 304, 305, 349, 350, 351, 352, 353, 354, 355, 356, 400, 401, 402, 403, 404, 405, 406, 407, 451,
     452, 453, 454, 455, 456, 457, 458, 478, 479, 480, 481, 490, 491, 492, 493, 502, 503, 504, 505, 506, 507, 508,
     509, 529, 530, 531, 532, 541, 542, 543, 544, 553, 554, 555, 556, 557, 558, 559, 560],
    [7, 41, 48, 1, 0, 1, 0, 48, 1, 47, 48, 0, 0, 1, 0, 0, 1, 47, 48, 0, 0, 1, 0, 48, 47, 48, 48, 0, 0, 0, 1, 47, 0,
     1, 47, 0, 0, 0, 1, 47, 0, 1, 47, 0, 0, 0, 1, 47, 0, 1, 47, 1, 1, 48, 47, 1, 1, 48, 47, 0, 0, 0, 1, 47, 0, 1,
     47, 1, 0, 48, 47, 1, 0, 48, 47, 7, 0, 0, 1, 47, 0, 1, 47]))


@pytest.fixture(scope="module")
def vehicle_result(scots_model):
    return sc.synthesize(scots_model, sc.ReachAvoid(vehicle.TARGET, obstacles=vehicle.OBSTACLES))


@pytest.fixture(scope="module")
def vehicle_file(vehicle_result, tmp_path_factory):
    return write_scs(vehicle_result, tmp_path_factory.mktemp("scots") / "vehicle.scs")


def test_vehicle_header_is_scots_own(vehicle_result, vehicle_file, tmp_path):
    """Byte for byte SCOTS's, with its upper-right corners computed with a fused multiply-add (that
    file was written on arm64); with two roundings (x86-64) the corners are, by hand,
    -17 * 0.2 + 0.2 * 34 = 3.4000000000000004 and -3 * 0.3 + 0.3 * 6 = 0.8999999999999999."""
    fused = write_scs(vehicle_result, tmp_path / "fused.scs", fma=True).read_text().split("\n")
    assert fused[:46] == SCOTS_VEHICLE_HEADER[:46]
    assert fused[46] == "#BEGIN:91035 49"                       # every admissible input: the matrix form
    plain = vehicle_file.read_text().split("\n")
    differ = [k for k in range(46) if plain[k] != SCOTS_VEHICLE_HEADER[k]]
    assert differ == [22, 40, 41]
    assert [plain[k] for k in differ] == ["3.4000000000000004", "0.89999999999999991", "0.89999999999999991"]


def test_vehicle_rows_agree_with_scots(vehicle_result, vehicle_file):
    """The states SCOTS lists among 0 .. 560 are exactly the winning states there, target cells left
    out (SCOTS's solve_reachability_game marks them losing), and SCOTS's input is admissible."""
    controller = read_scs(vehicle_file)
    shape = controller.grid.shape
    scots_states = np.arange(561)
    cells = np.ravel_multi_index(np.unravel_index(scots_states, shape, order="F"), shape)
    listed = {int(s) for s, c in zip(scots_states, cells) if controller.winning[c]}
    assert listed == set(SCOTS_VEHICLE_ROWS)
    target = vehicle_result.winning & (vehicle_result.control < 0)
    targets = {int(s) for s, c in zip(scots_states, cells) if target[c]}
    assert targets == {97, 98, 148, 149}                       # x in {9.2, 9.4}, y in {0.2, 0.4}: none listed
    for s, j in SCOTS_VEHICLE_ROWS.items():
        k = int(np.ravel_multi_index(np.unravel_index(j, (7, 7), order="F"), (7, 7)))
        assert k in controller.admissible_inputs(int(cells[s]))


def test_reading_a_scots_file(tmp_path):
    """SCOTS's own header and rows, in its one-input form, read back."""
    path = tmp_path / "scots.scs"
    body = [f"{s} {j}" for s, j in SCOTS_VEHICLE_ROWS.items()]
    path.write_text("\n".join(SCOTS_VEHICLE_HEADER + body + ["#END"]) + "\n")
    controller = read_scs(path, tau=0.3)
    assert controller.grid.shape == (51, 51, 35)
    assert controller.grid.first.tolist() == [0.0, 0.0, -3.4000000000000004]
    assert controller.grid.last[2] == 3.4000000000000004                 # SCOTS's grid, its points k eta
    assert np.array_equal(controller.inputs, sc.lattice_points(vehicle.INPUT_SET, 0.3))
    assert int(controller.winning.sum()) == len(SCOTS_VEHICLE_ROWS)
    x = controller.grid.point(np.ravel_multi_index((45, 2, 0), (51, 51, 35)))   # SCOTS's state 147
    assert x.round(12).tolist() == [9.0, 0.4, -3.4]
    assert controller(x).round(12).tolist() == [-0.9, -0.6]         # SCOTS's input 7: (i_1, i_2) = (0, 1)


# -- the permissive table against the definition of admissible inputs --------------------------------

def expected_rows(result, cells) -> dict[int, list[int]]:
    """Admissible inputs by their definition, successor by successor (independent of the kernel): every
    successor wins, with a value no larger (stay sets) or smaller (elsewhere); none at a target cell
    whose control is -1."""
    model = result.model
    rows = {}
    for c in cells:
        c = int(c)
        keep = []
        if result.winning[c] and result.control[c] >= 0:
            v = result.value[c]
            for j in model.enabled_inputs(c):
                succ = model.successors(c, int(j))
                if result.winning[succ].all() and ((result.value[succ] <= v).all() if result.stay[c]
                                                   else (result.value[succ] < v).all()):
                    keep.append(int(j))
        rows[c] = keep
    return rows


def table_rows(table, cells) -> dict[int, list[int]]:
    offsets, entries = table
    assert offsets.dtype == np.int64 and entries.dtype == np.int64
    return {int(c): entries[offsets[c]:offsets[c + 1]].tolist() for c in cells}


def small_model() -> sc.SymbolicModel:
    system = sc.ControlSystem(lambda x, u: u, 2, 2, flow=lambda x, u, t: x + u * t)
    same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
    inputs = sc.lattice_points(sc.Box([-1, -1], [1, 1]), 0.5)
    return sc.SymbolicModel.growth_bound(system, same, sc.Box([0, 0], [4, 3]), eta=0.25, inputs=inputs, tau=0.3)


SMALL_SPECS = [
    sc.ReachAvoid(sc.Box([3, 2], [4, 3]), obstacles=sc.Box([1.5, 0], [2, 2])),
    sc.ReachAndStay(sc.Box([3, 2], [4, 3]), obstacles=sc.Box([1.5, 0], [2, 2])),
    sc.Safety(safe=sc.Box([0.5, 0.5], [3.5, 2.5])),
    sc.Reach(sc.Box([0, 0], [1, 1])),
]


@pytest.mark.parametrize("spec", SMALL_SPECS, ids=lambda s: s.kind)
def test_permissive_table_on_every_cell_of_a_small_model(spec):
    model = small_model()
    result = sc.synthesize(model, spec)
    cells = range(model.grid.n_cells)
    table = permissive_table(result)
    assert table_rows(table, cells) == expected_rows(result, cells)
    assert table[0].shape == (model.grid.n_cells + 1,)
    assert sum(map(len, table_rows(table, cells).values())) > model.n_inputs     # not trivially empty


def periodic_model(seed: int) -> sc.SymbolicModel:
    """Boxes of width 1 to 3 cells, shifted by -3 .. 3 cells, on a grid periodic in its second
    dimension (8 cells a turn): many cross the seam."""
    rng = np.random.default_rng(seed)
    grid = sc.Grid(sc.Box([0.0, 0.0], [5.0, 2 * np.pi]), [1.0, 2 * np.pi / 8], periodic=[1])
    multi = grid.multi_index(np.arange(grid.n_cells))
    n_inputs = 6
    shift = rng.integers(-1, 2, size=(n_inputs, 2)) * [1, 3]
    lower = multi[:, None, :] + shift[None] + rng.integers(-1, 1, size=(grid.n_cells, n_inputs, 2))
    upper = lower + rng.integers(0, 3, size=(grid.n_cells, n_inputs, 2))
    return sc.SymbolicModel.from_boxes(grid, np.arange(n_inputs, dtype=float)[:, None], lower, upper)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_permissive_table_wraps_periodic_boxes(seed):
    model = periodic_model(seed)
    crossing = [(s, j) for s in range(model.grid.n_cells) for j in model.enabled_inputs(s)
                if not 0 <= model.post_box(s, int(j))[0][1] <= model.post_box(s, int(j))[1][1] < 8]
    assert crossing                                                   # the seam is exercised
    cells = range(model.grid.n_cells)
    for spec in (sc.Reach(sc.Box([4, 0], [5, 2 * np.pi])), sc.Safety(),
                 sc.ReachAndStay(sc.Box([2, 0], [5, 2 * np.pi]))):
        result = sc.synthesize(model, spec, semantics="epsilon-close")
        assert table_rows(permissive_table(result), cells) == expected_rows(result, cells)


def sampled_cells(result, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    winning = np.flatnonzero(result.winning)
    return np.concatenate([rng.choice(winning, n, replace=False),
                           rng.choice(result.model.grid.n_cells, n // 4, replace=False)])


def test_permissive_table_on_the_scots_vehicle(vehicle_result):
    cells = sampled_cells(vehicle_result, 1500)
    assert table_rows(permissive_table(vehicle_result), cells) == expected_rows(vehicle_result, cells)


def test_permissive_table_on_the_exact_vehicle(exact_model):
    result = sc.synthesize(exact_model, sc.ReachAndStay(vehicle.TARGET, obstacles=vehicle.OBSTACLES))
    cells = sampled_cells(result, 1500, seed=1)
    table = permissive_table(result)
    assert table_rows(table, cells) == expected_rows(result, cells)
    assert np.all(np.diff(table[0])[result.winning] > 0)          # reach-and-stay: every winning cell has one


# -- round trips ------------------------------------------------------------------------------------

def assert_same_decisions(first: TableController, second: TableController, states: np.ndarray) -> int:
    decided = 0
    for x in states:
        try:
            a = first.decide(x)
        except ControllerDomainError:
            with pytest.raises(ControllerDomainError):
                second.decide(x)
            continue
        b = second.decide(x)
        assert (a.abstract_state, a.input_index) == (b.abstract_state, b.input_index)
        assert np.array_equal(a.input, b.input)
        decided += 1
    return decided


def test_round_trip_of_the_scots_vehicle(vehicle_result, vehicle_file, vehicle_inputs):
    model = vehicle_result.model
    offsets, entries = permissive_table(vehicle_result)
    controller = read_scs(vehicle_file, tau=model.tau)
    assert np.array_equal(controller.offsets, offsets) and np.array_equal(controller.entries, entries)
    for name in ("eta", "first", "last"):
        assert np.array_equal(getattr(controller.grid, name), getattr(model.grid, name)), name
    assert controller.grid.shape == model.grid.shape
    assert np.array_equal(controller.inputs, vehicle_inputs)
    in_memory = TableController(model.grid, model.inputs, offsets, entries, tau=model.tau)
    rng = np.random.default_rng(3)
    lower, upper = model.grid.first - 0.1, model.grid.last + 0.1
    states = np.concatenate([rng.uniform(lower, upper, size=(5000, 3)),
                             model.grid.point(rng.choice(np.flatnonzero(controller.winning), 5000))
                             + rng.uniform(-0.1, 0.1, size=(5000, 3))])
    assert assert_same_decisions(in_memory, controller, states) > 5000
    concrete = ConcreteController(vehicle_result)
    for x in states[5000:5300]:                                 # each decided input keeps the guarantee
        decision = controller.decide(x)
        assert decision.input_index in concrete.admissible_inputs(decision.abstract_state)


def test_round_trip_of_a_small_model(tmp_path):
    model = small_model()
    for spec in SMALL_SPECS:
        result = sc.synthesize(model, spec)
        controller = read_scs(write_scs(result, tmp_path / "small.scs"), tau=model.tau)
        assert table_rows((controller.offsets, controller.entries), range(model.grid.n_cells)) == \
            expected_rows(result, range(model.grid.n_cells))
        assert np.array_equal(controller.inputs, model.inputs)
        in_memory = TableController(model.grid, model.inputs, *permissive_table(result), tau=model.tau)
        states = np.random.default_rng(4).uniform([-0.2, -0.2], [4.2, 3.2], size=(10_000, 2))
        assert assert_same_decisions(in_memory, controller, states) > 1000


def test_a_read_controller_drives_the_vehicle(vehicle_file):
    controller = read_scs(vehicle_file, tau=0.3)
    run = sc.simulate(vehicle.system(), controller, vehicle.X0, target=vehicle.TARGET)
    assert run.arrival_index is not None                       # the target: its cells are not in the table
    assert bool(vehicle.TARGET.contains(run.states[-1]))
    assert not run.collides(vehicle.OBSTACLES)


# -- refusals ---------------------------------------------------------------------------------------

def test_periodic_grids_are_refused(tmp_path):
    model = periodic_model(0)
    result = sc.synthesize(model, sc.Safety(), semantics="epsilon-close")
    with pytest.raises(SpecificationError, match="no periodic dimensions"):
        write_scs(result, tmp_path / "p.scs")
    with pytest.raises(SpecificationError, match="no periodic dimensions"):
        write_grid(model.grid, tmp_path / "p.scs")
    assert not (tmp_path / "p.scs").exists()


@pytest.mark.parametrize("inputs, rule", [
    ([[0.0], [1.0], [3.0]], "not the points k mu"),            # not equally spaced
    ([[-1.0], [1.0]], "not the points k mu"),                   # spacing 2, but the lattice misses 0
    ([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]], "not all the points of a lattice box"),
    ([[0.0, 0.0], [1.0, 1.0]], "not all the points of a lattice box"),
])
def test_inputs_that_are_no_scots_grid_are_refused(tmp_path, inputs, rule):
    grid = sc.Grid(sc.Box([0], [1]), 0.5)
    table = TableController(grid, inputs, [0, 1, 1, 1], [0])
    with pytest.raises(SpecificationError, match=rule):
        write_scs(table, tmp_path / "u.scs")


def test_inputs_in_any_order_are_mapped(tmp_path):
    grid = sc.Grid(sc.Box([0], [1]), 0.5)
    inputs = TINY_INPUTS[[3, 0, 2, 1]]                           # SCOTS's 3, 0, 1, 2
    table = TableController(grid, inputs, [0, 2, 2, 3], [0, 2, 3])
    path = write_scs(table, tmp_path / "u.scs")
    assert path.read_text().split("\n")[-4:-1] == ["0 1 3 ", "2 2 ", "#END"]
    assert rows(read_scs(path)) == {0: [2, 3], 1: [], 2: [1]}      # in C order: (0, 0), (0, 0.5); (-1, 0.5)


def test_bad_arguments():
    with pytest.raises(ArgumentTypeError, match="kind"):
        write_scs(TableController(tiny_grid(), TINY_INPUTS, *csr(TINY_TABLE)), "x.scs", kind="matrix")
    with pytest.raises(ArgumentTypeError, match="SynthesisResult"):
        write_scs(object(), "x.scs")
    with pytest.raises(ArgumentTypeError, match="SynthesisResult"):
        permissive_table(object())


# -- malformed files --------------------------------------------------------------------------------

def mutated(tmp_path, changes: dict[int, str | None]) -> pathlib.Path:
    """The fixture with its (1-based) lines replaced (``None``: removed)."""
    lines = TINY.read_text().split("\n")[:-1]
    for line in sorted(changes, reverse=True):
        lines[line - 1:line] = [] if changes[line] is None else [changes[line]]
    return written(tmp_path, "\n".join(lines) + "\n")


def written(tmp_path, text: str) -> pathlib.Path:
    path = tmp_path / "bad.scs"
    path.write_text(text)
    return path


@pytest.mark.parametrize("change, where, message", [
    ({1: "#SCOTS:v0.3"}, 1, "SCOTS v0.3 file"),
    ({1: "hello"}, 1, "not a SCOTS v0.2 file"),
    ({2: "#TYPE:TRANSITIONFUNCTION"}, 2, "expected '#TYPE:STATICCONTROLLER'"),
    ({6: "two"}, 6, "the dimension"),
    ({6: "0"}, 6, "positive integer"),
    ({8: "#BEGIN:3"}, 8, "'#BEGIN:2'"),
    ({9: "abc"}, 9, "ETA\\[0\\] \\(a number\\)"),
    ({9: "nan"}, 9, "a number"),
    ({9: "-0.1"}, 4, "ETA must be positive"),
    ({11: "#ENDE"}, 11, "expected '#END'"),
    ({14: "0.05", 19: "0.25"}, 4, "LOWER_LEFT 0.05 \\(dimension 0\\) is not a point k eta"),
    ({20: "0.25"}, 4, "not a multiple of ETA"),
    ({19: "-0.1"}, 4, "lies above UPPER_RIGHT"),
    ({22: "#SCOTS:INPUTS"}, 22, "'#SCOTS:INPUT_SPACE'"),
    ({33: "-1.5"}, 23, "not a multiple of ETA = 1.0 in dimension 0"),
    ({44: "#BEGIN:5 4"}, 44, "over 5 states, but the state grid has 6"),
    ({44: "#BEGIN:6 3"}, 44, "over 3 inputs, but the input grid has 4"),
    ({44: "#BEGIN:6"}, 44, "'#BEGIN:N M'"),
    ({45: "6 1 2 "}, 45, "state index 6 is outside the 6 states"),
    ({45: "0 1 4 "}, 45, "outside the 4 inputs"),
    ({45: "0 1 1.5 "}, 45, "expected a state index and input indices"),
    ({45: "0 -1 "}, 45, "expected a state index and input indices"),
    ({45: "0 "}, 45, "lists no input"),
    ({45: ""}, 45, "empty line"),
    ({45: "0 1 2 1 "}, 45, "lists an input twice"),
    ({46: "0 3 "}, 46, "state 0 is listed twice"),
    ({46: "2 " + "1" * 19}, 46, "expected a state index"),
])
def test_malformed_files(tmp_path, change, where, message):
    path = mutated(tmp_path, change)
    with pytest.raises(FileFormatError, match=message) as info:
        read_scs(path)
    assert f"{path}, line {where}:" in str(info.value)


def test_malformed_endings(tmp_path):
    with pytest.raises(FileFormatError, match="no '#END' closes the winning domain begun at line 44"):
        read_scs(mutated(tmp_path, {49: None}))
    with pytest.raises(FileFormatError, match="line 50: unexpected content after"):
        read_scs(written(tmp_path, TINY.read_text() + "7 0 "))
    assert rows(read_scs(written(tmp_path, TINY.read_text() + "\n"))) == TINY_TABLE
    with pytest.raises(FileFormatError, match="the file ends after line 30"):
        read_scs(written(tmp_path, "\n".join(TINY.read_text().split("\n")[:30])))
    with pytest.raises(FileFormatError, match="ends after line 0"):
        read_scs(written(tmp_path, ""))
    (tmp_path / "binary.scs").write_bytes(b"#SCOTS:v0.2\n\xff\n")
    with pytest.raises(FileFormatError, match="not ASCII"):
        read_scs(tmp_path / "binary.scs")


def test_windows_line_ends_are_read(tmp_path):
    path = tmp_path / "crlf.scs"
    path.write_bytes(TINY.read_bytes().replace(b"\n", b"\r\n"))
    assert rows(read_scs(path)) == TINY_TABLE
