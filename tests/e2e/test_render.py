"""``aria render``: the default performance offscreen to an MP4 with sound,
conducted by the bundled (simulated) baton log, at a small size."""

from __future__ import annotations

import numpy as np
import pytest

from aria.performing.encode import probe, read_frames
from aria.intelligence.devices.log import EventFeeder
from aria.intelligence.conductor.meter import recorded_rule
from aria.performing.production import DEFAULT_LOG, Production, conducted_clock
from aria.performing.render import open_recording

from e2e_fixtures import aria, audio_samples, mouth_centres, openness

SIZE = (320, 180)
FPS = 30
SECONDS = 5


@pytest.fixture(scope="module")
def first_five(tmp_path_factory, e2e_cache):
    """The default score's first 5 s, rendered twice."""
    folder = tmp_path_factory.mktemp("render")
    paths = []
    for run in ("a", "b"):
        path = folder / f"{run}.mp4"
        done = aria("render", "-o", str(path), "--seconds", str(SECONDS), "--size", "320x180", "--fps", str(FPS))
        assert "render [" in done.stderr and "left" in done.stderr, "a progress bar with the time left"
        paths.append(path)
    return paths


def test_the_video_has_every_frame_and_an_audio_stream(first_five):
    info = probe(first_five[0])
    kinds = {(s["kind"], s["codec"]) for s in info["streams"]}
    assert ("video", "h264") in kinds and ("audio", "aac") in kinds
    assert info["frames"] == SECONDS * FPS
    assert read_frames(first_five[0], SIZE).shape == (SECONDS * FPS, SIZE[1], SIZE[0], 3)


def test_the_accompaniment_sounds_once_the_conductor_starts(first_five):
    events, header = open_recording(f"log:{DEFAULT_LOG}")
    first_beat = header["reference_beats"][0]
    audio = audio_samples(first_five[0])
    assert abs(len(audio) / 44100 - SECONDS) < 0.1
    before = audio[: int(44100 * (first_beat - 0.2))]
    after = audio[int(44100 * (first_beat + 0.5)):]
    assert np.sqrt(np.mean(before ** 2)) < 1e-3, "silence while the conductor prepares"
    assert np.sqrt(np.mean(after ** 2)) > 0.01, "the piano plays after the first beat"


def test_two_runs_give_identical_frames(first_five):
    a, b = (read_frames(p, SIZE) for p in first_five)
    assert a.shape == b.shape and np.array_equal(a, b)
    assert a.std() > 10 and not np.array_equal(a[0], a[-1]), "a real picture that moves"


def test_the_audio_clock_is_the_clock_the_frames_see(e2e_cache):
    """The accompaniment is rendered on the whole log conducted at once; the
    frames build the clock event by event. Both histories are the same."""
    events, header = open_recording(f"log:{DEFAULT_LOG}")
    production = Production(None, seed=0, fps=FPS, anticipation=header["anticipation"],
                            beat_rule=recorded_rule(header))
    production.add_feeder(EventFeeder(events, production.conductor.handle))
    for i in range(int(12 * FPS)):
        production.show.step(i / FPS)
    at_once = conducted_clock([e for e in events if e.t <= 12.0], production.settings)
    assert production.clock.segments() == at_once.segments()
    assert production.clock.beat_at(12.0) > 10, "the log conducts the clock"


def test_the_mouth_moves_on_sung_notes_and_stays_still_on_rests(tmp_path, e2e_cache):
    """From bar 6 (where Giggio begins to sing) on his face camera: the mouth
    opens on the vowels and keeps its shape while the piano plays alone."""
    path = tmp_path / "sing.mp4"
    aria("render", "-o", str(path), "--seconds", str(SECONDS), "--size", "320x180", "--fps", str(FPS),
         "--from", "6", "--camera", "face:Giggio", "--no-audio")
    frames = read_frames(path, SIZE)
    assert len(frames) == SECONDS * FPS
    # the same performance stepped here (no drawing) gives the mouth's place and the lip-sync schedule
    events, header = open_recording(f"log:{DEFAULT_LOG}")
    production = Production(None, seed=0, fps=FPS, start_bar=6, anticipation=header["anticipation"],
                            beat_rule=recorded_rule(header))        # as `aria render` reads the log
    production.add_feeder(EventFeeder(events, production.conductor.handle))
    centres = mouth_centres(production, len(frames), FPS, "face:Giggio", "Giggio", SIZE)
    mouth = [s for s in production.player.log if s.actor == "Giggio"
             and s.kind in ("vowel", "consonant", "rest", "breath")]
    first = min(s.time for s in mouth)
    vowels = [s for s in mouth if s.kind == "vowel" and s.name in ("AI", "O", "E")]
    assert first > 1.5 and len(vowels) >= 4, "a rest, then singing, inside the five seconds"
    open_ = np.array([openness(f, c) for f, c in zip(frames, centres)])
    # the look-around cued at bar 3 is chased: at bar 6 it is still fading,
    # and the head turns until it ends
    look = next(s for s in production.player.log if s.actor == "Giggio" and s.name == "olhar_em_volta")
    action = production.show.actor("Giggio").actions.group("Cabeca").action("olhar_em_volta")
    settled = look.time + action.tin + action.tdur + action.tout
    assert look.time < 0 < settled < first - 0.5
    rest = open_[int(np.ceil(settled * FPS)): int((first - 0.1) * FPS)]
    # the frame two frames after each open vowel's start (past the 35 ms crossfade)
    sung = np.array([open_[min(len(open_) - 1, int(np.ceil(v.time * FPS)) + 2)] for v in vowels])
    baseline = np.median(rest)
    assert baseline > 0, "the lips are found on the face camera"
    assert sung.mean() > 1.5 * baseline, (sung, baseline)
    steps = np.abs(np.diff(rest))
    assert steps.max() < 0.15 * baseline, "no jumps while the mouth rests"
    assert np.abs(np.diff(open_[int(first * FPS):])).max() > 0.3 * baseline, "the mouth changes shape singing"


def test_bad_arguments_are_one_clear_line(tmp_path, e2e_cache):
    done = aria("render", "-o", str(tmp_path / "x.mp4"), "--baton", "log:/no/such.jsonl", check=False)
    assert done.returncode != 0 and "no such log file" in done.stderr and "Traceback" not in done.stderr
    done = aria("render", "-o", str(tmp_path / "x.mp4"), "--camera", "balcony", "--seconds", "1", check=False)
    assert done.returncode == 2 and "no camera 'balcony'" in done.stderr and "Traceback" not in done.stderr
    done = aria("render", "-o", str(tmp_path / "x.mp4"), "--baton", "osc:9000", "--seconds", "1", check=False)
    assert done.returncode == 2 and "needs a recording" in done.stderr
