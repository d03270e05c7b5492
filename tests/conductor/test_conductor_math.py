"""The pure math of the conductor, case by case: F-measure, bottom
refinement, tempo folding and snapping, the clock's catch-up."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from aria.clock import MusicalClock, catch_up_rate
from aria.intelligence.conductor.fmeasure import f_measure, match_beats
from aria.intelligence.conductor.ictus import (IctusDetector, Ictus, Preparation, corner_across_gap,
                                              refine_minimum)
from aria.intelligence.conductor.tempo import TempoEstimator, fold_period, limit_change, snap_interval


# -- F-measure ----------------------------------------------------------------
def test_f_measure_perfect_and_empty():
    beats = [1.0, 1.5, 2.0]
    assert f_measure(beats, beats) == 1.0
    assert f_measure([], beats) == 0.0
    assert f_measure(beats, []) == 0.0


def test_f_measure_window_edges():
    assert f_measure([1.0], [1.069]) == 1.0
    assert f_measure([1.0], [1.071]) == 0.0
    assert f_measure([1.0], [0.931]) == 1.0


def test_f_measure_one_to_one():
    # two estimates near one reference: only one may match (P = 1/2, R = 1)
    assert f_measure([1.0], [0.98, 1.02]) == pytest.approx(2 * 0.5 * 1 / 1.5)
    # one estimate between two references: it matches once (P = 1, R = 1/2)
    assert f_measure([1.0, 1.1], [1.05]) == pytest.approx(2 / 3)


def test_f_measure_hand_case():
    ref = [1.0, 2.0, 3.0, 4.0]
    est = [1.05, 2.2, 3.0, 3.95, 5.0]   # 3 matches of 5 estimates and 4 references
    p, r = 3 / 5, 3 / 4
    assert f_measure(ref, est) == pytest.approx(2 * p * r / (p + r))


def test_matching_is_maximum_not_nearest():
    # nearest-first would pair 1.0 with 1.06 and leave 1.12 unmatched;
    # a maximum matching pairs 1.0–0.95 and 1.12–1.06
    pairs = match_beats([1.0, 1.12], [0.95, 1.06])
    assert len(pairs) == 2


# -- ictus refinement ---------------------------------------------------------
def test_refine_minimum_finds_parabola_vertex():
    t = np.arange(0, 1, 0.01)
    y = (t - 0.4237) ** 2
    i = int(np.argmin(y))
    assert refine_minimum(t, y, t[i], 0.05) == pytest.approx(0.4237, abs=1e-9)


def test_refine_minimum_falls_back():
    assert refine_minimum([0.0, 0.1], [1.0, 0.0], 0.1, 0.05) == 0.1          # too few samples
    assert refine_minimum([0, 0.01, 0.02], [0, 1, 0], 0.01, 0.02) == 0.01     # opens downwards


def _v_stroke(rate: float, bottoms: list[float], height: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, bottoms[-1] + 0.5, 1.0 / rate)
    y = np.zeros_like(t)   # at rest until the first bottom: that one is not a beat
    for a, b in zip(bottoms[:-1], bottoms[1:]):
        sel = (t >= a) & (t < b)
        y[sel] = height * np.sin(math.pi * (t[sel] - a) / (b - a))
    sel = t >= bottoms[-1]
    y[sel] = np.minimum(height, height * np.sin(math.pi * (t[sel] - bottoms[-1]) / 0.6))
    return t, y


@pytest.mark.parametrize("rate", [30, 100, 240])
def test_detector_finds_bottoms(rate):
    bottoms = [1.0, 1.6, 2.2, 2.8, 3.4]
    t, y = _v_stroke(rate, bottoms)
    d = IctusDetector()
    found = [e for tt, yy in zip(t, y) for e in d.feed(float(tt), float(yy))]
    beats = [e for e in found if isinstance(e, Ictus)]
    # the first bottom follows a rise from rest, not a fall: no beat there
    assert [round(b.time, 2) for b in beats] == pytest.approx(bottoms[1:], abs=0.012)
    for b in beats:
        assert b.detected_at > b.time
        assert b.size == pytest.approx(0.15, abs=0.01)


def test_a_baton_resting_at_the_bottom_longer_than_the_history_keeps_giving_beats():
    """A fermata held at the bottom for 3 s (the detector keeps 2 s of
    samples): the beat is where the baton arrived, and the strokes after it
    are beats as before."""
    d = IctusDetector()
    samples = [(i / 100, 0.3 - 0.3 * i / 30) for i in range(31)]            # down to the bottom at 0.3 s
    samples += [(0.3 + i / 100, 0.0) for i in range(1, 301)]               # rests 3 s
    t, y = _v_stroke(100, [4.0, 4.6, 5.2, 5.8])                            # then rises at 4 s, strokes on
    samples += [(float(tt), float(yy)) for tt, yy in zip(t, y) if tt > 3.305]
    beats = [e for tt, yy in samples for e in d.feed(tt, yy) if isinstance(e, Ictus)]
    assert beats[0].time == pytest.approx(0.3)
    assert [round(b.time, 2) for b in beats[1:]] == pytest.approx([4.6, 5.2, 5.8], abs=0.012)


def test_detector_ignores_noise_below_rise():
    rng = np.random.default_rng(1)
    d = IctusDetector()
    events = [e for i in range(2000) for e in d.feed(i / 100.0, float(rng.normal(0, 0.003)))]
    assert events == []


def test_detector_refractory_and_bad_samples():
    d = IctusDetector(refractory=0.3)
    # two bottoms 0.1 s apart: the second is inside the refractory time
    seq = [(0.0, 0.2), (0.05, 0.0), (0.1, 0.05), (0.15, 0.0), (0.2, 0.05), (0.3, 0.1)]
    out = [e for t, y in seq for e in d.feed(t, y)]
    assert len([e for e in out if isinstance(e, Ictus)]) == 1
    assert d.feed(0.25, 0.0) == []             # out of time order
    assert d.feed(0.4, float("nan")) == []
    assert d.ignored == 2


def test_corner_across_gap_extrapolates_the_fall_to_the_bottom_level():
    # falling at 1 m/s into a bottom at height 0 at t = 0; samples every
    # 33 ms, and the bottom lost in a 130 ms dropout
    t = [-0.132, -0.099, -0.066, -0.033, 0.1, 0.133]
    y = [0.132, 0.099, 0.066, 0.033, 0.2, 0.25]
    assert corner_across_gap(t, y, lowest=3, gap=3, level=0.0, span=0.1) == pytest.approx(0.0, abs=1e-9)
    # a bottom level of 1 cm up is reached 10 ms sooner
    assert corner_across_gap(t, y, lowest=3, gap=3, level=0.01, span=0.1) == pytest.approx(-0.01, abs=1e-9)
    # never past the first sample after the gap
    assert corner_across_gap(t, y, lowest=3, gap=3, level=-1.0, span=0.1) == pytest.approx(0.1)


def test_corner_across_gap_sees_a_lowest_sample_already_on_the_rebound():
    # the fall reaches 0 at t = 0 (lost in the gap before the lowest
    # sample); the lowest sample at +0.02 is 4 cm up, on the rebound
    t = [-0.099, -0.066, -0.033, 0.02, 0.12, 0.15]
    y = [0.099, 0.066, 0.033, 0.04, 0.3, 0.32]
    assert corner_across_gap(t, y, lowest=3, gap=3, level=0.0, span=0.1) == pytest.approx(0.0, abs=1e-9)


def test_a_dropout_at_the_bottom_still_places_the_beat():
    # 100 BPM V strokes at 30 Hz: fall at 1 m/s, bounce at 2 m/s; every
    # third bottom falls into a 120 ms dropout
    period, bottoms = 0.6, [0.5 + 0.6 * k for k in range(9)]
    t = np.arange(0.0, 6.0, 1 / 30)

    def height(x):
        dt = (x - bottoms[0]) % period
        return 2.0 * dt if dt < 0.125 else 0.25 if dt < 0.35 else 0.25 - (dt - 0.35)

    lost = bottoms[2::3]
    keep = [x for x in t if not any(b - 0.06 < x < b + 0.06 for b in lost)]
    d = IctusDetector()
    found = [e.time for x in keep for e in d.feed(float(x), float(height(x))) if isinstance(e, Ictus)]
    errors = [min(abs(f - b) for f in found) for b in bottoms[1:-1]]
    assert len(found) >= len(bottoms) - 2
    assert max(errors) < 0.025


def test_the_follower_shortens_the_refractory_time_at_fast_tempi():
    from aria.intelligence.conductor.follower import BeatFollower, FollowerSettings
    f = BeatFollower(FollowerSettings(refractory=0.25))
    for k in range(6):
        f.tap(1.0 + k / 3.0)      # 180 BPM
    assert f.detector.refractory == pytest.approx(0.6 / 3.0, rel=0.05)
    slow = BeatFollower(FollowerSettings(refractory=0.25))
    for k in range(6):
        slow.tap(1.0 + k)         # 60 BPM: the configured time stands
    assert slow.detector.refractory == 0.25


def test_preparation_predicts_downbeat():
    # rest, then a 0.3 m arc from t = 1.0 to the downbeat at 1.6 (100 BPM)
    t = np.arange(0, 2.0, 0.01)
    y = np.where((t >= 1.0) & (t < 1.6), 0.3 * np.sin(math.pi * (t - 1.0) / 0.6), 0.0)
    d = IctusDetector()
    preps = [e for tt, yy in zip(t, y) for e in d.feed(float(tt), float(yy)) if isinstance(e, Preparation)]
    assert len(preps) == 1
    assert preps[0].downbeat == pytest.approx(1.6, abs=0.02)
    assert preps[0].period == pytest.approx(0.6, abs=0.03)
    assert preps[0].detected_at < 1.6


# -- tempo --------------------------------------------------------------------
def test_fold_period():
    assert fold_period(0.2, 0.3, 2.0) == pytest.approx(0.4)     # 300 BPM folds to 150
    assert fold_period(0.29, 0.3, 2.0) == pytest.approx(0.3)    # just past the edge: clamped
    assert fold_period(6.0, 0.3, 2.0) == pytest.approx(1.5)
    with pytest.raises(ValueError):
        fold_period(0.0, 0.3, 2.0)


def test_snap_interval():
    assert snap_interval(0.6, 0.6) == (1, 0.6)
    assert snap_interval(1.2, 0.6) == (2, 0.6)      # one beat missed
    assert snap_interval(1.83, 0.6) == (3, 0.61)
    assert snap_interval(0.2, 0.6)[0] == 0          # an extra bottom
    assert snap_interval(0.9, 0.6)[0] == 1          # a big slowing down is one beat


def test_limit_change():
    assert limit_change(2.0, 1.0, 0.3) == 1.3
    assert limit_change(0.5, 1.0, 0.3) == pytest.approx(1 / 1.3)
    assert limit_change(1.1, 1.0, 0.3) == 1.1


def test_tempo_estimator_median_ignores_one_outlier_and_follows_a_step():
    est = TempoEstimator()
    t = 0.0
    for _ in range(6):
        est.beat(t)
        t += 0.6
    assert est.period == pytest.approx(0.6)
    est.beat(t - 0.6 + 0.66)   # one late beat
    assert est.period == pytest.approx(0.6, abs=0.031)
    t = t - 0.6 + 0.66
    for _ in range(2):         # a step to 0.5 s
        t += 0.5
        est.beat(t)
    assert est.period == pytest.approx(0.5, abs=0.01)


def test_tempo_estimator_counts_missed_and_extra_beats():
    est = TempoEstimator()
    for t in (0.0, 0.5, 1.0, 1.5):
        assert est.beat(t) == 1
    assert est.beat(2.5) == 2            # a missed beat
    assert est.beat(2.6) == 0            # an extra bottom
    assert est.period == pytest.approx(0.5)


def test_tempo_estimator_follows_a_real_doubling():
    est = TempoEstimator()
    for t in (0.0, 1.0, 2.0, 3.0):
        est.beat(t)
    counts = [est.beat(t) for t in (3.4, 3.8, 4.2, 4.6)]
    assert counts == [0, 2, 1, 1]
    assert est.period == pytest.approx(0.4, abs=0.01)


# -- clock --------------------------------------------------------------------
def test_catch_up_rate_meets_the_line():
    rate, switch = catch_up_rate(0.0, 0.0, 2.5, 1.0, 0.5)
    assert rate == pytest.approx(2.5) and switch == pytest.approx(1.0)
    rate, switch = catch_up_rate(0.0, 0.0, 2.0, 1.0, 0.5)    # on the line already
    assert rate == pytest.approx(2.0) and switch == 0.0
    # behind: faster, capped at twice the tempo
    rate, switch = catch_up_rate(0.0, 0.0, 5.0, 1.0, 0.5)
    assert rate == pytest.approx(4.0)
    assert 0.0 + 4.0 * switch == pytest.approx(5.0 + (switch - 1.0) * 2.0)
    # ahead: slower, never backwards
    rate, _ = catch_up_rate(0.0, 5.0, 2.0, 1.0, 0.5)
    assert rate == pytest.approx(1.0)


def test_clock_start_waits_then_runs():
    c = MusicalClock()
    c.start(1.0, period=0.5, beat=0.0, at=2.0)
    assert c.beat_at(1.5) == 0.0
    assert c.beat_at(2.5) == pytest.approx(1.0)
    assert c.time_of(3.0) == pytest.approx(3.5)
    assert c.bpm_at(2.1) == pytest.approx(120.0)


def test_clock_history_is_never_rewritten():
    c = MusicalClock()
    c.start(0.0, period=1.0)
    c.plan(2.0, target_beat=4.0, target_time=3.0, period=1.0)
    before = c.beat_at(1.5)
    c.plan(1.0, target_beat=0.0, target_time=1.5, period=1.0)   # a stale command: committed at 2.0
    assert c.beat_at(1.5) == before
    assert c.beat_at(2.0) == pytest.approx(2.0)


def test_clock_hold_and_stop():
    c = MusicalClock()
    c.start(0.0, period=0.5)
    c.hold(0.0, 3.0)
    assert c.beat_at(10.0) == 3.0
    assert c.time_of(3.0) == pytest.approx(1.5)
    assert c.time_of(3.5) == math.inf
    assert not c.locate(0.5, 10.0)          # running: no seek
    c.stop(2.0)
    assert c.locate(2.0, 10.0)
    assert c.beat_at(2.5) == 10.0


def test_after_a_jump_back_the_beats_played_before_it_are_due_again():
    c = MusicalClock()
    c.start(0.0, period=0.5)                # beat 8 at 4 s
    assert c.time_of(8.0) == pytest.approx(4.0)
    c.stop(6.0)                             # at beat 12
    assert c.locate(6.0, 2.0)               # back to beat 2
    c.start(7.0, period=0.5, beat=2.0)
    assert c.time_of(8.0) == pytest.approx(7.0 + 3.0)     # the new pass, not the old one
    assert c.time_of(2.0) == pytest.approx(7.0)
    assert c.beat_at(3.0) == pytest.approx(6.0)            # history stays as it was
    assert c.beat_at(6.5) == pytest.approx(2.0)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.01, 0.5), st.floats(-3, 8), st.floats(0.25, 2.0)), min_size=1, max_size=20))
def test_clock_is_monotonic_and_continuous_under_any_plans(plans):
    c = MusicalClock()
    c.start(0.0, period=0.5)
    now = 0.0
    for dt, target, period in plans:
        now += dt
        b = c.beat_at(now)
        c.plan(now, b + target, now + 0.5, period)
    ts = np.linspace(0.0, now + 2.0, 4000)
    bs = np.array([c.beat_at(t) for t in ts])
    steps = np.diff(bs)
    assert np.all(steps >= -1e-9)
    # no jump: the largest step is what the fastest allowed rate gives
    fastest = max(s.rate for s in c.segments())
    assert np.max(steps) <= fastest * (ts[1] - ts[0]) + 1e-9
