"""The tempo plan: the (beat, bpm) changes the score player makes when it
drives the clock itself (no conductor), worked out once from the score's
tempo marks and the performance's fermata rule. Pure data and arithmetic."""

from __future__ import annotations

from dataclasses import dataclass

from aria.intelligence.score.chase import EPS, seconds_between
from aria.intelligence.score.musicxml import Score
from aria.intelligence.score.performance import Performance

DEFAULT_BPM = 100.0      # a plan with no marks at all


def _mark_at(marks: list[tuple[float, float]], beat: float) -> float:
    bpm = marks[0][1]
    for mark_beat, value in marks:
        if mark_beat <= beat + EPS:
            bpm = value
    return bpm


@dataclass(frozen=True)
class TempoPlan:
    """(beat, bpm) changes in beat order; bpm 0 holds the clock (a held
    fermata, until the player's ``resume``)."""

    events: tuple[tuple[float, float], ...]

    @classmethod
    def of(cls, score: Score, performance: Performance) -> "TempoPlan":
        """The score's marks (scaled to the performance's tempo), and each
        fermata note slowed by the stretch factor, or held."""
        marks = list(score.tempos)
        if performance.tempo:
            ratio = performance.tempo / marks[0][1]
            marks = [(beat, bpm * ratio) for beat, bpm in marks]
        events = list(marks)
        lengths: dict[float, float] = {}
        for part in score.vocal:
            for note in part.notes:
                if note.fermata:
                    lengths[note.beat] = max(lengths.get(note.beat, 0.0), note.duration)
        for beat in score.fermatas:
            length = lengths.get(beat, 1.0)
            if performance.fermata == "stretch" and performance.fermata_stretch > 1.0:
                events.append((beat, _mark_at(marks, beat) / performance.fermata_stretch))
                events.append((beat + length, _mark_at(marks, beat + length)))
            elif performance.fermata == "hold":
                # bpm 0: the clock stops at the end of the held note until resume()
                events.append((beat + length - 1e-6, 0.0))
        events.sort()
        return cls(tuple(events))

    def bpm_at(self, beat: float) -> float:
        """The tempo at ``beat`` (a fermata's hold aside)."""
        bpm = self.events[0][1] if self.events else DEFAULT_BPM
        for event_beat, value in self.events:
            if event_beat <= beat + EPS and value > 0:
                bpm = value
        return bpm

    def index_after(self, beat: float) -> int:
        """The first change after ``beat`` (where a player located there goes on)."""
        return next((i for i, (event_beat, _) in enumerate(self.events) if event_beat > beat + EPS),
                    len(self.events))

    def seconds(self, start: float, end: float) -> float:
        """Seconds from beat ``start`` to ``end`` on this plan."""
        return seconds_between(self.events, start, end, self.bpm_at(start))
