"""What C libraries print straight to the process' standard error (ALSA's
``ALSA lib seq_hw.c:…``, JACK's ``Cannot connect to server socket``), held
back while a device system is probed: the probe's own answer says what went
wrong in one line, and the raw lines stay available to whoever wants them."""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def native_stderr_held() -> Iterator[list[str]]:
    """``with native_stderr_held() as lines: probe()``: file descriptor 2 goes
    to a temporary file meanwhile; ``lines`` gets what was written there.
    For short probes on the main thread (other threads' stderr waits too)."""
    lines: list[str] = []
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:           # no descriptor 2 at all: nothing to hold back
        yield lines
        return
    with tempfile.TemporaryFile(mode="w+b") as held:
        os.dup2(held.fileno(), 2)
        try:
            yield lines
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            held.seek(0)
            lines.extend(held.read().decode("utf-8", "replace").splitlines())
