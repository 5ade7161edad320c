"""The interpreter of the expression language, as numba compiles it (kernels layer).

Problem files give ``f``, ``L(u)`` and ``g(x)`` as text; :mod:`symcontrol.lang.expressions`
checks the text and compiles it into a short stack program of the instruction set below.
In Python the program runs on numbers or on the tracer's symbols
(:mod:`symcontrol.lang.expressions.run`); inside compiled code it runs here:
:func:`run_compiled` is a plain function that numba compiles where a generated kernel
calls the interpreter (registered through ``overload`` on first use, so numba loads
only then).

A program is an ``int64`` array of ``(opcode, operand)`` rows after two header rows
(stack size and number of outputs; number of registers), and a ``float64`` array of
its constants.
"""

from __future__ import annotations

import math

# the compiled interpreter names these directly: hashing it (for numba's disk cache) then never walks numpy
from numpy import ceil as _np_ceil, empty as _np_empty, floor as _np_floor

__all__ = ["run_compiled"]

# Instruction set: (opcode, operand) rows after two header rows (stack size, outputs; registers).
LOAD_X, LOAD_U, CONST, DUP, STORE, LOAD, OUT, JUMP, JUMP_UNLESS, AND_JUMP, OR_JUMP, NOT, POW_INT = range(13)
(NEG, ABS, SIN, COS, TAN, ASIN, ACOS, ATAN, SINH, COSH, TANH, EXP, LOG, LOG10, SQRT, FLOOR,
 CEIL) = range(32, 49)
ADD, SUB, MUL, DIV, POW, ATAN2, HYPOT, MIN, MAX, LT, LE, GT, GE, EQ, NE = range(64, 79)
#: Opcodes from here on take one operand (unary functions), then two (binary operators and functions).
FIRST_UNARY, FIRST_BINARY = NEG, ADD


def run_compiled(ops, consts, x, u):
    """The interpreter as numba compiles it: floats only, conditions as 1.0 / 0.0, results in an array.

    The operations are those numba compiles for a hand-written ``f`` (its ``math`` functions, its
    integer powers), so a compiled text ``f`` computes what that ``f`` computes. The opcode tests
    are one per line, a table.
    """
    stack = _np_empty(max(ops[0, 0], 1))
    out = _np_empty(ops[0, 1])
    registers = _np_empty(max(ops[1, 0], 1))
    sp = 0
    pc = 2
    end = ops.shape[0]
    while pc < end:
        code = ops[pc, 0]
        arg = ops[pc, 1]
        pc += 1
        if code >= ADD:
            sp -= 1
            a = stack[sp - 1]
            b = stack[sp]
            if code == ADD: r = a + b
            elif code == SUB: r = a - b
            elif code == MUL: r = a * b
            elif code == DIV: r = a / b
            elif code == POW: r = a ** b
            elif code == ATAN2: r = math.atan2(a, b)
            elif code == HYPOT: r = math.sqrt(a * a + b * b)
            elif code == MIN: r = min(a, b)
            elif code == MAX: r = max(a, b)
            elif code == LT: r = 1.0 if a < b else 0.0
            elif code == LE: r = 1.0 if a <= b else 0.0
            elif code == GT: r = 1.0 if a > b else 0.0
            elif code == GE: r = 1.0 if a >= b else 0.0
            elif code == EQ: r = 1.0 if a == b else 0.0
            else: r = 1.0 if a != b else 0.0
            stack[sp - 1] = r
        elif code >= NEG:
            a = stack[sp - 1]
            if code == NEG: r = -a
            elif code == ABS: r = abs(a)
            elif code == SIN: r = math.sin(a)
            elif code == COS: r = math.cos(a)
            elif code == TAN: r = math.tan(a)
            elif code == ASIN: r = math.asin(a)
            elif code == ACOS: r = math.acos(a)
            elif code == ATAN: r = math.atan(a)
            elif code == SINH: r = math.sinh(a)
            elif code == COSH: r = math.cosh(a)
            elif code == TANH: r = math.tanh(a)
            elif code == EXP: r = math.exp(a)
            elif code == LOG: r = math.log(a)
            elif code == LOG10: r = math.log10(a)
            elif code == SQRT: r = math.sqrt(a)
            elif code == FLOOR: r = _np_floor(a)
            else: r = _np_ceil(a)
            stack[sp - 1] = r
        elif code == LOAD_X:
            stack[sp] = x[arg]
            sp += 1
        elif code == LOAD_U:
            stack[sp] = u[arg]
            sp += 1
        elif code == CONST:
            stack[sp] = consts[arg]
            sp += 1
        elif code == POW_INT:
            # numba's power by an integer (squaring and multiplying), as for `x ** 3` in a hand-written f
            stack[sp - 1] = stack[sp - 1] ** arg
        elif code == OUT:
            sp -= 1
            out[arg] = stack[sp]
        elif code == JUMP_UNLESS:
            sp -= 1
            if stack[sp] == 0.0:
                pc = arg
        elif code == JUMP:
            pc = arg
        elif code == AND_JUMP:
            if stack[sp - 1] == 0.0:
                pc = arg
            else:
                sp -= 1
        elif code == OR_JUMP:
            if stack[sp - 1] != 0.0:
                pc = arg
            else:
                sp -= 1
        elif code == NOT:
            stack[sp - 1] = 1.0 if stack[sp - 1] == 0.0 else 0.0
        elif code == DUP:
            stack[sp] = stack[sp - 1]
            sp += 1
        elif code == STORE:
            sp -= 1
            registers[arg] = stack[sp]
        else:
            stack[sp] = registers[arg]
            sp += 1
    return out
