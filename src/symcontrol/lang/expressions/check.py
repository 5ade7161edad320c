"""Checking a syntax tree against the language: one walk that refuses what is outside it."""

from __future__ import annotations

import ast
import math
from typing import Mapping

from symcontrol.core.errors import SpecificationError
from symcontrol.lang.expressions.compile import compile_trees
from symcontrol.lang.expressions.language import (
    CONSTANTS, FUNCTIONS, MAX_DEPTH, MAX_EXPONENT, _BINARY_OPERATORS, _CALLS, _COMPARISONS, _REFUSED_NODES,
    _REFUSED_OPERATORS, integer_exponent,
)
from symcontrol.lang.expressions.run import INTERPRETER

__all__ = ["Checker", "check_depth"]


def check_depth(tree: ast.AST, source) -> None:
    """Refuse nesting past MAX_DEPTH before any recursive walk (never a RecursionError)."""
    pending = [(tree, 1)]
    while pending:
        node, depth = pending.pop()
        if depth > MAX_DEPTH:
            raise source.error(f"the expression is nested more than {MAX_DEPTH} levels deep", node)
        pending.extend((child, depth + 1) for child in ast.iter_child_nodes(node))


class Checker:
    """Walks the tree once, refusing what is outside the language; records the names used."""

    def __init__(self, source, declared: Mapping[str, str]) -> None:
        self.source = source
        self.declared = declared
        self.first_use: dict[str, tuple[int, int]] = {}

    def error(self, message: str, node: ast.AST) -> SpecificationError:
        return self.source.error(message, node)

    def refuse(self, node: ast.AST) -> SpecificationError:
        if isinstance(node, ast.Attribute):
            end = self.source.position(node.end_lineno, node.end_col_offset - len(node.attr.encode("utf-8")))
            spelling = {"arctan": "atan", "arcsin": "asin", "arccos": "acos", "arctan2": "atan2", "power": "a ** b",
                        "absolute": "abs", "fabs": "abs"}.get(node.attr, node.attr)
            base = node.value.id if isinstance(node.value, ast.Name) else "a module"
            if spelling in _CALLS or spelling in CONSTANTS or spelling == "a ** b":
                shown = spelling if spelling in CONSTANTS or spelling == "a ** b" else f"{spelling}(...)"
                return self.source.error(f"attribute access ({base}.{node.attr}) is not allowed: write {shown}, "
                                         "without a module (the functions and constants are built in)", end)
            return self.source.error(f"attribute access (.{node.attr}) is not allowed (functions are called by "
                                     "their bare names, e.g. sqrt(x))", end)
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or node.value is None or node.value is Ellipsis:
                return self.error(f"{node.value!r} is not a number (conditions are comparisons such as x > 0)", node)
            if isinstance(node.value, (str, bytes)):
                return self.error("strings are not allowed", node)
            return self.error(f"{type(node.value).__name__} numbers are not allowed", node)
        return self.error(_REFUSED_NODES.get(type(node), f"{type(node).__name__} expressions are not allowed"),
                          node)

    def number(self, node: ast.expr) -> None:
        """``node`` must be a number-valued expression."""
        if isinstance(node, ast.Constant):
            self.literal(node)
        elif isinstance(node, ast.Name):
            self.name(node)
        elif isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.Not):
                raise self.error("`not` makes a condition; use it as the condition of `a if condition else b`",
                                 node)
            if not isinstance(node.op, (ast.UAdd, ast.USub)):
                raise self.error(_REFUSED_OPERATORS[type(node.op)], node)
            self.number(node.operand)
        elif isinstance(node, ast.BinOp):
            self.binary(node)
        elif isinstance(node, ast.Call):
            self.call(node)
        elif isinstance(node, ast.IfExp):
            self.condition(node.test)
            self.number(node.body)
            self.number(node.orelse)
        elif isinstance(node, (ast.Compare, ast.BoolOp)):
            raise self.error("a comparison (or and / or) makes a condition; use it as the condition of "
                             "`a if condition else b`", node)
        else:
            raise self.refuse(node)

    def condition(self, node: ast.expr) -> None:
        """``node`` must be a condition: a comparison, or and / or / not of conditions."""
        if isinstance(node, ast.Compare):
            for op, right in zip(node.ops, node.comparators):
                if type(op) not in _COMPARISONS:
                    raise self.error(_REFUSED_OPERATORS[type(op)], right)
            self.number(node.left)
            for right in node.comparators:
                self.number(right)
        elif isinstance(node, ast.BoolOp):
            for value in node.values:
                self.condition(value)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            self.condition(node.operand)
        else:
            raise self.error("a condition must be a comparison such as x > 0 (or and / or / not of comparisons)",
                             node)

    def literal(self, node: ast.Constant) -> None:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.refuse(node)
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            raise self.error("the number is too large (beyond the largest float)", node)

    def name(self, node: ast.Name) -> None:
        name = node.id
        if name.startswith("__"):
            raise self.error(f"names starting with '__' ({name}) are not allowed", node)
        if name in _CALLS:
            raise self.error(f"{name} is a function: call it, as {name}(...)", node)
        if name in CONSTANTS:
            return
        if name not in self.declared:
            raise self.error(f"undefined name {name!r} ({self.declared_names()})", node)
        self.first_use.setdefault(name, self.source.position(node.lineno, node.col_offset))

    def declared_names(self) -> str:
        groups: dict[str, list[str]] = {}
        for name, kind in self.declared.items():
            groups.setdefault(kind, []).append(name)
        listed = "; ".join(f"{kind} {', '.join(names)}" for kind, names in groups.items())
        return f"declared: {listed}; constants pi, e" if listed else "nothing is declared; constants pi, e"

    def binary(self, node: ast.BinOp) -> None:
        if type(node.op) not in _BINARY_OPERATORS:
            raise self.error(_REFUSED_OPERATORS[type(node.op)], self.operator_position(node))
        self.number(node.left)
        self.number(node.right)
        if isinstance(node.op, ast.Pow) and not self.uses_names(node.right):
            self.constant_exponent(node.right)

    def operator_position(self, node: ast.BinOp) -> tuple[int, int]:
        """Where the operator of ``node`` is: the first character after the left operand that is not
        a blank or a closing parenthesis."""
        line, offset = node.left.end_lineno, node.left.end_col_offset
        text = self.source.lines[line - 1].encode("utf-8")
        while offset < len(text) and text[offset: offset + 1] in (b" ", b")", b"\t"):
            offset += 1
        return self.source.position(line, offset)

    def uses_names(self, node: ast.expr) -> bool:
        return any(isinstance(n, ast.Name) and n.id not in CONSTANTS for n in ast.walk(node))

    def constant_exponent(self, node: ast.expr) -> None:
        """A constant exponent must be at most MAX_EXPONENT in size (its own exponents are already checked,
        so evaluating it is cheap)."""
        exponent = integer_exponent(node)
        shown = ast.unparse(node)
        if exponent is None:
            try:
                program = compile_trees([node], {})
                exponent = INTERPRETER(program.ops, program.consts, (), ())[0]
            except (ArithmeticError, ValueError) as error:
                raise self.error(f"the exponent cannot be evaluated ({type(error).__name__}: {error})", node) from None
        if not abs(exponent) <= MAX_EXPONENT:
            if shown != repr(exponent):
                shown += f" = {exponent:.6g}"
            raise self.error(f"the exponent {shown} is too large (a constant exponent "
                             f"must be at most {MAX_EXPONENT} in absolute value)", node)

    def call(self, node: ast.Call) -> None:
        func = node.func
        if not isinstance(func, ast.Name):
            if isinstance(func, ast.Attribute) or type(func) in _REFUSED_NODES:
                raise self.refuse(func)
            raise self.error("only the functions of the language can be called, by their name", node)
        name = func.id
        if name not in _CALLS:
            if name.startswith("__"):
                self.name(func)   # refused there
            if name in self.declared:
                raise self.error(f"{name} is a {self.declared[name]}, not a function", node)
            if name in CONSTANTS:
                raise self.error(f"{name} is a constant, not a function", node)
            raise self.error(f"{name} is not a function of the language (the functions are "
                             f"{', '.join(FUNCTIONS)})", node)
        for argument in node.args:
            if isinstance(argument, ast.Starred):
                raise self.error(f"starred arguments (*args) are not allowed in {name}(...)", argument)
        if node.keywords:
            keyword_node = node.keywords[0]
            shown = f"{keyword_node.arg}=..." if keyword_node.arg else "**kwargs"
            raise self.error(f"keyword arguments ({shown}) are not allowed in {name}(...)", keyword_node)
        _, low, high = _CALLS[name]
        count = len(node.args)
        if count < low or (high is not None and count > high):
            wanted = f"at least {low}" if high is None else str(low)
            raise self.error(f"{name} takes {wanted} argument{'s' if low > 1 else ''}, got {count}", node)
        for argument in node.args:
            self.number(argument)
