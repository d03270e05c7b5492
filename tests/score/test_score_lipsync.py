"""Mouth shapes timed like a singer, on the five real scores and in the
pure timing functions, at the printed tempo and under a changing clock."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aria.clock import MusicalClock
from aria.intelligence.score.lipsync import (MIN_CONSONANT, Consonant, MouthPlacer, Silence, Syllable,
                                             TempoMap, cues, fit_consonants, realize, vowel_shapes)

from score_fixtures import FRAME, SHARED, silences, timing_violations


@pytest.mark.parametrize("name", sorted(SHARED))
def test_singing_rules_hold_on_every_shared_score(loaded, name):
    score, tracks = loaded(name)
    tempo = TempoMap.of(score)
    for part, track in tracks.items():
        placed = realize(track, tempo.time_of)
        assert timing_violations(track, tempo.time_of, placed) == [], (name, part)
        # every sung note: its syllable's vowel on its onset, or the vowel of a melisma showing
        notes = sum(len(s.notes) for s in track.syllables)
        sung = [n for p in score.vocal if p.name == part for n in p.notes]
        assert notes == len(sung), "every note of the part belongs to a syllable"
        assert len(silences(track)) >= 3, "phrases end in rests that close the mouth"
        kinds = {p.kind for p in placed}
        assert kinds == {"vowel", "consonant", "rest"}


@pytest.mark.parametrize("name", sorted(SHARED))
def test_onsets_stay_on_the_notes_when_the_tempo_changes_mid_phrase(loaded, name):
    """±20 %: the clock speeds up in the middle of the first phrase and
    slows down in the middle of a later one."""
    score, tracks = loaded(name)
    track = next(iter(tracks.values()))
    syl = track.syllables
    bpm = score.tempos[0][1]
    clock = MusicalClock()
    clock.start(0.0, 60.0 / bpm)
    fast = clock.time_of(syl[3].beat + 0.25)              # between two notes of the first phrase
    clock.set_tempo(fast, 60.0 / (bpm * 1.2))
    slow = clock.time_of(syl[len(syl) // 2].beat + 0.1)
    clock.set_tempo(slow, 60.0 / (bpm * 0.8))
    placed = realize(track, clock.time_of)
    assert timing_violations(track, clock.time_of, placed) == []
    for k, e in enumerate(track.events):
        if isinstance(e, Syllable):
            first = min(p.start for p in placed if p.event == k and p.kind == "vowel")
            assert abs(first - clock.time_of(e.beat)) <= FRAME
    # and the same track at the printed tempo really is different in seconds
    nominal = realize(track, TempoMap.of(score).time_of)
    assert max(abs(a.start - b.start) for a, b in zip(placed, nominal)) > 0.5


def test_consonants_at_their_nominal_length_when_there_is_room():
    lead = (Consonant("FV", 80.0), Consonant("L", 80.0))
    placed = fit_consonants(lead, onset=10.0, earliest=9.0)
    assert placed == [("FV", pytest.approx(9.84)), ("L", pytest.approx(9.92))]


def test_squeezed_consonants_shrink_in_proportion_but_not_below_40_ms():
    lead = (Consonant("MBP", 95.0), Consonant("etc", 80.0))
    placed = fit_consonants(lead, onset=1.0, earliest=1.0 - 0.105)          # 105 ms of room for 175
    starts = [t for _, t in placed]
    assert starts[0] == pytest.approx(1.0 - 0.105)
    lengths = [starts[1] - starts[0], 1.0 - starts[1]]
    assert lengths[0] == pytest.approx(0.095 * 0.6) and lengths[1] == pytest.approx(0.080 * 0.6)
    assert min(lengths) >= MIN_CONSONANT


def test_too_little_room_drops_the_least_visible_consonant_first():
    lead = (Consonant("etc", 80.0), Consonant("MBP", 95.0), Consonant("etc", 80.0))
    placed = fit_consonants(lead, onset=2.0, earliest=2.0 - 0.05)           # room for one, squeezed
    assert placed == [("MBP", pytest.approx(1.95))]
    assert fit_consonants(lead, onset=2.0, earliest=2.0 - 0.03) == []       # not even 40 ms: none
    assert fit_consonants(lead, onset=2.0, earliest=2.5) == []


def test_previous_vowel_keeps_its_minimum():
    # two fast syllables "ba ba": 60 ms notes leave the consonant 0 room after
    # the first vowel's own (shorter-than-70 ms) minimum — the b is dropped
    from aria.intelligence.score.lipsync import LipTrack
    a = Syllable(0.0, 0.1, "ba", ("b", "a"), (Consonant("MBP", 95.0),), ("AI",), 0, (0.0,), 1)
    b = Syllable(0.1, 1.1, "ba", ("b", "a"), (Consonant("MBP", 95.0),), ("AI",), 0, (0.1,), 1)
    end = Silence(1.1, 1.1, ())
    track = LipTrack("v", "it", "rules", (a, b, end))
    seconds = TempoMap(((0.0, 100.0),))                   # a beat is 0.6 s: note a lasts 60 ms
    placed = realize(track, seconds.time_of)
    assert [(p.shape, p.kind) for p in placed if p.event == 1] == [("AI", "vowel")]
    assert timing_violations(track, seconds.time_of, placed) == []
    # with 200 ms notes the b fits in full before the second vowel
    slow = TempoMap(((0.0, 30.0),))                       # 0.1 beat = 200 ms
    placed = realize(track, slow.time_of)
    mbp = [p for p in placed if p.event == 1 and p.kind == "consonant"]
    assert [p.shape for p in mbp] == ["MBP"] and mbp[0].start == pytest.approx(0.2 - 0.095)


def test_rests_close_short_pauses_hold(loaded):
    score, tracks = loaded("mattinata")
    track = tracks["Flute"]
    tempo = TempoMap.of(score)
    out = cues(realize(track, tempo.time_of), tempo.time_of(score.length))
    for s in silences(track):
        at = tempo.time_of(s.beat) + 0.071
        showing = next(c for c in out if c.start <= at < c.end)
        assert showing.value == "rest", (s, showing)
    assert out[-1].value == "rest"
    # gaps shorter than 120 ms are not silences: the voice holds through them
    for a, b in zip(track.events, track.events[1:]):
        if isinstance(a, Syllable) and isinstance(b, Syllable) and b.beat > a.end:
            assert tempo.time_of(b.beat) - tempo.time_of(a.end) < 0.120


def test_vowel_onsets_in_beats_consonant_lengths_in_milliseconds(loaded):
    _, tracks = loaded("serment")
    for e in tracks["Soprano"].events:
        for c in e.lead:
            assert 70.0 <= c.ms <= 100.0
        assert isinstance(e.beat, float)


def test_melisma_holds_the_vowel(loaded):
    score, tracks = loaded("mattinata")
    bian = next(s for s in tracks["Flute"].syllables if s.text == "bian")
    assert len(bian.notes) == 3 and bian.vowels == ("AI",)
    assert [c.shape for c in bian.lead] == ["MBP", "etc"]                    # b, j
    tempo = TempoMap.of(score)
    out = cues(realize(tracks["Flute"], tempo.time_of))
    t0, t1 = tempo.time_of(bian.beat), tempo.time_of(bian.end)
    inside = [c for c in out if c.start < t1 - 0.1 and c.end > t0 + 1e-6]
    assert [c.value for c in inside] == ["AI"]


def test_elided_and_diphthong_vowels():
    assert vowel_shapes(["e", "a"]) == (("E", "AI"), 1)       # "de al": the e passes, the a is held
    assert vowel_shapes(["a", "u"]) == (("AI", "U"), 0)       # "L'au": a held, u at the end
    assert vowel_shapes(["aɪ"]) == (("AI", "E"), 0)
    assert vowel_shapes(["o", "o"]) == (("O",), 0)


def test_placer_lead_can_look_without_committing(loaded):
    score, tracks = loaded("mattinata")
    track = tracks["Flute"]
    tempo = TempoMap.of(score)
    placer = MouthPlacer(track)
    looked = placer.lead(0, tempo.time_of, commit=False)
    assert placer.lead(0, tempo.time_of) == looked
    assert realize(track, tempo.time_of)[:len(looked)] == looked


_SHAPES = st.sampled_from(["MBP", "FV", "WQ", "L", "etc"])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(_SHAPES, st.floats(70.0, 100.0)), max_size=5), st.floats(-0.1, 0.6))
def test_fit_consonants_properties(lead, room):
    """Whatever the room: back to back, ending on the onset, never before
    the earliest start, never under 40 ms, nominal when there is room, and
    the shapes kept are in their sung order."""
    consonants = [Consonant(s, ms) for s, ms in lead]
    onset = 5.0
    placed = fit_consonants(consonants, onset, onset - room)
    starts = [t for _, t in placed]
    ends = starts[1:] + [onset]
    assert all(b - a >= MIN_CONSONANT - 1e-9 for a, b in zip(starts, ends))
    assert all(t >= onset - room - 1e-9 for t in starts)
    assert starts == sorted(starts)
    shapes = [s for s, _ in placed]
    it = iter(c.shape for c in consonants)
    assert all(any(s == c for c in it) for s in shapes)          # a subsequence of the lead
    total = sum(c.ms for c in consonants) / 1000.0
    if room >= total:
        assert len(placed) == len(consonants)
        assert starts and starts[0] == pytest.approx(onset - total) or not consonants
