"""The problem-file schema is the reader's and the docs' one table: they cannot drift apart.

The reader takes its known keys from :mod:`symcontrol.app.problems.schema`, so the checks here are
behavioural: every example of the schema is accepted in the unicycle's file, every key the schema
lists is read (a value of the wrong type is refused at that key, so no listed key is ignored), a key
the schema does not list is refused, the defaults written in the table are what the reader uses,
and ``docs/problem-files.md`` is the schema's text.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from symcontrol.app.problems import reader, schema
from symcontrol.app.problems.problem import Problem
from symcontrol.core.errors import SpecificationError

DOCS = Path(__file__).resolve().parents[1] / "docs" / "problem-files.md"


def base_tables() -> dict[str, dict[str, str]]:
    """The schema's complete example file, section -> key -> TOML value text."""
    tables: dict[str, dict[str, str]] = {}
    current = None
    for line in schema.example_file().splitlines():
        if line.startswith("["):
            current = tables.setdefault(line.strip("[]"), {})
        elif line:
            key, value = line.split(" = ", 1)
            current[key] = value
    return tables


def text_of(tables: dict[str, dict[str, str]]) -> str:
    return "\n".join(f"[{name}]\n" + "".join(f"{k} = {v}\n" for k, v in table.items())
                     for name, table in tables.items())


def with_key(section: schema.Section, key: schema.Key, value: str, kind: str | None = None) -> str:
    """The example file with ``[section] key = value``, in a kind the key belongs to (and with the keys
    that kind requires and the keys it needs beside it)."""
    tables = base_tables()
    table = tables.setdefault(section.name, {})
    if kind is None and key.kinds:
        kind = key.kinds[0]
    if kind is not None:
        table.clear()
        table["kind"] = f'"{kind}"'
        for other in section.keys:
            if other.required and kind in other.kinds:
                table[other.name] = other.example
    for other in key.requires:
        table[other] = section.key(other).example
    for other in key.excludes:
        name, excluded = other.split(".")
        tables[name].pop(excluded)
    table[key.name] = value
    return text_of(tables)


KEYS = [(s, k) for s in schema.SECTIONS for k in s.keys]
IDS = [f"{s.name}.{k.name}" for s, k in KEYS]


def test_docs_are_the_schemas_text():
    generated = schema.markdown()
    assert DOCS.read_text(encoding="utf-8") == generated, (
        "docs/problem-files.md is stale: python -m symcontrol.app.problems > docs/problem-files.md")


def test_the_module_prints_the_docs():
    printed = subprocess.run([sys.executable, "-m", "symcontrol.app.problems"], capture_output=True,
                             text=True, check=True).stdout
    assert printed == schema.markdown()


def test_the_reader_knows_exactly_the_schemas_keys():
    assert reader._SECTIONS == schema.known_keys()
    assert list(reader._SECTIONS) == [s.name for s in schema.SECTIONS]   # the order messages list them in
    assert set(reader._REQUIRED) == {s.name for s in schema.SECTIONS if s.required}
    assert set(reader._GROWTH_KEYS) == set(schema.kinds("growth_bound")) == {"automatic", "metzler"}
    assert reader._GROWTH_KEYS == {"automatic": {"local"}, "metzler": {"L", "w", "radius_substeps"}}
    assert reader._SPEC_KEYS["reach"] == {"target", "safe", "between_instants"}
    assert reader._SPEC_KEYS["ltl"] == {"formula", "safe", "obstacles"}


def test_every_table_entry_is_complete():
    for s in schema.SECTIONS:
        assert s.description and (s.keys or s.entries) and not (s.keys and s.entries)
        for k in s.keys:
            assert k.type and k.default and k.description and k.example, (s.name, k.name)
            tomllib.loads(f"v = {k.example}")     # each example is a TOML value
            if k.name == "kind":
                assert k.choices and k.example.strip('"') in k.choices
            for kind in k.kinds:
                assert kind in schema.kinds(s.name), (s.name, k.name, kind)
        for e in s.entries:
            assert e.form and e.description and tomllib.loads(e.example)


def test_the_complete_example_solves():
    problem = Problem.from_text(schema.example_file(), "unicycle.toml")
    result = problem.synthesize(problem.build())
    assert result.realizable and result.is_winning(problem.x0)


@pytest.mark.parametrize(("section", "key"), KEYS, ids=IDS)
def test_every_example_is_accepted(section, key):
    Problem.from_text(with_key(section, key, key.example), "unicycle.toml")


@pytest.mark.parametrize("section", [s for s in schema.SECTIONS if any(k.name == "kind" for k in s.keys)],
                         ids=lambda s: s.name)
def test_every_kind_reads(section):
    for kind in schema.kinds(section.name):
        Problem.from_text(with_key(section, section.key("kind"), f'"{kind}"', kind=kind), "unicycle.toml")


@pytest.mark.parametrize(("section", "key"), KEYS, ids=IDS)
def test_every_key_is_read(section, key):
    """A table where the key wants a string, a number or a list is refused at that key: the reader
    reads every key the schema lists."""
    with pytest.raises(SpecificationError, match=rf"\[{section.name}\] {key.name}\b"):
        Problem.from_text(with_key(section, key, "{ wrong = 1 }"), "unicycle.toml")


@pytest.mark.parametrize("section", [s for s in schema.SECTIONS if not s.open], ids=lambda s: s.name)
def test_a_key_the_schema_does_not_list_is_refused(section):
    tables = base_tables()
    tables.setdefault(section.name, {})["colour"] = '"red"'
    with pytest.raises(SpecificationError, match=rf"\[{section.name}\] colour: is not a key of \[{section.name}\]"):
        Problem.from_text(text_of(tables), "unicycle.toml")


def plain_fields(problem: Problem) -> dict:
    """The problem's fields that compare as values (not the compiled system and growth bound)."""
    out = {}
    for name, value in vars(problem).items():
        if name in ("system", "growth_bound"):
            continue
        # regions decided cell by cell compare by what they are, not by identity
        out[name] = value.tolist() if isinstance(value, np.ndarray) else repr(value) if name == "regions" else value
    return out


def toml_default(key: schema.Key) -> bool:
    try:
        tomllib.loads(f"v = {key.default}")
    except tomllib.TOMLDecodeError:
        return False
    return True


WRITTEN_DEFAULTS = [(s, k) for s, k in KEYS if not k.required and toml_default(k)]


@pytest.mark.parametrize(("section", "key"), WRITTEN_DEFAULTS,
                         ids=[f"{s.name}.{k.name}" for s, k in WRITTEN_DEFAULTS])
def test_the_written_default_is_the_readers(section, key):
    given = Problem.from_text(with_key(section, key, key.default), "unicycle.toml")
    tables = base_tables()
    if key.requires or key.kinds:   # the same file, without the key
        text = with_key(section, key, key.default)
        text = "\n".join(line for line in text.splitlines() if not line.startswith(f"{key.name} = "))
    else:
        tables.get(section.name, {}).pop(key.name, None)
        text = text_of(tables)
    omitted = Problem.from_text(text, "unicycle.toml")
    assert plain_fields(given) == plain_fields(omitted)
    assert repr(given.growth_bound) == repr(omitted.growth_bound)
