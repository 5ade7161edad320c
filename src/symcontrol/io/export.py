"""Controllers as self-contained C99: the quantizer, a compressed table, ``symcontrol_control``.

:func:`export_c` writes ``<prefix>_controller.h`` and ``<prefix>_controller.c``. They hold

* the quantizer, with the rule of the Python refinement
  (:meth:`~symcontrol.space.grid.Grid.containing_cells`): the cells ``k`` with
  ``(k - 1/2) eta <= x - j P <= (k + 1/2) eta`` (``j = 0`` unless the dimension is
  periodic), decided *exactly*: the sign of ``2x - 2jP - (2k -+ 1) eta`` is computed
  as the sign of an exact sum of doubles (products split by ``fma``, sums by
  Shewchuk's error-free expansions), never by a rounded comparison; the sliver at a
  periodic seam that no cell holds gets both neighbours, as in Python;
* the table: per winning cell the input index and the value (needed to choose, as
  Python does, the winning cell of least value -- then of least index -- when the
  state lies on a face shared by several cells), bit-packed for the winning cells
  only, which a bitmask with per-block ranks locates (a succinct table: about
  ``bits(input) + bits(value)`` bits per winning cell plus 1.5 bits per cell);
* ``int symcontrol_control(const double *x, double *u)``: writes the input and returns
  ``SYMCONTROL_OK``, or returns ``SYMCONTROL_TARGET`` (a target cell of a reach
  specification: met, no input needed), ``SYMCONTROL_OUTSIDE`` (no winning cell holds
  ``x``: no guarantee) or ``SYMCONTROL_INVALID`` (``x`` not finite); ``u`` is untouched
  then. ``symcontrol_cell`` returns the abstract state chosen.

The C must be compiled with IEEE doubles, round-to-nearest and without
``-ffast-math`` (``cc -std=c99 -O2 ... -lm``; ISO mode keeps floating-point
contraction off). The choice of input is the controller's, fixed per cell:
``least-value`` (the synthesized input) or ``least-norm``; ``smooth`` and user
functions depend on the run and are refused, as are mission controllers (their
automaton state is memory the table does not hold).

Examples
--------
>>> import numpy as np, tempfile
>>> import symcontrol as sc
>>> sys = sc.ControlSystem(lambda x, u: u, 1, 1, flow=lambda x, u, t: x + u * t)
>>> same = sc.GrowthBound(lambda r0, u, t: np.tile(r0, (len(u), 1)))
>>> model = sc.SymbolicModel.growth_bound(sys, same, sc.Box([0], [6]), eta=1.0, inputs=np.array([[-1.0], [0.0], [1.0]]),
...                                       tau=1.5)
>>> ctrl = sc.ConcreteController(sc.synthesize(model, sc.ReachAndStay(sc.Box([2.5], [5.5]))))
>>> report = export_c(ctrl, tempfile.mkdtemp())
>>> sorted(p.name for p in report.files), report.n_winning
(['symcontrol_controller.c', 'symcontrol_controller.h'], 7)
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symcontrol.control.controller import Choice, ConcreteController, TableController
from symcontrol.control.mission import MissionController
from symcontrol.core.errors import ArgumentTypeError, SpecificationError

__all__ = ["ExportReport", "export_c", "controller_table"]

#: Cells per block of the winning mask (one 64-bit word) and its rank.
_BLOCK = 64


@dataclass(frozen=True)
class ExportReport:
    """What :func:`export_c` wrote, and the table's sizes in bytes."""

    files: tuple[Path, ...]
    n_cells: int
    n_winning: int
    raw_table_bytes: int
    compressed_table_bytes: int
    bits_per_winning_cell: int

    def summary(self) -> dict:
        return {"files": [str(p) for p in self.files], "n_cells": self.n_cells, "n_winning": self.n_winning,
                "raw_table_bytes": self.raw_table_bytes, "compressed_table_bytes": self.compressed_table_bytes,
                "bits_per_winning_cell": self.bits_per_winning_cell}


def controller_table(controller) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(winning, input_index, value)`` over the grid's cells (flat) for a controller whose choice
    does not depend on the run: the input each winning cell applies (-1 at a target cell that
    needs none) and the value that ranks cells sharing a face."""
    if isinstance(controller, MissionController):
        raise SpecificationError("a mission controller carries its automaton state (memory): it has no table of one "
                                 "input per cell to export")
    if not isinstance(controller, (ConcreteController, TableController)):
        raise ArgumentTypeError(f"export needs a ConcreteController or a TableController, got "
                                f"{type(controller).__name__}")
    if controller.choose not in (Choice.LEAST_VALUE, Choice.LEAST_NORM):
        raise SpecificationError(f"the input choice {controller.choose.value!r} depends on the run (it remembers the "
                                 "previous input, or calls a function): export a controller with choose='least-value' "
                                 "or 'least-norm' (on the command line: symcontrol export --choose least-value)")
    if isinstance(controller, TableController):
        winning = controller.winning.copy()
        value = np.zeros(winning.size, dtype=np.int64)
        inputs = np.full(winning.size, -1, dtype=np.int64)
        for c in np.flatnonzero(winning):
            listed = controller.admissible_inputs(int(c))
            inputs[c] = listed[0] if controller.choose == Choice.LEAST_VALUE else listed[
                np.argmin(np.abs(controller.inputs[listed]).max(axis=1), kind="stable")]
        return winning, inputs, value
    result = controller.result
    winning = np.asarray(result.winning, dtype=bool).copy()
    value = np.where(winning, result.value, 0).astype(np.int64)
    inputs = np.where(winning, result.control, -1).astype(np.int64)
    if controller.choose == Choice.LEAST_NORM:
        offsets, entries = controller.permissive_table()
        norms = np.abs(controller.model.inputs).max(axis=1)
        for c in np.flatnonzero(winning & (inputs >= 0)):
            row = entries[offsets[c]:offsets[c + 1]]
            if row.size:                      # the first of least norm, as determinize picks it
                inputs[c] = row[np.argmin(norms[row])]
    return winning, inputs, value


def export_c(controller, directory: str | Path, *, prefix: str = "symcontrol") -> ExportReport:
    """Write ``<prefix>_controller.h`` and ``.c`` into ``directory`` (see the module docstring)."""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prefix):
        raise ArgumentTypeError(f"prefix must be a C identifier, got {prefix!r}")
    winning, inputs, value = controller_table(controller)
    grid = controller.grid
    all_inputs = controller.inputs if getattr(controller, "model", None) is None else controller.model.inputs
    if np.any(value[winning] < 0):
        raise SpecificationError("a winning cell has a negative value")
    M = all_inputs.shape[0]
    codes = np.where(inputs >= 0, inputs, M)              # M: a target cell, no input needed
    input_bits = max(1, math.ceil(math.log2(M + 1)))
    value_bits = max(1, math.ceil(math.log2(int(value[winning].max(initial=0)) + 1)))
    bits = input_bits + value_bits
    if bits > 62:
        raise SpecificationError(f"values up to {int(value.max())} need too many bits for the table")
    n_cells = grid.n_cells
    n_blocks = -(-n_cells // _BLOCK)
    padded = np.zeros(n_blocks * _BLOCK, dtype=bool)
    padded[:n_cells] = winning
    masks = np.bitwise_or.reduce(padded.reshape(n_blocks, _BLOCK).astype(np.uint64)
                                 << np.arange(_BLOCK, dtype=np.uint64), axis=1)
    counts = padded.reshape(n_blocks, _BLOCK).sum(axis=1)
    ranks = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.uint32)
    records = (codes[winning].astype(np.uint64) << np.uint64(value_bits)) | value[winning].astype(np.uint64)
    packed = _pack(records, bits)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    header = directory / f"{prefix}_controller.h"
    source = directory / f"{prefix}_controller.c"
    lo, hi = grid.domain.bounding_box(grid.ndim)
    header.write_text(_HEADER.format(P=prefix.upper(), p=prefix, n=grid.ndim, m=all_inputs.shape[1]))
    source.write_text(_SOURCE.format(
        P=prefix.upper(), p=prefix, n=grid.ndim, m=all_inputs.shape[1], M=M,
        eta=_doubles(grid.eta), k0=_ints(grid.first_index), shape=_ints(grid.shape), strides=_ints(grid.strides),
        periodic=_ints([1 if d in grid.periodic else 0 for d in range(grid.ndim)]),
        period_hi=_doubles(hi), period_lo=_doubles(lo), inputs=_doubles(all_inputs.ravel()),
        n_blocks=n_blocks, masks=_ints(masks, "ULL"), ranks=_ints(ranks, "u"),
        n_packed=max(1, packed.size), packed=_ints(packed if packed.size else [0], "u"),
        value_bits=value_bits, bits=bits, value_mask=(1 << value_bits) - 1,
        first_lattice=_doubles((grid.first_index - 0.5) * grid.eta)))
    raw = n_cells * (-(-input_bits // 8) + -(-value_bits // 8))   # a byte-aligned input and value per cell
    compressed = masks.nbytes + ranks.nbytes + packed.nbytes
    return ExportReport((header, source), n_cells, int(winning.sum()), raw, compressed, bits)


def _pack(records: np.ndarray, bits: int) -> np.ndarray:
    """``records`` (uint64, each ``bits`` wide) as a little-endian bit stream in 32-bit words."""
    if records.size == 0:
        return np.zeros(0, dtype=np.uint32)
    stream = ((records[:, None] >> np.arange(bits, dtype=np.uint64)) & np.uint64(1)).astype(np.uint8).ravel()
    stream = np.concatenate([stream, np.zeros(-stream.size % 32, dtype=np.uint8)])
    return np.packbits(stream.reshape(-1, 32), axis=1, bitorder="little").view("<u4").ravel().astype(np.uint32)


def _doubles(values) -> str:
    return ", ".join(_c_double(float(v)) for v in np.asarray(values, dtype=float).ravel())


def _c_double(v: float) -> str:
    if not math.isfinite(v):
        raise SpecificationError(f"cannot write the non-finite number {v!r} into C")
    return float.hex(v)


def _ints(values, suffix: str = "") -> str:
    return ", ".join(f"{int(v)}{suffix}" for v in np.asarray(values).ravel())


_HEADER = """/* Generated by symcontrol: a controller refined from a symbolic model. Self-contained C99. */
#ifndef {P}_CONTROLLER_H
#define {P}_CONTROLLER_H

#define {P}_STATE_DIM {n}
#define {P}_INPUT_DIM {m}

#define {P}_OK 0       /* u holds the input to apply for the next tau */
#define {P}_OUTSIDE 1  /* x is in no winning cell: no guarantee, u untouched */
#define {P}_TARGET 2   /* x is in a target cell of a reach specification: met, u untouched */
#define {P}_INVALID 3  /* x is not finite, or a periodic coordinate more than 2^40 cells from its turn */

/* The input for the measured state x (length {P}_STATE_DIM) into u (length {P}_INPUT_DIM). */
int {p}_control(const double *x, double *u);

/* The abstract state (flat cell index, C order) the controller uses at x, or -1; *status as above. */
long long {p}_cell(const double *x, int *status);

#endif
"""

_SOURCE = r"""/* Generated by symcontrol. Compile with IEEE doubles and without -ffast-math: cc -std=c99 -O2 -c ... -lm */
#include <math.h>
#include <stdint.h>
#include "{p}_controller.h"

#define N {n}
#define M {M}
#define NB {n_blocks}

static const double ETA[N] = {{{eta}}};
static const long long K0[N] = {{{k0}}};
static const long long SHAPE[N] = {{{shape}}};
static const long long STRIDE[N] = {{{strides}}};
static const int PERIODIC[N] = {{{periodic}}};
static const double TURN_HI[N] = {{{period_hi}}};   /* a periodic turn is [TURN_LO, TURN_HI): P = HI - LO */
static const double TURN_LO[N] = {{{period_lo}}};
static const double LOWER_FACE[N] = {{{first_lattice}}};
static const double INPUTS[M * {m}] = {{{inputs}}};
static const uint64_t MASK[NB] = {{{masks}}};
static const uint32_t RANK[NB] = {{{ranks}}};
static const uint32_t PACKED[{n_packed}] = {{{packed}}};

/* Exact sign of the sum of k doubles: Shewchuk's expansion sum with zero elimination. */
static void two_sum(double a, double b, double *s, double *e) {{
    double x = a + b, bv = x - a, av = x - bv;
    *s = x;
    *e = (a - av) + (b - bv);
}}

static int exact_sign(const double *terms, int k) {{
    double e[64], h[64];
    int n = 0, i, j, m;
    for (i = 0; i < k; i++) {{
        double q = terms[i];
        m = 0;
        for (j = 0; j < n; j++) {{
            double s, err;
            two_sum(q, e[j], &s, &err);
            if (err != 0.0) h[m++] = err;
            q = s;
        }}
        if (q != 0.0) h[m++] = q;
        for (j = 0; j < m; j++) e[j] = h[j];
        n = m;
    }}
    return n == 0 ? 0 : (e[n - 1] > 0.0 ? 1 : -1);
}}

/* sign(c0 + a1*b1 + a2*b2 + a3*b3), each product split exactly by fma. */
static int sign_of(double c0, double a1, double b1, double a2, double b2, double a3, double b3) {{
    double t[7];
    t[0] = c0;
    t[1] = a1 * b1; t[2] = fma(a1, b1, -t[1]);
    t[3] = a2 * b2; t[4] = fma(a2, b2, -t[3]);
    t[5] = a3 * b3; t[6] = fma(a3, b3, -t[5]);
    return exact_sign(t, 7);
}}

/* Whether (k - 1/2) eta <= x - j P <= (k + 1/2) eta exactly, P = HI - LO (j = 0 off a turn). */
static int in_cell(int d, double x, long long k, long long j) {{
    double twice_j = 2.0 * (double)j;
    /* 2x - 2j HI + 2j LO - (2k - 1) eta >= 0 */
    if (sign_of(2.0 * x, -twice_j, TURN_HI[d], twice_j, TURN_LO[d], -(2.0 * (double)k - 1.0), ETA[d]) < 0) return 0;
    /* (2k + 1) eta - 2x + 2j HI - 2j LO >= 0 */
    if (sign_of(-2.0 * x, twice_j, TURN_HI[d], -twice_j, TURN_LO[d], 2.0 * (double)k + 1.0, ETA[d]) < 0) return 0;
    return 1;
}}

/* The grid indices along d whose cells hold x (at most 4, sorted); returns their number. */
static int axis_cells(int d, double x, long long *out) {{
    int count = 0, seen;
    long long i, jj, lo_i, hi_i, j_lo = 0, j_hi = 0, c;
    double turn = TURN_HI[d] - TURN_LO[d];
    if (PERIODIC[d]) {{
        double t = floor((x - LOWER_FACE[d]) / turn);
        /* beyond 2^40 cells from the turn the estimates below lose the cell: refused (INVALID) */
        if (!(fabs(x - TURN_LO[d]) < 1099511627776.0 * ETA[d])) return -1;
        j_lo = (long long)t - 2;
        j_hi = (long long)t + 2;
    }}
    for (jj = j_lo; jj <= j_hi; jj++) {{
        double xs = x - (double)jj * turn;           /* an estimate: the test below is exact */
        double t = xs / ETA[d] - (double)K0[d];
        if (!(fabs(t) < 4.0e15)) continue;
        lo_i = (long long)floor(t - 0.5) - 2;
        hi_i = (long long)ceil(t + 0.5) + 2;
        if (lo_i < 0) lo_i = 0;
        if (hi_i > SHAPE[d] - 1) hi_i = SHAPE[d] - 1;
        for (i = lo_i; i <= hi_i; i++) {{
            if (!in_cell(d, x, K0[d] + i, PERIODIC[d] ? jj : 0)) continue;
            seen = 0;
            for (c = 0; c < count; c++) if (out[c] == i) seen = 1;
            if (!seen && count < 4) out[count++] = i;
        }}
        if (!PERIODIC[d]) break;
    }}
    if (PERIODIC[d] && count == 0) {{                 /* the seam's sliver: both neighbours */
        out[count++] = 0;
        out[count++] = SHAPE[d] - 1;
    }}
    for (i = 1; i < count; i++)                        /* sort */
        for (c = i; c > 0 && out[c - 1] > out[c]; c--) {{ long long s = out[c]; out[c] = out[c - 1]; out[c - 1] = s; }}
    return count;
}}

static int popcount(uint64_t word) {{
    int count = 0;
    while (word) {{ word &= word - 1u; count++; }}
    return count;
}}

static int winning(long long cell, uint64_t *record) {{
    long long block = cell / 64, bit = cell % 64;
    uint64_t word = MASK[block];
    long long rank, position, w, shift;
    uint64_t lo, hi, mid;
    if (!((word >> bit) & 1u)) return 0;
    rank = (long long)RANK[block] + popcount(bit ? (word & ((1ULL << bit) - 1ULL)) : 0ULL);
    position = rank * {bits};
    w = position >> 5;
    shift = position & 31;
    lo = PACKED[w];
    mid = (w + 1 < {n_packed}) ? PACKED[w + 1] : 0u;
    hi = (w + 2 < {n_packed}) ? PACKED[w + 2] : 0u;
    *record = (lo >> shift) | (mid << (32 - shift));
    if (shift > 0) *record |= hi << (64 - shift);
    *record &= ((1ULL << {bits}) - 1ULL);
    return 1;
}}

long long {p}_cell(const double *x, int *status) {{
    long long cells[N][4], index[N], best = -1, flat;
    int counts[N], d, done;
    uint64_t record, best_value = 0, best_code = 0;
    for (d = 0; d < N; d++) {{
        if (!isfinite(x[d])) {{ *status = {P}_INVALID; return -1; }}
        counts[d] = axis_cells(d, x[d], cells[d]);
        if (counts[d] < 0) {{ *status = {P}_INVALID; return -1; }}
        if (counts[d] == 0) {{ *status = {P}_OUTSIDE; return -1; }}
        index[d] = 0;
    }}
    for (done = 0; !done;) {{
        flat = 0;
        for (d = 0; d < N; d++) flat += cells[d][index[d]] * STRIDE[d];
        if (winning(flat, &record)) {{
            uint64_t value = record & {value_mask}ULL;
            if (best < 0 || value < best_value || (value == best_value && flat < best)) {{
                best = flat;
                best_value = value;
                best_code = record >> {value_bits};
            }}
        }}
        for (d = N - 1; d >= 0; d--) {{                /* next combination, last axis fastest */
            if (++index[d] < counts[d]) break;
            index[d] = 0;
        }}
        if (d < 0) done = 1;
    }}
    if (best < 0) {{ *status = {P}_OUTSIDE; return -1; }}
    *status = best_code == M ? {P}_TARGET : {P}_OK;
    return best;
}}

int {p}_control(const double *x, double *u) {{
    int status, k;
    long long cell = {p}_cell(x, &status);
    uint64_t record;
    if (status != {P}_OK) return status;
    winning(cell, &record);
    for (k = 0; k < {m}; k++) u[k] = INPUTS[(record >> {value_bits}) * {m} + k];
    return {P}_OK;
}}
"""
