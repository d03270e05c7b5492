"""``aria beats --meter``: the meter is conducted as the shows conduct it
(6/8 in 2 dotted quarters, slow in 6), so the clock an accompaniment plays
on counts the same beats; ``--beat`` / ``--beats-per-bar`` override the rule
as a performance file's ``[conductor]`` does; ``--tempo`` is the score's
quarter-note mark, the prior in those beats."""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys

import pytest

from aria.commands import beats as beats_command
from aria.commands.beats import _score_meter, _told_the_score
from aria.intelligence.conductor.follower import FollowerSettings
from aria.intelligence.conductor.meter import BeatRule
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.conductor.simulate import Conducting, simulate
from aria.intelligence.devices.events import Event

from core_fixtures import PROJECT


def told(*flags: str) -> tuple[FollowerSettings, str]:
    parser = argparse.ArgumentParser()
    beats_command.add_arguments(parser)
    return _told_the_score(FollowerSettings(anticipation=0.1), parser.parse_args(["--baton", "csv:x", *flags]))


def counted(settings: FollowerSettings) -> tuple[float, int, float | None]:
    grid = settings.grid
    return grid.step(0), grid.bar_beats[0], settings.expected_bpm


def test_the_meter_is_conducted_as_the_shows_conduct_it():
    dotted, line = told("--meter", "6/8", "--tempo", "80")
    assert counted(dotted) == (1.5, 2, pytest.approx(80 / 1.5)) and dotted.meter is None
    assert line == "6/8 in 2, each beat a dotted quarter (the tempo column counts them a minute)"
    assert counted(told("--meter", "6/8")[0]) == (1.5, 2, None)            # no tempo: not slow
    # eighths at 100 a minute (quarters at 50): a dotted beat at 33 is beaten in its parts
    assert counted(told("--meter", "6/8", "--tempo", "50")[0]) == (0.5, 6, pytest.approx(100.0))
    assert counted(told("--meter", "3/4", "--tempo", "96")[0]) == (1.0, 3, pytest.approx(96.0))
    assert counted(told("--meter", "2/2", "--tempo", "120")[0]) == (2.0, 2, pytest.approx(60.0))
    assert counted(told("--meter", "3")[0]) == (1.0, 3, None)               # a bare number: that many quarters
    assert counted(told("--meter", "6")[0]) == (1.0, 6, None)
    # the performance file's [conductor], on the command line
    assert counted(told("--meter", "6/8", "--tempo", "80", "--beat", "eighth")[0]) == (0.5, 6, pytest.approx(160.0))
    bars, line = told("--meter", "4/4", "--beats-per-bar", "2")
    assert counted(bars) == (2.0, 2, None) and "4/4 in 2, each beat a half" in line
    assert "each beat 0.8 quarter notes" in told("--meter", "4/4", "--beats-per-bar", "5")[1]
    # no meter: the follower counts quarter notes, --tempo is its prior as it was
    plain, line = told("--tempo", "90")
    assert (plain.grid, plain.expected_bpm, line) == (None, 90.0, "")
    with pytest.raises(ValueError, match="need --meter"):
        told("--beat", "eighth")


def test_a_conductor_beating_six_eight_in_two_moves_the_clock_a_bar_in_two(tmp_path):
    """The clock an --accompany file plays on: a simulated conductor beats
    6/8 in 2 at 60 a minute; each downbeat finds the clock at its bar
    (3 quarters a bar), as a show's does; told six beats a bar it ran a
    quarter note an ictus, two bars in the time of three."""
    settings, _ = told("--meter", "6/8", "--tempo", "80")
    perf = simulate(Conducting(bpm=60, meter="6/8", beats=2, bars=12, rate_hz=100, lead=0.1, jitter=0.01, seed=5))
    conductor = Conductor(settings)
    for t, p in zip(perf.t, perf.pos):
        conductor.handle(Event(float(t), "baton", "sample", {"pos": [float(v) for v in p]}))
    clock = conductor.clock
    errors = [abs(clock.beat_at(perf.sound_beats[2 * bar]) - 3.0 * bar) for bar in range(2, 11)]
    assert max(errors) < 0.2, errors
    assert [round(b.bpm) for b in conductor.beats[-6:]] == [60] * 6


def test_the_accompaniments_time_signature_is_conducted_alike(tmp_path):
    import mido
    track = mido.MidiTrack([mido.MetaMessage("time_signature", numerator=6, denominator=8),
                            mido.MetaMessage("set_tempo", tempo=mido.bpm2tempo(60))])
    mido.MidiFile(tracks=[track]).save(str(tmp_path / "a.mid"))
    assert _score_meter(str(tmp_path / "a.mid")) == ((6, 8), pytest.approx(60.0))
    settings, line = told("--accompany", str(tmp_path / "a.mid"), "--wav", str(tmp_path / "a.wav"))
    assert counted(settings) == (1.5, 2, pytest.approx(40.0)) and line.startswith("6/8 in 2")
    # the command line still wins, and the override applies to the file's meter
    assert counted(told("--accompany", str(tmp_path / "a.mid"), "--beat", "eighth")[0]) == (0.5, 6,
                                                                                          pytest.approx(120.0))


@pytest.mark.parametrize("flags, words", [
    (["--beat", "crotchet", "--meter", "6/8"], "argument --beat: invalid choice: 'crotchet'"),
    (["--beats-per-bar", "13", "--meter", "6/8"], "argument --beats-per-bar: must be at least 1 and at most 12"),
    (["--beats-per-bar", "2", "--beat", "half", "--meter", "4/4"], "not allowed with argument"),
    (["--meter", "6/7"], "--meter: meter must look like 3/4"),
    (["--beat", "eighth"], "aria beats: --beat and --beats-per-bar need --meter N/D"),
])
def test_bad_beats_are_one_usage_error(flags, words):
    done = subprocess.run([sys.executable, "-m", "aria", "beats", "--baton",
                           f"log:{PROJECT / 'devices/logs/baton-default.jsonl'}", *flags],
                          capture_output=True, text=True, timeout=120, cwd=PROJECT)
    assert done.returncode == 2 and words in done.stderr and "Traceback" not in done.stderr, done.stderr


def test_the_command_says_how_it_counts(tmp_path):
    done = subprocess.run([sys.executable, "-m", "aria", "beats", "--baton",
                           f"log:{PROJECT / 'devices/logs/baton-default.jsonl'}", "--meter", "6/8", "--json"],
                          capture_output=True, text=True, timeout=120, cwd=PROJECT)
    assert done.returncode == 0
    assert "aria beats: 6/8 in 2, each beat a dotted quarter (the tempo column counts them a minute)" in done.stderr


def test_a_meter_alone_is_a_grid_that_goes_on():
    from aria.intelligence.conductor.meter import meter_grid, note_value_of, parse_meter
    assert [parse_meter(t) for t in ("6/8", " 3/4 ", "3", "12/8", "2/2")] == [(6, 8), (3, 4), (3, 4), (12, 8), (2, 2)]
    for bad in ("three", "6/7", "0/4", "13/8", "3/0", "/4", ""):
        with pytest.raises(ValueError, match="meter must look like 3/4"):
            parse_meter(bad)
    grid = meter_grid(6, 8, 80.0)
    # one bar, and past its end the beats and their places go on alike (bar 11's second beat)
    assert grid.positions == (0.0, 1.5, 3.0) and grid.beat(21) == 31.5 and grid.place(21) == (1, 2)
    assert grid.count(30.0) == 20.0 and meter_grid(6, 8, 50.0).place(13) == (1, 6)
    assert (note_value_of(1.5), note_value_of(0.5), note_value_of(0.8)) == ("dotted-quarter", "eighth", None)


def test_a_meter_whose_beats_differ_goes_on_bar_by_bar():
    """``aria beats --meter 5/8 --beat quarter``: each bar two quarters and
    an eighth, every bar (and 4/4 in dotted quarters: 1.5, 1.5, 1). Past the
    one bar the grid holds, its beats went on at the last one's length: bar
    2 in eighths, the clock half a quarter an ictus behind from then on."""
    from aria.intelligence.conductor.meter import meter_grid
    settings, line = told("--meter", "5/8", "--beat", "quarter")
    assert line.startswith("5/8 in 3")
    conductor = Conductor(dataclasses.replace(settings, anticipation=0.0, initial_bpm=60.0))
    for k in range(9):
        conductor.handle(Event(1.0 + k, "key", "tap"))
    assert [b.position for b in conductor.beats] == [0.0, 1.0, 2.0, 2.5, 3.5, 4.5, 5.0, 6.0, 7.0]
    grid = settings.grid
    assert [grid.step(i) for i in range(-3, 6)] == [1.0, 1.0, 0.5, 1.0, 1.0, 0.5, 1.0, 1.0, 0.5]
    assert grid.beat(-1) == -0.5 and grid.count(-0.5) == -1.0 and grid.count(4.0) == 4.5
    assert [grid.place(i) for i in (2, 3, 7)] == [(2, 3), (0, 3), (1, 3)]
    dotted = meter_grid(4, 4, None, BeatRule(beat="dotted-quarter"))
    assert [dotted.beat(i) for i in range(7)] == [0.0, 1.5, 3.0, 4.0, 5.5, 7.0, 8.0]
    # an even meter goes on as before, and its grid is the same as it was
    assert meter_grid(6, 8, 80.0).beat(21) == 31.5 and meter_grid(6, 8, 80.0).count(-3.0) == -2.0


def test_a_recording_says_the_beat_it_was_followed_in(tmp_path, capsys):
    """``aria beats --record``: the log's header names its beat, as ``aria
    perform``'s does, so a show or a render replays it so. It named none,
    which is what a log made before the score's meter was counted says:
    a take conducted in 6/8 in 2 was replayed one ictus a quarter note,
    Mattinata at two thirds of its tempo."""
    from aria.intelligence.conductor.meter import QUARTERS
    from aria.intelligence.devices.log import read_log
    from aria.performing.baton import recording_rule
    parser = argparse.ArgumentParser()
    beats_command.add_arguments(parser)
    log = f"log:{PROJECT / 'devices/logs/baton-default.jsonl'}"
    expected = {"in-two.jsonl": (["--meter", "6/8"], None), "in-six.jsonl": (["--meter", "6/8", "--beat", "eighth"],
                                                                             BeatRule(beat="eighth")),
                "bars.jsonl": (["--meter", "3"], BeatRule(beats_per_bar=3)), "plain.jsonl": ([], QUARTERS)}
    for name, (flags, rule) in expected.items():
        args = parser.parse_args(["--baton", log, *flags, "--record", str(tmp_path / name), "--json"])
        assert beats_command.run(args) == 0
        recorded = f"log:{tmp_path / name}"
        assert recording_rule(recorded, read_log(tmp_path / name).header) == (rule, ""), name
    capsys.readouterr()


def _meter_change_midi(path, signatures=((4, 4, 2, 60), (6, 8, 4, 90))) -> str:
    """A MIDI file of one short note on each downbeat (silence to the next): for
    each (numerator, denominator, bars, quarter-note bpm) a time signature and a
    tempo mark, then its bars."""
    import mido
    tpb = 480
    track = mido.MidiTrack()
    for numerator, denominator, bars, bpm in signatures:
        track += [mido.MetaMessage("time_signature", numerator=numerator, denominator=denominator),
                  mido.MetaMessage("set_tempo", tempo=mido.bpm2tempo(bpm))]
        for _ in range(bars):
            track += [mido.Message("note_on", note=72, velocity=100, time=0),
                      mido.Message("note_off", note=72, velocity=0, time=tpb // 4),
                      mido.MetaMessage("marker", text="", time=numerator * 4 * tpb // denominator - tpb // 4)]
    mido.MidiFile(tracks=[track], ticks_per_beat=tpb).save(str(path))
    return str(path)


def _onsets(wav: str) -> list[float]:
    """Seconds from the WAV's start at which a note begins (notes apart by more than 0.3 s)."""
    import wave

    import numpy as np
    with wave.open(wav) as f:
        rate, channels = f.getframerate(), f.getnchannels()
        x = np.abs(np.frombuffer(f.readframes(f.getnframes()), np.int16).reshape(-1, channels)[:, 0].astype(float))
    loud = np.flatnonzero(x > 0.1 * x.max())
    return (loud[np.insert(np.diff(loud) > 0.3 * rate, 0, True)] / rate).tolist()


def test_an_accompaniments_meter_change_is_at_its_bar(tmp_path):
    """``--accompany`` a MIDI file in 4/4 for 2 bars, then 6/8 (at 90 a
    quarter: in 2): every time signature is on the grid at its tick, as a
    score's meter change. Taps a second apart, 4 a bar then 2: the clock
    finds each downbeat at its bar (0, 4, 8, then 3 quarters a bar), and the
    rendered accompaniment's downbeat notes come at the downbeat taps (0, 4,
    8, 10, 12, 14 s); read as 4/4 throughout (the first signature only) the
    6/8 bars took 3 taps each (11, 14, 17 s)."""
    from aria.intelligence.devices.log import LogWriter
    from aria.intelligence.conductor.meter import meter_changes_grid
    score = _meter_change_midi(tmp_path / "change.mid")
    settings, line = told("--accompany", score, "--wav", str(tmp_path / "a.wav"))
    assert line == ("4/4 in 4, each beat a quarter; 6/8 in 2 from bar 3 (the tempo column counts them a minute)")
    grid = settings.grid
    assert grid.positions == (0, 1, 2, 3, 4, 5, 6, 7, 8, 9.5, 11, 12.5, 14, 15.5, 17, 18.5, 20)
    assert grid.places == (0, 1, 2, 3) * 2 + (0, 1) * 4 and settings.expected_bpm == pytest.approx(60.0)
    assert grid == meter_changes_grid([(0.0, 4, 4), (8.0, 6, 8)], 20.0, [(0.0, 60.0), (8.0, 90.0)])
    taps = [1.0 + k for k in range(18)]
    conductor = Conductor(dataclasses.replace(settings, anticipation=0.0))
    for t in taps:
        conductor.handle(Event(t, "key", "tap"))
    downbeats = [0, 4, 8, 10, 12, 14]
    assert [round(conductor.clock.beat_at(taps[k]), 3) for k in downbeats] == [0, 4, 8, 11, 14, 17]
    # the same through the command, heard: the WAV's notes at the downbeat taps
    log = tmp_path / "taps.jsonl"
    writer = LogWriter(log, {"anticipation": 0.0})
    for t in taps:
        writer.write(Event(t, "key", "tap"))
    writer.close()
    done = subprocess.run([sys.executable, "-m", "aria", "beats", "--baton", f"log:{log}", "--json", "--accompany",
                           score, "--wav", str(tmp_path / "a.wav")],
                          capture_output=True, text=True, timeout=120, cwd=PROJECT)
    assert done.returncode == 0, done.stderr
    assert "6/8 in 2 from bar 3" in done.stderr and "6 notes on the conducted clock" in done.stderr
    onsets = _onsets(str(tmp_path / "a.wav"))
    assert [round(t - onsets[0], 1) for t in onsets] == [taps[k] - taps[0] for k in downbeats], onsets


def test_an_accompaniment_in_one_meter_is_counted_as_before(tmp_path):
    """One time signature (or the same one again later): the one-bar grid
    that goes on, as ``--meter`` with the file's tempo gives."""
    once = _meter_change_midi(tmp_path / "once.mid", ((6, 8, 4, 60),))
    again = _meter_change_midi(tmp_path / "again.mid", ((6, 8, 2, 60), (6, 8, 2, 60)))
    expected, expected_line = told("--meter", "6/8", "--tempo", "60")
    for score in (once, again):
        settings, line = told("--accompany", score, "--wav", str(tmp_path / "a.wav"))
        assert (settings, line) == (expected, expected_line)
        assert settings.grid.repeats and settings.grid.positions == (0.0, 1.5, 3.0)


def test_a_meter_map_lays_each_meters_bars_from_its_change():
    """Before the first time signature MIDI's 4/4; a change inside a bar cuts
    that bar short (its beats as many as begin in it); the last meter's bars
    reach the end (at least one); each bar is judged slow at its own mark."""
    from aria.intelligence.conductor.meter import meter_changes_grid
    late = meter_changes_grid([(4.0, 3, 4)], 7.0)
    assert late.positions == (0, 1, 2, 3, 4, 5, 6, 7) and late.bar_beats == (4,) * 4 + (3,) * 3
    cut = meter_changes_grid([(0.0, 4, 4), (6.0, 2, 4)], 6.0)
    assert cut.positions == (0, 1, 2, 3, 4, 5, 6, 7, 8) and cut.places == (0, 1, 2, 3, 0, 1, 0, 1)
    # 6/8 at 50 a quarter is slow (in 6), at 90 in 2
    slow = meter_changes_grid([(0.0, 6, 8)], 3.0, [(0.0, 50.0)])
    assert slow.bar_beats == (6,) * 6 and meter_changes_grid([(0.0, 6, 8)], 3.0, [(0.0, 90.0)]).bar_beats == (2, 2)


@pytest.mark.parametrize("ticks_per_beat, tempo, code", [(0, 500000, 1), (480, 0, 0)])
def test_a_midi_file_with_no_time_base_or_a_zero_tempo_is_no_traceback(tmp_path, ticks_per_beat, tempo, code):
    # ticks_per_beat 0 divided every tick by zero; a set_tempo of 0 made mido's tempo2bpm divide by zero
    import mido
    midi = mido.MidiFile(ticks_per_beat=480)
    track = mido.MidiTrack([mido.MetaMessage("set_tempo", tempo=tempo),
                            mido.MetaMessage("time_signature", numerator=6, denominator=8),
                            mido.Message("note_on", note=60, velocity=80, time=0),
                            mido.Message("note_off", note=60, time=480)])
    midi.tracks.append(track)
    midi.ticks_per_beat = ticks_per_beat
    path = tmp_path / "odd.mid"
    midi.save(path)
    done = subprocess.run([sys.executable, "-m", "aria", "beats", "--baton", f"log:{PROJECT / 'devices/logs/baton-default.jsonl'}",
                           "--accompany", str(path), "--wav", str(tmp_path / "out.wav")],
                          capture_output=True, text=True, cwd=PROJECT, timeout=120)
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr
    if code:
        assert f"{path}:0: not a valid MIDI file: its header gives 0 ticks per beat" in done.stderr
