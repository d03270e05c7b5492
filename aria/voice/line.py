"""A singer's line for the synthesizer, from the lip-sync's own placements.

The mouth and the voice read one timeline: the score player's
:class:`~aria.intelligence.score.singing.SingerTrack` places each shape with the
phoneme sung there (consonants before the vowel, the vowel on the note);
:class:`LineBuilder` turns those same placements into phones, and the
notes into tones (pitch in the singer's octave and range, loudness,
portamento on slurred leaps). Offline renders run the placement frame by
frame exactly as the show does (:func:`conducted_lines`), so the voice's
vowels start where the video's mouths open; ``aria sing`` places on the
score's tempo; live, the player hands each placement over as it makes it."""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace

from aria.intelligence.score.lipsync import LipTrack, Placed, Syllable
from aria.intelligence.score.musicxml import Score, VocalPart
from aria.voice.synth import BreathSound, Phone, Tone
from aria.voice.types import VoiceType

DEFAULT_LEVEL = 0.62          # an unmarked part: mezzo-forte-ish on music21's volume scale
LEAP = 3                      # semitones: a slurred interval this wide or wider glides


@dataclass(frozen=True)
class SingerSpec:
    """Who sings what: the actor, its voice, the part and its lip-sync track,
    and the pitch each note is sung at (octave and range applied)."""

    actor: str
    voice: VoiceType
    part: VocalPart
    track: LipTrack
    pitches: tuple[int, ...]
    group: str = "Labial"
    levels: tuple[float, ...] = ()       # the dynamic mark in force at each note (0–1)

    def tone(self, i: int, start: float, end: float, gesture: float = 0.5) -> Tone:
        """Note ``i`` as a tone from ``start`` to ``end`` (seconds; inf:
        held), louder or softer with the conductor's ``gesture`` (0–1)."""
        notes = self.part.notes
        n, prev = notes[i], notes[i - 1] if i > 0 else None
        glide = (prev is not None and prev.slur and abs(prev.end - n.beat) < 1e-6
                 and abs(self.pitches[i] - self.pitches[i - 1]) >= LEAP)
        level = self.levels[i] if self.levels else DEFAULT_LEVEL
        louder = 0.8 + 0.4 * gesture
        return Tone(start, float(self.pitches[i]), float(min(1.0, max(0.15, level * louder))), glide,
                    end - start if math.isfinite(end) else math.inf)


def dynamic_levels(part: VocalPart) -> tuple[float, ...]:
    """The dynamic mark in force at each note (unmarked: :data:`DEFAULT_LEVEL`)."""
    out, level = [], DEFAULT_LEVEL
    for n in part.notes:
        level = n.dynamic if n.dynamic is not None else level
        out.append(level)
    return tuple(out)


def sung_pitches(part: VocalPart, voice: VoiceType, shift: int) -> tuple[tuple[int, ...], list[str]]:
    """Each note's sung MIDI pitch: written + ``shift`` (a tenor's plain
    treble clef an octave down), moved by octaves into the voice's range;
    one warning for the notes moved, naming their bars."""
    out: list[int] = []
    moved: list[tuple[int, str]] = []
    for n in part.notes:
        p = n.pitch + shift
        q = p
        while q < voice.low:
            q += 12
        while q > voice.high:
            q -= 12
        if q < voice.low:              # a range narrower than an octave cannot happen (parse_singing)
            q = voice.low
        if q != p:
            moved.append((n.bar, "up" if q > p else "down"))
        out.append(q)
    warnings = []
    if moved:
        bars = sorted({b for b, _ in moved})
        shown = ", ".join(str(b) for b in bars[:8]) + (" …" if len(bars) > 8 else "")
        warnings.append(f"{part.name}: {len(moved)} note{'s' if len(moved) > 1 else ''} outside the "
                        f"{voice.name}'s range ({_name(voice.low)}–{_name(voice.high)}) sung an octave "
                        f"{'up' if moved[0][1] == 'up' else 'down'} or more (bar{'s' if len(bars) > 1 else ''} {shown})")
    return tuple(out), warnings


def _name(pitch: int) -> str:
    return ("C", "C#", "D", "Eb", "E", "F", "F#", "G", "Ab", "A", "Bb", "B")[pitch % 12] + str(pitch // 12 - 1)


@dataclass
class LineBuilder:
    """Collects one singer's placements and breaths; makes the tones."""

    spec: SingerSpec
    phones: list[Phone] = field(default_factory=list)
    breaths: list[BreathSound] = field(default_factory=list)
    onsets: dict[int, float] = field(default_factory=dict)     # event index → its first vowel's start
    placed: list[Placed] = field(default_factory=list)

    def add(self, p: Placed) -> Phone:
        """One placement (its start as the mouth got it)."""
        self.placed.append(p)
        if p.kind == "vowel":
            phone = Phone(p.start, p.phoneme or "a", "vowel")
            # the first vowel placed for a syllable is its onset (a diphthong's
            # tail comes later under the same number)
            if p.event >= 0 and p.event not in self.onsets and \
                    isinstance(self.spec.track.events[p.event], Syllable):
                self.onsets[p.event] = p.start
        elif p.kind == "consonant":
            phone = Phone(p.start, p.phoneme, "consonant")
        else:
            phone = Phone(p.start, "", "rest")
        self.phones.append(phone)
        return phone

    def add_breath(self, start: float, onset: float) -> BreathSound:
        b = BreathSound(start, start + 0.85 * (onset - start))
        self.breaths.append(b)
        return b

    def vowel_onsets(self) -> dict[float, float]:
        """Beat of each syllable → where its vowel was placed (seconds)."""
        events = self.spec.track.events
        return {events[k].beat: t for k, t in self.onsets.items()}

    def tones(self, time_of: Callable[[float], float], gesture: Callable[[float], float] | None = None) -> list[Tone]:
        """A tone per note: the syllable's first note where its vowel was
        placed, melisma notes where the clock has them."""
        return tones_for(self.spec, time_of, self.vowel_onsets(), gesture)


def tones_for(spec: SingerSpec, time_of: Callable[[float], float], onsets: dict[float, float] | None = None,
              gesture: Callable[[float], float] | None = None) -> list[Tone]:
    onsets = onsets or {}
    out: list[Tone] = []
    for i, n in enumerate(spec.part.notes):
        start = onsets.get(n.beat)
        if start is None:
            start = time_of(n.beat)
        if not math.isfinite(start):
            break                             # the clock never gets there (a hold at the end)
        out.append(spec.tone(i, start, time_of(n.end), 0.5 if gesture is None else gesture(start)))
    return out


def singer_specs(score: Score, tracks: dict[str, LipTrack], cast: Iterable[tuple[str, str, VoiceType, str]]
                 ) -> tuple[list[SingerSpec], list[str]]:
    """Specs for (actor, part name, voice, lip-sync group) of a cast."""
    specs: list[SingerSpec] = []
    warnings: list[str] = []
    for actor, part_name, voice, group in cast:
        part = score.part(part_name)
        pitches, w = sung_pitches(part, voice, part.octave_shift(voice.name))
        warnings.extend(f"{actor}: {x}" for x in w)
        specs.append(SingerSpec(actor, voice, part, tracks[part.name], pitches, group, dynamic_levels(part)))
    return specs, warnings


def realized_line(spec: SingerSpec, clock, breath=None, score: Score | None = None) -> LineBuilder:
    """A line placed with one beat → seconds map (``clock.time_of``: a
    finished clock, the score's :class:`TempoMap`) — ``aria sing``, tests —
    by the placer and breath rule the player uses."""
    from aria.intelligence.score.singing import SingerTrack

    singer = SingerTrack(spec.actor, spec.track, spec.group)
    builder = LineBuilder(spec)
    if breath is not None and score is not None:
        for start, onset in singer.breaths_due(clock, breath, score, -math.inf, math.inf):
            builder.add_breath(start, onset)
    for p, _ in singer.due(clock.time_of, math.inf):
        builder.add(p)
    return builder


def conducted_lines(specs: Sequence[SingerSpec], events: Sequence, settings, fps: float, frames: int,
                    start_beat: float = 0.0, breath=None, score: Score | None = None):
    """The placements a render makes, frame by frame: the recorded events
    due by each frame steer a conductor's clock, then every singer places
    what is due within the score player's horizon, as
    :meth:`~aria.intelligence.score.player.ScorePlayer.frame` does.
    Returns (a builder per singer, the conductor)."""
    from aria.intelligence.conductor.session import Conductor
    from aria.intelligence.score.singing import SingerTrack
    from aria.intelligence.devices.log import EventFeeder

    conductor = Conductor(settings)
    clock = conductor.clock
    singers = [SingerTrack(s.actor, s.track, s.group) for s in specs]
    builders = [LineBuilder(s) for s in specs]
    if start_beat:
        clock.locate(0.0, start_beat)
        for s in singers:
            s.seek(start_beat)
    feeder = EventFeeder(events, conductor.handle)
    horizon = 2.0 / fps
    for i in range(frames):
        t = i / fps
        feeder(t)
        limit = t + horizon
        if not clock.started(limit):
            continue
        for singer, builder in zip(singers, builders):
            if breath is not None and score is not None:
                for start, onset in singer.breaths_due(clock, breath, score, t, limit):
                    builder.add_breath(start, onset)
            for p, _ in singer.due(clock.time_of, limit):
                builder.add(replace(p, start=max(p.start, t)))
    return builders, conductor


def gesture_of(conductor) -> Callable[[float], float]:
    """The conductor's gesture size (0–1, 0.5 neutral) at a time, from its beats."""
    beats = [(b.time, b.dynamics) for b in conductor.beats]
    times = [t for t, _ in beats]

    def at(t: float) -> float:
        i = bisect.bisect_right(times, t) - 1
        return beats[i][1] if i >= 0 else 0.5
    return at
