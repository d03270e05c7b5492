"""The sound systems of this machine: which audio drivers are worth trying
(probing the others only prints errors), and a way to keep a C library's
failed attempts off the terminal."""

from __future__ import annotations

import contextlib
import glob
import os


def audio_drivers() -> list[str]:
    """Audio drivers worth trying here (probing the others only prints errors)."""
    found = []
    runtime = os.environ.get("XDG_RUNTIME_DIR", "")
    if os.environ.get("PULSE_SERVER") or (runtime and os.path.exists(os.path.join(runtime, "pulse"))):
        found.append("pulseaudio")
    if runtime and glob.glob(os.path.join(runtime, "pipewire-*")):
        found.append("pipewire")
    if glob.glob("/dev/snd/pcm*"):
        found.append("alsa")
    return found


@contextlib.contextmanager
def quiet_stderr():
    """The C library prints its failed attempts on fd 2: hide them."""
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
