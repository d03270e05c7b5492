"""``MusicalClock.time_of`` bisects to the segment it needs (a kiosk's frame
cost grew with every beat of a performance while it walked them all): the
same answers as the walk, on clocks driven at random."""

from __future__ import annotations

import math
import random

from aria.clock import MusicalClock


def walked_time_of(clock: MusicalClock, beat: float) -> float:
    """The walk over every segment since the latest locate, as time_of was."""
    seg = [None, *clock.segments()]
    moved = False
    for i in range(min(clock._epoch, len(seg) - 1), len(seg)):
        s = seg[i] if i else clock._seg[0]
        end_t = seg[i + 1].t0 if i + 1 < len(seg) else math.inf
        if s.rate > 0.0:
            end_b = s.b0 + s.rate * (end_t - s.t0) if math.isfinite(end_t) else math.inf
            if beat <= s.b0 and math.isfinite(s.t0):
                return s.t0
            if s.b0 <= beat <= end_b:
                return s.t0 + (beat - s.b0) / s.rate
            moved = True
        elif moved and beat <= s.b0:
            return s.t0
    return math.inf


def test_time_of_answers_as_the_walk_did():
    rng = random.Random(19)
    compared = 0
    for trial in range(40):
        clock = MusicalClock(start_beat=rng.choice((0.0, 4.0)))
        now = rng.uniform(0.0, 1e5) if trial % 2 else 0.0       # a kiosk's uptime, or a fresh show
        for _ in range(120):
            now += rng.choice((0.0, rng.uniform(0.001, 0.8)))
            op = rng.random()
            period = rng.uniform(0.3, 1.2)
            if op < 0.1:
                clock.start(now, period, beat=clock.beat_at(now) + rng.uniform(0, 1), at=now + rng.uniform(0, 1))
            elif op < 0.6:
                b = clock.beat_at(now)
                clock.plan(now, b + rng.uniform(0.2, 2.0), now + rng.uniform(0.05, 1.5), period,
                           cap=b + rng.uniform(0.5, 4.0) if rng.random() < 0.3 else None)
            elif op < 0.7:
                clock.set_tempo(now, period)
            elif op < 0.8:
                clock.hold(now, clock.beat_at(now) + rng.uniform(-0.5, 2.0))
            elif op < 0.9:
                clock.stop(now)
            else:
                clock.locate(now, rng.uniform(0.0, 40.0))
            top = clock.beat_at(now + 5.0) + 2.0
            probes = [rng.uniform(-1.0, top) for _ in range(6)] + [s.b0 for s in clock.segments()[-4:]]
            for beat in probes:
                assert clock.time_of(beat) == walked_time_of(clock, beat), (trial, beat)
                compared += 1
    assert compared > 40 * 120 * 6


def test_a_hold_at_a_beat_already_passed_stops_now_and_drops_the_plan():
    """It used to append the stop after the planned future, out of time order."""
    clock = MusicalClock()
    clock.start(0.0, 0.5)
    clock.plan(1.0, 3.5, 1.5, 0.5)            # catching up until 1.5 s: a plan into the future
    clock.hold(1.2, 1.0)                      # beat 1 was passed at 0.5 s: stop at 1.2 s
    t0s = [s.t0 for s in clock.segments()]
    assert t0s == sorted(t0s), clock.segments()
    stopped = clock.beat_at(1.2)
    assert abs(stopped - 2.6) < 1e-9
    assert clock.beat_at(1.3) == clock.beat_at(1.6) == clock.beat_at(5.0) == stopped
