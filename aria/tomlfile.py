"""Reading and atomically writing the human-editable TOML files of actors,
expressions, performances and device profiles, with ``path:line`` errors."""

from __future__ import annotations

import bisect
import os
import re
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from aria.errors import FileError

_LINE_RE = re.compile(r"at line (\d+)")
_HEADER_RE = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")


class TomlDocument:
    """A parsed TOML file that can tell on which line a table or key stands."""

    def __init__(self, path: str | Path, text: str):
        self.path = str(path)
        self.text = text
        try:
            self.data: dict[str, Any] = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            found = _LINE_RE.search(str(exc))
            line = int(found.group(1)) if found else 1
            message = _LINE_RE.sub("", str(exc)).replace("(, column", "(column").strip()
            raise FileError.single(self.path, line, f"TOML syntax: {message}") from None
        self._lines = text.splitlines()
        # Built on first use, so one lookup per entry keeps loading linear.
        self._heads: dict[str, tuple[int, ...]] | None = None
        self._starts: list[int] = []                 # 0-based indexes of every header line
        self._keys: dict[tuple[int, int], dict[str, int]] = {}

    @classmethod
    def load(cls, path: str | Path) -> "TomlDocument":
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise FileError.single(path, 0, f"cannot read: {exc.strerror}") from None
        except UnicodeDecodeError:
            raise FileError.single(path, 1, "not UTF-8 text") from None
        return cls(path, text)

    def _header_index(self) -> dict[str, tuple[int, ...]]:
        if self._heads is None:
            heads: dict[str, list[int]] = {}
            for j, line in enumerate(self._lines):
                if m := _HEADER_RE.match(line):
                    self._starts.append(j)
                    heads.setdefault(m.group(1).strip().strip('"'), []).append(j + 1)
            self._heads = {name: tuple(lines) for name, lines in heads.items()}
        return self._heads

    def headers(self, name: str) -> tuple[int, ...]:
        """Lines (1-based) of every ``[name]`` or ``[[name]]`` header."""
        return self._header_index().get(name, ())

    def line_of(self, key: str, table: str | None = None, occurrence: int = 0) -> int:
        """Best-effort line of ``key`` inside ``table`` (the ``occurrence``-th
        array-of-tables entry), falling back to the table header, then line 1."""
        start, end = 0, len(self._lines)
        if table is not None:
            heads = self.headers(table)
            if occurrence >= len(heads):
                return 1
            start = heads[occurrence]        # the header's 1-based line: its body starts at this index
            following = bisect.bisect_left(self._starts, start)
            end = self._starts[following] if following < len(self._starts) else len(self._lines)
        keys = self._keys.get((start, end))
        if keys is None:
            keys = self._keys[(start, end)] = {}
            for j in range(start, end):
                name, equals, _ = self._lines[j].partition("=")
                if equals:
                    keys.setdefault(_unquoted(name.strip()), j + 1)
        return keys.get(key, start if start else 1)


def _unquoted(key: str) -> str:
    return key[1:-1] if len(key) >= 2 and key[0] == key[-1] == '"' else key


def reject_unknown_keys(table: dict[str, Any], known: set[str] | frozenset[str], what: str) -> None:
    """ValueError naming the first key of ``table`` not in ``known`` (a typo
    in a hand-written file), as ``unknown WHAT field 'KEY'``."""
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise ValueError(f"unknown {what} field {unknown[0]!r}")


def write_atomically(path: str | Path, text: str) -> None:
    """Write through a temporary file in the same folder and rename it into
    place, so a crash never leaves a half-written file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as out:
            out.write(text)
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def dumps(data: dict[str, Any]) -> str:
    return tomli_w.dumps(data)
