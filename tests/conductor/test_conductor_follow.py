"""Beat and tempo following on generated conductors: F-measure across
tempi, meters, rubato, noise, dropouts and sample rates; tempo steps; the
clock that the accompaniment reads; hold when the beats stop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aria.intelligence.conductor.fmeasure import f_measure
from aria.intelligence.conductor.follower import BeatFollower, FollowerSettings
from aria.intelligence.conductor.simulate import Conducting, simulate


def follow(c: Conducting, **settings) -> tuple[BeatFollower, object]:
    perf = simulate(c)
    f = BeatFollower(FollowerSettings(anticipation=c.lead, **settings))
    for t, pos in zip(perf.t, perf.pos):
        f.sample(float(t), float(pos[1]))
    return f, perf


CONDITIONS = [
    # bpm, meter, rate, lead, rubato, noise, dropout, burst
    (40, "4/4", 30, 0.15, 0.0, 0.001, 0.0, 0.0),
    (40, "3/4", 240, 0.05, 0.1, 0.003, 0.02, 0.0),
    (60, "6/8", 100, 0.10, 0.1, 0.002, 0.05, 0.1),
    (72, "2/4", 60, 0.15, 0.15, 0.002, 0.0, 0.0),
    (90, "3/4", 30, 0.08, 0.1, 0.002, 0.05, 0.1),
    (100, "4/4", 100, 0.10, 0.1, 0.002, 0.05, 0.1),
    (120, "6/8", 240, 0.12, 0.0, 0.003, 0.03, 0.0),
    (140, "2/4", 30, 0.06, 0.1, 0.002, 0.02, 0.1),
    (160, "4/4", 240, 0.15, 0.1, 0.002, 0.05, 0.0),
    (180, "3/4", 100, 0.10, 0.1, 0.002, 0.05, 0.1),
    (180, "2/4", 30, 0.05, 0.0, 0.001, 0.0, 0.0),
]


@pytest.mark.parametrize("bpm,meter,rate,lead,rubato,noise,dropout,burst", CONDITIONS)
@pytest.mark.parametrize("seed", [1, 2])
def test_f_measure_across_conditions(bpm, meter, rate, lead, rubato, noise, dropout, burst, seed):
    c = Conducting(bpm=bpm, meter=meter, rate_hz=rate, lead=lead, rubato=rubato, noise=noise,
                   dropout=dropout, burst=burst, bars=8 if bpm < 100 else 12, seed=seed * 1000 + bpm)
    f, perf = follow(c)
    estimated = [b.time for b in f.beats]
    assert f_measure(perf.sound_beats, estimated) >= 0.98
    # the clock started on the preparation and counted every beat
    assert f.preparations, "the preparatory gesture was seen"
    assert [b.index for b in f.beats] == sorted({b.index for b in f.beats})


def test_untrained_conductor_jitter_still_scores():
    # untrained: ~50 % more spread (Lee, Wolf, Borchers 2005)
    c = Conducting(bpm=96, meter="4/4", rate_hz=60, lead=0.05, jitter=0.018, rubato=0.05, bars=12, seed=7)
    f, perf = follow(c)
    assert f_measure(perf.sound_beats, [b.time for b in f.beats]) >= 0.98


def test_without_anticipation_the_beats_are_early():
    c = Conducting(bpm=100, lead=0.15, bars=8, seed=3)
    perf = simulate(c)
    f = BeatFollower(FollowerSettings(anticipation=0.0))
    for t, pos in zip(perf.t, perf.pos):
        f.sample(float(t), float(pos[1]))
    assert f_measure(perf.sound_beats, [b.time for b in f.beats]) < 0.2


def test_detection_delay_at_100_hz():
    c = Conducting(bpm=100, rate_hz=100, bars=8, seed=4)
    f, perf = follow(c)
    delays = [b.detected_at - b.ictus for b in f.beats]
    assert np.median(delays) <= 0.030


def test_dynamics_follow_stroke_size():
    c = Conducting(bpm=90, bars=8, seed=5, stroke=(0.05, 0.35))
    f, perf = follow(c)
    got = np.array([b.dynamics for b in f.beats])
    want = np.minimum(1.0, perf.sizes[: len(got)] / 0.4)
    assert np.corrcoef(got, want)[0, 1] > 0.95


def _clock_errors(f: BeatFollower, perf) -> np.ndarray:
    return np.array([f.clock.time_of(k) - perf.sound_beats[k] for k in range(len(perf.sound_beats) - 1)])


@pytest.mark.parametrize("factor", [1.2, 1 / 1.2, 0.8])
def test_tempo_step_accompaniment_lands_within_30ms_within_two_beats(factor):
    step = 16
    c = Conducting(bpm=100, rate_hz=100, bars=10, jitter=0.003, noise=0.001, steps=((step, factor),), seed=3)
    f, perf = follow(c)
    errors = _clock_errors(f, perf)
    # beat step+1 is the first that shows the change; two beats later the
    # clock (what the accompaniment plays by) is on the conductor again
    assert np.all(np.abs(errors[step + 3:]) <= 0.030), np.round(errors * 1000)
    assert np.all(np.abs(errors[4:step + 1]) <= 0.030)
    assert f.beats[-1].bpm == pytest.approx(100 * factor, rel=0.03)


def test_clock_never_runs_backwards_or_jumps_under_rubato():
    c = Conducting(bpm=110, rate_hz=60, bars=10, rubato=0.15, jitter=0.02, dropout=0.05, burst=0.15, seed=9)
    f, perf = follow(c)
    ts = np.arange(0.0, perf.t[-1] + 2.0, 0.002)
    bs = np.array([f.clock.beat_at(t) for t in ts])
    steps = np.diff(bs)
    assert np.all(steps >= 0.0)
    fastest = max(s.rate for s in f.clock.segments())
    assert fastest <= 2.0 * 200 / 60.0
    assert np.max(steps) <= fastest * 0.002 + 1e-9


def test_hold_when_beats_stop_and_continue_when_told():
    c = Conducting(bpm=120, bars=4, seed=2)
    f, perf = follow(c)
    last = f.beats[-1]
    end = perf.t[-1] + 5.0
    # hold: one missing beat is played through, then the music waits
    assert f.clock.beat_at(end) == pytest.approx(last.index + 2.0)
    f2, _ = follow(c, on_stop="continue")
    assert f2.clock.beat_at(end) > last.index + 8


def test_taps_drive_the_clock():
    f = BeatFollower(FollowerSettings(anticipation=0.0))
    for k in range(8):
        f.tap(1.0 + 0.5 * k)
    assert f.beats[-1].bpm == pytest.approx(120.0)
    assert f.clock.time_of(7.0) == pytest.approx(4.5, abs=0.005)


def test_followers_are_deterministic():
    c = Conducting(bpm=88, rate_hz=120, bars=6, rubato=0.1, dropout=0.05, seed=11)
    a, _ = follow(c)
    b, _ = follow(c)
    assert [x.as_dict() for x in a.beats] == [x.as_dict() for x in b.beats]
    assert a.clock.segments() == b.clock.segments()


def test_after_a_stop_the_next_beats_continue_from_where_the_clock_stood():
    f = BeatFollower(FollowerSettings(anticipation=0.0))
    for k in range(6):
        f.tap(1.0 + 0.5 * k)
    f.stop(3.8)
    stood = f.clock.beat_at(3.8)
    assert f.clock.beat_at(6.0) == stood
    for k in range(4):
        f.tap(7.0 + 0.5 * k)
    assert f.beats[6].index == math.ceil(stood)
    # the clock cannot jump to the first beat after the restart: it sets off
    # from where it stood and is on the taps again two beats later
    assert f.clock.time_of(f.beats[6].index) < 7.0 + 0.5
    assert f.clock.time_of(f.beats[8].index) == pytest.approx(f.beats[8].time, abs=0.02)
    ts = np.arange(3.0, 9.0, 0.001)
    assert np.all(np.diff([f.clock.beat_at(t) for t in ts]) >= 0)
