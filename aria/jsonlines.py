"""Append-only JSON-lines files (device logs, IFP session logs): a header
object first, then one line per record, written from any thread and flushed
line by line so a crash loses at most the line being written."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import IO, Any


class JsonLinesWriter:
    def __init__(self, path: str | Path, header: dict[str, Any]):
        self.path = Path(path)
        self._lock = threading.Lock()
        self._out: IO[str] = open(self.path, "w", encoding="utf-8")
        self._out.write(json.dumps(header) + "\n")
        self._out.flush()
        self.count = 0

    def write_line(self, line: str) -> None:
        """Append one already-encoded JSON line; ignored once closed."""
        with self._lock:
            if self._out.closed:
                return
            self._out.write(line + "\n")
            self._out.flush()
            self.count += 1

    def close(self) -> None:
        with self._lock:
            self._out.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
