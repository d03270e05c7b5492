"""A throw-away X server for window tests (Xvfb: GLX on llvmpipe), shared by
the stage, console and end-to-end tests."""

from __future__ import annotations

import shutil
import subprocess
import time
from pathlib import Path


def start_xvfb(screen: str = "1280x800x24", first: int = 91) -> tuple[subprocess.Popen, str] | None:
    """An Xvfb server on a free display number: (process, ":N"), or None when
    the binary is missing. Raises RuntimeError if it does not come up."""
    if shutil.which("Xvfb") is None:
        return None
    number = next(n for n in range(first, first + 200)
                  if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists())
    proc = subprocess.Popen(["Xvfb", f":{number}", "-screen", "0", screen, "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 10
    while not Path(f"/tmp/.X11-unix/X{number}").exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError("Xvfb did not start")
        time.sleep(0.05)
    return proc, f":{number}"


def stop_xvfb(proc: subprocess.Popen) -> None:
    proc.terminate()
    proc.wait(5)
