"""The soak's scripted visitors beat what a person would beat for the score:
its conducted beat (Mattinata's 6/8 in 2 dotted quarters) at tempi near the
score's, the same events for the same seed, and the live follower takes
them at their tempo (inside its prior)."""

from __future__ import annotations

import numpy as np

from aria.intelligence.conductor.follower import prior_range
from aria.intelligence.conductor.session import Conductor
from aria.performing.production import Production
from aria.performing.soak import TEMPO_SPREAD, HeadlessKiosk, Visitor, VisitorBeat, visitor_beat, visitor_events


def test_a_visitor_beats_mattinata_in_two_dotted_quarters_near_its_tempo():
    settings = Production("mattinata").settings
    beat = visitor_beat(settings)
    assert beat.per_bar == 2 and beat.quarters == 1.5
    assert abs(beat.bpm - 53.333) < 1e-2 and beat.bpm == settings.expected_bpm
    lo, hi = beat.bpm * (1 - TEMPO_SPREAD), beat.bpm * (1 + TEMPO_SPREAD)
    for seed in range(20):
        taps = visitor_events(Visitor(0.0, "tap", 30.0, seed=seed), beat=beat)
        period = taps[1].t - taps[0].t
        assert 60.0 / hi - 1e-9 <= period <= 60.0 / lo + 1e-9, (seed, period)
    # a tempo a person would use: inside the follower's prior, which 70-130 quarters a minute was not
    low, high = prior_range(settings.bpm_range, settings.expected_bpm)
    assert low < lo and hi < high, (low, lo, hi, high)


def test_the_same_seed_gives_the_same_visitor():
    beat = VisitorBeat(53.3, 2, 1.5)
    for kind in ("simulated", "tap", "recorded"):
        a = visitor_events(Visitor(0.0, kind, 10.0, seed=11), beat=beat)
        b = visitor_events(Visitor(0.0, kind, 10.0, seed=11), beat=beat)
        assert a == b and len(a) > 5, kind
    assert visitor_events(Visitor(0.0, "tap", 10.0, seed=11), beat=beat) != \
        visitor_events(Visitor(0.0, "tap", 10.0, seed=12), beat=beat)


def test_the_follower_takes_a_simulated_visitor_at_the_visitors_tempo():
    settings = Production("mattinata").settings
    beat = visitor_beat(settings)
    for seed in (3, 8):
        events = visitor_events(Visitor(0.0, "simulated", 40.0, seed=seed), beat=beat)
        taps = visitor_events(Visitor(0.0, "tap", 40.0, seed=seed), beat=beat)
        tempo = 60.0 / (taps[1].t - taps[0].t)         # the same seed draws the same tempo for either kind
        conductor = Conductor(settings)
        for e in events:
            conductor.handle(e)
        bpms = [b.bpm for b in conductor.beats[4:]]
        assert len(conductor.beats) >= 40.0 / 60.0 * tempo * 0.8, (seed, len(conductor.beats))
        assert abs(np.median(bpms) / tempo - 1.0) < 0.1, (seed, np.median(bpms), tempo)


def test_the_headless_kiosk_gives_its_visitors_the_scores_beat():
    kiosk = HeadlessKiosk(idle=1.0)
    try:
        assert kiosk.visitor_beat.per_bar == 2 and kiosk.visitor_beat.quarters == 1.5
        assert abs(kiosk.visitor_beat.bpm - 53.333) < 1e-2
    finally:
        kiosk.close()


def test_a_recorded_visitor_beaten_in_quarters_is_played_at_the_scores_beat():
    """The bundled log's conductor beat quarters at about 92 a minute (its
    header says so); as a visitor to Mattinata (in 2 dotted quarters) it is
    played 1.5 times slower, so the follower hears about 61 beats a minute,
    inside its prior, not 92 dotted quarters (1.7 times the score's 53)."""
    settings = Production("mattinata").settings
    beat = visitor_beat(settings)
    stay = 60.0
    plain = visitor_events(Visitor(0.0, "recorded", stay, seed=1), beat=VisitorBeat(100.0, 4, 1.0))
    stretched = visitor_events(Visitor(0.0, "recorded", stay, seed=1), beat=beat)
    assert plain and stretched
    assert abs(stretched[-1].t - 1.5 * [e for e in plain if e.t <= stay / 1.5][-1].t) < 1e-9
    tempi = []
    for events in (plain, stretched):
        conductor = Conductor(settings)
        for e in events:
            conductor.handle(e)
        ictuses = [b.ictus for b in conductor.beats]
        assert len(ictuses) > 10
        tempi.append(float(np.median(60.0 / np.diff(ictuses))))     # ictuses a minute
    low, high = prior_range(settings.bpm_range, settings.expected_bpm)
    assert low < tempi[1] < high and abs(tempi[1] - beat.bpm) / beat.bpm < 0.25, tempi
    assert tempi[0] > beat.bpm * 1.4, tempi        # unstretched: far above the score's tempo
