"""Surgical edits of an actor's created-expressions file.

Saving one expression must not re-dump the whole file: artists keep
comments, the order of their entries and their aliases in it. So the text is
edited in place — a table's existing ``channel = weight`` lines get their new
numbers (their trailing comments stay), keys the expression no longer uses
are dropped, new keys are added after the table's last key, and a new
expression is appended at the end. The result is parsed before it is
written; the write is atomic."""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path

from aria.tomlfile import write_atomically

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")
_HEADER = re.compile(r"^\s*\[\s*(?P<name>\"(?:[^\"\\]|\\.)*\"|'[^']*'|[A-Za-z0-9_-]+)\s*\]\s*(#.*)?$")
_ANY_HEADER = re.compile(r"^\s*\[")
_KEY = re.compile(r"^(?P<indent>\s*)(?P<key>\"(?:[^\"\\]|\\.)*\"|'[^']*'|[A-Za-z0-9_-]+)\s*="
                  r"\s*(?P<value>[^#\n]*?)(?P<rest>\s*(#.*)?)$")

NEW_FILE_HEADER = "# Created expressions: name = { basic channel = weight }\n"


def toml_key(name: str) -> str:
    if _BARE.match(name):
        return name
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _unquote(key: str) -> str:
    if key.startswith('"'):
        return tomllib.loads(f"k = {key}")["k"]
    if key.startswith("'"):
        return key[1:-1]
    return key


def format_weight(value: float) -> str:
    if not math.isfinite(value):
        raise ValueError("weights must be finite numbers")
    text = repr(float(value))       # shortest text that reads back as the same float
    return text


def set_expression(text: str, name: str, weights: Mapping[str, float]) -> str:
    """``text`` with expression ``name`` set to ``weights`` (zero weights dropped).

    A top-level alias of the same name is removed (the name now has its own
    weights)."""
    weights = {c: float(w) for c, w in weights.items() if w != 0}
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"

    # an alias line with that name, before the first table
    first_table = next((i for i, line in enumerate(lines) if _ANY_HEADER.match(line)), len(lines))
    for i in range(first_table):
        m = _KEY.match(lines[i].rstrip("\n"))
        if m and _unquote(m.group("key")) == name:
            del lines[i]
            first_table -= 1
            break

    start = next((i for i, line in enumerate(lines)
                  if (m := _HEADER.match(line.rstrip("\n"))) and _unquote(m.group("name")) == name), None)
    if start is None:
        if lines and lines[-1].strip():
            lines.append("\n")
        lines.append(f"[{toml_key(name)}]\n")
        lines.extend(f"{toml_key(c)} = {format_weight(w)}\n" for c, w in weights.items())
        return "".join(lines)

    end = next((j for j in range(start + 1, len(lines)) if _ANY_HEADER.match(lines[j])), len(lines))
    remaining = dict(weights)
    body: list[str] = []
    last_key = -1
    for line in lines[start + 1:end]:
        m = _KEY.match(line.rstrip("\n"))
        if m is None:
            body.append(line)         # comments and blank lines stay where they are
            continue
        key = _unquote(m.group("key"))
        if key not in remaining:
            continue                  # the expression no longer uses this channel
        body.append(f"{m.group('indent')}{m.group('key')} = {format_weight(remaining.pop(key))}{m.group('rest')}\n")
        last_key = len(body) - 1
    added = [f"{toml_key(c)} = {format_weight(w)}\n" for c, w in remaining.items()]
    body[last_key + 1:last_key + 1] = added
    return "".join(lines[:start + 1] + body + lines[end:])


def save_expression(path: str | Path, name: str, weights: Mapping[str, float]) -> str:
    """Write expression ``name`` into the file at ``path`` (created when
    missing), atomically; returns the new text. Raises ValueError when the
    edited text would not read back as intended (nothing is written then)."""
    path = Path(path)
    text = path.read_text(encoding="utf-8") if path.exists() else NEW_FILE_HEADER
    new = set_expression(text, name, weights)
    try:
        data = tomllib.loads(new)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: the edited file would not be valid TOML ({exc}); nothing written") from None
    expected = {c: float(w) for c, w in weights.items() if w != 0}
    if data.get(name) != expected:
        raise ValueError(f"{path}: the edited file would not read back {name!r}; nothing written")
    write_atomically(path, new)
    return new
