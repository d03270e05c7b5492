"""Camera batons through OpenCV: a recorded video whose beats are known
(rendered here: a bright dot moving as a simulated conductor's baton tip),
tracked through ``aria beats --baton video:FILE``; the trackers on real
frames; a missing, busy or unplugged camera; ``aria devices`` listing them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from aria.intelligence.conductor.fmeasure import f_measure  # noqa: E402
from aria.intelligence.conductor.follower import FollowerSettings  # noqa: E402
from aria.intelligence.conductor.session import Conductor  # noqa: E402
from aria.intelligence.conductor.simulate import Conducting, render_dot_video, simulate  # noqa: E402
from aria.intelligence.devices.base import DeviceLost, DeviceRunner  # noqa: E402
from aria.intelligence.devices.camera import (CameraBaton, PointTracker, TrackerSettings,  # noqa: E402
                                              read_video_file)

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def baton_video(tmp_path_factory):
    """A 30 fps video of a baton tip at 100 BPM and the performance it shows."""
    perf = simulate(Conducting(bpm=100, bars=5, rate_hz=240, lead=0.1, seed=5))
    path = tmp_path_factory.mktemp("video") / "baton.avi"
    frames = render_dot_video(str(path), perf, fps=30.0, size=(240, 180))
    assert frames > 200
    return path, perf


def aria(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aria", *argv], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)


def test_aria_beats_follows_a_video_on_the_videos_clock(baton_video):
    path, perf = baton_video
    done = aria("beats", "--baton", f"video:{path}", "--profile", str(ROOT / "devices" / "camera-bright.toml"),
                "--json")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    # the profile's anticipation (0.10 s) is the simulated conductor's lead: the
    # beats printed are the sound beats, on the video's clock (frame k at k/30 s)
    assert f_measure(perf.sound_beats, out["beats"]) >= 0.98
    assert abs(out["beats"][0] - perf.sound_beats[0]) < 0.04


def test_camera_beat_delay_at_30_fps_is_under_60_ms(baton_video):
    path, perf = baton_video
    source = read_video_file(path, TrackerSettings(tracker="bright"))
    assert source.header["fps"] == 30.0 and source.header["untracked_frames"] == 0
    c = Conductor(FollowerSettings(anticipation=0.0))
    for e in source.events:
        c.handle(e)
    assert f_measure(perf.ictus, [b.ictus for b in c.beats]) >= 0.98
    # from the true ictus to the frame that made the beat known: the wait
    # for the camera's next frame is in it
    delays = [b.detected_at - perf.ictus[np.argmin(np.abs(perf.ictus - b.ictus))] for b in c.beats]
    assert 0.0 < np.median(delays) <= 0.060
    # and the ictus itself is placed well inside the frame spacing
    errors = [abs(b.ictus - perf.ictus[np.argmin(np.abs(perf.ictus - b.ictus))]) for b in c.beats]
    assert np.median(errors) < 0.015


def test_a_file_that_is_no_video_is_one_clear_line(tmp_path):
    bad = tmp_path / "notes.avi"
    bad.write_text("not a video\n")
    done = aria("beats", "--baton", f"video:{bad}")
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [f"{bad}:0: cannot open as a video (OpenCV/FFmpeg could not decode it)"]
    missing = aria("beats", "--baton", f"video:{tmp_path / 'gone.avi'}")
    assert missing.returncode == 1 and missing.stderr.strip() == f"{tmp_path / 'gone.avi'}:0: no such video file"


def _frame(w=160, h=120):
    return np.full((h, w, 3), 20, np.uint8)


def test_the_trackers_find_the_point():
    f = _frame()
    cv2.circle(f, (40, 90), 3, (255, 255, 255), -1)
    x, y = PointTracker(TrackerSettings(tracker="bright")).find(f)
    assert (x, y) == pytest.approx((40.5 / 160, 90.5 / 120), abs=0.004)
    mirrored = PointTracker(TrackerSettings(tracker="bright", mirror=True)).find(f)
    assert mirrored[0] == pytest.approx(1 - x)
    red = _frame()
    cv2.circle(red, (120, 30), 6, (0, 0, 230), -1)          # BGR red
    cv2.circle(red, (30, 30), 6, (230, 0, 0), -1)           # a blue one is not the marker
    assert PointTracker(TrackerSettings(tracker="colour", min_area=10)).find(red) == pytest.approx(
        (120.5 / 160, 30.5 / 120), abs=0.01)
    # motion: nothing on the first frame; then the top of what moved
    motion = PointTracker(TrackerSettings(tracker="motion", min_area=10))
    a, b = _frame(), _frame()
    cv2.rectangle(a, (60, 40), (70, 100), (200, 200, 200), -1)     # an arm
    cv2.rectangle(b, (80, 30), (90, 100), (200, 200, 200), -1)     # moved right and up
    assert motion.find(a) is None
    x, y = motion.find(b)
    assert y < 40 / 120 and 55 / 160 < x < 95 / 160
    # nothing there: no point (the follower sees no sample: the hand is lost)
    assert PointTracker(TrackerSettings(tracker="bright")).find(_frame()) is None


def test_a_missing_camera_is_one_line_and_the_runner_reconnects_when_it_returns(baton_video):
    path, _ = baton_video
    missing = CameraBaton(97)
    with pytest.raises(DeviceLost) as lost:
        missing.open()
    assert "\n" not in str(lost.value) and str(lost.value).startswith("camera:97: no camera")
    # a camera that is busy at first, then there (a video stands in for it),
    # then unplugged (no frames), then back
    plugged = {"n": 0}

    def opener(index):
        plugged["n"] += 1
        return cv2.VideoCapture(str(path)) if plugged["n"] in (3, 5) else cv2.VideoCapture()

    cam = CameraBaton(0, TrackerSettings(tracker="bright"), opener=opener, clock=iter(np.arange(0, 1e3, 0.01)).__next__)
    events, lost_with, said = [], [], []
    runner = DeviceRunner(cam, events.append, sleep=lambda s: None,
                          on_lost=lambda: lost_with.append(cam.stats.last_error), on_status=said.append)
    for _ in range(2):
        runner.step()
    assert not runner.is_open and cam.stats.last_error.startswith("camera:0: no camera")
    assert len(said) == 1 and said[0].startswith("camera:0: no camera")     # two failures, one line
    while plugged["n"] < 5:
        runner.step()
    assert lost_with == ["camera:0: no frame (unplugged?)"] and len(events) > 200
    assert said[1] == "camera:0: connected" and said[2].startswith("camera:0: no camera") and \
        said[3] == "camera:0: connected" and len(said) == 4
    got = len(events)
    for _ in range(20):
        runner.step()
    assert runner.is_open and cam.stats.reconnects == 1 and len(events) == got + 20
    assert cam.preview.image is not None and cam.preview.image.shape[1] == 160 and cam.preview.point is not None
    runner.adapter.close()


def test_aria_devices_lists_cameras_and_camera_profiles():
    done = aria("devices", "--json")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert isinstance(report["cameras"], list)
    cams = {p["file"].rsplit("/", 1)[-1]: p for p in report["profiles"] if p.get("adapter") == "camera"}
    assert set(cams) == {"camera-bright.toml", "camera-colour.toml", "camera-motion.toml"}
    assert cams["camera-motion.toml"]["where"] == "camera:0 (motion)"


def test_a_camera_profile_with_a_bad_tracker_is_one_line(tmp_path):
    from aria.errors import FileError
    from aria.intelligence.devices.profile import load_profile
    bad = tmp_path / "cam.toml"
    bad.write_text('[device]\nadapter = "camera"\ntracker = "telepathy"\n')
    with pytest.raises(FileError) as err:
        load_profile(bad)
    assert str(err.value) == f"{bad}:3: device tracker must be bright, colour or motion, got 'telepathy'"


def test_aria_beats_on_a_missing_camera_says_so_once_and_goes_on():
    done = aria("beats", "--baton", "camera:97", "--seconds", "1.5")
    assert done.returncode == 1                  # a device that never opened (issue 15): exit 1, said
    lines = done.stderr.strip().splitlines()
    reason = "camera:97: no camera (/dev/video97 does not exist)"
    assert lines == [f"aria beats: {reason}; retrying (the show goes on)", "0 beats",
                     f"aria beats: camera:97 never opened ({reason})"]     # retried for 1.5 s, said once
