"""Running a program in Python (numbers or the tracer's symbols), and the one interpreter object
that generated kernels call (numba then compiles :func:`symcontrol.kernels.interpreter.run_compiled`)."""

from __future__ import annotations

import math
import operator
import threading
from functools import lru_cache
from typing import Callable

import numpy as np

from symcontrol.kernels.interpreter import (
    AND_JUMP, CONST, DUP, FIRST_BINARY, FIRST_UNARY, JUMP, JUMP_UNLESS, LOAD_U, LOAD_X, NOT, OR_JUMP, OUT, POW_INT,
    STORE, run_compiled,
)
from symcontrol.lang.tracing import Symbol, TraceError

__all__ = ["INTERPRETER", "run_python"]


def _traceable(ufunc: Callable, function: Callable) -> Callable:
    """``function`` on numbers (math's, as in a hand-written ``f``), numpy's ``ufunc`` on the tracer's
    symbols (which record it)."""
    def apply(*arguments):
        if any(isinstance(a, Symbol) for a in arguments):
            return ufunc(*arguments)
        return function(*arguments)
    return apply


def _untraceable(name: str, function: Callable) -> Callable:
    def apply(a):
        if isinstance(a, Symbol):
            raise TraceError(f"{name} of the state cannot be recorded; f is compiled as written")
        return function(a)
    return apply


def _power(a, b):
    result = a ** b
    if isinstance(result, complex):   # Python's float power of a negative base; math.pow's error instead
        raise ValueError("math domain error (a negative number to a fractional power)")
    return result


def _rounding(function: Callable) -> Callable:
    return lambda a: float(function(a)) if math.isfinite(a) else float(a)


_sqrt = _traceable(np.sqrt, math.sqrt)
_UNARY_PYTHON: tuple[Callable, ...] = (
    operator.neg, abs, _traceable(np.sin, math.sin), _traceable(np.cos, math.cos), _traceable(np.tan, math.tan),
    _traceable(np.arcsin, math.asin), _traceable(np.arccos, math.acos), _traceable(np.arctan, math.atan),
    _traceable(np.sinh, math.sinh), _traceable(np.cosh, math.cosh), _traceable(np.tanh, math.tanh),
    _traceable(np.exp, math.exp), _traceable(np.log, math.log), _untraceable("log10", math.log10), _sqrt,
    _untraceable("floor", _rounding(math.floor)), _untraceable("ceil", _rounding(math.ceil)),
)
_BINARY_PYTHON: tuple[Callable, ...] = (
    operator.add, operator.sub, operator.mul, operator.truediv, _power, _traceable(np.arctan2, math.atan2),
    lambda a, b: _sqrt(a * a + b * b), min, max,
    operator.lt, operator.le, operator.gt, operator.ge, operator.eq, operator.ne,
)


def run_python(ops, consts, x, u) -> tuple:
    """The interpreter in Python: numbers or the tracer's symbols on a list as the stack."""
    program = ops.tolist() if isinstance(ops, np.ndarray) else ops
    numbers = consts.tolist() if isinstance(consts, np.ndarray) else consts
    stack: list = []
    registers: list = [None] * program[1][0]
    out: list = [None] * program[0][1]
    pc, end = 2, len(program)
    while pc < end:
        code, arg = program[pc]
        pc += 1
        if code >= FIRST_BINARY:
            right = stack.pop()
            stack[-1] = _BINARY_PYTHON[code - FIRST_BINARY](stack[-1], right)
        elif code >= FIRST_UNARY:
            stack[-1] = _UNARY_PYTHON[code - FIRST_UNARY](stack[-1])
        elif code == LOAD_X:
            stack.append(x[arg])
        elif code == LOAD_U:
            stack.append(u[arg])
        elif code == CONST:
            stack.append(numbers[arg])
        elif code == POW_INT:
            stack[-1] = stack[-1] ** arg
        elif code == OUT:
            out[arg] = stack.pop()
        elif code == JUMP_UNLESS:
            if not stack.pop():
                pc = arg
        elif code == JUMP:
            pc = arg
        elif code == AND_JUMP:   # keep a false left operand as the result, else drop it
            if not stack[-1]:
                pc = arg
            else:
                stack.pop()
        elif code == OR_JUMP:
            if stack[-1]:
                pc = arg
            else:
                stack.pop()
        elif code == NOT:
            stack[-1] = not stack[-1]
        elif code == DUP:
            stack.append(stack[-1])
        elif code == STORE:
            registers[arg] = stack.pop()
        else:   # LOAD
            stack.append(registers[arg])
    return tuple(out)


class _Interpreter:
    """Runs a program: :func:`run_python` when called from Python, :func:`~symcontrol.kernels.interpreter.run_compiled` in numba code.

    The functions this module returns call the one instance, :data:`INTERPRETER`, with their
    program as closure constants, so numba compiles them like any ``f`` (the program's arrays
    become constants of the compiled code). numba asks an object it meets in compiled code for
    its ``_numba_type_``; answering registers the compiled implementation, so numba is imported
    only when something is compiled.
    """

    _lock = threading.Lock()
    _registered = False

    def __call__(self, ops, consts, x, u):
        return run_python(ops, consts, x, u)

    def __repr__(self) -> str:
        # part of the disk-cache key of kernels that call it (symcontrol.kernels.generated.fingerprint)
        return f"<symcontrol.lang.expressions interpreter {_implementation_digest()}>"

    @property
    def _numba_type_(self):
        with self._lock:
            if not _Interpreter._registered:
                # lazy: numba is imported only when compiled code calls the interpreter
                from numba.core.registry import cpu_target
                from numba.extending import overload

                def typing(ops, consts, x, u):
                    return run_compiled

                overload(self)(typing)
                # numba is typing a function that calls us: install the registration now, then numba's
                # lookup of registered globals (which follows this attribute) finds it
                cpu_target.typing_context.refresh()
                _Interpreter._registered = True
        return None


@lru_cache(maxsize=1)
def _implementation_digest() -> str:
    from symcontrol.kernels.generated import fingerprint  # lazy: hashing reads the kernel's source

    return fingerprint(run_compiled)


INTERPRETER = _Interpreter()


def _the_interpreter() -> _Interpreter:
    return INTERPRETER


# Pickled (with a function made here, by cloudpickle for a worker) as the module's one instance.
_Interpreter.__reduce__ = lambda self: (_the_interpreter, ())
