"""What each console control does, without ImGui: queued compositor commands."""

from __future__ import annotations

import pytest

from aria.clock import MusicalClock
from aria.console import logic
from aria.intelligence.devices.base import Adapter, DeviceLost, DeviceRunner
from aria.show import Show


@pytest.fixture
def show(giggio):
    return Show([giggio], seed=3)


def group(show, name):
    return next(g for g in show.compositor.groups("Giggio") if g.name == name)


def test_start_is_queued_until_the_next_frame(show):
    show.step(0.0)
    instance = logic.start_action(show.compositor, "Giggio", "Olhos", "olhar_cima")
    assert group(show, "Olhos").running == ()            # nothing touches the frame's state
    show.step(0.1)
    g = group(show, "Olhos")
    assert g.active == "olhar_cima" and g.running[0].instance == instance


def test_random_draws_from_the_group(show):
    show.step(0.0)
    _, name = logic.start_random(show.compositor, "Giggio", "Labial")
    show.step(0.05)
    assert name in logic.group_actions(show.compositor, "Giggio", "Labial")
    assert group(show, "Labial").active == name


def test_stop_group_fades_and_keeps_the_default_off(show):
    show.step(0.0)
    assert group(show, "NaoIntencionais").active == "respirar"
    logic.stop_group(show.compositor, "Giggio", "NaoIntencionais")
    show.step(0.1)
    g = group(show, "NaoIntencionais")
    assert g.active is None


def test_stop_one_instance(show):
    show.step(0.0)
    a = logic.start_action(show.compositor, "Giggio", "Olhos", "olhar_cima")
    b = logic.start_action(show.compositor, "Giggio", "Cabeca", "sim")
    show.step(0.1)
    logic.stop_instance(show.compositor, a)
    show.step(0.2)
    assert [(r.instance, r.active) for r in group(show, "Olhos").running] == [(a, False)]   # falling
    assert [(r.instance, r.active) for r in group(show, "Cabeca").running] == [(b, True)]


def test_transparency_is_clamped_and_queued(show):
    show.step(0.0)
    assert logic.set_transparency(show.compositor, "Giggio", "Olhos", 1.7) == 1.0
    assert logic.set_transparency(show.compositor, "Giggio", "Cabeca", -3) == 0.0
    assert logic.set_transparency(show.compositor, "Giggio", "Labial", float("nan")) == 0.0
    logic.set_transparency(show.compositor, "Giggio", "Emocoes", 0.25)
    show.step(0.1)
    assert group(show, "Olhos").transparency == 1.0 and group(show, "Emocoes").transparency == 0.25


def test_moved_and_move_group(show):
    assert logic.moved(["a", "b", "c", "d"], "d", 0) == ["d", "a", "b", "c"]
    assert logic.moved(["a", "b", "c"], "a", 99) == ["b", "c", "a"]
    assert logic.moved(["a", "b", "c"], "b", -5) == ["b", "a", "c"]
    show.step(0.0)
    first = [g.name for g in show.compositor.groups("Giggio")]
    assert logic.move_group(show.compositor, "Giggio", first[0], -1) == first    # already lowest
    new = logic.move_group(show.compositor, "Giggio", "All", -1)
    show.step(0.1)
    assert [g.name for g in show.compositor.groups("Giggio")] == new
    assert new[-2:] == ["All", "Cabeca"]


def test_drop_group_takes_the_targets_place(show):
    show.step(0.0)
    new = logic.drop_group(show.compositor, "Giggio", "Cabeca", "Emocoes")
    show.step(0.1)
    assert new == [g.name for g in show.compositor.groups("Giggio")]
    assert new.index("Cabeca") == 1 and new.index("Emocoes") == 2
    assert logic.drop_group(show.compositor, "Giggio", "Cabeca", "Cabeca") == new


def test_the_all_group_menu_holds_every_action(show):
    every = logic.group_actions(show.compositor, "Giggio", "All")
    assert set(logic.group_actions(show.compositor, "Giggio", "Labial")) < set(every)


def test_play_animation_checks_the_time_scale():
    calls = []

    class Body:
        def play(self, actor, clip, time_scale=1.0, at=None):
            calls.append((actor, clip, time_scale))

    assert logic.play_animation(Body(), "Giggio", "bow", 2.0) == 2.0
    for bad in (0.0, -1.0, float("inf")):
        with pytest.raises(ValueError):
            logic.play_animation(Body(), "Giggio", "bow", bad)
    assert calls == [("Giggio", "bow", 2.0)]


def test_live_bars_follow_the_envelope(show):
    show.step(0.0)
    logic.start_action(show.compositor, "Giggio", "Emocoes", "feliz")   # tin 1 s
    show.step(0.0)
    show.step(0.5)
    bars = logic.live_bars(group(show, "Emocoes"))
    assert [b.label for b in bars] == ["feliz"] and bars[0].level == pytest.approx(0.5)
    logic.start_action(show.compositor, "Giggio", "Emocoes", "triste")
    show.step(0.6)
    bars = logic.live_bars(group(show, "Emocoes"))
    assert [(b.label, b.active) for b in bars] == [("feliz", False), ("triste", True)]


def test_tempo_readout_from_the_musical_clock():
    clock = MusicalClock()
    clock.start(0.0, 0.5)                       # 120 BPM from t = 0
    tempo = logic.tempo_readout(clock, 2.25)    # beat 4.5: bar 2, beat 1, half way
    assert tempo.bpm == pytest.approx(120)
    assert (tempo.bar, tempo.beat_in_bar) == (2, 1) and tempo.phase == pytest.approx(0.5)
    assert logic.tempo_readout(clock, 2.25, beats_per_bar=3).bar == 2
    assert logic.tempo_readout(clock, 2.25, beats_per_bar=3).beat_in_bar == 2
    assert tempo.unit == 1.0 and tempo.text() == "quarter = 120.0   bar 2:1"


def test_tempo_readout_counts_the_conducted_beats_as_the_hud_does():
    """Mattinata's 6/8 in 2: the tempo in dotted quarters a minute, the bar's
    beats 1 and 2 (not the printed eighths 1-6 nor quarters 1-4), with the
    note value, and the pulse over the dotted quarter."""
    from aria.intelligence.conductor.meter import meter_grid
    from aria.intelligence.conductor.status import ConductingStatus, conducted_place
    from aria.performing.production import Production
    clock = MusicalClock()
    clock.start(0.0, 0.75)                      # 80 quarters a minute: 53.3 dotted quarters
    grid = meter_grid(6, 8, 80.0)
    tempo = logic.tempo_readout(clock, 7.5 * 0.75, grid=grid)       # quarter 7.5: conducted beat 5
    assert tempo.bpm == pytest.approx(80 / 1.5) and tempo.unit == 1.5
    assert (tempo.bar, tempo.beat_in_bar) == (3, 2) and tempo.phase == pytest.approx(0.0)
    assert logic.tempo_readout(clock, 8.25 * 0.75, grid=grid).phase == pytest.approx(0.5)
    assert tempo.text() == "dotted quarter = 53.3   bar 3:2"
    # the score's own bars and grid, as the live show hands them: the HUD's words, bar for bar
    p = Production("mattinata")
    grid = p.performance.beat_grid(p.score)
    for quarters in (0.0, 1.6, 4.0, 20.0, 31.0):
        tempo = logic.tempo_readout(clock, quarters * 0.75, position=p.position, grid=grid)
        place, unit = conducted_place(grid, quarters)
        hud = ConductingStatus("following", 80 / unit, p.position(quarters)[0], place, "mouse", 0.0, unit=unit)
        assert tempo.beat_in_bar in (1, 2) and tempo.unit == unit == 1.5, quarters
        assert hud.lines()[1].split("=")[1] == tempo.text().split("=")[1], quarters


class Flaky(Adapter):
    kind = "test"

    def __init__(self):
        super().__init__("baton")
        self.present = False

    def open(self):
        if not self.present:
            raise DeviceLost("unplugged")

    def read(self, timeout):
        self.stats.records += 1
        self.stats.malformed += 1
        return []

    def close(self):
        pass


def test_device_states_from_runners_and_plain_objects():
    adapter = Flaky()
    runner = DeviceRunner(adapter, lambda e: None, sleep=lambda s: None)
    runner.step()
    assert logic.device_status(runner).state == "reconnecting"
    assert "unplugged" in logic.device_status(runner).detail
    adapter.present = True
    runner.step()
    runner.step()
    status = logic.device_status(runner)
    assert status.ok and status.name == "baton" and "2 malformed" in status.detail   # opening reads once, then one more read

    class Plain:
        name, state = "osc", "listening"

    assert logic.device_statuses([Plain()]) == [logic.DeviceStatus("osc", "listening")]
    assert logic.device_statuses(None) == []


def test_performance_meter():
    meter = logic.PerformanceMeter()
    for i in range(31):
        meter.tick(i / 30, compositions=2 * i)
    assert meter.fps == pytest.approx(30)
    assert meter.compositions_per_second == pytest.approx(60)
    assert meter.graph()[-1] == pytest.approx(1000 / 30)
