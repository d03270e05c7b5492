"""Live sound for ``aria perform`` without a MIDI port: FluidSynth playing
through its own audio driver (PulseAudio, PipeWire, ALSA), as a mido output
the accompaniment scheduler sends to; without FluidSynth or a soundfont,
the built-in synthesizer through a player program (``pw-cat``, ``pacat``,
``aplay``; or the command in ``$ARIA_AUDIO_PLAYER``, which reads raw mono
float32 at 44.1 kHz). Where there is no audio device either, the
performance goes on silent and says so."""

from __future__ import annotations

import contextlib
import glob
import os
import shlex

import mido

from aria.music.fluid import find_soundfont, select_general_midi, send_message


def _drivers() -> list[str]:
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
def _quiet_stderr():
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


class FluidSynthPort(mido.ports.BaseOutput):
    """A mido output port that is a FluidSynth playing through ``driver``."""

    def __init__(self, soundfont: str, driver: str, gain: float = 0.5, **kw):
        import fluidsynth
        self._fs = fluidsynth.Synth(gain=gain)
        self._fs.setting("audio.driver", driver)
        with _quiet_stderr():
            self._driver = fluidsynth.new_fluid_audio_driver(self._fs.settings, self._fs.synth)
        if not self._driver:
            self._fs.delete()
            raise OSError(f"FluidSynth cannot open the {driver} audio device")
        select_general_midi(self._fs, soundfont)
        self.driver = driver
        super().__init__(name=f"fluidsynth ({driver})", **kw)

    def _send(self, msg: mido.Message) -> None:
        send_message(self._fs, msg)

    def _close(self) -> None:
        try:
            import fluidsynth
            fluidsynth.delete_fluid_audio_driver(self._driver)
            self._fs.delete()
        except Exception:
            pass


def open_live_synth(soundfont: str | None = None) -> tuple[mido.ports.BaseOutput | None, str]:
    """(port, what it is) — or (None, why there is no sound)."""
    why = _fluidsynth_missing(soundfont)
    if why is None and not os.environ.get("ARIA_AUDIO_PLAYER"):
        path = find_soundfont(soundfont)
        for driver in _drivers():
            try:
                return FluidSynthPort(path, driver), f"FluidSynth through {driver}"
            except Exception:
                continue
    port, what = open_builtin_synth()
    if port is not None:
        return port, what if why is None else f"{what} ({why})"
    return None, f"silent: {what}" + (f"; {why}" if why else "") + " (use --midi-out PORT; aria render mixes the sound in)"


def _fluidsynth_missing(soundfont: str | None) -> str | None:
    try:
        import fluidsynth  # noqa: F401
    except (ImportError, OSError):
        return "no FluidSynth (install pyfluidsynth and libfluidsynth3)"
    if find_soundfont(soundfont) is None:
        return "no soundfont (set ARIA_SOUNDFONT)"
    return None


def open_builtin_synth(rate: int = 44100) -> tuple[mido.ports.BaseOutput | None, str]:
    """The built-in synthesizer playing live through a player program."""
    from aria.music.stream import LiveSynthPort, PlayerSink, player_command
    custom = os.environ.get("ARIA_AUDIO_PLAYER")
    command = shlex.split(custom) if custom else player_command(rate)
    if not command:
        return None, "no audio device or player program (pw-cat, pacat, aplay) here"
    try:
        sink = PlayerSink(command)
    except OSError as e:
        return None, f"cannot start {command[0]}: {e.strerror or e}"
    return LiveSynthPort(sink, rate=rate), f"built-in synthesizer through {os.path.basename(command[0])}"
