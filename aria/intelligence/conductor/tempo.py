"""Tempo as a robust estimate over the last few beat intervals (SPEC §6).

Pure pieces first (:func:`fold_period`, :func:`snap_interval`,
:func:`limit_change`), then :class:`TempoEstimator` that strings them
together: intervals that are about n periods long (missed beats) count as n
beats; one much shorter than a period is an extra beat and is ignored; the
estimate is the median of the recent intervals, except that two consecutive
intervals that agree with each other and not with the median are a real
tempo change and are taken at once (a conductor who moves on is followed
within two beats, jitter on one beat is not); the result is limited to a
range and to a maximum change per beat."""

from __future__ import annotations

import statistics
from collections import deque


def fold_period(period: float, shortest: float, longest: float) -> float:
    """Halve or double ``period`` while it lies well outside
    ``[shortest, longest]`` (half/double-tempo folding), then clamp.

    Only periods more than a factor 1.4 outside are folded: one just past
    the limit is a fast (or slow) tempo, and doubling it would make a
    conductor at the edge of the range suddenly half as fast."""
    if period <= 0:
        raise ValueError("period must be positive")
    while period < shortest / 1.4 and period * 2.0 <= longest * 1.4:
        period *= 2.0
    while period > longest * 1.4 and period / 2.0 >= shortest / 1.4:
        period /= 2.0
    return min(max(period, shortest), longest)


def snap_interval(interval: float, period: float, tolerance: float = 0.22, most: int = 3) -> tuple[int, float]:
    """How many beats an interval spans given the current period, and the
    length of one of them: ``(n, interval / n)``. ``n`` is 0 for an interval
    too short to be a beat (below ``1 − 2·tolerance`` … of a period, an extra
    bottom); intervals near 2 or 3 periods are missed beats."""
    ratio = interval / period
    if ratio < 1.0 - 2.0 * tolerance:
        return 0, interval
    n = max(1, min(most, round(ratio)))
    if n > 1 and abs(ratio / n - 1.0) > tolerance:
        n = 1   # neither n beats nor one: a real slowing down, taken as one
    return n, interval / n


def limit_change(new: float, old: float, max_change: float) -> float:
    """Keep ``new`` within a factor ``1 + max_change`` of ``old``."""
    factor = 1.0 + max_change
    return min(max(new, old / factor), old * factor)


class TempoEstimator:
    """Beat period in seconds from successive beat times."""

    def __init__(self, bpm_range: tuple[float, float] = (30.0, 200.0), history: int = 4,
                 max_change: float = 0.3, agree: float = 0.08, initial_bpm: float | None = None,
                 trend: float = 0.0):
        self.shortest = 60.0 / bpm_range[1]
        self.longest = 60.0 / bpm_range[0]
        self.max_change = max_change
        self.agree = agree
        self.trend = trend
        self._intervals: deque[float] = deque(maxlen=history)
        self.period: float | None = None if initial_bpm is None else 60.0 / initial_bpm
        self._last: float | None = None
        self._rejected: float | None = None   # time of the last beat taken as extra

    @property
    def bpm(self) -> float | None:
        return None if self.period is None else 60.0 / self.period

    def reset(self, period: float | None = None) -> None:
        self._intervals.clear()
        self._last = None
        self._rejected = None
        self.period = period

    def prime(self, period: float) -> None:
        """Seed the estimate (from a preparatory gesture or a tempo command)."""
        self.period = fold_period(period, self.shortest, self.longest)

    def mark(self, t: float) -> int:
        """A beat from a source that knows its tempo (MIDI clock): remember
        when it was, estimate nothing."""
        self._last = t
        self._rejected = None
        return 1

    def beat(self, t: float) -> int:
        """Take a beat at ``t``; returns how many beats it advances (0 means
        it was an extra bottom and was ignored, 2 or 3 that beats were missed)."""
        if self._last is None:
            self._last = t
            return 1
        interval = t - self._last
        if interval <= 0:
            return 0
        if self.period is None:
            # second beat ever: fold it into range, nothing to compare with yet
            self.period = fold_period(interval, self.shortest, self.longest)
            self._intervals.append(self.period)
            self._last = t
            return 1
        rejected = self._rejected
        if rejected is not None and self._last < rejected < t:
            first, second = rejected - self._last, t - rejected
            if (abs(first - second) <= 0.15 * max(first, second)
                    and max(first, second) < 0.75 * self.period):
                # two short intervals in a row that agree: the tempo did
                # double (or the estimate was wrong): follow it, and count
                # the bottom that was set aside as the beat it was
                self._intervals.clear()
                self._intervals.extend((first, second))
                self.period = fold_period(0.5 * (first + second), self.shortest, self.longest)
                self._last = t
                self._rejected = None
                return 2
        n, one = snap_interval(interval, self.period)
        if n == 0:
            self._rejected = t
            return 0
        self._rejected = None
        self._last = t
        self._intervals.append(one)
        recent = list(self._intervals)
        estimate = statistics.median(recent)
        if len(recent) >= 2:
            a, b = recent[-2], recent[-1]
            pair = 0.5 * (a + b)
            if abs(a - b) <= self.agree * pair and abs(pair - estimate) > self.agree * estimate:
                estimate = pair
                # forget what came before the change so the median follows
                self._intervals.clear()
                self._intervals.extend((a, b))
        if self.trend > 0 and len(self._intervals) >= 4:
            # rubato: intervals that grow (or shrink) beat after beat are a
            # ritardando (accelerando); a median lags it by a beat or two, so
            # lean towards the line through the recent intervals, one beat on
            recent = list(self._intervals)[-4:]
            x = [0.0, 1.0, 2.0, 3.0]
            mean = sum(recent) / 4.0
            slope = sum((xi - 1.5) * (yi - mean) for xi, yi in zip(x, recent)) / 5.0
            estimate += self.trend * (mean + slope * 2.5 - estimate)
        estimate = limit_change(estimate, self.period, self.max_change)
        self.period = fold_period(estimate, self.shortest, self.longest)
        return n
