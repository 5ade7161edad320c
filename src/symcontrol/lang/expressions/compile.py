"""Checked syntax trees to one stack program of the interpreter's instruction set."""

from __future__ import annotations

import ast
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from symcontrol.kernels.interpreter import (
    AND_JUMP, CONST, DUP, JUMP, JUMP_UNLESS, LOAD, NEG, NOT, OR_JUMP, OUT, POW_INT, STORE,
)
from symcontrol.lang.expressions.language import (
    CONSTANTS, _BINARY_OPERATORS, _CALLS, _COMPARISONS, integer_exponent,
)

__all__ = ["Program", "compile_trees"]


@dataclass(frozen=True)
class Program:
    """A stack program: ``ops`` rows ``(opcode, operand)`` after the header, ``consts`` its numbers."""

    ops: np.ndarray
    consts: np.ndarray


class _Emitter:
    """Turns checked trees into one stack program (postfix, in Python's evaluation order)."""

    def __init__(self, binding: Mapping[str, tuple[int, int] | float]) -> None:
        self.binding = binding
        self.ops: list[list[int]] = [[0, 0], [0, 0]]   # header: stack size, outputs; registers
        self.consts: list[float] = []
        self.const_index: dict[str, int] = {}
        self.depth = 0
        self.registers = 0

    def emit(self, code: int, arg: int = 0, push: int = 0) -> int:
        self.ops.append([code, arg])
        self.depth += push
        self.ops[0][0] = max(self.ops[0][0], self.depth)
        return len(self.ops) - 1

    def constant(self, value: float) -> None:
        key = float(value).hex()   # -0.0 and 0.0 are two numbers
        if key not in self.const_index:
            self.const_index[key] = len(self.consts)
            self.consts.append(float(value))
        self.emit(CONST, self.const_index[key], 1)

    def patch(self, at: int) -> None:
        self.ops[at][1] = len(self.ops)

    def output(self, node: ast.expr, index: int) -> None:
        self.number(node)
        self.emit(OUT, index, -1)
        self.ops[0][1] = max(self.ops[0][1], index + 1)

    def number(self, node: ast.expr) -> None:
        if isinstance(node, ast.Constant):
            self.constant(node.value)
        elif isinstance(node, ast.Name):
            bound = CONSTANTS[node.id] if node.id in CONSTANTS else self.binding[node.id]
            if isinstance(bound, tuple):
                self.emit(bound[0], bound[1], 1)
            else:
                self.constant(bound)
        elif isinstance(node, ast.UnaryOp):
            self.number(node.operand)
            if isinstance(node.op, ast.USub):
                self.emit(NEG)
        elif isinstance(node, ast.BinOp):
            self.number(node.left)
            exponent = integer_exponent(node.right) if isinstance(node.op, ast.Pow) else None
            if exponent is not None:
                self.emit(POW_INT, exponent)
            else:
                self.number(node.right)
                self.emit(_BINARY_OPERATORS[type(node.op)], 0, -1)
        elif isinstance(node, ast.Call):
            code = _CALLS[node.func.id][0]
            self.number(node.args[0])
            for argument in node.args[1:]:   # min and max of many: from the left, as Python's builtins
                self.number(argument)
                self.emit(code, 0, -1)
            if len(node.args) == 1:
                self.emit(code)
        else:   # ast.IfExp
            self.condition(node.test)
            to_else = self.emit(JUMP_UNLESS, 0, -1)
            self.number(node.body)
            to_end = self.emit(JUMP, 0, -1)   # the other branch pushes the same slot again
            self.patch(to_else)
            self.number(node.orelse)
            self.patch(to_end)

    def condition(self, node: ast.expr) -> None:
        if isinstance(node, ast.Compare):
            self.number(node.left)
            exits = []
            for k, (op, right) in enumerate(zip(node.ops, node.comparators)):
                self.number(right)
                last = k == len(node.ops) - 1
                if not last:   # a < b < c: b is compared twice but evaluated once, and c only when a < b
                    register = self.registers
                    self.registers += 1
                    self.ops[1][0] = self.registers
                    self.emit(DUP, 0, 1)
                    self.emit(STORE, register, -1)
                self.emit(_COMPARISONS[type(op)], 0, -1)
                if not last:
                    exits.append(self.emit(AND_JUMP, 0, -1))
                    self.emit(LOAD, register, 1)
            for at in exits:
                self.patch(at)
        elif isinstance(node, ast.BoolOp):
            jump = AND_JUMP if isinstance(node.op, ast.And) else OR_JUMP
            exits = []
            for k, value in enumerate(node.values):
                self.condition(value)
                if k < len(node.values) - 1:
                    exits.append(self.emit(jump, 0, -1))
            for at in exits:
                self.patch(at)
        else:   # not
            self.condition(node.operand)
            self.emit(NOT)


def compile_trees(trees: Sequence[ast.expr], binding: Mapping[str, tuple[int, int] | float]) -> Program:
    """One program computing every checked tree, output ``k`` the value of ``trees[k]``; ``binding`` maps
    each name to ``(LOAD_X, i)``, ``(LOAD_U, j)`` or a number."""
    emitter = _Emitter(binding)
    for index, tree in enumerate(trees):
        emitter.output(tree, index)
    consts = emitter.consts or [0.0]   # numba needs an array with a dtype it can index
    return Program(np.array(emitter.ops, dtype=np.int64), np.array(consts, dtype=float))
