"""One singer's lip-sync track and where a player is in it: what is due is
worked out from the clock as it is when asked. The score player hands what
is due to the compositor (mouth shapes) and to its listeners (the singing
voice); ``aria sing`` and the render's voice (:mod:`aria.voice.line`) place
their lines with the same scheduler, so lips and voice follow one placement."""

from __future__ import annotations

import math
from collections.abc import Callable

from aria.clock import MusicalClock
from aria.intelligence.score.lipsync import MIN_SHAPE, LipTrack, MouthPlacer, Placed, Silence, Syllable
from aria.intelligence.score.musicxml import Score
from aria.intelligence.score.performance import Breath


class SingerTrack:
    """The scheduler of ``actor``'s track; its mouth shapes go to ``group``."""

    def __init__(self, actor: str, track: LipTrack, group: str):
        self.actor, self.track, self.group = actor, track, group
        self.placer = MouthPlacer(track)
        self.position = 0            # the next event of the track
        self.phase = "lead"          # its lead-in consonants are placed first, then its body
        # entries: syllables after a silence (or the first) — breathe a beat
        # before, but never before the rest begins (the last note is sung out)
        events = track.events
        starts = [i for i, event in enumerate(events)
                  if isinstance(event, Syllable) and (i == 0 or isinstance(events[i - 1], Silence))]
        self.entries = [events[i].beat for i in starts]
        self.rest_starts = {events[i].beat: (events[i - 1].beat if i > 0 else -math.inf) for i in starts}
        self.next_entry = 0

    @property
    def done(self) -> bool:
        return self.position >= len(self.track.events)

    def seek(self, beat: float) -> None:
        self.placer = MouthPlacer(self.track)
        events = self.track.events
        self.position = next((i for i, e in enumerate(events) if e.beat >= beat - 1e-9), len(events))
        self.phase = "lead"
        self.next_entry = next((i for i, b in enumerate(self.entries) if b >= beat - 1e-9), len(self.entries))

    def due(self, time_of: Callable[[float], float], limit: float) -> list[tuple[Placed, float]]:
        """The shapes (with their phonemes) that start by ``limit``, placed
        now, each with the beat it belongs to."""
        events = self.track.events
        out: list[tuple[Placed, float]] = []
        while self.position < len(events):
            index = self.position
            if self.phase == "lead":
                placed = self.placer.lead(index, time_of, commit=False)
                due = placed[0].start if placed else time_of(events[index].beat)
                if not math.isfinite(due) or due > limit:
                    break
                out.extend((p, events[p.event].beat if p.event >= 0 else events[index].beat)
                           for p in self.placer.lead(index, time_of))
                self.phase = "body"
            else:
                due = time_of(events[index].beat)
                if not math.isfinite(due) or due > limit:
                    break
                out.extend((p, events[index].beat) for p in self.placer.body(index, time_of))
                self.position += 1
                self.phase = "lead"
        return out

    def breaths_due(self, clock: MusicalClock, breath: Breath, score: Score, t: float,
                    limit: float) -> list[tuple[float, float]]:
        """(start, onset) of the breaths before entries that start by
        ``limit``: ``breath.beats`` counted beats before the entry, never
        before its rest begins, and only with 150 ms or more to breathe."""
        out: list[tuple[float, float]] = []
        if not breath.beats:
            return out
        while self.next_entry < len(self.entries):
            entry = self.entries[self.next_entry]
            ahead = breath.beats * score.bar_at(entry).beat_unit     # counted beats → quarter notes
            when = clock.time_of(max(0.0, entry - ahead))
            rest = self.rest_starts.get(entry, -math.inf)
            if math.isfinite(rest):
                when = max(when, clock.time_of(rest) + MIN_SHAPE)
            if not math.isfinite(when) or when > limit:
                break
            self.next_entry += 1
            onset = clock.time_of(entry)
            if not math.isfinite(onset) or onset - max(when, t) < 0.15:
                continue          # no time left to breathe (a seek, a late start)
            out.append((max(when, t), onset))
        return out
