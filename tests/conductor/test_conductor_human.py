"""The follower on motion like real people's: no metric scale (metres,
centimetres, pixels, frame fractions, a growing bounding box), 15–240 Hz,
camera-like simulated takes, cold starts, rebounds, a conductor who stops
against a tracker that loses the hand; the offset-free scoring and the
naive baseline; the real takes when they have been fetched."""

from __future__ import annotations

import http.server
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from aria.errors import FileError
from aria.intelligence.conductor.fmeasure import f_measure
from aria.intelligence.conductor.follower import BeatFollower, FollowerSettings
from aria.intelligence.conductor.gesture import jitter
from aria.intelligence.conductor.simulate import Conducting, HumanConducting, camera_take, growing_box, simulate
from aria.intelligence.conductor.takes import (Take, constant_offset, naive_lowest_points, offset_free_f,
                                               read_takes, read_tutor_csv)

ROOT = Path(__file__).resolve().parents[2]
REAL = ROOT / "devices" / "logs" / "real" / "conducting-tutor"


def follow_heights(t, h, **settings) -> BeatFollower:
    f = BeatFollower(FollowerSettings(**settings))
    for tt, hh in zip(t, h):
        f.sample(float(tt), float(hh))
    return f


@pytest.mark.parametrize("scale,offset", [(1.0, 0.0), (100.0, 0.0), (1 / 0.0254, 40.0), (1000.0, -300.0),
                                          (0.01, 0.5)])
def test_the_same_conductor_in_any_unit_gives_the_same_beats(scale, offset):
    """Metres, centimetres, inches above a table, millimetres below the
    camera's axis, a hundredth: nothing is assumed about the unit."""
    c = Conducting(bpm=96, meter="3/4", rate_hz=60, lead=0.1, rubato=0.08, noise=0.002, bars=10, seed=21)
    perf = simulate(c)
    f = follow_heights(perf.t, offset + scale * perf.pos[:, 1], anticipation=c.lead)
    assert f_measure(perf.sound_beats, [b.time for b in f.beats]) >= 0.98
    # dynamics are the conductor's own: the same in every unit
    base = follow_heights(perf.t, perf.pos[:, 1], anticipation=c.lead)
    assert [round(b.dynamics, 6) for b in f.beats] == pytest.approx([round(b.dynamics, 6) for b in base.beats],
                                                                    abs=1e-6)


@pytest.mark.parametrize("fps", [15, 30, 60, 240])
@pytest.mark.parametrize("normalise", ["frame", "pixels"])
def test_camera_like_takes_at_any_rate(fps, normalise):
    take = camera_take(HumanConducting(bpm=100, meter="4/4", bars=8, fps=fps, normalise=normalise, seed=fps))
    f = follow_heights(take.t, take.height, anticipation=0.0)
    score, _, _ = offset_free_f(take.beats, [b.ictus for b in f.beats])
    naive, _, _ = offset_free_f(take.beats, naive_lowest_points(take.t, take.height))
    assert score >= (0.9 if fps == 15 else 0.95)
    assert score >= naive - 0.02


def test_rebound_dips_are_not_beats_and_the_tempo_is_not_doubled():
    take = camera_take(HumanConducting(bpm=80, meter="2/4", bars=12, rebound=0.3, dropout=0.0, burst=0.0, seed=4))
    f = follow_heights(take.t, take.height, anticipation=0.0)
    assert offset_free_f(take.beats, [b.ictus for b in f.beats])[0] >= 0.95
    assert f.rejected > 0                        # it saw the dips and set them aside
    assert np.median([b.bpm for b in f.beats[4:]]) == pytest.approx(80, rel=0.1)


def test_never_silent_for_long_while_the_hand_beats():
    """Stroke sizes wandering over 3x: between two beats found there is at
    most one beat period more than the conductor's own interval."""
    take = camera_take(HumanConducting(bpm=110, meter="4/4", bars=12, amplitude=3.0, dropout=0.0, burst=0.0,
                                       seed=8))
    f = follow_heights(take.t, take.height, anticipation=0.0)
    found = np.array([b.ictus for b in f.beats])
    assert np.max(np.diff(found)) <= 2.0 * 60 / 110 * 1.1
    assert offset_free_f(take.beats, found)[0] >= 0.95


def test_the_first_beat_comes_within_two_gestures_of_a_cold_start():
    for seed in range(4):
        c = Conducting(bpm=90, meter="4/4", rate_hz=30, bars=4, seed=seed)
        perf = simulate(c)
        f = follow_heights(perf.t, 7.0 * perf.pos[:, 1], anticipation=c.lead)
        assert f.beats and f.beats[0].ictus <= perf.ictus[1] + 0.07
    # joining a conductor mid-gesture (the camera switched on while they
    # conduct): the first beat by the second ictus, from 15 frames/s up
    for rate, bpm in ((15, 90), (30, 120), (30, 160), (240, 160)):
        perf = simulate(Conducting(bpm=bpm, rate_hz=rate, bars=6, seed=1))
        start = perf.ictus[4] + 0.37 * (perf.ictus[5] - perf.ictus[4])
        late = perf.t >= start
        f = follow_heights(perf.t[late], 40.0 * perf.pos[late, 1] + 3.0, anticipation=0.0)
        assert f.beats[0].ictus <= perf.ictus[perf.ictus > start][1] + 0.07, (rate, bpm)
    # a hand at rest, in any unit, makes no beat at all
    rng = np.random.default_rng(3)
    t = np.arange(0, 20, 1 / 100)
    for scale in (0.003, 3.0):
        assert follow_heights(t, rng.normal(0, scale, t.size)).beats == []


def test_stopped_is_told_from_lost():
    c = Conducting(bpm=100, rate_hz=60, bars=4, seed=2)
    perf = simulate(c)
    f = follow_heights(perf.t, perf.pos[:, 1])
    end = float(perf.t[-1])
    assert f.state(end) in ("beating", "stopped")
    # the hand holds still (jitter only) for two seconds: stopped
    rng = np.random.default_rng(0)
    still = end + np.arange(1, 121) / 60
    for t in still:
        f.sample(float(t), float(perf.pos[-1, 1] + rng.normal(0, 0.001)))
    assert f.state(float(still[-1])) == "stopped"
    # then nothing arrives: the tracker lost the hand
    assert f.state(float(still[-1]) + 1.0) == "lost"
    assert BeatFollower().state(0.0) == "lost"       # nothing ever came


def test_jitter_estimate():
    rng = np.random.default_rng(1)
    assert jitter(rng.normal(0, 0.01, 400)) == pytest.approx(0.01, rel=0.15)
    t = np.arange(0, 2, 1 / 30)
    # a smooth stroke at 30 Hz barely moves it
    assert jitter(0.3 * np.sin(2 * np.pi * t / 0.6) + rng.normal(0, 0.003, t.size)) < 0.012


def test_growing_box_and_the_naive_detector():
    xy = np.array([[0.5, 0.5], [0.6, 0.4], [0.4, 0.7], [0.5, 0.5]])
    box = growing_box(xy)
    assert box[0].tolist() == [0.5, 0.5] and box[1].tolist() == [1.0, 0.0] and box[2].tolist() == [0.0, 1.0]
    assert box[3] == pytest.approx([0.5, 1 / 3])
    t = np.arange(0, 2.8, 0.01)
    h = np.abs(np.sin(np.pi * t / 0.5))          # bottoms every 0.5 s
    assert naive_lowest_points(t, h) == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0, 2.5], abs=0.011)


def test_offset_free_scoring_removes_a_constant_lag():
    ref = [1.0, 1.5, 2.0, 2.5, 3.0]
    late = [r + 0.09 for r in ref]               # a key pressed 90 ms after each ictus
    assert f_measure(ref, late) == 0.0
    assert constant_offset(ref, late) == pytest.approx(-0.09)
    score, shift, counts = offset_free_f(ref, late + [5.0])
    assert shift == pytest.approx(-0.09) and counts == (5, 5, 6) and score == pytest.approx(2 * 5 / 11)


def _write_tutor(path: Path, take: Take) -> None:
    rows = ["frame,time_sig,x_norm,y_norm,vx_norm,vy_norm,ax_norm,ay_norm,beat"]
    beats = {round(b * 30) for b in take.beats}
    for t, (x, y) in zip(take.t, take.xy):
        k = round(t * 30)
        rows.append(f"{k},{take.meter},{x:.4f},{y:.4f},0,0,0,0,{int(k in beats)}")
    path.write_text("\n".join(rows) + "\n")


def test_tutor_takes_are_read_and_bad_ones_refused(tmp_path):
    take = camera_take(HumanConducting(bpm=100, meter="3/4", bars=4, fps=30, normalise="bbox", jitter=0.0, seed=1))
    path = tmp_path / "conducting_3_4_test.csv"
    _write_tutor(path, take)
    back = read_tutor_csv(path)
    assert back.meter == "3/4" and back.beats_per_bar == 3 and back.t.size == take.t.size
    assert back.height == pytest.approx(-take.xy[:, 1], abs=1e-4)
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,x_norm,y_norm,beat\n0,0.5,0.5,0\n1,0.4,oops,0\n")
    with pytest.raises(FileError) as err:
        read_tutor_csv(bad)
    assert str(err.value) == f"{bad}:3: frame, x_norm, y_norm and beat must be numbers"
    assert read_takes(tmp_path / "nowhere") == []


def test_the_fetch_script_downloads_and_checks_takes(tmp_path):
    """Over a real HTTP server standing in for GitHub: good takes land in the
    folder, a broken one is one line and the rest go on."""
    sys.path.insert(0, str(ROOT / "tools"))
    import fetch_real_conducting as fetch
    served = tmp_path / "served"
    take = camera_take(HumanConducting(bpm=90, meter="2/4", bars=3, normalise="bbox", seed=2))
    names = list(fetch.TAKES)
    for i, name in enumerate(names):
        where = served / fetch.REPOSITORY / fetch.TAKES[name] / fetch.FOLDER
        where.mkdir(parents=True, exist_ok=True)
        if i == 1:
            (where / name).write_text("this is not a take\n")
        elif i != 2:                       # the third is missing: a 404
            _write_tutor(where / name, take)

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(served), **k)

        def log_message(self, *a):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        out = tmp_path / "out"
        done = subprocess.run([sys.executable, str(ROOT / "tools" / "fetch_real_conducting.py"), "--out", str(out),
                               "--base", f"http://127.0.0.1:{server.server_port}"],
                              capture_output=True, text=True, timeout=120)
    finally:
        server.shutdown()
    assert done.returncode == 1                      # two failed
    errors = done.stderr.strip().splitlines()
    assert len(errors) == 2 and names[1] in errors[0] and "frame, x_norm" in errors[0] and "404" in errors[1]
    assert sorted(p.name for p in out.iterdir()) == sorted(n for i, n in enumerate(names) if i not in (1, 2))
    assert f"{len(names) - 2} takes in {out}, 2 failed" in done.stdout
    shutil.rmtree(out)


@pytest.mark.skipif(not any(REAL.glob("*.csv")), reason="real takes not fetched (tools/fetch_real_conducting.py)")
def test_real_takes_score_about_as_the_naive_detector_or_better():
    takes = read_takes(REAL)
    ours, naive = [], []
    for take in takes:
        f = follow_heights(take.t, take.height, anticipation=0.0)
        ours.append(offset_free_f(take.beats, [b.ictus for b in f.beats])[0])
        naive.append(offset_free_f(take.beats, naive_lowest_points(take.t, take.height))[0])
    # the key presses of these takes are loose (bench/conductor.py's oracle): a
    # guard against a follower that breaks on them, not a measure of it
    assert np.mean(ours) >= np.mean(naive) - 0.05
