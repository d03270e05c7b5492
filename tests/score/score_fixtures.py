"""Shared helpers of the score tests (a unique module name: no conftest
elsewhere can shadow it)."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from aria.intelligence.score.lipsync import (MIN_CONSONANT, MIN_SHAPE, LipTrack, Placed, Silence, Syllable,
                                             realize)

REPO = Path(__file__).resolve().parents[2]
# The five real (CC0) scores, all inside the repository so the tests run on a
# plain clone: two are the shipped performances' music, three are test data.
TEST_SCORES = REPO / "tests" / "data" / "scores"
SHARED = {
    "mattinata": REPO / "scores" / "mattinata" / "mattinata.mxl",
    "serment": REPO / "scores" / "le-serment" / "le-serment.mxl",
    "lost_chord": TEST_SCORES / "en_sullivan_the_lost_chord__openscore_lc6205441.mxl",
    "home": TEST_SCORES / "en_bishop_clari_home_sweet_home__openscore_lc6486038.mxl",
    "mignon": TEST_SCORES / "de_schubert_mignon_und_der_harfner_duet__openscore_lc5093434.mxl",
}
FRAME = 1.0 / 60.0
EPS = 1e-6
VOWELS = {"AI", "E", "O", "U"}


def shared(name: str) -> Path:
    return SHARED[name]


def timing_violations(track: LipTrack, time_of: Callable[[float], float],
                      placed: list[Placed] | None = None) -> list[str]:
    """Every way the placed shapes of ``track`` break the singing rules, as
    readable lines (empty when all hold):

    - every syllable has a vowel shape starting within one 60 fps frame of
      its onset, and every further note of a melisma finds a vowel showing;
    - its consonants start before the onset, after the previous event began;
    - every rest long enough to close shows the rest shape from its onset;
    - no shape is shorter than 70 ms, except consonants (never under 40 ms)
      and vowels of notes that are themselves shorter."""
    placed = realize(track, time_of) if placed is None else placed
    order = sorted(placed, key=lambda p: p.start)
    starts = [p.start for p in order]
    problems: list[str] = []
    events = track.events

    def showing(t: float) -> Placed | None:
        import bisect
        i = bisect.bisect_right(starts, t + EPS) - 1
        return order[i] if i >= 0 else None

    for k, e in enumerate(events):
        onset = time_of(e.beat)
        mine = [p for p in placed if p.event == k]
        if isinstance(e, Syllable):
            vowels = [p for p in mine if p.kind == "vowel"]
            if not vowels or abs(min(p.start for p in vowels) - onset) > FRAME:
                problems.append(f"syllable {k} {e.text!r} (bar {e.bar}): no vowel within a frame of {onset:.3f}s "
                                f"(vowels at {[round(p.start, 3) for p in vowels]})")
            for beat in e.notes[1:]:
                p = showing(time_of(beat))
                if p is None or p.kind != "vowel":
                    problems.append(f"melisma note at beat {beat} of {e.text!r}: shows {p}")
        else:
            rests = [p for p in mine if p.kind == "rest"]
            if not rests or abs(rests[0].start - onset) > FRAME:
                problems.append(f"silence {k} at {onset:.3f}s: mouth not closed ({rests})")
        prev_start = -math.inf
        if k > 0:
            prev = [p.start for p in placed if p.event == k - 1 and p.kind != "consonant"]
            prev_start = min(prev) if prev else -math.inf
        for p in mine:
            if p.kind == "consonant" and not (prev_start - EPS <= p.start < onset):
                problems.append(f"consonant {p.shape} of event {k} at {p.start:.3f}s not between "
                                f"{prev_start:.3f} and onset {onset:.3f}")
    for i, p in enumerate(order[:-1]):
        length = order[i + 1].start - p.start
        if p.kind == "consonant":
            floor = MIN_CONSONANT
        elif p.kind == "vowel" and isinstance(events[p.event], Syllable):
            e = events[p.event]
            floor = min(MIN_SHAPE, time_of(e.end) - time_of(e.beat))
        else:
            floor = MIN_SHAPE
        if length < floor - EPS:
            problems.append(f"{p.kind} {p.shape} at {p.start:.3f}s lasts {length * 1000:.1f} ms (< {floor * 1000:.0f})")
    return problems


def silences(track: LipTrack) -> list[Silence]:
    return [e for e in track.events if isinstance(e, Silence)]
