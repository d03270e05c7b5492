"""The one musical clock of a performance: beats ↔ seconds (SPEC §6).

The map is piecewise linear in time: a list of segments ``(t0, b0, rate)``
(rate in beats per second). Everything before the latest commit time is
history and is never rewritten, so the clock never runs backwards; every new
segment starts where the clock is at that moment, so it never jumps; a
tempo change is a change of slope, and a phase correction is a temporary
slope that meets the conductor's beat line a little later
(:func:`catch_up_rate`). Locating (a transport seek) is allowed only while
the clock is stopped. Schedulers (MIDI, score cues, lip-sync) read
:meth:`beat_at` and :meth:`time_of`; the conductor writes through
:meth:`start`, :meth:`plan`, :meth:`set_tempo`, :meth:`hold`, :meth:`stop`.
Thread-safe: devices write from their threads, the frame loop reads."""

from __future__ import annotations

import bisect
import math
import threading
from dataclasses import dataclass


def catch_up_rate(now: float, beat_now: float, target_beat: float, target_time: float,
                  period: float, max_ratio: float = 2.0) -> tuple[float, float]:
    """Rate to reach the conductor's beat line, and when to switch back.

    The conductor's line is ``L(t) = target_beat + (t − target_time)/period``.
    The clock leaves ``(now, beat_now)`` at the rate that meets L at
    ``target_time``, limited to ``[1/(period·max_ratio), max_ratio/period]``
    (never stopping, never racing), and switches to ``1/period`` where it
    meets L. Returns ``(rate, switch_time)``; the switch time is ``inf``
    when the limited rate never meets the line."""
    tempo = 1.0 / period
    lo, hi = tempo / max_ratio, tempo * max_ratio
    span = target_time - now
    wanted = (target_beat - beat_now) / span if span > 1e-9 else (hi if target_beat > beat_now else lo)
    rate = min(max(wanted, lo), hi)
    if abs(rate - tempo) < 1e-12:
        # already on the line's slope: the offset (if any) stays, switch at once
        return tempo, now
    meet = now + (target_beat - beat_now - (target_time - now) * tempo) / (rate - tempo)
    if meet < now:
        return tempo, now
    return rate, meet


@dataclass(frozen=True)
class Segment:
    t0: float
    b0: float
    rate: float


class MusicalClock:
    """Beats ↔ seconds for the whole performance."""

    def __init__(self, start_beat: float = 0.0):
        self._lock = threading.RLock()
        self._t: list[float] = [-math.inf]
        self._b: list[float] = [float(start_beat)]   # the segments' b0, for time_of's bisection
        self._seg: list[Segment] = [Segment(-math.inf, float(start_beat), 0.0)]
        self._committed = -math.inf
        self._epoch = 0           # the segment of the latest locate: the history before it is another run
        self.max_ratio = 2.0

    # -- reading ---------------------------------------------------------------
    def _index(self, t: float) -> int:
        return bisect.bisect_right(self._t, t) - 1

    def beat_at(self, t: float) -> float:
        with self._lock:
            s = self._seg[self._index(t)]
            return s.b0 if s.rate == 0.0 else s.b0 + s.rate * (t - s.t0)

    def rate_at(self, t: float) -> float:
        """Beats per second at ``t`` (0 when stopped or holding)."""
        with self._lock:
            return self._seg[self._index(t)].rate

    def bpm_at(self, t: float) -> float:
        return 60.0 * self.rate_at(t)

    def started(self, t: float) -> bool:
        """Has the clock moved by ``t`` (it stands still before the first beat)?"""
        with self._lock:
            return any(s.rate > 0.0 for s in self._seg[1:self._index(t) + 1])

    def running(self, t: float) -> bool:
        return self.rate_at(t) > 0.0

    def time_of(self, beat: float) -> float:
        """First time since the latest locate that the clock is at ``beat``,
        as far as is known now (history for the past, the current plan for
        the future); ``inf`` if the plan never gets there (stopped or holding
        before it). After a jump back, a beat played before the jump is due
        again when the clock comes back to it."""
        with self._lock:
            moved = False   # before the first beat the clock waits: that is not "being at" a beat
            first = min(self._epoch, len(self._seg) - 1)
            # Since the locate the beat never goes down, so the segments ending well before
            # ``beat`` are skipped by bisection: a frame's scheduling costs the same at the
            # end of a performance as at its start (walking them all grew with every beat).
            start = bisect.bisect_left(self._b, beat - 1e-9 * max(1.0, abs(beat)), first) - 1
            if start > first:
                moved = self._b[start] > self._b[first]     # a segment moved in between
            else:
                start = first
            for i in range(start, len(self._seg)):
                s = self._seg[i]
                end_t = self._seg[i + 1].t0 if i + 1 < len(self._seg) else math.inf
                if s.rate > 0.0:
                    end_b = s.b0 + s.rate * (end_t - s.t0) if math.isfinite(end_t) else math.inf
                    if beat <= s.b0 and math.isfinite(s.t0):
                        return s.t0
                    if s.b0 <= beat <= end_b:
                        return s.t0 + (beat - s.b0) / s.rate
                    moved = True
                elif moved and beat <= s.b0:
                    return s.t0
            return math.inf

    def segments(self) -> tuple[Segment, ...]:
        with self._lock:
            return tuple(self._seg[1:])

    # -- writing ---------------------------------------------------------------
    def _commit(self, now: float) -> float:
        """Freeze history up to ``now`` (never earlier than before) and drop
        the planned future after it."""
        now = max(float(now), self._committed)
        self._committed = now
        cut = bisect.bisect_right(self._t, now)
        del self._t[cut:]
        del self._b[cut:]
        del self._seg[cut:]
        return now

    def _append(self, t0: float, b0: float, rate: float) -> None:
        if self._t and self._t[-1] == t0:
            self._t.pop()
            self._b.pop()
            self._seg.pop()
        self._t.append(t0)
        self._b.append(b0)
        self._seg.append(Segment(t0, b0, max(0.0, rate)))

    def locate(self, now: float, beat: float) -> bool:
        """Move to ``beat`` while stopped (a seek); refused while running."""
        with self._lock:
            if self.rate_at(max(now, self._committed)) > 0.0:
                return False
            now = self._commit(now)
            self._append(now, float(beat), 0.0)
            self._epoch = len(self._seg) - 1
            return True

    def start(self, now: float, period: float, beat: float = 0.0, at: float | None = None) -> None:
        """Start from stopped so that the clock is at ``beat`` at time ``at``
        (default ``now``) running at ``1/period``. The clock does not jump:
        it waits where it stands and sets off when that line reaches it (a
        clock already past ``beat`` starts now and the next plan slows it)."""
        at = now if at is None else at
        with self._lock:
            if self.rate_at(max(now, self._committed)) > 0.0:
                self.plan(now, beat, at, period)
                return
            now = self._commit(now)
            here = self.beat_at(now)
            rate = 1.0 / period
            go = at - (beat - here) * period
            if go > now:
                self._append(now, here, 0.0)
                self._append(go, here, rate)
            else:
                self._append(now, here, rate)

    def plan(self, now: float, target_beat: float, target_time: float, period: float,
             cap: float | None = None) -> None:
        """Steer towards being at ``target_beat`` at ``target_time`` with the
        tempo ``1/period`` afterwards; optionally never pass ``cap`` (hold)."""
        with self._lock:
            now = self._commit(now)
            b = self.beat_at(now)
            if self._seg[-1].rate == 0.0 and cap is not None and b >= cap:
                return   # holding at the cap already
            rate, switch = catch_up_rate(now, b, target_beat, target_time, period, self.max_ratio)
            self._append(now, b, rate)
            if math.isfinite(switch) and switch > now:
                self._append(switch, b + rate * (switch - now), 1.0 / period)
            if cap is not None:
                self._cap(cap)

    def set_tempo(self, now: float, period: float) -> None:
        """Change the slope now, keeping the position (a tempo command)."""
        with self._lock:
            now = self._commit(now)
            self._append(now, self.beat_at(now), 1.0 / period)

    @property
    def committed(self) -> float:
        """The latest time the clock was written at: its history up to there is fixed."""
        return self._committed

    def hold(self, now: float, beat: float) -> None:
        """Stop at ``beat`` when the plan reaches it (now, if already past)."""
        with self._lock:
            # freeze history but keep the plan: the cap only cuts it short
            self._committed = max(float(now), self._committed)
            self._cap(beat)

    def _cap(self, beat: float) -> None:
        reach = self.time_of(beat)
        if not math.isfinite(reach):
            return
        now = self._committed
        if reach <= now:        # already past it: stop now, the plan after now dropped (it was left
            self._append(self._commit(now), self.beat_at(now), 0.0)     # after the stop, out of order)
            return
        cut = bisect.bisect_right(self._t, reach)
        del self._t[cut:]
        del self._b[cut:]
        del self._seg[cut:]
        self._append(reach, beat, 0.0)

    def stop(self, now: float) -> None:
        with self._lock:
            now = self._commit(now)
            self._append(now, self.beat_at(now), 0.0)
