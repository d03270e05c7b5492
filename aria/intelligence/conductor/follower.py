"""Beat and tempo following: baton samples, taps and external beats in,
beats out, the musical clock steered (SPEC §6).

A beat's *sound* time is its ictus plus the profile's anticipation
(conductors lead the sound by 50–150 ms), so a beat is usually known before
the music must play it and the clock can be on time. After every beat the
clock is planned to meet the conductor's line ``catch_up`` beats later
(phase corrections spread over two beats, so one hurried beat moves the
music half as much) — or ``catch_up_after_change`` beats (one) when this beat
changed the tempo estimate, since a conductor who moves on means it; in ``hold`` mode it
never runs more than ``hold_beats`` past the beat that should follow the last
conducted one (one missed beat is played through at tempo), so when the beats
stop the music waits (fermata) and continues with the next ictus."""

from __future__ import annotations

import math
from dataclasses import dataclass

from aria.clock import MusicalClock
from aria.intelligence.conductor.gesture import StrokeGate
from aria.intelligence.conductor.ictus import IctusDetector, Preparation
from aria.intelligence.conductor.meter import BeatGrid
from aria.intelligence.conductor.pattern import MOST_BEATS, BarShape, subdivision
from aria.intelligence.conductor.tempo import TempoEstimator, fold_period


@dataclass(frozen=True)
class Beat:
    """One conducted beat."""

    time: float          # when it should sound (ictus + anticipation)
    ictus: float         # when the baton (or tap) marked it
    detected_at: float   # when it became known
    index: int           # conducted beat number (0 the first of the score's grid)
    bpm: float           # tempo estimate after this beat, in conducted beats a minute
    dynamics: float      # 0..1 from the stroke size (taps: the last value)
    position: float | None = None   # where it is on the musical clock (quarter notes)

    def as_dict(self) -> dict:
        return {"time": self.time, "ictus": self.ictus, "detected_at": self.detected_at,
                "index": self.index, "bpm": self.bpm, "dynamics": self.dynamics, "position": self.position}


ANTICIPATION_RANGE = (-1.0, 1.0)     # seconds the sound may lead (or lag) the ictus


@dataclass(frozen=True)
class FollowerSettings:
    """``min_rise``, ``prep_travel`` and ``dynamics_scale`` are in the
    tracker's units; left out (None), they are learned from the conductor
    (:mod:`aria.intelligence.conductor.gesture`), which is what works for
    any tracker. Given, they are fixed thresholds, as for a metric tracker
    whose user knows the baton."""

    anticipation: float = 0.1
    min_rise: float | None = None
    refractory: float = 0.25
    fit_window: float = 0.06
    prep_travel: float | None = None
    bpm_range: tuple[float, float] = (30.0, 200.0)
    max_change: float = 0.3
    tempo_trend: float = 0.5       # 0: plain median; 1: follow the recent intervals' trend fully
    initial_bpm: float = 90.0
    catch_up: float = 2.0              # beats over which a phase error is spread
    catch_up_after_change: float = 1.0   # … and after a tempo change, which is followed at once
    on_stop: str = "hold"          # or "continue"
    hold_beats: float = 1.0
    dynamics_scale: float | None = None   # stroke height that is full dynamics (None: the conductor's largest)
    meter: int | None = None       # beats per bar (the score's meter): each place in the bar has its own stroke
    expected_bpm: float | None = None   # the score's tempo: a prior against half and double tempo
    grid: BeatGrid | None = None   # where each conducted beat is on the clock (None: one a quarter note)

    def __post_init__(self) -> None:
        if self.on_stop not in ("hold", "continue"):
            raise ValueError(f"on_stop must be 'hold' or 'continue', got {self.on_stop!r}")
        lo, hi = self.bpm_range
        if not 0 < lo < hi:
            raise ValueError("bpm_range must be two increasing positive numbers")
        for name in ("min_rise", "prep_travel", "dynamics_scale"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                      or not 0 < value < math.inf):
                raise ValueError(f"{name} must be a positive number (or left out to learn it), got {value!r}")
        if self.meter is not None and (isinstance(self.meter, bool) or not isinstance(self.meter, int)
                                       or not 1 <= self.meter <= MOST_BEATS):
            raise ValueError(f"meter must be a number of beats per bar from 1 to {MOST_BEATS}, got {self.meter!r}")
        if self.expected_bpm is not None and (isinstance(self.expected_bpm, bool)
                                              or not isinstance(self.expected_bpm, (int, float))
                                              or not 1.0 <= self.expected_bpm <= 1000.0):
            raise ValueError(f"expected_bpm must be a number from 1 to 1000, got {self.expected_bpm!r}")
        if self.grid is not None and not isinstance(self.grid, BeatGrid):
            raise ValueError(f"grid must be a BeatGrid, got {type(self.grid).__name__}")
        for name in ("catch_up", "catch_up_after_change"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise ValueError(f"{name} must be a positive number of beats, got {value!r}")
        # Every other number: finite and in a range where the follower stays sane (NaN made 504 NaN beats).
        for name, (low, high) in _SETTING_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
                raise ValueError(f"{name} must be a number from {low:g} to {high:g}, got {value!r}")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                   for v in self.bpm_range):
            raise ValueError("bpm_range must be two increasing positive numbers")


def prior_range(bpm_range: tuple[float, float], expected_bpm: float | None,
                factor: float = 1.8) -> tuple[float, float]:
    """The tempi a follower may settle on: ``bpm_range``, narrowed to within
    ``factor`` of the score's tempo when it is known (a conductor takes a
    piece faster or slower, not at double or half its tempo: that is a
    rebound counted as a beat, or every other beat missed)."""
    lo, hi = bpm_range
    if expected_bpm is None:
        return lo, hi
    near = (max(lo, expected_bpm / factor), min(hi, expected_bpm * factor))
    return near if near[0] < near[1] else (lo, hi)


# (min_rise, prep_travel and dynamics_scale are in the tracker's own units, pixels
# included: only positive and finite, checked above)
_SETTING_RANGES: dict[str, tuple[float, float]] = {
    "anticipation": ANTICIPATION_RANGE, "refractory": (0.0, 5.0),
    "fit_window": (0.001, 1.0), "max_change": (0.0, 10.0),
    "tempo_trend": (0.0, 1.0), "initial_bpm": (1.0, 1000.0), "hold_beats": (0.0, 1000.0),
}


class BeatFollower:
    """Turns conductor input into :class:`Beat` objects and drives a clock."""

    def __init__(self, settings: FollowerSettings = FollowerSettings(), clock: MusicalClock | None = None):
        self.settings = settings
        self.clock = clock if clock is not None else MusicalClock()
        s = settings
        self.learning = s.min_rise is None   # thresholds from the conductor's own strokes
        self.gate = StrokeGate()
        self.detector = IctusDetector(min_rise=s.min_rise or 1e-9, refractory=s.refractory,
                                      fit_window=s.fit_window, prep_travel=s.prep_travel or math.inf,
                                      prep_bpm=(max(40.0, s.bpm_range[0]), min(200.0, s.bpm_range[1])))
        self.tempo = TempoEstimator(bpm_range=prior_range(s.bpm_range, s.expected_bpm), max_change=s.max_change,
                                    trend=s.tempo_trend)
        if s.expected_bpm is not None:
            # the score's tempo before any beat: the second bottom of a cold
            # start is judged against it (a rebound is no beat) and the gate
            # knows from the first beat how early is early
            self.tempo.prime(60.0 / s.expected_bpm)
            self.gate.prior = True
        self.bar = BarShape(s.meter) if s.meter is not None else None
        # conducted beats ↔ the clock's quarter notes; a source that keeps its
        # own time (MIDI clock, OSC beats with an index) counts quarters
        self.grid = s.grid if s.grid is not None else BeatGrid()
        self._shapes: dict[int, BarShape] = {}   # the grid's bars, by beats a bar
        self._set_aside: list[float] = []   # bottoms the gate rejected since the last beat
        self.beats: list[Beat] = []
        self.preparations: list[Preparation] = []
        self._index = -1
        self._dynamics = 0.5
        self._started = False
        self.extra_beats = 0   # bottoms ignored as too close to be beats
        self.rejected = 0      # bottoms the gate did not take for beats (rebounds, wobbles)

    @property
    def period(self) -> float:
        return self.tempo.period if self.tempo.period is not None else 60.0 / self.settings.initial_bpm

    # -- inputs --------------------------------------------------------------
    def sample(self, t: float, height: float) -> list[Beat]:
        """A baton sample: ``height`` is the vertical position, up positive,
        in any unit (metres, pixels with the sign flipped, frame fractions)."""
        s = self.settings
        if not (math.isfinite(t) and math.isfinite(height)) or t <= self.gate.last_sample:
            self.detector.ignored += 1
            return []
        self.gate.sample(t, height)
        if self.learning:
            self.detector.min_rise = self.gate.hysteresis(t)
        if s.prep_travel is None:
            # a preparation is most of what the hand covered lately: before the
            # music starts that is the preparation itself
            self.detector.prep_travel = max(0.6 * self.gate.range(), 2.0 * self.detector.min_rise)
        out: list[Beat] = []
        for found in self.detector.feed(t, height):
            if isinstance(found, Preparation):
                if not self._started:
                    self.preparations.append(found)
                    self._prepare(found)
                continue
            fall = found.size
            if self.learning:
                fall = self.gate.fall_into(found.time, found.level) if math.isfinite(found.level) else found.size
                shape = self._shape(self._index + 1) if self._started else None
                expected = shape[0].expected(shape[1]) if shape is not None else None
                if not self.gate.accept(found.time, fall, t, self.tempo.period, expected):
                    self.rejected += 1
                    self._set_aside.append(found.time)
                    self.detector.release()
                    continue
                self._subdivide(found.time, self._set_aside)
            dynamics = (min(1.0, fall / s.dynamics_scale) if s.dynamics_scale is not None
                        else self.gate.dynamics_with(fall))
            beat = self._beat(found.time + s.anticipation, found.time, t, dynamics)
            if beat is None:
                # too soon after the last beat for the tempo: an extra bottom, which
                # must not move the gate's idea of when the last beat was
                self._set_aside.append(found.time)
                self.detector.release()
                continue
            self.gate.accepted(found.time, fall)
            self._dynamics = dynamics
            self._set_aside = []
            shape = self._shape(beat.index)
            if shape is not None:
                shape[0].record(shape[1], fall)
            out.append(beat)
        return out

    def state(self, now: float) -> str:
        """What the hand is doing: ``beating``, ``stopped`` (the conductor
        holds still), ``lost`` (the tracker sends nothing: it lost the hand)
        or ``waiting`` (nothing seen yet)."""
        return self.gate.state(now, self.period)

    def tap(self, t: float) -> Beat | None:
        """A tap (key, pedal, MIDI note) marks a beat at its own time."""
        return self._beat(t, t, t, self._dynamics)

    def external_beat(self, t: float, now: float, period: float | None = None,
                      index: int | None = None) -> Beat | None:
        """A beat from a source that knows its tempo (MIDI clock, OSC
        /aria/beat): with a tempo or an index it counts quarter notes
        (MIDI's 24 clocks a quarter), whatever the score's meter; without
        either it is a tap."""
        if period is not None or index is not None:
            self._count_quarters()
        if period is not None and period > 0:
            self.tempo.prime(period)
        return self._beat(t, t, now, self._dynamics, index=index, trusted_period=period is not None)

    def _count_quarters(self) -> None:
        if not self.grid.positions:
            return
        if self._started:
            self._index = math.floor(self.grid.beat(self._index) + 1e-9)
        self.grid = BeatGrid()
        # the score's tempo prior was in conducted beats: a machine's quarters go by the plain range
        s = self.settings
        self.tempo = TempoEstimator(bpm_range=s.bpm_range, max_change=s.max_change, trend=s.tempo_trend)

    def set_tempo(self, now: float, bpm: float) -> None:
        """A tempo command (OSC, a MIDI fader), in quarter notes a minute as
        the score's marks are: the clock runs at ``bpm``, the follower
        expects the conducted beats that makes."""
        here = self.grid.count(self.clock.beat_at(now))
        period = fold_period(60.0 / bpm * self.grid.step(here), self.tempo.shortest, self.tempo.longest)
        self.tempo.prime(period)
        if self.clock.running(now):
            self.clock.set_tempo(now, self._clock_period(period, here))

    def start(self, now: float, beat: float = 0.0) -> None:
        """A start command: run from ``beat`` (on the clock, quarter notes)
        at the current tempo estimate."""
        self._started = True
        here = self.grid.count(beat)
        self._index = math.ceil(here - 1e-9) - 1
        self.tempo.reset(self.tempo.period)
        self.clock.start(now, self._clock_period(self.period, here), beat=beat, at=now)

    def stop(self, now: float) -> None:
        self.clock.stop(now)
        self._started = False
        self.tempo.reset(self.tempo.period)

    @property
    def dynamics(self) -> float:
        """The loudness the conductor asks for now, 0 to 1."""
        return self._dynamics

    def set_dynamics(self, value: float) -> None:
        self._dynamics = min(1.0, max(0.0, float(value)))

    # -- the logic -------------------------------------------------------------
    def _clock_period(self, period: float, at: float) -> float:
        """Seconds per quarter note when conducted beat ``at`` lasts ``period`` seconds."""
        return period / self.grid.step(at)

    def _shape(self, index: int) -> tuple[BarShape, int] | None:
        """The strokes of the bar beat ``index`` is in, and its place there
        (the settings' meter, else the grid's bars; None: no meter known)."""
        if self.bar is not None:
            return self.bar, index % self.bar.beats
        placed = self.grid.place(index)
        if placed is None:
            return None
        place, beats = placed
        if beats not in self._shapes:
            self._shapes[beats] = BarShape(beats)
        return self._shapes[beats], place

    def _subdivide(self, ictus: float, set_aside: list[float]) -> None:
        """With the meter known: the bottoms set aside since the last beat
        that divide the interval to this one evenly were beats too (small
        inner beats of the bar, followed so far only on the downbeats): the
        tempo is that many times faster, and this beat is that many beats on."""
        shape = self._shape(self._index + 1)
        if shape is None or not self.beats or not set_aside:
            return
        last = self.beats[-1].ictus
        period = self.tempo.period
        aside = [b for b in set_aside if b > last]
        k = subdivision(last, ictus, aside, shape[0].beats, self.tempo.shortest)
        if k > 1 and (period is None or period > 1.5 * (ictus - last) / k):
            self.tempo.prime((ictus - last) / k)

    def _prepare(self, prep: Preparation) -> None:
        period = fold_period(prep.period, self.tempo.shortest, self.tempo.longest)
        self.tempo.prime(period)
        self._started = True
        first = self._next_whole(prep.detected_at)
        self._index = first - 1
        self.clock.start(prep.detected_at, self._clock_period(period, first), beat=self.grid.beat(first),
                         at=prep.downbeat + self.settings.anticipation)
        self._cap(first)

    def _next_whole(self, now: float) -> int:
        """The next whole conducted beat from where the clock is at ``now``."""
        return math.ceil(self.grid.count(self.clock.beat_at(now)) - 1e-9)

    def _cap(self, index: int) -> None:
        if self.settings.on_stop == "hold":
            self.clock.hold(self.clock.committed, self.grid.beat(index + 1 + self.settings.hold_beats))

    def _beat(self, sound: float, ictus: float, now: float, dynamics: float,
              index: int | None = None, trusted_period: bool = False) -> Beat | None:
        s = self.settings
        clock = self.clock
        held = self._started and self._index >= 0 and not clock.running(now) and clock.rate_at(now) == 0.0
        before = self.tempo.period
        restart = not self._started or held   # the music sets off again: be on the beat at once
        if not self._started:
            # no preparation seen: the first beat starts the music at the last
            # tempo known, on the next whole beat of the clock (0 at the start,
            # where a stop left it otherwise)
            self._started = True
            self._index = self._next_whole(now) - 1
            self.tempo.reset(self.tempo.period)
            count = self.tempo.beat(sound)
        elif held:
            # after a fermata the next ictus releases the music; its long
            # interval says nothing about the tempo
            self.tempo.reset(self.tempo.period)
            count = self.tempo.beat(sound)
        else:
            count = self.tempo.beat(sound) if not trusted_period else self.tempo.mark(sound)
        if count == 0:
            self.extra_beats += 1
            return None
        self._index = index if index is not None else self._index + count
        period = self.period
        changed = restart or (before is not None and abs(period - before) > 0.05 * before)
        catch_up = s.catch_up_after_change if changed else s.catch_up
        grid = self.grid
        target = grid.even_until(self._index, self._index + catch_up)   # a meter change: aim at its bar
        catch_up = target - self._index
        cap = grid.beat(self._index + 1 + s.hold_beats) if s.on_stop == "hold" else None
        position = grid.beat(self._index)
        if not clock.started(now) and clock.beat_at(now) <= position:
            # still waiting for the downbeat: set off on it, not at once
            clock.start(now, self._clock_period(period, self._index), beat=position, at=sound)
            if cap is not None:
                clock.hold(now, cap)
        else:
            clock.plan(now, grid.beat(target), sound + catch_up * period, self._clock_period(period, target),
                       cap=cap)
        # a hurried beat at a fast tempo may come sooner than the configured refractory time
        self.detector.refractory = min(s.refractory, 0.6 * period)
        beat = Beat(time=sound, ictus=ictus, detected_at=now, index=self._index,
                    bpm=60.0 / period, dynamics=dynamics, position=position)
        self.beats.append(beat)
        return beat
