"""Reading and atomically writing the human-editable TOML files of actors,
expressions, performances and device profiles, with ``path:line`` errors."""

from __future__ import annotations

import bisect
import glob
import os
import stat
import re
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from aria.errors import FileError
from aria.limits import MAX_TEXT_FILE_BYTES, MAX_TOML_DEPTH

_LINE_RE = re.compile(r"at line (\d+)")
_HEADER_RE = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")


class TomlDocument:
    """A parsed TOML file that can tell on which line a table or key stands."""

    def __init__(self, path: str | Path, text: str):
        self.path = str(path)
        self.text = text
        if len(text) > MAX_TEXT_FILE_BYTES:
            raise FileError.single(self.path, 1, f"larger than the {MAX_TEXT_FILE_BYTES >> 20} MiB limit")
        try:
            self.data: dict[str, Any] = tomllib.loads(text)
            deepest = _depth(self.data)
        except RecursionError:
            deepest = MAX_TOML_DEPTH + 1
        except tomllib.TOMLDecodeError as exc:
            found = _LINE_RE.search(str(exc))
            line = int(found.group(1)) if found else 1
            message = _LINE_RE.sub("", str(exc)).replace("(, column", "(column").strip()
            raise FileError.single(self.path, line, f"TOML syntax: {message}") from None
        self._lines = text.splitlines()
        if deepest > MAX_TOML_DEPTH:
            raise FileError.single(self.path, self._too_deep_line(),
                                   f"tables and arrays nested more than {MAX_TOML_DEPTH} deep")
        # Built on first use, so one lookup per entry keeps loading linear.
        self._heads: dict[str, tuple[int, ...]] | None = None
        self._starts: list[int] = []                 # 0-based indexes of every header line
        self._keys: dict[tuple[int, int], dict[str, int]] = {}

    def _too_deep_line(self) -> int:
        """The first line where brackets and braces open past the limit (a guide, strings are not parsed)."""
        depth = 0
        for number, line in enumerate(self._lines, start=1):
            for char in line:
                depth += char in "[{"
                depth -= char in "]}"
                if depth > MAX_TOML_DEPTH:
                    return number
        return 1

    @classmethod
    def load(cls, path: str | Path) -> "TomlDocument":
        try:
            if Path(path).stat().st_size > MAX_TEXT_FILE_BYTES:
                raise FileError.single(path, 1, f"larger than the {MAX_TEXT_FILE_BYTES >> 20} MiB limit")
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


def _depth(value: Any) -> int:
    """How deep tables and arrays nest in parsed TOML (a scalar is 0)."""
    if isinstance(value, dict):
        return 1 + max(map(_depth, value.values()), default=0)
    if isinstance(value, list):
        return 1 + max(map(_depth, value), default=0)
    return 0


def _unquoted(key: str) -> str:
    return key[1:-1] if len(key) >= 2 and key[0] == key[-1] == '"' else key


def reject_unknown_keys(table: dict[str, Any], known: set[str] | frozenset[str], what: str) -> None:
    """ValueError naming the first key of ``table`` not in ``known`` (a typo
    in a hand-written file), as ``unknown WHAT field 'KEY'``."""
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise ValueError(f"unknown {what} field {unknown[0]!r}")


def write_atomically(path: str | Path, text: str, mode: int | None = None) -> None:
    """Write through a temporary file in the same folder, fsync it, rename it
    into place and fsync the folder, so a crash leaves the old file or the new
    one, never half of one. The file keeps its permissions (``mode`` when
    given; a new file gets the umask's); temporary files a killed save left
    behind are removed."""
    path = Path(path)
    if mode is None:
        try:
            mode = stat.S_IMODE(path.stat().st_mode)
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
    prefix = f".{path.name}."
    _remove_stale_temporaries(path.parent, prefix)
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, mode)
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
    folder = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(folder)         # the rename itself survives a power cut
    finally:
        os.close(folder)


def _remove_stale_temporaries(folder: Path, prefix: str, older_than: float = 60.0) -> None:
    """Temporary files of earlier saves killed half-way (a save in progress
    elsewhere is younger than ``older_than`` seconds and is left alone)."""
    now = time.time()
    for leftover in folder.glob(glob.escape(prefix) + "*.tmp"):
        try:
            if now - leftover.stat().st_mtime > older_than:
                leftover.unlink()
        except OSError:
            pass


def dumps(data: dict[str, Any]) -> str:
    return tomli_w.dumps(data)
