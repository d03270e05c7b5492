"""Chasing cues (pure functions): which earlier cues stand at a start
point, and how long ago they were on the score's tempo plan."""

from __future__ import annotations

import pytest

from aria.intelligence.score.chase import seconds_between, standing_cues
from aria.intelligence.score.performance import Cue


def cue(beat, kind, actor="A", name="", group=None, value=0.0):
    return Cue(at=f"{beat}", beat=beat, kind=kind, actor=actor, name=name, group=group, value=value)


def test_seconds_between_beats_follow_the_tempo_changes():
    plan = [(0.0, 120.0), (8.0, 60.0), (12.0, 90.0)]
    assert seconds_between(plan, 0.0, 8.0, 120.0) == pytest.approx(4.0)
    assert seconds_between(plan, 6.0, 10.0, 120.0) == pytest.approx(1.0 + 2.0)     # 2 beats at 120, 2 at 60
    assert seconds_between(plan, 4.0, 14.0, 120.0) == pytest.approx(2.0 + 4.0 + 2 * 60 / 90)
    assert seconds_between(plan, 12.0, 12.0, 120.0) == 0.0
    assert seconds_between(plan, 9.0, 8.5, 120.0) == 0.0            # never negative


def test_a_change_at_the_start_beat_counts_and_one_at_the_end_does_not():
    plan = [(4.0, 60.0), (8.0, 240.0)]
    assert seconds_between(plan, 4.0, 8.0, 120.0) == pytest.approx(4.0)
    assert seconds_between(plan, 0.0, 4.0, 120.0) == pytest.approx(2.0)


def test_a_held_fermata_adds_no_time_and_keeps_the_tempo():
    # the player's plan for a held fermata: bpm 0 at the end of the held note
    plan = [(0.0, 100.0), (5.999999, 0.0)]
    assert seconds_between(plan, 0.0, 10.0, 100.0) == pytest.approx(6.0)
    # a stretched fermata (slower over the note, back after it) does add time
    stretched = [(0.0, 100.0), (6.0, 50.0), (7.0, 100.0)]
    assert seconds_between(stretched, 0.0, 10.0, 100.0) == pytest.approx(3.6 + 1.2 + 1.8)


def test_the_last_cue_of_each_kind_and_place_stands():
    cues = [
        cue(0, "camera", None, "wide"),
        cue(0, "action", "A", "sleep", "Head"),
        cue(0, "transparency", "A", group="Eyes", value=0.6),
        cue(4, "camera", None, "stage"),
        cue(4, "action", "B", "look", "Head"),        # another actor's group: both stand
        cue(6, "animation", "A", "bow"),
        cue(8, "action", "A", "happy", "Mood"),
        cue(10, "stop", "A", group="Mood"),            # the stop supersedes "happy"
        cue(12, "animation", "A", "open_arms"),
        cue(14, "transparency", "A", group="Eyes", value=1.0),
        cue(16, "camera", None, "face"),               # at the start point: played, not chased
    ]
    standing = standing_cues(cues, 16.0)
    assert [(c.kind, c.actor, c.name or c.group) for c in standing] == [
        ("action", "A", "sleep"),
        ("camera", None, "stage"),
        ("action", "B", "look"),
        ("stop", "A", "Mood"),
        ("animation", "A", "open_arms"),
        ("transparency", "A", "Eyes"),
    ]
    assert standing[-1].value == 1.0
    assert standing_cues(cues, 0.0) == ()


def test_a_later_action_in_the_same_group_supersedes_the_earlier():
    cues = [cue(0, "action", "A", "sleep", "Head"), cue(2, "action", "A", "wake", "Head"),
            cue(3, "action", "A", "nod", "Other")]
    assert [c.name for c in standing_cues(cues, 5.0)] == ["wake", "nod"]
    assert [c.name for c in standing_cues(cues, 2.0)] == ["sleep"]
