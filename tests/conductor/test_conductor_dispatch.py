"""Device events drive actors through the dispatcher (a real Compositor
with a small action file), and the mouse/keyboard as baton and tap."""

from __future__ import annotations

import pytest

from aria.actions import Compositor, parse_action_file
from aria.expressions import ChannelSet, CreatedExpression, ExpressionTable
from aria.intelligence.conductor.fmeasure import f_measure
from aria.intelligence.conductor.follower import FollowerSettings
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.conductor.simulate import Conducting, simulate
from aria.intelligence.devices.dispatch import Dispatcher
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.pointer import MouseBaton

ACTIONS = """
ActionGroup emocoes
Action feliz 0 0 0
feliz 0 0 0 0 constante 1
ActionGroup boca
Action AI 0 0.2 0
aberta 0 0 0 0 constante 1
"""


@pytest.fixture
def compositor():
    channels = ChannelSet()
    table = ExpressionTable(channels, [CreatedExpression("feliz", {"smile_left": 1.0, "smile_right": 1.0}),
                                       CreatedExpression("aberta", {"ahh": 1.0})])
    c = Compositor(seed=1)
    c.add_actor("Giggio", parse_action_file(ACTIONS, "test.act"), table)
    return c


def channel(c: Compositor, values, name: str) -> float:
    vec = c.actor_vector(values, "Giggio")
    return float(vec[c.actor_channels("Giggio").index(name)])


def test_events_become_compositor_commands(compositor):
    d = Dispatcher(compositor, mouth_group="boca")
    src = "osc"
    assert d(Event(0.0, src, "action", {"actor": "Giggio", "group": "emocoes", "action": "feliz", "intensity": 0.5})) is None
    values = compositor.evaluate(1.0)
    values = compositor.evaluate(1.2)
    assert channel(compositor, values, "smile_left") == pytest.approx(0.5)
    d(Event(0.1, src, "transparency", {"actor": "Giggio", "group": "emocoes", "value": 0.5}))
    values = compositor.evaluate(1.3)
    assert channel(compositor, values, "smile_left") == pytest.approx(0.25)
    d(Event(0.2, src, "mouth", {"actor": "Giggio", "shape": "AI", "duration": 0.2}))
    values = compositor.evaluate(1.4)
    assert channel(compositor, values, "ahh") == pytest.approx(1.0)
    d(Event(0.3, src, "stop_action", {"actor": "Giggio", "group": "emocoes", "action": "feliz"}))
    compositor.evaluate(1.5)
    values = compositor.evaluate(1.7)
    assert channel(compositor, values, "smile_left") == pytest.approx(0.0)
    d(Event(0.4, src, "order", {"actor": "Giggio", "groups": ["boca", "emocoes", "All"]}))
    assert d.applied == {"action": 1, "transparency": 1, "mouth": 1, "stop_action": 1, "order": 1}


def test_unknown_names_are_counted_not_raised(compositor):
    lips = []
    d = Dispatcher(compositor, lip_handler=lips.append)
    for e in (Event(0, "x", "action", {"actor": "Nobody", "group": "emocoes", "action": "feliz"}),
              Event(0, "x", "action", {"actor": "Giggio", "group": "emocoes", "action": "nope"}),
              Event(0, "x", "transparency", {"actor": "Giggio", "group": "emocoes", "value": 3.0}),
              Event(0, "x", "order", {"actor": "Giggio", "groups": ["boca"]}),
              Event(0, "x", "action", {"actor": "Giggio"})):
        assert d.dispatch(e) is False
    assert sum(d.rejected.values()) == 5
    assert d.dispatch(Event(0, "x", "phoneme", {"actor": "Giggio", "phoneme": "a"}))
    assert lips and d.dispatch(Event(0, "x", "channels", {"actor": "Giggio", "values": {}})) is False
    assert d.unhandled == {"channels": 1}


def test_conductor_forwards_actions_to_the_dispatcher(compositor):
    d = Dispatcher(compositor)
    conductor = Conductor(forward=d)
    conductor.handle(Event(0.0, "midi", "action", {"actor": "Giggio", "group": "emocoes", "action": "feliz"}))
    conductor.handle(Event(0.1, "midi", "tap", {}))
    assert d.applied["action"] == 1 and len(conductor.beats) == 1


def test_mouse_drag_is_a_baton_and_space_a_tap():
    c = Conducting(bpm=90, bars=6, rate_hz=60, lead=0.08, seed=6)
    perf = simulate(c)
    conductor = Conductor(FollowerSettings(anticipation=0.08))
    mouse = MouseBaton(conductor.handle, metres_per_pixel=0.001)
    mouse.motion(0.0, 10, 10)                # not dragging: nothing
    mouse.press(float(perf.t[0]), 0, -perf.pos[0][1] / 0.001)
    for t, p in zip(perf.t[1:], perf.pos[1:]):
        mouse.motion(float(t), p[0] / 0.001, -p[1] / 0.001)
    mouse.release(float(perf.t[-1]) + 0.01, 0, 0)
    assert mouse.samples == len(perf.t) + 1
    assert f_measure(perf.sound_beats, [b.time for b in conductor.beats]) >= 0.98
    taps = Conductor(FollowerSettings(anticipation=0.0))
    keys = MouseBaton(taps.handle)
    for k in range(6):
        assert keys.key(1.0 + 0.5 * k, "space")
    assert not keys.key(5.0, "a")
    assert taps.beats[-1].bpm == pytest.approx(120.0)
