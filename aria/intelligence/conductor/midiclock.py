"""MIDI clock as a tempo and transport source (24 clocks per quarter note,
Start FA, Continue FB, Stop FC, Song Position F2 in sixteenths).

Clocks arrive with jitter (rtmidi has no timestamps: they are stamped on
arrival), so the tick period is a least-squares line through the last
``window`` clocks rather than the last interval, and the beat time is that
line's value at the beat's clock. After Start the first clock is beat 0;
after Continue the first clock is the Song Position last set."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

CLOCKS_PER_BEAT = 24


def fit_ticks(times: list[float], numbers: list[int]) -> tuple[float, float]:
    """Least-squares ``t = a + b·n``: returns (a, b); b is seconds per clock."""
    n = np.asarray(numbers, dtype=float)
    t = np.asarray(times, dtype=float)
    n0 = n.mean()
    b = float(np.dot(n - n0, t - t.mean()) / np.dot(n - n0, n - n0))
    return float(t.mean() - b * n0), b


@dataclass(frozen=True)
class ClockBeat:
    time: float       # fitted time of the beat's clock
    now: float        # arrival of that clock
    index: int        # quarter-note number from the song start
    period: float | None   # seconds per quarter (None until enough clocks)


class MidiClockTracker:
    def __init__(self, window: int = 24):
        self.window = window
        self.running = False
        self._ticks: deque[tuple[float, int]] = deque(maxlen=window)
        self._next_tick = 0        # clock number of the next F8
        self._position = 0         # clock number where Continue resumes
        self.transport: list[tuple[str, float]] = []

    @property
    def period(self) -> float | None:
        if len(self._ticks) < 3:
            return None
        _, b = fit_ticks([t for t, _ in self._ticks], [n for _, n in self._ticks])
        return b * CLOCKS_PER_BEAT if b > 0 else None

    def start(self, t: float) -> None:
        self._position = 0
        self._resume(t, "start")

    def resume(self, t: float) -> None:
        self._resume(t, "continue")

    def _resume(self, t: float, what: str) -> None:
        self.running = True
        self._next_tick = self._position
        self._ticks.clear()
        self.transport.append((what, t))

    def stop(self, t: float) -> None:
        self.running = False
        self._position = self._next_tick
        self.transport.append(("stop", t))

    def song_position(self, sixteenths: int) -> None:
        """Honoured only while stopped, as the MIDI spec says."""
        if not self.running:
            self._position = int(sixteenths) * (CLOCKS_PER_BEAT // 4)

    @property
    def position_beats(self) -> float:
        return self._position / CLOCKS_PER_BEAT

    def clock(self, t: float) -> ClockBeat | None:
        if not self.running:
            return None
        n = self._next_tick
        self._next_tick += 1
        self._ticks.append((t, n))
        if n % CLOCKS_PER_BEAT:
            return None
        period = self.period
        when = t
        if len(self._ticks) >= 3:
            a, b = fit_ticks([x for x, _ in self._ticks], [m for _, m in self._ticks])
            when = a + b * n
        return ClockBeat(time=when, now=t, index=n // CLOCKS_PER_BEAT, period=period)
