"""What a beat looks like for *this* conductor, learned while they conduct
(SPEC §6): no metric scale assumed.

Trackers report the hand in metres, inches, pixels, fractions of the frame
or of a bounding box that grows while recording; people beat with strokes
of 3 cm or 40 cm, and the same person's strokes vary two or three times
within a piece. So the thresholds are fractions of the conductor's own
stroke (:class:`StrokeGate`): the median fall into the last accepted
beats, and before the first beats the range the hand covered in the last
two seconds. A floor from the tracker's own jitter (:func:`jitter`) keeps a
hand at rest from making beats at any scale.

The gate also uses time, once three beats have shown the tempo: a bottom
in the first third of the beat (a rebound that dips again right after the
ictus) must be a much deeper stroke to count, a later one needs a modest
one, and once a beat is overdue any clear stroke counts, so the follower is
never silent for long while the hand keeps beating. (Judging the middle of
the beat as "early" too would reject real beats whenever the tempo estimate
is off by an octave, and keep it off.) Sizes become
dynamics relative to the largest strokes seen (:meth:`StrokeGate.dynamics`).

:meth:`StrokeGate.state` tells "the conductor stopped" (samples arrive, the
hand hardly moves) from "the tracker lost the hand" (no samples)."""

from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass

import numpy as np


def jitter(values: np.ndarray) -> float:
    """The tracker's sample-to-sample jitter (a standard deviation) in a
    stretch of heights: from the third differences, which a smooth motion
    (locally a parabola) cancels and white noise of deviation σ turns into
    deviation √20·σ; their median (a few corners of the motion do not move
    it), scaled back for a normal distribution."""
    v = np.asarray(values, dtype=float)
    if v.size < 8:
        return 0.0
    d3 = np.abs(v[3:] - 3.0 * v[2:-1] + 3.0 * v[1:-2] - v[:-3])
    return float(np.median(d3) / (math.sqrt(20.0) * 0.6745))


@dataclass(frozen=True)
class GateSettings:
    hysteresis: float = 0.12       # of the stroke: the turn that confirms a bottom or an apex
    on_time: float = 0.2           # of the stroke: a bottom at about the expected time
    early: float = 0.55            # … one early in the beat (a real doubling of the tempo still shows)
    early_phase: float = 0.35      # what "early" is, as a fraction of the beat: a dip off the rebound
    overdue: float = 0.12          # … any bottom once a beat is overdue
    unknown: float = 0.15          # … any bottom while the tempo is not known yet (inner beats can be a quarter of a downbeat)
    first: float = 0.45            # of the range covered in the last 2 s: the first beat
    range_share: float = 0.35      # the stroke is taken as at least this much of that range
    trusted: int = 3               # beats before the tempo is trusted to judge timing
    jitter_floor: float = 6.0      # strokes below this many jitter deviations are never beats
    first_floor: float = 12.0      # … nor a first beat (the most a hand at rest wanders is about 6)
    first_samples: int = 12        # samples seen before a first beat (to know the jitter) …
    first_seconds: float = 0.4     # … and seconds
    memory: int = 6                # accepted strokes the median is taken over
    place_share: float = 0.45      # with the meter: a bottom after the rebound needs this much of the
    place_until: float = 0.75      # … strokes at its place in the bar, up to this far into the beat


class StrokeGate:
    """Feed every sample (:meth:`sample`), ask about every candidate bottom
    (:meth:`accept`), and tell it which were beats (:meth:`accepted`)."""

    def __init__(self, settings: GateSettings = GateSettings(), horizon: float = 2.0):
        self.settings = settings
        self.horizon = horizon
        self._t: deque[float] = deque()
        self._y: deque[float] = deque()
        self._highs: deque[tuple[float, float]] = deque()   # sliding maximum: (t, y), y decreasing
        self._lows: deque[tuple[float, float]] = deque()    # sliding minimum: (t, y), y increasing
        self._falls: deque[float] = deque(maxlen=settings.memory)
        self._largest = 0.0
        self._stroke: float | None = None
        self._last_beat: float | None = None
        self._jitter: float | None = None
        self._jitter_at = -math.inf
        self._jitter_n = 0
        self.last_sample = -math.inf
        self._seen_from: float | None = None   # the first sample ever
        self._last_bottom = -math.inf           # the last bottom asked about
        self.samples = 0
        self.beats = 0
        self.prior = False   # the tempo is known before any beat (the score's): timing judged at once

    # -- learning --------------------------------------------------------------
    def sample(self, t: float, y: float) -> None:
        if self._seen_from is None:
            self._seen_from = t
        self.samples += 1
        self._t.append(t)
        self._y.append(y)
        self.last_sample = t
        while self._highs and self._highs[-1][1] <= y:
            self._highs.pop()
        self._highs.append((t, y))
        while self._lows and self._lows[-1][1] >= y:
            self._lows.pop()
        self._lows.append((t, y))
        start = t - self.horizon
        while self._t and self._t[0] < start:
            self._t.popleft()
            self._y.popleft()
        while self._highs[0][0] < start:
            self._highs.popleft()
        while self._lows[0][0] < start:
            self._lows.popleft()

    def range(self) -> float:
        """How far the hand went in the last ``horizon`` seconds."""
        return self._highs[0][1] - self._lows[0][1] if self._highs else 0.0

    def jitter(self, now: float) -> float:
        """Jitter of the recent samples, recomputed at most every half second
        (at every call while fewer than 32 samples say little)."""
        if self._jitter is None or now - self._jitter_at > 0.5 or self._jitter_n < 32:
            self._jitter = jitter(np.fromiter(self._y, float, len(self._y)))
            self._jitter_at, self._jitter_n = now, len(self._y)
        return self._jitter

    @property
    def stroke(self) -> float | None:
        """The conductor's typical stroke, once two beats have shown it."""
        return self._stroke

    def reference(self) -> float:
        """The stroke thresholds are fractions of: the typical stroke, but
        never under a third of the range the hand covered lately (so a few
        wobbles taken for beats at the start cannot make wobbles the norm)."""
        s = self.stroke
        return self.range() if s is None else max(s, self.settings.range_share * self.range())

    def hysteresis(self, now: float) -> float:
        """The turn that confirms a bottom or an apex, in the tracker's units."""
        return max(self.settings.hysteresis * self.reference(), 3.0 * self.jitter(now), 1e-12)

    def fall_into(self, bottom_t: float, level: float) -> float:
        """How far the hand fell into a bottom: from its highest point since
        the last beat (a dip that was no beat does not cut the stroke short).
        Before the first beat a fall from the very first sample is no
        stroke: where the hand came from is not known (0)."""
        # before the first beat, from the last bottom seen (the first bottoms
        # of a cold start must not all be measured from one early high point)
        since = self._last_beat if self._last_beat is not None else self._last_bottom
        self._last_bottom = bottom_t
        top, top_t = level, bottom_t
        for t, y in zip(self._t, self._y):
            if since < t <= bottom_t and y > top:
                top, top_t = y, t
        if self._last_beat is None and self._t and top_t == self._t[0] and self._seen_from == top_t:
            return 0.0
        return top - level

    # -- deciding --------------------------------------------------------------
    def accept(self, bottom_t: float, fall: float, now: float, period: float | None,
               expected: float | None = None) -> bool:
        """Is the bottom at ``bottom_t``, into which the hand fell ``fall``,
        a beat? ``period`` is the tempo estimate; ``expected`` the stroke
        the beat at this place in the bar usually has (with the meter known,
        :class:`~aria.intelligence.conductor.pattern.BarShape`): a dip after
        the rebound much smaller than that is no beat (a doubling), and a
        small inner beat is judged against its own place's strokes, not the
        downbeats' (a halving)."""
        s = self.settings
        if fall < s.jitter_floor * self.jitter(now):
            return False
        if self._last_beat is None:
            seen = now - self._seen_from if self._seen_from is not None else 0.0
            return (self.samples >= s.first_samples and seen >= s.first_seconds and fall >= s.first * self.range()
                    and fall >= s.first_floor * self.jitter(now))
        since = bottom_t - self._last_beat
        if since < 0.2:                          # 300 BPM: no conductor, a wobble
            return False
        ref = self.reference()
        if period is None or (self.beats < s.trusted and not self.prior):
            return fall >= s.unknown * ref
        phase = since / period
        if expected is not None and phase >= s.early_phase:
            if phase < s.place_until and fall < s.place_share * expected:
                return False
            ref = min(ref, expected)
        need = s.early if phase < s.early_phase else s.on_time if phase < 1.4 else s.overdue
        return fall >= need * ref

    def accepted(self, bottom_t: float, fall: float) -> None:
        self._falls.append(fall)
        self._stroke = statistics.median(self._falls) if len(self._falls) >= 2 else None
        # the largest strokes fade slowly, so a conductor who calms down is
        # soon full range again
        self._largest = max(fall, 0.985 * self._largest)
        self._last_beat = bottom_t
        self.beats += 1

    def dynamics(self, fall: float) -> float:
        """0..1: this stroke against the largest this conductor made lately."""
        return min(1.0, fall / self._largest) if self._largest > 0 else 1.0

    def dynamics_with(self, fall: float) -> float:
        """:meth:`dynamics` of a stroke as it will be once :meth:`accepted`
        has taken it among the largest."""
        largest = max(fall, 0.985 * self._largest)
        return min(1.0, fall / largest) if largest > 0 else 1.0

    def state(self, now: float, period: float, lost_after: float = 0.25) -> str:
        """``lost`` (no samples: the tracker lost the hand), ``stopped``
        (samples, but the hand has moved less than a stroke's worth for a
        beat and a half), ``beating`` or ``waiting`` (nothing learned yet)."""
        if now - self.last_sample > max(lost_after, 0.5 * period):
            return "lost"
        if self.stroke is None and self._last_beat is None:
            return "waiting"
        recent = [y for t, y in zip(self._t, self._y) if t >= now - 1.5 * period]
        moved = (max(recent) - min(recent)) if recent else 0.0
        overdue = self._last_beat is None or now - self._last_beat > 1.5 * period
        still = moved < self.settings.on_time * self.reference()
        return "stopped" if overdue and still else "beating"
