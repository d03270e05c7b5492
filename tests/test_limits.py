"""docs/limits.md and aria/limits.py agree: every constant is in the table
with its value, and every test the table names exists."""

from __future__ import annotations

import re

import aria.limits as limits

from core_fixtures import PROJECT

DOC = (PROJECT / "docs" / "limits.md").read_text(encoding="utf-8")


def shown(value) -> str:
    """A value as the table writes it."""
    if isinstance(value, tuple):
        return " … ".join(shown(v) for v in value)
    if isinstance(value, int) and value >= 1 << 20 and value % (1 << 20) == 0:
        return f"{value >> 20} MiB"
    return str(value) if isinstance(value, int) else f"{value:g}"


def test_every_constant_is_in_the_table_with_its_value():
    rows = {m.group(2): m.group(1).strip() for m in re.finditer(r"^\|[^|]*\|([^|]*)\| `([A-Z_]+)` \|", DOC, re.M)}
    constants = {name: getattr(limits, name) for name in dir(limits) if name.isupper()}
    assert set(rows) == set(constants)
    for name, value in constants.items():
        assert rows[name] == shown(value), (name, rows[name], shown(value))


def test_every_named_test_exists():
    named = re.findall(r"`(tests/[\w/]+\.py)::(\w+)`", DOC)
    assert len(named) >= 25
    for path, test in named:
        source = (PROJECT / path).read_text(encoding="utf-8")
        assert re.search(rf"^def {test}\(", source, re.M), f"{path}::{test}"


def test_in_range():
    assert limits.in_range(1.0, 0, 1) and not limits.in_range(float("nan"), 0, 1)
    assert not limits.in_range(float("inf"), 0, float("inf")) and not limits.in_range(-0.1, 0, 1)
