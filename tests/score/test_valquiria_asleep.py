"""The default performance's staging reads: Valquiria sleeps through the
first verse (eyes shut, head dropped on her chest and a little aside, the
closed lids still towards the audience: turned away, the face could not be
read as asleep) and wakes at
bar 24, "Metti anche tu la veste bianca", to look at Giggio."""

from __future__ import annotations

import math

import numpy as np

from aria.intelligence.devices.log import EventFeeder
from aria.intelligence.conductor.meter import recorded_rule
from aria.performing.production import DEFAULT_LOG, Production
from aria.performing.render import open_recording

FPS = 6.0


def head_state(production: Production, frame) -> tuple[float, float, float]:
    """(eyes shut 0..1, degrees the face turns from the audience, degrees it drops)."""
    names = production.show.compositor.actor_channels("Valquiria").names
    vector = frame.vector("Valquiria")
    shut = min(float(vector[names.index("blink_left")]), float(vector[names.index("blink_right")]))
    pose = frame.pose("Valquiria")
    place = production.layout().placements["Valquiria"].matrix()
    forward = (place @ pose.world[pose.node_index("head")])[:3, 2]
    forward = forward / np.linalg.norm(forward)
    away = math.degrees(math.atan2(forward[0], forward[2]))       # 0: straight at the audience (+z)
    drop = math.degrees(math.asin(-forward[1]))
    return shut, away, drop


def test_asleep_through_the_first_verse_of_the_default_render():
    events, header = open_recording(f"log:{DEFAULT_LOG}")
    production = Production(None, fps=FPS, conducted=True, anticipation=header.get("anticipation"),
                            beat_rule=recorded_rule(header))       # the log beats quarters, as the render reads it
    production.add_feeder(EventFeeder(events, production.conductor.handle))
    score = production.score
    first_verse = (score.beat_of(6), score.beat_of(23))        # "L'aurora…" to "…a cantar"
    seen = []
    for i in range(int(66 * FPS)):
        frame = production.show.step(i / FPS)
        beat = production.clock.beat_at(i / FPS)
        if beat >= first_verse[1]:
            break
        if beat >= first_verse[0]:
            seen.append(head_state(production, frame))
    assert len(seen) > 30 * FPS, "the render covers the whole first verse"
    shut, away, drop = (np.array(column) for column in zip(*seen))
    assert shut.min() > 0.99, "eyes shut throughout"
    assert 12 < np.abs(away).min() and np.abs(away).max() < 50, \
        f"a little aside, the face still seen ({np.abs(away).min():.0f}°..{np.abs(away).max():.0f}°)"
    assert drop.min() > 30, f"head dropped ({drop.min():.0f}° at least)"


def test_she_wakes_at_bar_24_and_looks_up():
    production = Production(None, fps=FPS, conducted=False, start_bar=22)
    production.start_autonomous(0.0)
    score = production.score
    asleep = awake = None
    for i in range(int(20 * FPS)):
        t = i / FPS
        frame = production.show.step(t)
        beat = production.clock.beat_at(t)
        if asleep is None and beat >= score.beat_of(23):
            asleep = head_state(production, frame)
        if beat >= score.beat_of(25, 4):
            awake = head_state(production, frame)
            break
    assert asleep is not None and awake is not None
    assert asleep[0] > 0.99 and asleep[2] > 30, asleep
    shut, away, drop = awake
    assert shut < 0.3, "eyes open"
    assert abs(away) < 35 and drop < 12, f"awake, the face up and to the front ({away:.0f}°, {drop:.0f}°)"
