"""Bundled logs, record/replay, malformed records and the ``aria beats``
command on every file source."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from aria.commands import beats as beats_command
from aria.intelligence.conductor.follower import FollowerSettings
from aria.intelligence.conductor.fmeasure import f_measure
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.devices.events import BadEvent, Event
from aria.intelligence.devices.log import LogWriter, parse_log, read_log, replay

ROOT = Path(__file__).resolve().parents[2]
LOGS = ROOT / "devices" / "logs"


def run_beats(*argv: str, capsys) -> dict:
    parser = argparse.ArgumentParser()
    beats_command.add_arguments(parser)
    assert beats_command.run(parser.parse_args([*argv, "--json"])) == 0
    # The summary is the first thing printed; a thread left over from another
    # test may print after it into the same captured stream, so decode only it.
    summary, _ = json.JSONDecoder().raw_decode(capsys.readouterr().out)
    return summary


def test_bundled_logs_say_they_are_simulated():
    for name in ("baton-default.jsonl", "midi-clock.jsonl", "osc-session.jsonl"):
        log = read_log(LOGS / name)
        assert log.header["simulated"] is True and "SIMULATED" in log.header["note"]
        assert log.malformed == 0 and log.events


def test_bundled_logs_are_what_the_simulator_makes(tmp_path):
    subprocess.run([sys.executable, str(ROOT / "tools" / "simulate_conductor.py"), "--out", str(tmp_path)],
                   check=True, capture_output=True)
    for name in ("baton-default.jsonl", "midi-clock.jsonl", "osc-session.jsonl"):
        assert (tmp_path / name).read_bytes() == (LOGS / name).read_bytes(), name


def test_bundled_baton_log_scores(capsys):
    log = read_log(LOGS / "baton-default.jsonl")
    out = run_beats("--baton", f"log:{LOGS / 'baton-default.jsonl'}",
                    "--anticipation", str(log.header["anticipation"]), capsys=capsys)
    assert f_measure(log.header["reference_beats"], out["beats"]) >= 0.98
    assert len(out["tempo"]) == len(out["beats"]) == len(out["dynamics"])
    assert all(80 <= bpm <= 105 for bpm in out["tempo"][2:])
    # without --anticipation the log's header says how far its conductor leads
    assert run_beats("--baton", f"log:{LOGS / 'baton-default.jsonl'}", capsys=capsys) == out


def test_bundled_midi_clock_log(capsys):
    out = run_beats("--baton", f"log:{LOGS / 'midi-clock.jsonl'}", capsys=capsys)
    tempo = out["tempo"]
    assert tempo[5] == pytest.approx(120.0, rel=0.01)
    assert tempo[-1] == pytest.approx(132.0, rel=0.01)
    # 16 + 16 beats before the stop, then 8 more from Song Position bar 9
    assert len(out["beats"]) == 16 + 16 + 8
    c = Conductor()
    replay(read_log(LOGS / "midi-clock.jsonl").events, c.handle)
    assert [b.index for b in c.beats] == list(range(32)) + list(range(32, 40))
    stop = next(e.t for e in read_log(LOGS / "midi-clock.jsonl").events if e.kind == "stop")
    assert c.clock.beat_at(stop + 0.5) == c.clock.beat_at(stop + 0.9)   # stopped means stopped


def test_bundled_osc_log(capsys):
    out = run_beats("--baton", f"log:{LOGS / 'osc-session.jsonl'}", capsys=capsys)
    assert len(out["beats"]) == 16 and set(out["tempo"]) == {80.0}
    # at 10x live speed the replay takes about 1.3 s and gives the same beats
    import time
    start = time.monotonic()
    assert run_beats("--baton", f"log:{LOGS / 'osc-session.jsonl'}", "--speed", "10", capsys=capsys) == out
    assert 1.2 < time.monotonic() - start < 3.0


def test_replaying_a_log_twice_gives_identical_outputs():
    log = read_log(LOGS / "baton-default.jsonl")
    results = []
    for _ in range(2):
        conductor = Conductor(FollowerSettings(anticipation=0.12))
        replay(log.events, conductor.handle)
        results.append((conductor.summary(), conductor.clock.segments()))
    assert results[0] == results[1]


def test_record_then_replay_live_speed_on_a_virtual_clock(tmp_path):
    log = read_log(LOGS / "osc-session.jsonl")
    path = tmp_path / "rec.jsonl"
    forwarded = []
    live = Conductor(forward=forwarded.append)
    with LogWriter(path, {"source": "test"}) as w:
        for e in log.events:
            w.write(e)
            live.handle(e)
    assert {e.kind for e in forwarded} >= {"action", "transparency", "mouth", "phoneme", "channels"}
    again = read_log(path)
    assert again.events == log.events
    now = [0.0]
    slept = []
    def sleep(s):
        slept.append(s)
        now[0] += s
    replayed = Conductor()
    n = replay(again.events, replayed.handle, speed=1.0, clock=lambda: now[0], sleep=sleep)
    assert n == len(log.events)
    assert replayed.summary() == live.summary()
    assert sum(slept) == pytest.approx(log.events[-1].t - log.events[0].t)


def test_malformed_log_lines_are_counted_and_dropped():
    lines = [
        '{"aria_log": 1}',
        '{"t": 0.0, "src": "x", "kind": "tap"}',
        'not json',
        '{"t": "soon", "kind": "tap"}',
        '{"t": 1.0, "kind": "warp"}',
        '[1, 2]',
        '{"kind": "tap"}',
        '{"t": 0.5, "src": "x", "kind": "tap"}',
    ]
    log = parse_log(lines, "x.jsonl")
    assert len(log.events) == 2 and log.malformed == 5
    assert log.problems[0].startswith("x.jsonl:3:")


def test_events_that_do_not_fit_never_raise_out_of_the_conductor():
    c = Conductor()
    for e in (Event(0.0, "x", "sample", {}), Event(0.1, "x", "tempo", {"bpm": "fast"}),
              Event(0.2, "x", "tempo", {"bpm": 0}), Event(0.3, "x", "sample", {"pos": [1]}),
              Event(0.4, "x", "beat", {"bpm": "x"})):
        c.handle(e)
    assert c.errors == 5
    with pytest.raises(BadEvent):
        Event(float("nan"), "x", "tap")


def test_beats_from_a_csv_file_and_the_json_shape(tmp_path, capsys):
    from aria.intelligence.conductor.simulate import Conducting, simulate
    perf = simulate(Conducting(bpm=120, bars=6, seed=3))
    path = tmp_path / "baton.csv"
    lines = ["t,x,y,z"] + [f"{t:.4f},{p[0]:.5f},{p[1]:.5f},{p[2]:.5f}" for t, p in zip(perf.t, perf.pos)]
    lines.insert(50, "garbage,,")
    path.write_text("\n".join(lines) + "\n")
    out = run_beats("--baton", f"csv:{path}", "--anticipation", "0.1", capsys=capsys)
    assert set(out) == {"beats", "tempo", "dynamics"}
    assert f_measure(perf.sound_beats, out["beats"]) >= 0.98


def test_beats_cli_records_a_log(tmp_path, capsys):
    rec = tmp_path / "out.jsonl"
    out = run_beats("--baton", f"log:{LOGS / 'osc-session.jsonl'}", "--record", str(rec), capsys=capsys)
    assert len(read_log(rec).events) == len(read_log(LOGS / "osc-session.jsonl").events)
    assert len(out["beats"]) == 16


def test_beats_cli_bad_source(capsys):
    parser = argparse.ArgumentParser()
    beats_command.add_arguments(parser)
    assert beats_command.run(parser.parse_args(["--baton", "carrier-pigeon:1"])) == 2
    assert "source must be one of" in capsys.readouterr().err


def test_beats_cli_record_where_no_file_can_be_made_is_a_usage_error(capsys):
    # missing folders are made (a fresh clone has no out/); a file in the way cannot be
    parser = argparse.ArgumentParser()
    beats_command.add_arguments(parser)
    with pytest.raises(SystemExit) as done:
        parser.parse_args(["--baton", f"log:{LOGS / 'osc-session.jsonl'}",
                           "--record", str(LOGS / "osc-session.jsonl" / "out.jsonl")])
    assert done.value.code == 2 and "osc-session.jsonl: is a file, not a folder" in capsys.readouterr().err


@pytest.mark.parametrize("argv, code, says", [
    (["--speed", "0"], 2, "--speed must be positive"),
    (["--wav", "x.wav"], 2, "--accompany and --wav go together"),
    (["--play"], 2, "--play needs --accompany MIDI"),
])
def test_beats_cli_bad_arguments_are_one_line_before_anything_runs(argv, code, says, capsys):
    parser = argparse.ArgumentParser()
    beats_command.add_arguments(parser)
    args = parser.parse_args(["--baton", f"log:{LOGS / 'osc-session.jsonl'}", *argv])
    assert beats_command.run(args) == code
    captured = capsys.readouterr()
    assert says in captured.err and "Traceback" not in captured.err
    assert captured.out == ""                  # no beats were followed


def test_beats_renders_a_midi_file_on_the_conducted_clock(tmp_path, capsys):
    import mido
    import wave
    mid = mido.MidiFile(ticks_per_beat=480)
    track = mido.MidiTrack()
    for k in range(8):
        track.append(mido.Message("note_on", note=60 + k, velocity=90, time=0 if k == 0 else 240))
        track.append(mido.Message("note_off", note=60 + k, time=240))
    mid.tracks.append(track)
    mid.save(str(tmp_path / "acc.mid"))
    out = run_beats("--baton", f"log:{LOGS / 'baton-default.jsonl'}", "--accompany", str(tmp_path / "acc.mid"),
                    "--wav", str(tmp_path / "acc.wav"), capsys=capsys)
    with wave.open(str(tmp_path / "acc.wav")) as w:
        seconds = w.getnframes() / w.getframerate()
    # eight beats of music, starting on the first conducted beat
    assert out["beats"][8] < seconds < out["beats"][8] + 1.5


def test_beats_are_on_the_files_own_clock(tmp_path, capsys):
    """A tracker whose clock reads 5000 s when the file starts: the beats
    printed are on that clock, not counted from the first sample."""
    from aria.intelligence.conductor.simulate import Conducting, simulate
    perf = simulate(Conducting(bpm=100, bars=6, seed=4))
    path = tmp_path / "late.csv"
    path.write_text("t,x,y,z\n" + "".join(f"{5000 + t:.4f},{p[0]:.5f},{p[1]:.5f},{p[2]:.5f}\n"
                                          for t, p in zip(perf.t, perf.pos)))
    out = run_beats("--baton", f"csv:{path}", "--anticipation", "0.1", capsys=capsys)
    assert f_measure(5000 + perf.sound_beats, out["beats"]) >= 0.98
    # the table says the same, on the same clock
    parser = argparse.ArgumentParser()
    beats_command.add_arguments(parser)
    assert beats_command.run(parser.parse_args(["--baton", f"csv:{path}", "--anticipation", "0.1"])) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()[1:]]
    assert [float(r[1]) for r in rows] == pytest.approx(out["beats"], abs=0.0011)
