"""The accompaniment scheduler: notes in beats, played through the musical
clock to anything with ``send(mido.Message)`` (a mido output port, the
built-in synthesizer's recorder).

Each note-on and note-off is due when the clock reaches its beat. The
scheduler asks the clock when that is (:meth:`MusicalClock.time_of`), sleeps
until then in short steps (the clock may be re-planned by a beat meanwhile),
and sends when ``beat_at(now)`` has got there — so the music follows every
tempo change the conductor makes. Stop, seek and device loss send all notes
off."""

from __future__ import annotations

import bisect
import math
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import mido

from aria.clock import MusicalClock
from aria.music.notes import Note


@dataclass(frozen=True, order=True)
class Due:
    beat: float
    order: int        # note-offs before note-ons at the same beat (repeated notes)
    kind: str
    pitch: int
    velocity: int
    channel: int


def note_events(notes: Iterable[Note]) -> list[Due]:
    out = []
    for n in notes:
        out.append(Due(n.beat + n.duration, 0, "note_off", n.pitch, 0, n.channel))
        out.append(Due(n.beat, 1, "note_on", n.pitch, n.velocity, n.channel))
    return sorted(out)


class Accompaniment:
    def __init__(self, notes: Iterable[Note], clock: MusicalClock, output, max_sleep: float = 0.002,
                 on_send: Callable[[mido.Message, float, float], object] | None = None, spin: float = 0.0015):
        self.clock = clock
        self.output = output
        self.events = note_events(notes)
        self._beats = [e.beat for e in self.events]
        self.position = 0
        self.max_sleep = max_sleep
        self.spin = spin
        self.on_send = on_send
        self.sounding: set[tuple[int, int]] = set()
        self.sent = 0
        self.priority = "normal priority"
        self._timed = callable(getattr(output, "send_at", None))
        self._lock = threading.RLock()
        self._stop = threading.Event()

    def tick(self, now: float) -> int:
        """Send everything due at ``now``; returns how many messages went out."""
        with self._lock:
            if not self.clock.started(now):
                return 0   # waiting for the conductor: beat 0 sounds when the clock sets off
            beat = self.clock.beat_at(now)
            sent = 0
            while self.position < len(self.events) and self.events[self.position].beat <= beat + 1e-9:
                e = self.events[self.position]
                self.position += 1
                key = (e.channel, e.pitch)
                if e.kind == "note_off" and key not in self.sounding:
                    continue   # seeked past its note-on, or already silenced
                if e.kind == "note_on" and key in self.sounding:
                    self._send(mido.Message("note_off", note=e.pitch, channel=e.channel), now, e.beat)
                msg = mido.Message(e.kind, note=e.pitch, velocity=e.velocity, channel=e.channel)
                (self.sounding.add if e.kind == "note_on" else self.sounding.discard)(key)
                self._send(msg, now, e.beat)
                sent += 1
            return sent

    def next_due(self) -> float:
        """Time the next message is due, as the clock's plan says now."""
        with self._lock:
            if self.position >= len(self.events):
                return math.inf
            return self.clock.time_of(self.events[self.position].beat)

    @property
    def finished(self) -> bool:
        return self.position >= len(self.events)

    def _send(self, msg: mido.Message, now: float, beat: float) -> None:
        try:
            if self._timed:
                # given the due time, so a late wake-up is not heard (on the
                # scheduler's clock, which run() gave the output)
                due = self.clock.time_of(beat)
                self.output.send_at(msg, due if math.isfinite(due) and due <= now else now)
            else:
                self.output.send(msg)
        except (OSError, IOError, ValueError):
            return   # a vanished port: the show goes on, all notes off when it returns
        self.sent += 1
        if self.on_send is not None:
            self.on_send(msg, now, beat)

    def all_notes_off(self) -> None:
        """Note-off for everything sounding and All Notes Off (CC 123) on
        every channel used: nothing hangs after stop, seek or device loss."""
        with self._lock:
            channels = {e.channel for e in self.events} | {c for c, _ in self.sounding}
            for channel, pitch in sorted(self.sounding):
                try:
                    self.output.send(mido.Message("note_off", note=pitch, channel=channel))
                except (OSError, IOError, ValueError):
                    pass
            self.sounding.clear()
            for channel in sorted(channels):
                try:
                    self.output.send(mido.Message("control_change", channel=channel, control=123, value=0))
                except (OSError, IOError, ValueError):
                    pass

    def seek(self, beat: float) -> None:
        with self._lock:
            self.all_notes_off()
            self.position = bisect.bisect_left(self._beats, beat)

    def stop(self) -> None:
        self._stop.set()
        self.all_notes_off()

    def run(self, now: Callable[[], float] = time.perf_counter, sleep: Callable[[float], None] = time.sleep,
            until: Callable[[], bool] = lambda: False, realtime: bool = False) -> None:
        """Play until the notes run out, :meth:`stop`, or ``until()``. With
        ``realtime`` the calling thread first asks for real-time scheduling
        (:func:`aria.music.realtime.raise_priority`; ``self.priority`` says
        what it got)."""
        if realtime:
            from aria.music.realtime import raise_priority
            self.priority = raise_priority()
        if self._timed and callable(getattr(self.output, "use_clock", None)):
            self.output.use_clock(now)   # due times are on this clock
        self._stop.clear()
        while not self._stop.is_set() and not until() and not self.finished:
            t = now()
            sent = self.tick(t)
            wait = self.next_due() - now()
            if math.isinf(wait):
                sleep(self.max_sleep)          # held or stopped: look again soon
            elif wait > self.spin:
                # sleep short of the due time (the OS wakes us late by up to
                # a millisecond or more), then yield in a tight loop
                sleep(min(self.max_sleep, wait - self.spin))
            elif wait > 0:
                sleep(0)
            elif not sent:
                # due by the plan but not by the clock (rounding, a clock not
                # yet started): a real sleep, never a busy loop at real-time priority
                sleep(0.0005)


class CaptureOutput(mido.ports.BaseOutput):
    """A mido output that keeps what it is sent, with the time (tests, bench)."""

    def __init__(self, clock: Callable[[], float] = time.perf_counter, **kw):
        self.clock = clock
        self.messages: list[tuple[float, mido.Message]] = []
        super().__init__(**kw)

    def _send(self, msg: mido.Message) -> None:
        self.messages.append((self.clock(), msg.copy()))
