"""Reading an expression: the text parsed by :mod:`ast` and checked, never evaluated by Python."""

from __future__ import annotations

import ast
import keyword
import unicodedata
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Mapping, Sequence

from symcontrol.core.errors import SpecificationError
from symcontrol.kernels.interpreter import LOAD_X
from symcontrol.lang.expressions.check import Checker, check_depth
from symcontrol.lang.expressions.compile import Program, compile_trees
from symcontrol.lang.expressions.language import CONSTANTS, MAX_DEPTH, MAX_LENGTH, _CALLS
from symcontrol.lang.expressions.run import INTERPRETER

__all__ = ["Expression", "parse_expression"]


class _Source:
    """The text of one expression, for positions (1-based, in characters) and error messages."""

    def __init__(self, text: str, what: str) -> None:
        self.text = text
        self.what = what
        self.parsed = text.lstrip()   # ast.parse refuses leading blanks (an "unexpected indent")
        prefix = text[: len(text) - len(self.parsed)]
        self.line_shift = prefix.count("\n")
        self.column_shift = len(prefix) - (prefix.rfind("\n") + 1)
        self.lines = self.parsed.split("\n")

    def position(self, line: int, byte_offset: int) -> tuple[int, int]:
        """The (line, column) of the original text at ``ast``'s line and UTF-8 byte offset."""
        line = min(max(line, 1), len(self.lines))
        column = len(self.lines[line - 1].encode("utf-8")[:byte_offset].decode("utf-8", "replace")) + 1
        return line + self.line_shift, column + (self.column_shift if line == 1 else 0)

    def error(self, message: str, where: tuple[int, int] | ast.AST | None) -> SpecificationError:
        if isinstance(where, ast.AST):
            where = self.position(getattr(where, "lineno", 1), getattr(where, "col_offset", 0))
        if where is None:
            return SpecificationError(f"{self.what}: {message}")
        line, column = where
        all_lines = self.text.split("\n")
        shown = all_lines[min(line, len(all_lines)) - 1]
        place = f"column {column}" if len(all_lines) == 1 else f"line {line}, column {column}"
        if len(shown) > 80:   # an excerpt around the column
            begin = max(0, column - 40)
            shown = ("..." if begin else "") + shown[begin: begin + 80] + ("..." if begin + 80 < len(shown) else "")
        return SpecificationError(f"{self.what}: {message}, at {place} of {shown!r}")


@dataclass(frozen=True, eq=False)
class Expression:
    """A checked expression of a problem file.

    Made by :func:`parse_expression`; :func:`dynamics_function`, :func:`scalar_function`
    and :func:`matrix_function` turn expressions into the functions symcontrol takes.

    Attributes
    ----------
    text
        The text as written.
    what
        Where it comes from, for messages (``"problem.toml: [dynamics] f[2]"``).
    names
        The declared names and their kinds (``"state"``, ``"input"``, ...).
    variables
        The declared names the text uses, in order of first use.

    Examples
    --------
    >>> expression = parse_expression("a * x if x > 0 else 0", names={"x": "state", "a": "parameter"},
    ...                               what="g")
    >>> expression.variables          # the condition is evaluated first
    ('x', 'a')
    >>> expression.evaluate({"x": 2.0, "a": 1.5}), expression.evaluate({"x": -2.0, "a": 1.5})
    (3.0, 0.0)
    """

    text: str
    what: str
    names: Mapping[str, str]
    variables: tuple[str, ...]
    _tree: ast.expr = field(repr=False)
    _source: _Source = field(repr=False)
    _first_use: Mapping[str, tuple[int, int]] = field(repr=False)

    def evaluate(self, values: Mapping[str, float]) -> float:
        """The value for the given values of its :attr:`variables` (floats, or the tracer's symbols).

        Raises
        ------
        SpecificationError
            When a variable has no value.
        """
        missing = [name for name in self.variables if name not in values]
        if missing:
            raise SpecificationError(f"{self.what}: no value for {', '.join(missing)}")
        program = self._program
        return INTERPRETER(program.ops, program.consts, [values[name] for name in self.variables], ())[0]

    @cached_property
    def _program(self) -> Program:
        return compile_trees([self._tree], {name: (LOAD_X, i) for i, name in enumerate(self.variables)})

    def refuse_kinds(self, kinds: Sequence[str], why: str) -> None:
        """Raise :class:`SpecificationError` at the first use of a name of one of ``kinds``."""
        for name in self.variables:
            if self.names[name] in kinds:
                raise self._source.error(f"{self.names[name]} {name!r} cannot appear here: {why}",
                                         self._first_use[name])


def parse_expression(text: str, *, names: Mapping[str, str] | Sequence[str], what: str) -> Expression:
    """Read one expression of the language of this module (see the module docstring).

    Parameters
    ----------
    text
        The expression, e.g. ``"v * cos(theta)"``.
    names
        The names it may use: a mapping from each name to its kind (``"state"``,
        ``"input"``, ``"parameter"``; kinds appear in messages), or a sequence of names.
        Each must be a Python identifier in NFKC normal form, not a keyword, not
        starting with ``__`` and not the name of a function or constant of the language.
    what
        Where the text comes from, e.g. ``"problem.toml: [dynamics] f[2]"``; every
        message starts with it.

    Returns
    -------
    Expression

    Raises
    ------
    SpecificationError
        For a malformed declaration, a syntax error, or any construct outside the
        language; the message names ``what``, the construct and its line and column.

    Examples
    --------
    >>> parse_expression("x ** 2 - 1", names=["x"], what="g").evaluate({"x": 3.0})
    8.0
    >>> parse_expression("x[0] + 1", names=["x"], what="g")
    Traceback (most recent call last):
    ...
    symcontrol.SpecificationError: g: indexing (a[...]) is not allowed: refer to a state or input by its name, at column 1 of 'x[0] + 1'
    """
    what = str(what)
    declared = _declared(names, what)
    if not isinstance(text, str):
        raise SpecificationError(f"{what}: an expression must be a string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise SpecificationError(f"{what}: the expression is {len(text)} characters long; at most {MAX_LENGTH} "
                                 "are accepted")
    source = _Source(text, what)
    if not source.parsed:
        raise source.error("the expression is empty", None)
    try:
        with warnings.catch_warnings():   # `1(2)` and the like: refused below, no warning on the way
            warnings.simplefilter("ignore")
            tree = ast.parse(source.parsed, mode="eval").body
    except SyntaxError as error:
        line = error.lineno or 1
        column = max(error.offset or 1, 1) + (source.column_shift if line == 1 else 0)
        message = "invalid syntax" if error.msg == "invalid syntax" else f"invalid syntax ({error.msg})"
        raise source.error(message, (line + source.line_shift, column)) from None
    except (MemoryError, RecursionError):
        # the parser's own limits (no position comes with them); far beyond MAX_DEPTH in any case
        raise source.error(f"the expression is nested too deeply to be parsed (at most {MAX_DEPTH} levels are "
                           "accepted)", None) from None
    except (ValueError, OverflowError) as error:   # e.g. characters that are not valid UTF-8
        raise source.error(f"the text cannot be parsed ({error})", None) from None
    check_depth(tree, source)
    checker = Checker(source, declared)
    checker.number(tree)
    return Expression(text, what, MappingProxyType(dict(declared)), tuple(checker.first_use), tree, source,
                      MappingProxyType(dict(checker.first_use)))


# ----------------------------------------------------------------------------------------- declarations


def _declared(names, what: str) -> dict[str, str]:
    if isinstance(names, Mapping):
        pairs = list(names.items())
    elif isinstance(names, (str, bytes)) or not isinstance(names, Sequence):
        raise SpecificationError(f"{what}: names must be a mapping from name to kind or a list of names, "
                                 f"got {names!r:.80}")
    else:
        pairs = [(name, "variable") for name in names]
    declared: dict[str, str] = {}
    for name, kind in pairs:
        _check_name(name, kind, what)
        if name in declared:
            raise SpecificationError(f"{what}: the name {name!r} is declared twice ({declared[name]} and {kind})")
        declared[name] = str(kind)
    return declared


def _check_name(name, kind, what: str) -> None:
    if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
        raise SpecificationError(f"{what}: {kind} name {name!r} is not a name (a Python identifier that is not a "
                                 "keyword, like x1 or theta)")
    if unicodedata.normalize("NFKC", name) != name:
        raise SpecificationError(f"{what}: {kind} name {name!r} is not in Unicode normal form NFKC; write it as "
                                 f"{unicodedata.normalize('NFKC', name)!r}")
    if name.startswith("__"):
        raise SpecificationError(f"{what}: {kind} name {name!r} starts with '__', which is not allowed")
    if name in _CALLS or name in CONSTANTS:
        role = "function" if name in _CALLS else "constant"
        raise SpecificationError(f"{what}: {kind} name {name!r} is the name of the {role} {name} of the "
                                 "expression language; choose another name")
