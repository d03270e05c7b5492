"""The conducted beat of each meter (issue 14): one ictus moves the musical
clock by the beat a conductor gives the bar (6/8 in 2 dotted quarters, 2/2
in halves, 3/8 in 1), meter changes at their bar, the performance file's
override, and recordings that beat quarter notes replayed as they were."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aria.errors import FileError
from aria.intelligence.conductor.follower import FollowerSettings
from aria.intelligence.conductor.meter import (QUARTERS, BeatGrid, BeatRule, beat_grid, conducted_beat,
                                               recorded_rule)
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.conductor.simulate import Conducting, simulate
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.log import LogWriter
from aria.intelligence.score.performance import load_performance
from aria.performing.production import DEFAULT_LOG, Production, conducted_clock

from core_fixtures import PROJECT


def unit(meter: str, bpm: float | None = None, rule: BeatRule = BeatRule()) -> tuple[float, int]:
    n, d = (int(x) for x in meter.split("/"))
    u = conducted_beat(n, d, bpm, rule)
    return u.quarters, u.per_bar


def test_the_beat_of_each_meter():
    assert unit("4/4") == (1.0, 4) and unit("3/4") == (1.0, 3) and unit("2/4") == (1.0, 2)
    assert unit("2/2") == (2.0, 2) and unit("3/2") == (2.0, 3)
    assert unit("6/8") == (1.5, 2) and unit("9/8") == (1.5, 3) and unit("12/8") == (1.5, 4)
    assert unit("3/8") == (1.5, 1) and unit("6/4") == (3.0, 2) and unit("6/16") == (0.75, 2)
    assert unit("5/8") == (0.5, 5) and unit("7/8") == (0.5, 7)      # irregular: the printed unit
    # the tempo decides a compound meter: Mattinata's 80 a quarter is 53 dotted quarters, in 2;
    # eighths at 100 (quarters at 50) are 33 dotted: beaten in 6
    assert unit("6/8", 80.0) == (1.5, 2) and unit("6/8", 60.0) == (1.5, 2)
    assert unit("6/8", 50.0) == (0.5, 6) and unit("3/8", 50.0) == (0.5, 3)
    assert unit("4/4", 20.0) == (1.0, 4)                                 # a simple meter stays
    # the performance file's override
    assert unit("6/8", 80.0, BeatRule(beat="eighth")) == (0.5, 6)
    assert unit("6/8", 80.0, BeatRule(beats_per_bar=6)) == (0.5, 6)
    assert unit("4/4", None, BeatRule(beat="half")) == (2.0, 2)
    for bad in ({"beat": "crotchet"}, {"beats_per_bar": 0}, {"beats_per_bar": 2.5},
                {"beat": "eighth", "beats_per_bar": 6}):
        with pytest.raises(ValueError):
            BeatRule(**bad)


def test_a_grid_with_a_meter_change_and_a_pickup():
    # a quarter's pickup in 4/4, a bar of 4/4, two of 6/8 (in 2), one of 2/2
    grid = beat_grid([(0.0, 1.0, 4, 4, 100.0), (1.0, 4.0, 4, 4, 100.0), (5.0, 3.0, 6, 8, 100.0),
                      (8.0, 3.0, 6, 8, 100.0), (11.0, 4.0, 2, 2, 100.0)])
    assert grid.positions == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.5, 8.0, 9.5, 11.0, 13.0, 15.0)
    assert [grid.place(i) for i in range(11)] == [(3, 4), (0, 4), (1, 4), (2, 4), (3, 4), (0, 2), (1, 2),
                                                  (0, 2), (1, 2), (0, 2), (1, 2)]
    assert grid.beat(5.5) == 5.75 and grid.count(5.75) == 5.5 and grid.step(5) == 1.5 and grid.step(9) == 2.0
    assert grid.beat(12) == 17.0 and grid.count(-1.0) == -1.0 and grid.place(11) == (0, 2)
    # an eighth's pickup in 6/8 in 2 has no beat of its own: the first is bar 2's downbeat
    six = beat_grid([(0.0, 0.5, 6, 8, 80.0), (0.5, 3.0, 6, 8, 80.0)])
    assert six.positions == (0.5, 2.0, 3.5) and math.ceil(six.count(0.0)) == 0
    empty = BeatGrid()
    assert (empty.beat(3.5), empty.count(2.0), empty.step(7), empty.place(3)) == (3.5, 2.0, 1.0, None)


def taps(times: list[float]) -> list[Event]:
    return [Event(t, "key", "tap") for t in times]


def test_a_meter_change_is_honoured_at_its_bar():
    """Two bars of 4/4 then 6/8 in 2, tapped at a steady 60: four taps a
    bar, then two; each tap is where its beat is on the clock."""
    grid = beat_grid([(0.0, 4.0, 4, 4, 60.0), (4.0, 4.0, 4, 4, 60.0), (8.0, 3.0, 6, 8, 90.0),
                      (11.0, 3.0, 6, 8, 90.0), (14.0, 3.0, 6, 8, 90.0)])
    c = Conductor(FollowerSettings(anticipation=0.0, grid=grid, initial_bpm=60.0))
    times = [1.0 + k for k in range(14)]
    for e in taps(times):
        c.handle(e)
    assert [b.index for b in c.beats] == list(range(14))
    assert [b.position for b in c.beats] == list(grid.positions[:14])
    for k in range(2, 14):
        assert c.clock.beat_at(times[k]) == pytest.approx(grid.positions[k], abs=1e-6), k
    # at 60 conducted beats a minute the clock runs at 60 quarters in 4/4, 90 in 6/8
    assert c.clock.bpm_at(6.5) == pytest.approx(60.0) and c.clock.bpm_at(12.5) == pytest.approx(90.0)


def test_a_four_four_grid_conducts_as_one_ictus_a_quarter():
    """A 4/4 score's grid changes nothing: the same clock, segment for
    segment, as the follower told no score."""
    from aria.intelligence.devices.log import read_log
    grid = beat_grid([(4.0 * k, 4.0, 4, 4, 92.0) for k in range(30)])
    events = read_log(DEFAULT_LOG).events            # 4/4 at about 92, beaten in quarters
    plain, gridded = Conductor(FollowerSettings(anticipation=0.12)), Conductor(FollowerSettings(anticipation=0.12,
                                                                                                   grid=grid))
    for e in events:
        plain.handle(e)
        gridded.handle(e)
    assert len(plain.beats) >= 100
    assert gridded.clock.segments() == plain.clock.segments()
    assert [b.index for b in gridded.beats] == [b.index for b in plain.beats]


@pytest.fixture(scope="module")
def mattinata(aria_cache):
    return Production(None)


def sampled(perf) -> list[Event]:
    return [Event(float(t), "baton", "sample", {"pos": [float(v) for v in p]}) for t, p in zip(perf.t, perf.pos)]


def test_a_conductor_beating_six_eight_in_two_drives_mattinata_bar_by_bar(mattinata):
    """Mattinata (6/8, 80 a quarter): the live follower expects 53 dotted
    quarters a minute, two to a bar. A simulated conductor beating in 2 at
    60 with rubato: every downbeat sounds at its bar's start, 32 bars in
    64 ictuses, the last note at about 66 s."""
    settings = mattinata.settings
    assert settings.expected_bpm == pytest.approx(80.0 / 1.5)
    assert settings.grid.positions[:4] == (0.0, 1.5, 3.0, 4.5) and len(settings.grid.positions) == 65
    perf = simulate(Conducting(bpm=60, meter="6/8", beats=2, bars=34, rate_hz=100, lead=0.1, jitter=0.01,
                               rubato=0.05, seed=3))
    clock = conducted_clock(sampled(perf), settings)
    score = mattinata.score
    errors = []
    for bar in range(2, 33):
        sound = perf.sound_beats[2 * (bar - 1)]
        errors.append(abs(clock.beat_at(sound) - score.beat_of(bar)))
        assert score.bar_beat(clock.beat_at(sound) + 0.2)[:2][0] == bar
    # measured: median 0.03 quarter, worst 0.09 (rubato, 10 ms jitter)
    assert max(errors) < 0.2 and sorted(errors)[len(errors) // 2] < 0.06, errors
    end = clock.time_of(mattinata.end_beat)     # the last note ends at 95.5: between ictus 63 and 64
    when = float(np.interp(mattinata.end_beat, 1.5 * np.arange(len(perf.sound_beats)), perf.sound_beats))
    assert end == pytest.approx(when, abs=0.2) and 60.0 < end < 70.0


def test_a_quarter_note_log_still_conducts_mattinata_in_66_seconds(mattinata, tmp_path):
    """The bundled baton log beats quarter notes (its header says so): a
    show replays it so, the length the README quotes. A log of before
    (no beat in its header) is replayed the same way and says why."""
    from aria.performing.baton import open_baton
    from aria.intelligence.devices.log import read_log
    log = read_log(DEFAULT_LOG)
    assert log.header["beat"] == "quarter" and recorded_rule(log.header) == QUARTERS
    baton = open_baton(f"log:{DEFAULT_LOG}")
    assert baton.beat_rule == QUARTERS and baton.note == ""
    quarters = Production(None, beat_rule=baton.beat_rule, anticipation=log.header["anticipation"])
    clock = conducted_clock(baton.events, quarters.settings)
    assert clock.time_of(quarters.end_beat) == pytest.approx(64.0, abs=0.5)
    old = tmp_path / "old.jsonl"
    header = {k: v for k, v in log.header.items() if k not in ("aria_log", "beat")}
    with LogWriter(old, header) as w:
        for e in log.events[:50]:
            w.write(e)
    legacy = open_baton(f"log:{old}")
    assert legacy.beat_rule == QUARTERS and "quarter note" in legacy.note
    # read in 2, the same log would finish the piece in two thirds of the time
    in_two = conducted_clock(baton.events, mattinata.settings)
    assert in_two.time_of(mattinata.end_beat) < 0.75 * clock.time_of(quarters.end_beat)


def test_recorded_rules():
    assert recorded_rule({"aria_log": 1}) == QUARTERS
    assert recorded_rule({"aria_log": 1, "beat": "score"}) is None
    assert recorded_rule({"aria_log": 1, "beat": "eighth"}) == BeatRule(beat="eighth")
    assert recorded_rule({"aria_log": 1, "beat": "score", "beats_per_bar": 6}) == BeatRule(beats_per_bar=6)
    assert recorded_rule({}) is None                  # a CSV take: the score's beat
    for rule in (BeatRule(), BeatRule(beat="eighth"), BeatRule(beats_per_bar=6)):
        assert recorded_rule({"aria_log": 1, **rule.header()}) == (None if rule == BeatRule() else rule)
    with pytest.raises(ValueError):
        recorded_rule({"aria_log": 1, "beat": 3})


def performance_with(tmp_path, conductor: str):
    folder = tmp_path / "slow"
    folder.mkdir()
    source = PROJECT / "scores" / "mattinata"
    (folder / "mattinata.mxl").write_bytes((source / "mattinata.mxl").read_bytes())
    (folder / "SOURCES.md").write_text("test copy\n")
    text = (source / "performance.toml").read_text(encoding="utf-8").replace("[timing]", conductor + "\n[timing]")
    (folder / "performance.toml").write_text(text, encoding="utf-8")
    return folder / "performance.toml"


@pytest.mark.parametrize("conductor", ['[conductor]\nbeat = "eighth"', "[conductor]\nbeats_per_bar = 6"])
def test_the_performance_file_can_ask_for_a_slow_six_eight_in_six(tmp_path, mattinata, conductor):
    path = performance_with(tmp_path, conductor)
    production = Production(path, prepared=None)
    s = production.settings
    assert s.expected_bpm == pytest.approx(160.0) and s.grid.step(0) == 0.5 and s.grid.place(7) == (1, 6)
    # six taps a bar at 120 eighths a minute: bar 3 at the 13th
    c = Conductor(s)
    times = [1.0 + 0.5 * k for k in range(20)]
    for e in taps(times):
        c.handle(e)
    assert c.clock.beat_at(times[12]) == pytest.approx(production.score.beat_of(3), abs=1e-3)
    assert production.beat_rule.header() == ({"beat": "eighth"} if "eighth" in conductor
                                             else {"beat": "score", "beats_per_bar": 6})


def test_the_override_is_checked(tmp_path):
    path = performance_with(tmp_path, '[conductor]\nbeat = "eighth"\nbeats_per_bar = 6\ntempo = 3')
    with pytest.raises(FileError) as err:
        load_performance(path)
    text = str(err.value)
    assert "not both" in text and "unknown" in text and "tempo" in text


def test_midi_clock_counts_quarters_on_a_six_eight_score(mattinata):
    """MIDI clock is 24 to the quarter whatever the meter: on Mattinata's
    grid it still moves the clock a quarter a beat."""
    from aria.intelligence.devices.log import read_log, replay
    c = Conductor(mattinata.settings)
    replay(read_log(PROJECT / "devices" / "logs" / "midi-clock.jsonl").events, c.handle)
    assert [b.index for b in c.beats] == list(range(32)) + list(range(32, 40))
    assert c.beats[10].position == 10
    # … at the sequencer's tempo, not held inside the score's prior for dotted quarters (30–96)
    plain = Conductor()
    replay(read_log(PROJECT / "devices" / "logs" / "midi-clock.jsonl").events, plain.handle)
    assert [b.bpm for b in c.beats] == [b.bpm for b in plain.beats] and c.beats[-1].bpm == pytest.approx(132.0, rel=0.01)
    assert c.clock.segments() == plain.clock.segments()


def test_a_live_show_follows_in_two_and_its_recording_says_so(tmp_path, aria_cache):
    """``aria perform``'s show: the mouse (a live baton) conducts Mattinata
    in 2 with the score's tempo as prior; ``--record`` writes the beat in
    the log's header, and the log replayed (as ``aria render`` reads it)
    builds the same clock."""
    import io

    from aria.intelligence.devices.log import read_log
    from aria.performing.baton import Baton, open_baton
    from aria.performing.live import LiveOptions, LiveShow
    from aria.performing.soak import VirtualClock
    rec = tmp_path / "take.jsonl"
    clock = VirtualClock()
    live = LiveShow(None, Baton("mouse", "window"), LiveOptions(audio=False, console=False, ifp=False, record=rec),
                    stream=io.StringIO(), clock=clock)
    perf = simulate(Conducting(bpm=56, meter="6/8", beats=2, bars=5, rate_hz=100, lead=0.1, jitter=0.005,
                               rest=0.5, seed=2))
    try:
        settings = live.production.settings
        assert settings.expected_bpm == pytest.approx(80.0 / 1.5) and settings.grid.step(0) == 1.5
        for t, p in zip(perf.t, perf.pos):
            clock.t = float(t)
            live.hub.handle(Event(float(t), "mouse", "sample", {"pos": [float(v) for v in p]}))
        played = live.production.clock
        assert played.beat_at(perf.sound_beats[8]) == pytest.approx(live.production.score.beat_of(5), abs=0.1)
    finally:
        live.close()
    log = read_log(rec)
    assert log.header["beat"] == "score"
    baton = open_baton(f"log:{rec}")
    assert baton.beat_rule is None and baton.note == ""
    again = conducted_clock([e for e in log.events], Production(None, beat_rule=baton.beat_rule).settings)
    # the same history up to the show's close (which stops its clock)
    assert [again.beat_at(t) for t in perf.sound_beats[:10]] == [played.beat_at(t) for t in perf.sound_beats[:10]]


def test_a_full_first_bar_that_its_beats_do_not_divide_is_no_pickup():
    """A first bar as long as its meter is a whole bar, however the rule
    beats it: a 5/8 (or 3/8) score replayed from a log that counted quarter
    notes, ``[conductor] beat = "quarter"``, 4/4 beaten in dotted quarters.
    It was taken for a pickup (shorter than its beats), its beats counted back
    from bar 2: the downbeat of bar 1 was gone and every beat of the bar half a
    quarter late."""
    five = beat_grid([(0.0, 2.5, 5, 8, 90.0), (2.5, 2.5, 5, 8, 90.0)], QUARTERS)
    assert five.positions == (0.0, 1.0, 2.0, 2.5, 3.5, 4.5, 5.0)
    assert [five.place(i) for i in range(6)] == [(0, 3), (1, 3), (2, 3), (0, 3), (1, 3), (2, 3)]
    three = beat_grid([(0.0, 1.5, 3, 8, 90.0), (1.5, 1.5, 3, 8, 90.0)], QUARTERS)
    assert three.positions[:3] == (0.0, 1.0, 1.5) and three.place(0) == (0, 2)
    dotted = beat_grid([(0.0, 4.0, 4, 4, 90.0), (4.0, 4.0, 4, 4, 90.0)], BeatRule(beat="dotted-quarter"))
    assert dotted.positions[:4] == (0.0, 1.5, 3.0, 4.0)
    # a real pickup still counts back from the downbeat: an eighth before a 5/8 bar in quarters has none
    pickup = beat_grid([(0.0, 0.5, 5, 8, 90.0), (0.5, 2.5, 5, 8, 90.0)], QUARTERS)
    assert pickup.positions[0] == 0.5 and pickup.place(0) == (0, 3)
    # taps at 60 on the 5/8 score in quarters: the first tap is bar 1's downbeat
    c = Conductor(FollowerSettings(anticipation=0.0, grid=five, initial_bpm=60.0))
    times = [1.0 + k for k in range(6)]
    for e in taps(times):
        c.handle(e)
    assert [b.position for b in c.beats] == [0.0, 1.0, 2.0, 2.5, 3.5, 4.5]
