"""The conducted beat: how many beats a conductor gives a bar of each meter
and how long each is on the musical clock (quarter notes), SPEC §6.

The rule (:func:`conducted_beat`), as conductors beat:

- a **simple** meter in its printed unit: 2/4, 3/4, 4/4 in quarters, 2/2
  and 3/2 in halves;
- a **compound** meter (a numerator that is a multiple of 3 above 3) in
  dotted units, numerator/3 a bar: 6/8 in 2 dotted quarters, 9/8 in 3,
  12/8 in 4, 6/4 in 2 dotted halves; and 3/8 (3/16) in 1, a dotted
  quarter a bar;
- **unless slow**: when that dotted beat would come fewer than
  :data:`SLOW_BEAT_BPM` times a minute (6/8 with the eighths under 120 a
  minute) the conductor beats the printed unit instead, 6/8 in 6;
- an **irregular** meter (5/8, 7/8) in its printed unit (its 2+3 grouping
  is not in the meter: a performance file says it);
- a performance file's ``[conductor]`` overrides it all
  (:class:`BeatRule`): ``beat = "eighth"`` (every beat that note value: a
  slow 6/8 in 6) or ``beats_per_bar = 6`` (every bar in that many equal
  beats).

:class:`BeatGrid` is the score's bars laid out in conducted beats: where
each beat falls on the clock (meter changes at their bars; a pickup bar's
beats counted back from the first downbeat) and its place in its bar."""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Mapping, Sequence
import dataclasses
from dataclasses import dataclass

from aria.intelligence.conductor.pattern import MOST_BEATS

SLOW_BEAT_BPM = 40.0    # a dotted beat slower than this is beaten in its parts

# note values a performance file (or a log's header) may name, in quarter notes
NOTE_VALUES: dict[str, float] = {
    "whole": 4.0, "dotted-half": 3.0, "half": 2.0, "dotted-quarter": 1.5, "quarter": 1.0,
    "dotted-eighth": 0.75, "eighth": 0.5, "sixteenth": 0.25,
}

EPS = 1e-6


@dataclass(frozen=True)
class BeatRule:
    """How a performance is conducted: the meter's rule (both None), one
    note value for every beat (``beat``, a name of :data:`NOTE_VALUES`), or
    every bar in ``beats_per_bar`` equal beats."""

    beat: str | None = None
    beats_per_bar: int | None = None

    def __post_init__(self) -> None:
        if self.beat is not None and self.beat not in NOTE_VALUES:
            raise ValueError(f"beat must be one of {', '.join(NOTE_VALUES)}, got {self.beat!r}")
        n = self.beats_per_bar
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MOST_BEATS):
            raise ValueError(f"beats_per_bar must be a whole number from 1 to {MOST_BEATS}, got {n!r}")
        if self.beat is not None and n is not None:
            raise ValueError("give beat or beats_per_bar, not both")

    def header(self) -> dict:
        """What a recording's header says about how it was followed."""
        if self.beats_per_bar is not None:
            return {"beat": "score", "beats_per_bar": self.beats_per_bar}
        return {"beat": self.beat or "score"}


QUARTERS = BeatRule(beat="quarter")


def recorded_rule(header: Mapping) -> BeatRule | None:
    """The rule a recording was followed with, from its header: ``beat``
    (a note value, or ``"score"``: the performance's own rule, None here)
    and ``beats_per_bar``. An Aria log that says nothing was recorded when
    every ictus was a quarter note, and is replayed so; a file from
    elsewhere (CSV, a take) follows the score. A header that names
    something unknown is a ValueError."""
    if "aria_log" not in header and "beat" not in header:
        return None
    beat = header.get("beat", "quarter")
    per_bar = header.get("beats_per_bar")
    if per_bar is not None:
        return BeatRule(beats_per_bar=per_bar)
    if beat == "score":
        return None
    if not isinstance(beat, str):
        raise ValueError(f"the header's beat must be a note value or \"score\", got {beat!r}")
    return BeatRule(beat=beat)


@dataclass(frozen=True)
class BeatUnit:
    quarters: float     # one conducted beat, in quarter notes
    per_bar: int        # beats a full bar has


def conducted_beat(numerator: int, denominator: int, bpm: float | None = None,
                   rule: BeatRule = BeatRule()) -> BeatUnit:
    """The beat a conductor gives a bar of ``numerator/denominator`` at
    ``bpm`` quarter notes a minute (None: not slow), under ``rule`` (see
    the module's docstring)."""
    if numerator < 1 or denominator < 1:
        raise ValueError(f"a meter needs positive numbers, got {numerator}/{denominator}")
    printed = 4.0 / denominator
    bar = numerator * printed
    if rule.beats_per_bar is not None:
        return BeatUnit(bar / rule.beats_per_bar, rule.beats_per_bar)
    if rule.beat is not None:
        unit = NOTE_VALUES[rule.beat]
        return BeatUnit(unit, max(1, math.ceil(bar / unit - EPS)))
    compound = numerator % 3 == 0 and (numerator > 3 or denominator >= 8)
    if compound:
        dotted = 3.0 * printed
        if bpm is None or bpm / dotted >= SLOW_BEAT_BPM:
            return BeatUnit(dotted, numerator // 3)
    return BeatUnit(printed, numerator)


@dataclass(frozen=True)
class BeatGrid:
    """Where each conducted beat falls on the musical clock: beat ``i`` at
    ``positions[i]`` quarter notes (the last entry is the end of the last
    bar), ``places[i]`` its place in its bar (0 the downbeat) of
    ``bar_beats[i]`` beats. Fractions of a beat are on the line between two;
    before the first and after the last the beats go on at the nearest
    beat's length (with ``repeats``, the one bar it holds goes on bar by
    bar). An empty grid is a beat per quarter note from 0 with no
    bars (what a follower told no score counts)."""

    positions: tuple[float, ...] = ()
    places: tuple[int, ...] = ()
    bar_beats: tuple[int, ...] = ()
    repeats: bool = False   # the grid is one bar that goes on both ways, bar by bar (a meter without a score)

    def _interval(self, u: float) -> int:
        return min(max(math.floor(u), 0), len(self.positions) - 2)

    def _cycle(self, u: float) -> tuple[int, float]:
        """(bars before, beat in its bar) of beat ``u`` of a repeating grid."""
        n = len(self.positions) - 1
        k = math.floor(u / n)
        return k, u - k * n

    def beat(self, u: float) -> float:
        """The clock position (quarter notes) of conducted beat ``u``."""
        p = self.positions
        if len(p) < 2:
            return float(u)
        bars = 0
        if self.repeats:
            bars, u = self._cycle(u)
        i = self._interval(u)
        return bars * (p[-1] - p[0]) + p[i] + (u - i) * (p[i + 1] - p[i])

    def count(self, q: float) -> float:
        """Conducted beats at clock position ``q`` (the inverse of :meth:`beat`)."""
        p = self.positions
        if len(p) < 2:
            return float(q)
        before = 0
        if self.repeats:
            bar = p[-1] - p[0]
            bars = math.floor((q - p[0]) / bar)
            before, q = bars * (len(p) - 1), q - bars * bar
        i = min(max(bisect.bisect_right(p, q) - 1, 0), len(p) - 2)
        return before + i + (q - p[i]) / (p[i + 1] - p[i])

    def step(self, u: float) -> float:
        """Quarter notes in conducted beat ``u``."""
        p = self.positions
        if len(p) < 2:
            return 1.0
        if self.repeats:
            u = self._cycle(u)[1]
        i = self._interval(u)
        return p[i + 1] - p[i]

    def even_until(self, index: int, target: float) -> float:
        """``target``, or the first beat after ``index`` where the beats'
        length changes (a meter change) if that is sooner: the clock can aim
        at a beat along a straight line only while the beats are alike."""
        here = self.step(index)
        for k in range(index + 1, math.ceil(target)):
            if abs(self.step(k) - here) > 1e-9 * here:
                return float(k)
        return target

    def place(self, index: int) -> tuple[int, int] | None:
        """(place in its bar, beats in that bar) of beat ``index``; None for
        an empty grid. Past either end the last (first) bar's pattern goes on."""
        if not self.places:
            return None
        n = len(self.places)
        if index < 0:
            beats = self.bar_beats[0]
            return (self.places[0] + index) % beats, beats
        if index >= n:
            beats = self.bar_beats[-1]
            return (self.places[-1] + index - (n - 1)) % beats, beats
        return self.places[index], self.bar_beats[index]


def beat_grid(bars: Iterable[tuple[float, float, int, int, float | None]],
              rule: BeatRule = BeatRule()) -> BeatGrid:
    """The grid of a score's bars, each ``(start, length, numerator,
    denominator, bpm)`` in quarter notes (``bpm``: the quarter-note tempo
    the bar starts at, None: unknown), in order. A first bar shorter than
    its meter is a pickup: its beats are counted back from the next
    downbeat (an eighth's pickup in 6/8 in 2 has none: it is played on the
    preparation). Any other bar gets its beats from its start, as many as
    begin inside it."""
    positions: list[float] = []
    places: list[int] = []
    bar_beats: list[int] = []
    end = 0.0
    for k, (start, length, numerator, denominator, bpm) in enumerate(bars):
        unit = conducted_beat(numerator, denominator, bpm, rule)
        step = unit.quarters
        end = start + length
        # a pickup is shorter than its meter (not than its beats: a 5/8 in quarters is 3 beats of 2.5)
        if k == 0 and length < numerator * 4.0 / denominator - EPS:
            count = math.floor(length / step + EPS)
            where = [(end - j * step, unit.per_bar - j) for j in range(count, 0, -1)]
        else:
            count = max(1, math.ceil(length / step - EPS))
            where = [(start + j * step, j % unit.per_bar) for j in range(count)]
        for position, place in where:
            positions.append(position)
            places.append(place)
            bar_beats.append(unit.per_bar)
    if not positions:
        return BeatGrid()
    positions.append(max(end, positions[-1] + EPS))
    return BeatGrid(tuple(positions), tuple(places), tuple(bar_beats))


def parse_meter(text: str) -> tuple[int, int]:
    """A meter as a command line writes it: ``"6/8"`` → (6, 8); a bare
    number of beats is that many quarters (``"3"`` → (3, 4)). A numerator
    from 1 to :data:`MOST_BEATS` and a denominator 1, 2, 4, 8, 16 or 32,
    else a ValueError that says so."""
    top, slash, bottom = str(text).strip().partition("/")
    try:
        numerator, denominator = int(top), int(bottom) if slash else 4
    except ValueError:
        raise ValueError(f"meter must look like 3/4, got {text!r}") from None
    if not 1 <= numerator <= MOST_BEATS or denominator not in (1, 2, 4, 8, 16, 32):
        raise ValueError(f"meter must look like 3/4 with 1 to {MOST_BEATS} beats over 1, 2, 4, 8, 16 or 32, "
                         f"got {text!r}")
    return numerator, denominator


def meter_grid(numerator: int, denominator: int, bpm: float | None = None,
               rule: BeatRule = BeatRule()) -> BeatGrid:
    """The beats of a piece in one meter throughout, from 0 (a grid of one
    bar that repeats: past its end the bars, their beats and places go on alike), at ``bpm``
    quarter notes a minute (None: unknown), under ``rule`` — what a
    follower that knows a meter but no score counts."""
    bar = beat_grid([(0.0, numerator * 4.0 / denominator, numerator, denominator, bpm)], rule)
    # bar by bar both ways: a beat shorter than the rest (5/8 in quarters) comes in every bar
    return dataclasses.replace(bar, repeats=True)


def meter_changes_grid(changes: Sequence[tuple[float, int, int]], end: float,
                       tempos: Sequence[tuple[float, float]] = (), rule: BeatRule = BeatRule()) -> BeatGrid:
    """The beats of a piece whose meter changes, as a MIDI file's time
    signatures say: ``changes`` are ``(position, numerator, denominator)``
    in quarter notes, in order (before the first, 4/4: MIDI's default).
    Each meter's bars run from its change to the next (a change inside a
    bar cuts that bar short), the last meter's to ``end`` (at least one
    bar: past it its bars go on). ``tempos`` are ``(position, bpm)``
    quarter-note marks, in order: each bar is conducted at the mark it
    starts at (the first before it; none: unknown)."""
    marks = [(0.0, 4, 4)] if not changes or changes[0][0] > EPS else []
    marks += [(float(q), n, d) for q, n, d in changes]
    bars: list[tuple[float, float, int, int, float | None]] = []
    for k, (start, numerator, denominator) in enumerate(marks):
        bar = numerator * 4.0 / denominator
        until = marks[k + 1][0] if k + 1 < len(marks) else max(end, start + bar)
        while start < until - EPS:
            length = min(bar, until - start) if k + 1 < len(marks) else bar
            bars.append((start, length, numerator, denominator, _mark_at(tempos, start)))
            start += length
    return beat_grid(bars, rule)


def _mark_at(tempos: Sequence[tuple[float, float]], position: float) -> float | None:
    """The quarter-note tempo at ``position`` (the last mark at or before it, else the first)."""
    if not tempos:
        return None
    before = [bpm for q, bpm in tempos if q <= position + EPS]
    return before[-1] if before else tempos[0][1]


def note_value_of(quarters: float) -> str | None:
    """The name in :data:`NOTE_VALUES` of a beat ``quarters`` long, None
    when it is no single note value (a 4/4 bar in 5)."""
    return next((name for name, q in NOTE_VALUES.items() if abs(q - quarters) < EPS), None)
