"""The tempo plan alone (pure): the score's marks scaled to the
performance's tempo, fermatas stretched or held, and the seconds between
beats on it."""

from __future__ import annotations

from dataclasses import replace

import pytest

from aria.intelligence.score.performance import SCORES_DIR
from aria.intelligence.score.player import prepare
from aria.intelligence.score.tempo import TempoPlan


@pytest.fixture(scope="module")
def mattinata(score_cache, actors):
    performance, score, _ = prepare(SCORES_DIR / "mattinata" / "performance.toml", actors)
    # one mark, one fermata on a note at beat 10 lasting 1.5 quarters: every number below by hand
    notes = (replace(score.vocal[0].notes[0], beat=10.0, duration=1.5, fermata=True),)
    score = replace(score, tempos=((0.0, 60.0),), fermatas=(10.0,), vocal=(replace(score.vocal[0], notes=notes),))
    return performance, score


def test_a_stretched_fermata_slows_its_note_and_comes_back(mattinata):
    performance, score = mattinata
    plan = TempoPlan.of(score, replace(performance, tempo=120.0, fermata="stretch", fermata_stretch=2.0))
    assert plan.events == ((0.0, 120.0), (10.0, 60.0), (11.5, 120.0))
    assert plan.bpm_at(5.0) == 120.0 and plan.bpm_at(10.5) == 60.0 and plan.bpm_at(12.0) == 120.0
    assert plan.index_after(10.0) == 2 and plan.index_after(-1.0) == 0
    # 10 beats at 120, 1.5 at 60, 0.5 at 120
    assert plan.seconds(0.0, 12.0) == pytest.approx(5.0 + 1.5 + 0.25)


def test_a_held_fermata_stops_the_clock_and_adds_no_time(mattinata):
    performance, score = mattinata
    plan = TempoPlan.of(score, replace(performance, tempo=None, fermata="hold"))
    assert plan.events == ((0.0, 60.0), (11.5 - 1e-6, 0.0))
    assert plan.bpm_at(12.0) == 60.0                       # the hold is not a tempo
    assert plan.seconds(0.0, 12.0) == pytest.approx(12.0)
    assert TempoPlan.of(score, replace(performance, tempo=None, fermata="ignore")).events == ((0.0, 60.0),)
