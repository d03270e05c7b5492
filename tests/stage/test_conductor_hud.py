"""The conductor's HUD: the status it shows (waiting, following, lost, the
hints), drawn offscreen over the default performance conducted by the
bundled log (beat light, the baton's path with its ictuses, the panel), and
the console listing the mouse and the keyboard once they conduct."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from aria.intelligence.conductor.follower import Beat
from aria.intelligence.conductor.status import (BEAT_SIGNS, HINT_HOVER, HINT_WAITING, BatonTrace, conducted_place,
                                               conducting_status)
from aria.console.logic import device_statuses
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.pointer import MouseBaton
from aria.performing.live import ConsoleInputs, production_status
from aria.stage.conductor_hud import TRACE_SIZE, ConductorHud
from aria.stage.offscreen import OffscreenStage

from core_fixtures import load_tool

FPS = 30.0
SIZE = (640, 360)


def beats_at(times, bpm=90.0):
    return [Beat(t, t - 0.1, t - 0.05, i, bpm, 0.5) for i, t in enumerate(times)]


def test_waiting_following_lost_and_the_hints():
    period = 60 / 90
    waiting = conducting_status([], 1.0, 0.0, (1, 1), "mouse drag")
    assert (waiting.state, waiting.hint, waiting.flash) == ("waiting", HINT_WAITING, 0.0)
    assert waiting.lines() == ["waiting  mouse drag", "\u2669 = ---   bar 1:1", HINT_WAITING]
    beats = beats_at([2.0, 2.0 + period, 2.0 + 2 * period])
    on_the_beat = conducting_status(beats, beats[-1].time, 90.0, (3, 2), "mouse drag")
    assert (on_the_beat.state, on_the_beat.hint, on_the_beat.flash) == ("following", "", 1.0)
    assert on_the_beat.lines()[1] == "\u2669 = 90.0   bar 3:2"
    assert on_the_beat.ictuses == tuple(b.ictus for b in beats)
    between = conducting_status(beats, beats[-1].time + period / 2, 90.0, (3, 2), "x")
    assert between.state == "following" and between.flash < 0.05
    # a beat detected before it sounds: no flash yet, and not heard before its detection
    early = conducting_status(beats, beats[-1].detected_at, 90.0, (3, 2), "x")
    assert early.flash == 0.0
    assert conducting_status(beats, beats[0].detected_at - 0.01, 0.0, (1, 1), "x").state == "waiting"
    lost = conducting_status(beats, beats[-1].time + 2.6 * period, 90.0, (3, 3), "x")
    assert (lost.state, lost.hint) == ("lost", HINT_WAITING)
    assert conducting_status(beats, beats[-1].time + 2.4 * period, 90.0, (3, 3), "x").state == "following"
    assert conducting_status(beats, beats[-1].time, 90.0, (3, 3), "x", device_lost=True).state == "lost"
    hover = conducting_status([], 1.0, 0.0, (1, 1), "mouse drag", hovering=True)
    assert hover.hint == HINT_HOVER
    autonomous = conducting_status([], 1.0, 80.0, (1, 1), "the score's tempo", autonomous=True)
    assert (autonomous.state, autonomous.hint) == ("following", "")


def test_the_tempo_is_a_metronome_mark_in_the_conducted_beat():
    beats = beats_at([2.0, 2.5, 3.0], bpm=53.3)
    dotted = conducting_status(beats, 3.0, 53.3, (3, 2), "mouse drag", unit=1.5)
    assert dotted.lines()[1] == "\u2669. = 53.3   bar 3:2"
    assert conducting_status(beats, 3.0, 92.0, (3, 2), "x").lines()[1] == "\u2669 = 92.0   bar 3:2"
    assert conducting_status(beats, 3.0, 40.0, (1, 2), "x", unit=2.0).lines()[1] == "\U0001D15E = 40.0   bar 1:2"
    assert conducting_status([], 1.0, 0.0, (1, 1), "x", unit=1.5).lines()[1] == "\u2669. = ---   bar 1:1"
    # a bar of 4/4 in five beats: no note value, beats a minute
    assert conducting_status(beats, 3.0, 75.0, (1, 4), "x", unit=0.8).lines()[1] == " 75.0 bpm   bar 1:4"
    # the HUD's font draws every note sign (not the "?" of an unknown character)
    from aria.stage.hud import text_image
    unknown = text_image(["?"])
    for sign in BEAT_SIGNS.values():
        assert not np.array_equal(text_image([sign[0]]), unknown), sign


def test_the_trace_keeps_the_last_seconds_of_samples_and_the_source():
    trace = BatonTrace(seconds=1.0)
    for i in range(300):
        trace.add(Event(i / 100, "fastrak", "sample", {"pos": [0.0, np.sin(i / 10), 0.0]}))
    trace.add(Event(3.0, "keyboard", "tap", {}))
    trace.add(Event(3.0, "osc", "action", {"actor": "Giggio"}))     # not a baton event
    assert trace.source == "keyboard" and trace.last_input == 3.0
    # the tap at 3.0 let go of the samples before 2.0; the window ends where asked
    window = trace.window(2.99)
    assert len(window) == 100 and window[0][0] == pytest.approx(2.0) and window[-1][0] == pytest.approx(2.99)


def test_the_mouse_and_the_keyboard_are_listed_once_they_conduct():
    mouse = MouseBaton(lambda e: None)
    live = SimpleNamespace(hub=SimpleNamespace(runners=[]), mouse=mouse, clock=SimpleNamespace(now=lambda: 10.0),
                           production=SimpleNamespace(replays=[]))
    assert device_statuses(ConsoleInputs(live)) == []
    mouse.motion(9.0, 10, 10)                       # no button: conducts nothing
    assert mouse.samples == 0 and mouse.hovered_at == 9.0
    mouse.press(9.5, 10, 10)
    mouse.motion(9.6, 10, 40)
    mouse.release(9.7, 10, 50)
    mouse.key(5.0, "space")
    rows = device_statuses(ConsoleInputs(live))
    assert [(r.name, r.state, r.detail, r.ok) for r in rows] == [
        ("mouse (drag)", "conducting", "3 samples", True), ("keyboard (space)", "idle", "1 taps", False)]


def test_a_replayed_log_is_listed_with_the_devices(tmp_path):
    # the default run conducts from the bundled log, a kiosk's attract loop
    # from its own: the console said "no devices" while either conducted
    from aria.performing.baton import open_baton
    from aria.performing.live import LiveOptions, LiveShow
    from aria.performing.production import DEFAULT_LOG
    from aria.performing.soak import HeadlessKiosk, RecentLines, VirtualClock

    clock = VirtualClock()
    live = LiveShow(None, open_baton(f"log:{DEFAULT_LOG}"), LiveOptions(audio=False, console=False, ifp=False),
                    stream=RecentLines(), clock=clock)
    try:
        live.start_parts()
        live.begin()
        for _ in range(300):
            clock.t += 1 / 30
            live.step(clock.t)
        rows = device_statuses(ConsoleInputs(live))
        replay = [r for r in rows if r.name == f"log {DEFAULT_LOG.name}"]
        assert len(replay) == 1 and replay[0].state == "replaying" and replay[0].ok, rows
        sent, total = (int(w) for w in replay[0].detail.replace(" events", "").split(" of "))
        assert 0 < sent < total == len(live.baton.events)
    finally:
        live.close()
    kiosk = HeadlessKiosk(idle=0.5)
    try:
        assert kiosk.run_until(lambda: kiosk.kiosk.state == "attract", 10.0, 60.0)
        kiosk.run_for(5.0, 10.0)
        rows = device_statuses(ConsoleInputs(kiosk.live))
        assert [r.name for r in rows if r.state == "replaying"] == [f"attract log {DEFAULT_LOG.name}"], rows
    finally:
        kiosk.close()


@pytest.fixture(scope="module")
def conducted():
    """The default performance on the bundled log (fed to the conductor and
    the trace as the window's hub feeds them) at 1 s, then stepped on to a
    frame just after a beat some 14 s in."""
    production, trace, frame = load_tool("screenshots").conducted(1.0)
    frames = {"waiting": (frame.time, frame, production_status(production, frame.time, "log"))}
    t = frame.time
    while t < 16:
        t += 1 / FPS
        frame = production.show.step(t)
        status = production_status(production, t, "log")
        if t > 14 and status.flash > 0.7:
            frames["following"] = (t, frame, status)
            break
    return production, trace, frames


def test_the_hud_drawn_over_the_conducted_stage(conducted, ctx):
    production, trace, frames = conducted
    t, frame, status = frames["following"]
    assert status.state == "following" and 80 < status.bpm < 110
    q = production.clock.beat_at(t)
    bar, _, _ = production.score.bar_beat(q)
    # the bundled log beats quarter notes: Mattinata's 6/8 bar (3 quarters) counts 1-3
    assert (status.bar, status.beat, status.unit) == (bar, 1 + int((q - 3.0 * (bar - 1)) // 1.0), 1.0) and bar >= 6
    assert status.lines()[1].startswith("\u2669 = ")
    with OffscreenStage(production.actors, size=SIZE, layout=production.layout(), samples=0, ctx=ctx) as stage:
        plain = stage.render(frame, "stage")
        hud = ConductorHud(stage.ctx, lambda now: production_status(production, now, "log"), trace, now=lambda: t)
        try:
            drawn = stage.render(frame, "stage", overlay=hud)
            panel_w, panel_h = hud.panel.panel_size
        finally:
            hud.release()
    h = SIZE[1]
    # the strip: 8 px in from the left, above the text panel
    bottom = h - 8 - panel_h - 8
    strip = drawn[bottom - TRACE_SIZE[1]:bottom, 8:8 + TRACE_SIZE[0]].astype(int)
    white = (strip.min(axis=2) > 200).sum()
    orange = ((strip[..., 0] > 200) & (strip[..., 1] > 100) & (strip[..., 1] < 170) & (strip[..., 2] < 80)).sum()
    assert white > 150, "the baton's path is drawn"
    assert orange >= 3 * 40, "an ictus mark (8x8) for each of the strip's beats"
    light = drawn[bottom - 25:bottom - 3, 8 + TRACE_SIZE[0] + 11:8 + TRACE_SIZE[0] + 33].astype(int)
    r, g, b = light[..., 0].mean(), light[..., 1].mean(), light[..., 2].mean()
    assert g > 150 and g > r + 40 and g > b + 40, "the beat light flashes green while following"
    text = drawn[h - 8 - panel_h:h - 8, 8:8 + panel_w].astype(int)
    assert (text.min(axis=2) > 240).sum() > 300 and not np.array_equal(text, plain[h - 8 - panel_h:h - 8,
                                                                              8:8 + panel_w])
    assert hud.last.lines()[0] == "following  log"


def test_before_the_first_beat_it_says_what_to_do(conducted):
    production, _, frames = conducted
    _, _, status = frames["waiting"]
    assert status.state == "waiting" and status.hint == HINT_WAITING


def test_mattinata_is_shown_in_its_conducted_beats_before_and_after_the_first(aria_cache):
    """Mattinata's 6/8 is followed in 2 dotted quarters: the HUD says so
    throughout. Waiting: no tempo yet, bar 1:1, in dotted quarters; tapped
    once a second: 60 dotted quarters a minute (the clock's 90 quarters),
    the counter 1, 2, 1, 2 (not 1-6 nor 1-3); played at the score's tempo
    (no conductor): 80 quarters a minute are 53.3 dotted quarters, before
    any beat."""
    from aria.performing.production import Production

    production = Production(None)
    t = 0.0
    production.show.step(t)
    waiting = production_status(production, 0.5, "space bar")
    assert (waiting.state, waiting.unit, waiting.bar, waiting.beat) == ("waiting", 1.5, 1, 1)
    assert waiting.lines()[1] == "\u2669. = ---   bar 1:1"
    seen = []
    for k in range(12):
        tap = 1.0 + k
        production.conductor.handle(Event(tap, "keyboard", "tap", {}))
        while t < tap + 0.999:
            t = round(t + 1 / FPS, 6)
            production.show.step(t)
            if t > tap + 0.1:
                seen.append((production_status(production, t, "space bar"), production.clock.beat_at(t)))
    late = [(s, q) for s, q in seen if s.state == "following" and q > 6.0]
    assert len(late) > 150
    for status, q in late:
        assert status.unit == 1.5 and status.bpm == pytest.approx(60.0, abs=1.0)
        bar, _, _ = production.score.bar_beat(q)
        assert (status.bar, status.beat) == (bar, 1 if (q - 3.0 * (bar - 1)) % 3.0 < 1.5 else 2), q
    assert {s.beat for s, _ in late} == {1, 2}
    assert late[-1][0].lines()[1].startswith("\u2669. = 60.")
    assert production.clock.bpm_at(t) == pytest.approx(90.0, abs=1.5)
    score = Production(None, conducted=False, prepared=production.prepared)
    score.start_autonomous(0.0)
    for i in range(1, 60):
        score.show.step(i / FPS)
    played = production_status(score, 59 / FPS, "the score's tempo")
    assert played.state == "following" and played.unit == 1.5
    assert played.bpm == pytest.approx(80.0 / 1.5, abs=0.05) and played.lines()[1].startswith("\u2669. = 53.3")


def test_the_conducted_place_in_the_bar():
    from aria.intelligence.conductor.meter import BeatGrid, beat_grid
    grid = beat_grid([(0.0, 3.0, 6, 8, 80.0), (3.0, 4.0, 4, 4, 80.0)])
    assert [conducted_place(grid, q) for q in (0.0, 1.4, 1.5, 2.99, 3.0, 4.2, 6.5)] == [
        (1, 1.5), (1, 1.5), (2, 1.5), (2, 1.5), (1, 1.0), (2, 1.0), (4, 1.0)]
    assert conducted_place(BeatGrid(), 2.5) == (None, 1.0)
