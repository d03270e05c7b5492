"""Live sound for ``aria perform`` without a MIDI port: FluidSynth playing
through its own audio driver (PulseAudio, PipeWire, ALSA), as a mido output
the accompaniment scheduler sends to; without FluidSynth or a soundfont,
the built-in synthesizer through a player program (``pw-cat``, ``pacat``,
``aplay``; or the command in ``$ARIA_AUDIO_PLAYER``, which reads raw mono
float32 at 44.1 kHz). Where there is no audio device either, the
performance goes on silent and says so."""

from __future__ import annotations

import collections
import contextlib
import functools
import glob
import os
import shlex
import threading
import time
from collections.abc import Callable

import mido

from aria.music.fluid import find_soundfont, fluidsynth_missing, load_fluidsynth, select_general_midi, send_message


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
    """A mido output port that is a FluidSynth playing through ``driver``.

    Notes go through FluidSynth's own sequencer, timed by the synthesizer's
    sample clock: the scheduler gives each message its due time
    (:meth:`send_at`) and it sounds ``latency`` after it, to FluidSynth's
    64-sample block, however late the scheduling thread woke. ``driver``
    ``"file"`` writes raw float32 stereo to ``file`` at real-time pace
    instead of playing (a recording of the live output; tests)."""

    def __init__(self, soundfont: str, driver: str, gain: float = 0.5, latency: float = 0.03,
                 file: str | None = None, clock: Callable[[], float] = time.perf_counter, **kw):
        fluidsynth = load_fluidsynth()
        self._fs = fluidsynth.Synth(gain=gain)
        self._fs.setting("audio.driver", driver)
        if file is not None:
            for key, value in (("audio.file.name", file), ("audio.file.type", "raw"), ("audio.file.format", "float")):
                self._fs.setting(key, value)
        self._driver = None
        try:
            # the soundfont before the driver: a driver rendering while it loads
            # has put non-finite samples out (seen with the file driver)
            select_general_midi(self._fs, soundfont)
            with _quiet_stderr():
                self._driver = fluidsynth.new_fluid_audio_driver(self._fs.settings, self._fs.synth)
            if not self._driver:
                raise OSError(f"FluidSynth cannot open the {driver} audio device")
            # the synthesizer's sample clock drives the sequencer: its ticks (ms)
            # are the samples rendered, which advance in bursts of the driver's period
            self._seq = fluidsynth.Sequencer(time_scale=1000, use_system_timer=False)
            self._dest = self._seq.register_fluidsynth(self._fs)
        except BaseException:
            # nothing half-open: the next driver (or the built-in synth) gets the device
            if self._driver:
                fluidsynth.delete_fluid_audio_driver(self._driver)
            self._fs.delete()
            raise
        self._send_control = _control_change()
        self.latency = float(latency)
        self.clock = clock
        self.driver = driver
        self._lock = threading.Lock()
        # (clock ms, offset) readings of the last two seconds, offsets falling from
        # the left: the highest is the first (a sliding-window maximum)
        self._offsets: collections.deque[tuple[float, float]] = collections.deque()
        self._stop = threading.Event()
        self._watch = threading.Thread(target=self._watch_ticks, name="fluidsynth-ticks", daemon=True)
        self._watch.start()
        super().__init__(name=f"fluidsynth ({driver})", **kw)

    def use_clock(self, clock: Callable[[], float]) -> None:
        """The scheduler's clock, on which :meth:`send_at` times are."""
        with self._lock:
            self.clock = clock
            self._offsets.clear()

    def tick_of(self, when: float) -> int:
        """The sequencer tick (ms of samples rendered) that sounds at ``when``
        on this port's clock, less the latency. Ticks jump by a driver
        period at a time, so the line they follow is taken through the
        highest of their offsets from the clock over the last two seconds
        (each just after a burst), not from one reading."""
        offset = self._observe()
        return int(round(when * 1000.0 + offset))

    def send_at(self, msg: mido.Message, when: float) -> None:
        """Sound ``msg`` ``latency`` after ``when`` (on this port's clock)."""
        tick = max(self.tick_of(when) + int(round(self.latency * 1000)), self._seq.get_tick())
        self._schedule(msg, tick)

    def _send(self, msg: mido.Message) -> None:
        # through the sequencer too, so it keeps its place after notes already queued
        self.send_at(msg, self.clock())

    def _observe(self) -> float:
        with self._lock:
            tick = self._seq.get_tick()
            # the clock read after the tick: a pause between the two can only
            # lower this offset, and the highest is kept (reading the clock
            # first, a pause raised it: notes 2-3 ms late, seen here)
            now = self.clock() * 1000.0
            offset = tick - now
            while self._offsets and self._offsets[-1][1] <= offset:
                self._offsets.pop()               # never the highest again while this one is in the window
            self._offsets.append((now, offset))
            while self._offsets[0][0] < now - 2000.0:
                self._offsets.popleft()
            return self._offsets[0][1]

    def _watch_ticks(self) -> None:
        while not self._stop.wait(0.002):
            self._observe()

    def _schedule(self, msg: mido.Message, tick: int) -> None:
        if msg.type == "note_on" and msg.velocity > 0:
            self._seq.note_on(tick, msg.channel, msg.note, msg.velocity, dest=self._dest)
        elif msg.type in ("note_on", "note_off"):
            self._seq.note_off(tick, msg.channel, msg.note, dest=self._dest)
        elif msg.type == "control_change" and self._send_control is not None:
            f = load_fluidsynth()
            event = f.new_fluid_event()
            try:
                f.fluid_event_set_source(event, -1)
                f.fluid_event_set_dest(event, self._dest)
                self._send_control(event, msg.channel, msg.control, msg.value)
                f.fluid_sequencer_send_at(self._seq.sequencer, event, tick, True)
            finally:
                f.delete_fluid_event(event)
        else:
            send_message(self._fs, msg)

    def _close(self) -> None:
        self._stop.set()
        self._watch.join(1)
        try:
            fluidsynth = load_fluidsynth()
            self._seq.delete()
            fluidsynth.delete_fluid_audio_driver(self._driver)
            self._fs.delete()
        except Exception:
            pass


@functools.lru_cache(maxsize=1)
def _control_change():
    """``fluid_event_control_change`` from libfluidsynth (pyfluidsynth binds
    the note events only)."""
    from ctypes import c_int, c_short, c_void_p

    fluidsynth = load_fluidsynth()
    if not hasattr(fluidsynth, "cfunc"):
        return None
    return fluidsynth.cfunc("fluid_event_control_change", None, ("evt", c_void_p, 1), ("channel", c_int, 1),
                            ("control", c_short, 1), ("val", c_short, 1))


def open_live_synth(soundfont: str | None = None) -> tuple[mido.ports.BaseOutput | None, str]:
    """(port, what it is) — or (None, why there is no sound)."""
    why = fluidsynth_missing(soundfont)
    if why is None and not os.environ.get("ARIA_AUDIO_PLAYER", "").strip():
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


def open_builtin_synth(rate: int = 44100, synth=None, variable: str = "ARIA_AUDIO_PLAYER",
                       block: int = 256) -> tuple[mido.ports.BaseOutput | None, str]:
    """The built-in synthesizer playing live through a player program
    (``synth``: another block renderer instead, such as the singing voices,
    with its own ``variable`` naming a player command)."""
    from aria.music.stream import LiveSynthPort, PlayerSink, player_command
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
