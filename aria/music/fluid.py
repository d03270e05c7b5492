"""FluidSynth through pyfluidsynth, when it is installed (with Debian's
``libfluidsynth3`` and a soundfont such as ``timgm6mb-soundfont``), for
offline rendering; otherwise the built-in synthesizer. The soundfont is the
``soundfont`` argument, else ``$ARIA_SOUNDFONT``, else the first ``.sf2`` in
``/usr/share/sounds/sf2``."""

from __future__ import annotations

import contextlib
import glob
import io
import os
import sys
from collections.abc import Iterable
from types import ModuleType

import mido
import numpy as np

from aria.music import synth

SOUNDFONT_DIRS = ("/usr/share/sounds/sf2", "/usr/share/soundfonts")


def find_soundfont(soundfont: str | None = None) -> str | None:
    if soundfont:
        return soundfont if os.path.isfile(soundfont) else None
    env = os.environ.get("ARIA_SOUNDFONT")
    if env and os.path.isfile(env):
        return env
    for folder in SOUNDFONT_DIRS:
        found = sorted(glob.glob(os.path.join(folder, "*.sf2")))
        if found:
            return found[0]
    return None


def load_fluidsynth() -> ModuleType:
    """The ``fluidsynth`` module (pyfluidsynth). Imported with stdout held
    back: with ``$CI`` set, pyfluidsynth prints where it found the library on
    stdout, which would corrupt ``--json`` output and piped audio. Only the
    first import prints, so later calls leave stdout alone."""
    if "fluidsynth" in sys.modules:
        return sys.modules["fluidsynth"]
    with contextlib.redirect_stdout(io.StringIO()):
        import fluidsynth
    return fluidsynth


def fluidsynth_missing(soundfont: str | None = None) -> str | None:
    """Why FluidSynth cannot play here, or None when it can."""
    try:
        load_fluidsynth()
    except (ImportError, OSError):   # OSError: the module is there, the C library is not
        return "no FluidSynth (install pyfluidsynth and libfluidsynth3)"
    if find_soundfont(soundfont) is None:
        return "no soundfont (set ARIA_SOUNDFONT)"
    return None


def fluidsynth_available(soundfont: str | None = None) -> bool:
    return fluidsynth_missing(soundfont) is None


def render_fluidsynth(timed: Iterable[tuple[float, mido.Message]], soundfont: str | None = None,
                      rate: int = 44100, start: float | None = None, tail: float = 0.8,
                      gain: float = 0.5) -> np.ndarray:
    """(time, message) pairs → mono float32 samples, played by FluidSynth."""
    fluidsynth = load_fluidsynth()
    path = find_soundfont(soundfont)
    if path is None:
        raise FileNotFoundError("no soundfont found (set ARIA_SOUNDFONT)")
    timed = sorted(timed, key=lambda x: x[0])
    if not timed:
        return np.zeros(0, dtype=np.float32)
    fs = fluidsynth.Synth(gain=gain, samplerate=float(rate))
    try:
        select_general_midi(fs, path)
        origin = timed[0][0] if start is None else start
        chunks: list[np.ndarray] = []
        done = 0
        for t, msg in timed:
            frame = max(done, int(round((t - origin) * rate)))
            if frame > done:
                chunks.append(fs.get_samples(frame - done))
                done = frame
            send_message(fs, msg)
        chunks.append(fs.get_samples(int(tail * rate)))
    finally:
        fs.delete()
    stereo = np.concatenate(chunks).astype(np.float32).reshape(-1, 2) / 32768.0
    return stereo.mean(axis=1).astype(np.float32)


def render_best(timed: Iterable[tuple[float, mido.Message]], rate: int = 44100, start: float | None = None,
                soundfont: str | None = None) -> tuple[np.ndarray, str]:
    """FluidSynth when it is there, else the built-in synth: (samples, which)."""
    timed = list(timed)
    if fluidsynth_available(soundfont):
        return render_fluidsynth(timed, soundfont, rate, start), "fluidsynth"
    return synth.render(timed, rate, start), "builtin"


def select_general_midi(fs, soundfont: str) -> None:
    """Load the soundfont and give every channel but the drums (10) piano."""
    sfid = fs.sfload(soundfont)
    for channel in range(16):
        if channel != 9:
            fs.program_select(channel, sfid, 0, 0)


def send_message(fs, msg: mido.Message) -> None:
    """Play one MIDI message on a pyfluidsynth ``Synth`` (other kinds are ignored)."""
    if msg.type == "note_on":
        fs.noteon(msg.channel, msg.note, msg.velocity)
    elif msg.type == "note_off":
        fs.noteoff(msg.channel, msg.note)
    elif msg.type == "control_change":
        fs.cc(msg.channel, msg.control, msg.value)
    elif msg.type == "program_change":
        fs.program_change(msg.channel, msg.program)
