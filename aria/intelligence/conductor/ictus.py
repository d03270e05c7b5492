"""Ictus detection from a baton's vertical trajectory (SPEC §6).

The ictus is the bottom of a downward stroke. Extremes are found with
hysteresis: a bottom is confirmed once the baton has risen ``min_rise`` above
it (2 cm, as open implementations do), an apex once it has fallen
``min_rise`` below it. Hysteresis, not a velocity sign, so tracker noise of a
few millimetres never makes a beat, at any sample rate. A bottom is a beat
when the stroke that led into it fell at least ``min_rise`` and the previous
beat is at least ``refractory`` seconds before it (the follower shortens that
to 60 % of the beat at fast tempi, where a hurried beat of a 180 BPM
conductor comes 250 ms after the one before). Its time is refined below the
sample spacing as the corner of the V the baton draws (:func:`corner_fit`),
so 30 Hz trackers place beats nearly as well as 240 Hz ones. When a dropout
swallowed the bottom and only one sample of the rebound has arrived, the beat
waits for the next sample: one line through one point has no slope.

The preparatory gesture (the conductor's "breath" before the first
downbeat) is a rise of at least ``prep_travel`` from rest to an apex; the
downbeat is predicted at apex + (apex − bottom), with that doubled duration
as the first beat period."""

from __future__ import annotations

import math
import statistics
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Ictus:
    """One detected beat of the baton (times in the source's seconds)."""

    time: float          # refined time of the bottom of the stroke
    detected_at: float   # time of the sample that confirmed it
    size: float          # height of the stroke that led into it (the tracker's units)
    level: float = math.nan   # height of the bottom itself


@dataclass(frozen=True)
class Preparation:
    """A preparatory gesture: the performance may start."""

    bottom: float
    apex: float
    detected_at: float
    size: float

    @property
    def downbeat(self) -> float:
        return self.apex + (self.apex - self.bottom)

    @property
    def period(self) -> float:
        return 2.0 * (self.apex - self.bottom)


# seconds: samples closer than this are the same instant (far below any tracker's
# spacing, far above float rounding at a season's uptime of ~1e6 s)
TIME_EPS = 1e-7


def refine_minimum(times: Sequence[float], values: Sequence[float], centre: float,
                   half_width: float) -> float:
    """Time of the minimum of a least-squares parabola through the samples
    within ``half_width`` of ``centre`` (the lowest sample's time).

    Falls back to ``centre`` when fewer than three samples are there, when the
    parabola opens downwards, or when its vertex leaves the window (a fit
    that disagrees with the data it was given is not a refinement)."""
    t = np.asarray(times, dtype=float)
    y = np.asarray(values, dtype=float)
    keep = np.abs(t - centre) <= half_width + TIME_EPS
    t, y = t[keep], y[keep]
    if t.size < 3:
        return float(centre)
    x = t - centre   # centred so the normal equations stay well conditioned
    try:
        a, b, _ = np.polyfit(x, y, 2)
    except (np.linalg.LinAlgError, ValueError):
        return float(centre)
    if not (a > 0 and math.isfinite(a) and math.isfinite(b)):
        return float(centre)
    vertex = -b / (2.0 * a)
    if abs(vertex) > half_width:
        return float(centre)
    return float(centre + vertex)


class IctusDetector:
    """Streaming detector: feed ``(t, height)`` samples in time order."""

    def __init__(self, min_rise: float = 0.02, refractory: float = 0.25, fit_window: float = 0.06,
                 prep_travel: float = 0.20, prep_bpm: tuple[float, float] = (40.0, 200.0)):
        self.min_rise = float(min_rise)
        self.refractory = float(refractory)
        self.fit_window = float(fit_window)
        self.prep_travel = float(prep_travel)
        self.prep_bpm = prep_bpm
        self._history: deque[tuple[float, float]] = deque()
        self._mode = "unknown"
        self._low: tuple[float, float] | None = None    # lowest point since the last apex
        self._high: tuple[float, float] | None = None   # highest point since the last bottom
        self._last_apex: tuple[float, float] | None = None
        self._last_bottom: tuple[float, float] | None = None
        self._last_beat: float = -math.inf
        self._before_last: float = -math.inf
        self._last_t: float = -math.inf
        self._pending: tuple[tuple[float, float], tuple[float, float]] | None = None   # (low, apex)
        self._levels: deque[float] = deque(maxlen=5)   # heights of the recent well-seen bottoms
        self.ignored = 0   # samples out of time order or not finite

    def feed(self, t: float, y: float) -> list[Ictus | Preparation]:
        if not (math.isfinite(t) and math.isfinite(y)) or t <= self._last_t:
            self.ignored += 1
            return []
        self._last_t = t
        self._history.append((t, y))
        # long enough to see a whole preparatory half-beat at 40 BPM
        horizon = t - max(2.0, 2.0 * self.fit_window)
        while self._history and self._history[0][0] < horizon:
            self._history.popleft()
        out: list[Ictus | Preparation] = []
        if self._pending is not None:
            low, apex = self._pending
            self._pending = None
            self._emit(low, apex, t, out)
        if self._mode == "unknown":
            if self._low is None or y < self._low[1]:
                self._low = (t, y)
            if self._high is None or y > self._high[1]:
                self._high = (t, y)
            if y >= self._low[1] + self.min_rise:
                # first rise: the start was higher only if the high came before the low
                self._last_apex = self._high if self._high[0] < self._low[0] else None
                self._bottom_confirmed(t, out)
            elif y <= self._high[1] - self.min_rise:
                self._last_bottom = None
                self._mode = "down"
                self._last_apex = self._high
                self._low = (t, y)
            return out
        if self._mode == "down":
            if y < self._low[1]:
                self._low = (t, y)
            elif y >= self._low[1] + self.min_rise:
                self._bottom_confirmed(t, out)
        else:
            if y > self._high[1]:
                self._high = (t, y)
            elif y <= self._high[1] - self.min_rise:
                self._apex_confirmed(t, out)
        return out

    def _bottom_confirmed(self, t: float, out: list) -> None:
        low_t, low_y = self._low
        apex = self._last_apex
        if apex is not None and apex[1] - low_y >= self.min_rise:
            rising = sum(1 for st, _ in self._history if st > low_t)
            if rising < 2 and t - low_t > 2.0 * self._spacing():
                self._pending = (self._low, apex)   # a gap at the bottom: wait for a second rising sample
            else:
                self._emit(self._low, apex, t, out)
        self._last_bottom = self._low
        self._mode = "up"
        self._high = (t, self._history[-1][1])

    def _spacing(self) -> float:
        """Typical sample spacing: the median of the last few, so one dropout does not stretch it."""
        times = [self._history[i][0] for i in range(max(0, len(self._history) - 6), len(self._history))]
        gaps = sorted(b - a for a, b in zip(times, times[1:]))
        return gaps[len(gaps) // 2] if gaps else 0.0

    def _emit(self, low: tuple[float, float], apex: tuple[float, float], now: float, out: list) -> None:
        when = self._corner(low, now)
        if when - self._last_beat >= self.refractory:
            out.append(Ictus(time=when, detected_at=now, size=apex[1] - low[1], level=low[1]))
            self._before_last, self._last_beat = self._last_beat, when

    def release(self) -> None:
        """The last bottom emitted was not taken for a beat (the follower
        judged it a rebound): the refractory time counts from the beat before."""
        self._last_beat = self._before_last

    def _corner(self, low: tuple[float, float], now: float) -> float:
        """When the baton turned at the bottom ``low`` (its lowest sample)."""
        low_t, low_y = low
        if not self._history or low_t < self._history[0][0]:
            # it rested at the bottom longer than the history (a fermata): no V to fit,
            # the ictus is where it arrived
            return low_t
        times = [s[0] for s in self._history]
        values = [s[1] for s in self._history]
        spacing = self._spacing()
        i = times.index(low_t)
        # at low rates each side of the V needs at least two samples
        half = max(self.fit_window, 2.5 * spacing)
        # a gap matters where the baton was still at the bottom's level on one side of it
        near = [j for j in range(max(0, i - 3), min(len(times) - 1, i + 3))
                if min(values[j], values[j + 1]) <= low_y + 0.2 * self.min_rise]
        widest, gap = max(((times[j + 1] - times[j], j) for j in near), default=(0.0, i))
        if spacing > 0 and widest > max(1.5 * spacing, 0.025):
            # a dropout took the bottom: no V to fit across it
            level = statistics.median(self._levels) if self._levels else low_y
            return corner_across_gap(times, values, i, gap, level, span=half, tolerance=0.2 * self.min_rise)
        fit = corner_fit(times, values, low_t, half, after=now - low_t)
        if fit is None:
            return refine_minimum(times, values, low_t, half)
        self._levels.append(fit[1])
        return fit[0]

    def _apex_confirmed(self, t: float, out: list) -> None:
        apex = self._high
        bottom = self._last_bottom
        if bottom is not None and apex[1] - bottom[1] >= self.prep_travel:
            # from rest the lowest sample is anywhere in the noise: the
            # gesture began when the baton last left the bottom's level
            left = bottom[0]
            for st, sy in self._history:
                if bottom[0] <= st <= apex[0] and sy <= bottom[1] + 0.5 * self.min_rise:
                    left = st
            bottom = (left, bottom[1])
            # the top of the arc is flat, so its highest noisy sample may be
            # tens of ms off: fit a parabola to the top quarter instead
            top = [(st, sy) for st, sy in self._history
                   if st >= bottom[0] and sy >= apex[1] - 0.25 * (apex[1] - bottom[1])]
            if len(top) >= 3:
                span = max(abs(top[0][0] - apex[0]), abs(top[-1][0] - apex[0]))
                when = refine_minimum([st for st, _ in top], [-sy for _, sy in top], apex[0], span)
                apex = (when, apex[1])
            half_period = apex[0] - bottom[0]
            lo, hi = self.prep_bpm
            # 15 % slack: a preparation is rarely as exact as the beats after it
            if half_period > 0 and 30.0 / hi / 1.15 <= half_period <= 1.15 * 30.0 / lo:
                out.append(Preparation(bottom=bottom[0], apex=apex[0], detected_at=t,
                                       size=apex[1] - bottom[1]))
        self._last_apex = apex
        self._mode = "down"
        self._low = (t, self._history[-1][1])


def corner_fit(times: Sequence[float], values: Sequence[float], centre: float, half_width: float,
               after: float | None = None) -> tuple[float, float] | None:
    """A stroke's bottom as the corner of a V, ``(time, height)``: a line
    fitted to the falling samples and one to the rising samples, intersected.

    A baton bounces off the ictus (its velocity flips within a few
    milliseconds), so the bottom is a corner, not a parabola, and the two
    sides have different slopes; a parabola's vertex leans towards the
    gentler side. The lowest sample (at ``centre``) may belong to either
    side: both assignments are tried and the one with the smaller residual
    kept. None when a side has under two samples or the lines do not make a
    V (the detector then falls back to :func:`refine_minimum`). ``after``
    widens the rising side's window (at confirmation only the samples up to
    now exist, so the falling side may look further back than the rising
    side looks forward)."""
    # times from the centre, tolerances of TIME_EPS: after a kiosk's days of
    # uptime absolute times are ~1e5 s, where a 1e-12 tolerance vanishes and
    # a sample on a window's edge falls in or out by rounding alone
    t = np.asarray(times, dtype=float) - centre
    y = np.asarray(values, dtype=float)
    after = half_width if after is None else after
    keep = (t >= -half_width - TIME_EPS) & (t <= after + TIME_EPS)
    t, y = t[keep], y[keep]
    best: tuple[float, float] | None = None
    for split in (0, 1):   # the lowest sample on the falling side (0) or the rising side (1)
        left = t < (0 if split else TIME_EPS)
        right = ~left
        if left.sum() < 2 or right.sum() < 2:
            continue
        (a1, b1), r1 = _line(t[left], y[left])
        (a2, b2), r2 = _line(t[right], y[right])
        if not (a1 < 0 < a2):
            continue
        x = (b2 - b1) / (a1 - a2)
        if not -half_width <= x <= after:
            continue
        residual = r1 + r2
        if best is None or residual < best[0]:
            best = (residual, centre + x, a1 * x + b1)
    if best is None:
        return None
    return float(best[1]), float(best[2])


def corner_across_gap(times: Sequence[float], values: Sequence[float], lowest: int, gap: int, level: float,
                      span: float, tolerance: float = 0.004) -> float:
    """Time of a bottom that fell into a dropout between samples ``gap`` and
    ``gap + 1`` (``lowest`` is the index of the lowest sample).

    The baton comes into the ictus at a steady speed and rebounds sharply on
    a curve, so the fall, not the rebound, says where the bottom was: a line
    through the falling samples of the last ``span`` seconds before the
    bottom, extrapolated down to ``level`` (where the recent bottoms were),
    kept inside the gap. A lowest sample more than ``tolerance`` above the
    line through the samples before it is already on the rebound, and the
    bottom lies before it."""
    t = np.asarray(times, dtype=float)
    y = np.asarray(values, dtype=float)
    i, end = int(lowest), int(gap)
    if end >= i > 0:
        line = _fall_line(t, y, i - 1, span)
        if line is not None and y[i] > line[1] + line[0] * (t[i] - t[i - 1]) + tolerance:
            end = i - 1
    line = _fall_line(t, y, end, span)
    if line is None or line[0] >= 0:
        return float(t[end])
    slope, height = line
    latest = t[end + 1] if end + 1 < t.size else math.inf
    return float(min(t[end] + max(0.0, height - level) / -slope, latest))


def _fall_line(t: np.ndarray, y: np.ndarray, end: int, span: float) -> tuple[float, float] | None:
    """Slope and fitted height at ``t[end]`` of a line through the samples
    of the ``span`` seconds up to ``t[end]`` (at least two)."""
    side = (t - t[end] >= -span - TIME_EPS) & (t <= t[end])
    side[end + 1:] = False
    if side.sum() < 2:
        side[max(0, end - 1): end + 1] = True
    if side.sum() < 2:
        return None
    (slope, intercept), _ = _line(t[side] - t[end], y[side])
    return slope, intercept


def _line(x: np.ndarray, y: np.ndarray) -> tuple[tuple[float, float], float]:
    if x.size == 2:
        a = (y[1] - y[0]) / (x[1] - x[0])
        return (float(a), float(y[0] - a * x[0])), 0.0
    a, b = np.polyfit(x, y, 1)
    return (float(a), float(b)), float(np.sum((a * x + b - y) ** 2))
