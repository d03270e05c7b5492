"""FluidSynth as a mido output port, playing through an audio driver on its
own sequencer and sample clock (the accompaniment scheduler sends to it as
to any MIDI port); :mod:`aria.music.fluid` finds and loads the library and
the soundfont."""

from __future__ import annotations

import collections
import functools
import threading
import time
from collections.abc import Callable

import mido

from aria.music.drivers import quiet_stderr
from aria.music.fluid import load_fluidsynth, select_general_midi, send_message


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
            with quiet_stderr():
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
