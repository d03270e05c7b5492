"""The conductor of one performance: every tempo-related device event in,
beats out, one musical clock steered.

:class:`Conductor` takes :class:`~aria.intelligence.devices.events.Event`
objects in time order (live from adapters or replayed from a log, with the
events' own times as the clock, so a replay gives the same beats) and routes
them: baton samples to the ictus detector, taps, OSC beats and tempo, MIDI
clock through :class:`MidiClockTracker`, transport. Other events (actions,
lip shapes …) are passed on to ``forward`` (the dispatcher)."""

from __future__ import annotations

import threading
from collections.abc import Callable

from aria.clock import MusicalClock
from aria.intelligence.conductor.follower import Beat, BeatFollower, FollowerSettings
from aria.intelligence.conductor.midiclock import MidiClockTracker
from aria.intelligence.devices.events import Event

TEMPO_KINDS = frozenset({"sample", "tap", "beat", "tempo", "dynamics", "start", "stop", "continue",
                         "position", "clock"})


class Conductor:
    def __init__(self, settings: FollowerSettings = FollowerSettings(), clock: MusicalClock | None = None,
                 forward: Callable[[Event], object] | None = None,
                 on_beat: Callable[[Beat], object] | None = None,
                 on_transport: Callable[[str, float], object] | None = None):
        self.follower = BeatFollower(settings, clock)
        self.clock = self.follower.clock
        self.midi = MidiClockTracker()
        self.forward = forward
        self.on_beat = on_beat
        self.on_transport = on_transport
        self.origin: float | None = None   # time of the first event (for "seconds from the start")
        self.dynamics: list[tuple[float, float]] = []
        self.errors = 0
        self._lock = threading.Lock()

    @property
    def beats(self) -> list[Beat]:
        return self.follower.beats

    def __call__(self, event: Event) -> None:
        self.handle(event)

    def handle(self, event: Event) -> list[Beat]:
        """Route one event; a malformed one is counted, never raised."""
        with self._lock:
            if self.origin is None:
                self.origin = event.t
            try:
                beats = self._handle(event)
            except (KeyError, TypeError, ValueError, IndexError):
                self.errors += 1
                return []
        for beat in beats:
            if self.on_beat is not None:
                self.on_beat(beat)
        return beats

    def _handle(self, e: Event) -> list[Beat]:
        f = self.follower
        d = e.data
        kind = e.kind
        if kind == "sample":
            return f.sample(e.t, float(d["pos"][1]))
        if kind == "tap":
            b = f.tap(e.t)
            return [b] if b else []
        if kind == "beat":
            bpm = d.get("bpm")
            period = 60.0 / float(bpm) if bpm else None
            idx = d.get("index")
            b = f.external_beat(e.t, e.t, period, index=None if idx is None else int(idx))
            return [b] if b else []
        if kind == "tempo":
            bpm = float(d["bpm"])
            if not 1.0 <= bpm <= 1000.0:
                raise ValueError("tempo out of range")
            f.set_tempo(e.t, bpm)
            return []
        if kind == "dynamics":
            f.set_dynamics(float(d["value"]))
            self.dynamics.append((e.t, f.dynamics))
            return []
        if kind == "start":
            if e.source.startswith("midi"):
                self.midi.start(e.t)
            else:
                f.start(e.t, float(d.get("beat", 0.0)))
            self._transport("start", e.t)
            return []
        if kind == "continue":
            self.midi.resume(e.t)
            self._transport("continue", e.t)
            return []
        if kind == "stop":
            self.midi.stop(e.t)
            f.stop(e.t)
            self._transport("stop", e.t)
            return []
        if kind == "position":
            if "sixteenths" in d:
                self.midi.song_position(int(d["sixteenths"]))
                self.clock.locate(e.t, self.midi.position_beats)
            else:
                self.clock.locate(e.t, float(d["beat"]))
            return []
        if kind == "clock":
            cb = self.midi.clock(e.t)
            if cb is None:
                return []
            b = f.external_beat(cb.time, cb.now, cb.period, index=cb.index)
            return [b] if b else []
        if self.forward is not None:
            self.forward(e)
        return []

    def _transport(self, what: str, t: float) -> None:
        if self.on_transport is not None:
            self.on_transport(what, t)

    def summary(self, from_start: bool = False) -> dict:
        """The ``aria beats --json`` object: beat times on the source's own
        clock (a file's times, a video's frame times), or with
        ``from_start`` in seconds from the first event (live devices, whose
        clock is the machine's)."""
        o = (self.origin or 0.0) if from_start else 0.0
        return {
            "beats": [round(b.time - o, 6) for b in self.beats],
            "tempo": [round(b.bpm, 3) for b in self.beats],
            "dynamics": [round(b.dynamics, 4) for b in self.beats],
        }
