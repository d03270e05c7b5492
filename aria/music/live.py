"""Live sound for ``aria perform`` without a MIDI port: FluidSynth playing
through its own audio driver (PulseAudio, PipeWire, ALSA), as a mido output
the accompaniment scheduler sends to; without FluidSynth or a soundfont,
the built-in synthesizer through a player program (``pw-cat``, ``pacat``,
``aplay``; or the command in ``$ARIA_AUDIO_PLAYER``, which reads raw mono
float32 at 44.1 kHz). Where there is no audio device either, the
performance goes on silent and says so."""

from __future__ import annotations

import os
import shlex

import mido

from aria.music.drivers import audio_drivers
from aria.music.fluid import find_soundfont, fluidsynth_missing
from aria.music.fluid_port import FluidSynthPort
from aria.music.stream import LiveSynthPort, PlayerSink, player_command


def open_live_synth(soundfont: str | None = None) -> tuple[mido.ports.BaseOutput | None, str]:
    """(port, what it is) — or (None, why there is no sound)."""
    why = fluidsynth_missing(soundfont)
    if why is None and not os.environ.get("ARIA_AUDIO_PLAYER", "").strip():
        path = find_soundfont(soundfont)
        for driver in audio_drivers():
            try:
                return FluidSynthPort(path, driver), f"FluidSynth through {driver}"
            except Exception:
                continue
    port, what = open_builtin_synth()
    if port is not None:
        return port, what if why is None else f"{what} ({why})"
    return None, f"silent: {what}" + (f"; {why}" if why else "") + " (use --midi-out PORT; aria render mixes the sound in)"


def open_builtin_synth(rate: int = 44100, synth=None, variable: str = "ARIA_AUDIO_PLAYER",
                       block: int = 256) -> tuple[mido.ports.BaseOutput | None, str]:
    """The built-in synthesizer playing live through a player program
    (``synth``: another block renderer instead, such as the singing voices,
    with its own ``variable`` naming a player command)."""
    custom = os.environ.get(variable, "").strip()
    try:
        command = shlex.split(custom) if custom else player_command(rate)
    except ValueError as exc:   # unbalanced quotes in the variable
        return None, f"{variable} is not a command line ({exc})"
    if not command:
        return None, "no audio device or player program (pw-cat, pacat, aplay) here"
    try:
        sink = PlayerSink(command)
    except OSError as e:
        return None, f"cannot start {command[0]}: {e.strerror or e}"
    what = "built-in synthesizer" if synth is None else "voices"
    return LiveSynthPort(sink, rate=rate, block=block, synth=synth), f"{what} through {os.path.basename(command[0])}"
