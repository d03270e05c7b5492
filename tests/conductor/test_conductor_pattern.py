"""The meter and the beat pattern against half and double tempo (issue 14):
each property measured on camera-like simulated conductors whose inner
beats are small (a halving trap) and whose rebounds dip again (a doubling
trap), with the follower told nothing, the meter, or the meter and the
score's tempo."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from aria.intelligence.conductor.follower import BeatFollower, FollowerSettings, prior_range
from aria.intelligence.conductor.pattern import BarShape, meter_beats, stroke_shape, subdivision
from aria.intelligence.conductor.simulate import HumanConducting, camera_take
from aria.intelligence.conductor.takes import offset_free_f

# small inner beats: a quarter to a third of the downbeat's stroke
SMALL_INNER = {2: (1.0, 0.3), 3: (1.0, 0.25, 0.3), 4: (1.0, 0.22, 0.25, 0.3), 6: (1.0, 0.2, 0.2, 0.3, 0.2, 0.25)}
CASES = [(meter, bpm, seed) for meter, bpm in (("2/4", 100), ("3/4", 90), ("4/4", 120), ("6/8", 140), ("3/4", 150))
         for seed in range(3)]


def hard_take(meter: str, bpm: float, seed: int):
    return camera_take(HumanConducting(bpm=bpm, meter=meter, bars=8, rebound=0.6, shape=SMALL_INNER[meter_beats(meter)],
                                       dropout=0.0, burst=0.0, seed=seed))


def follow(take, **settings) -> BeatFollower:
    f = BeatFollower(FollowerSettings(anticipation=0.0, **settings))
    for t, h in zip(take.t, take.height):
        f.sample(float(t), float(h))
    return f


@pytest.fixture(scope="module")
def runs():
    """Milder takes (frame fractions, no lost frames), per case: (take,
    tempo, plain follower, with the meter, with meter and tempo)."""
    out = []
    for meter, bpm, seed in CASES:
        take = hard_take(meter, bpm, seed)
        beats = meter_beats(meter)
        out.append((take, bpm, follow(take), follow(take, meter=beats),
                    follow(take, meter=beats, expected_bpm=float(bpm))))
    return out


def score(take, follower: BeatFollower) -> float:
    return offset_free_f(take.beats, [b.ictus for b in follower.beats])[0]


def test_pure_pieces():
    assert [meter_beats(m) for m in ("2/4", "3/4", "4/4", "6/8", 5)] == [2, 3, 4, 6, 5]
    for bad in ("x/4", "0/4", "13/8", True):
        with pytest.raises(ValueError):
            meter_beats(bad)
    assert stroke_shape(4)[0] == 1.0 and max(stroke_shape(4)[1:]) < 1.0 and stroke_shape(5) == (1.0,) + (0.6,) * 4
    # two bottoms set aside at the thirds of an interval: three beats of 3/4
    assert subdivision(0.0, 1.5, [0.52, 0.98], 3, shortest=0.3) == 3
    assert subdivision(0.0, 1.0, [0.51], 4, shortest=0.3) == 2            # 1 and 3 of a 4 were followed
    assert subdivision(0.0, 1.0, [0.3], 2, shortest=0.3) == 1             # a rebound's dip: early, no subdivision
    assert subdivision(0.0, 0.5, [0.25], 2, shortest=0.3) == 1            # beats faster than the fastest tempo
    bar = BarShape(3)
    for index, fall in enumerate([1.0, 0.3, 0.4, 0.9, 0.25, 0.45, 1.1]):
        bar.record(index, fall)
    assert bar.expected(7) == pytest.approx(0.275) and bar.expected(9) == pytest.approx(1.0)
    assert BarShape(2).expected(0) is None              # not before two strokes at that place
    assert prior_range((30.0, 200.0), 120.0) == pytest.approx((120 / 1.8, 200.0))
    assert prior_range((30.0, 200.0), None) == (30.0, 200.0)
    for bad in ({"meter": 0}, {"meter": 2.5}, {"expected_bpm": 0.0}, {"expected_bpm": float("nan")}):
        with pytest.raises(ValueError):
            FollowerSettings(**bad)


@pytest.fixture(scope="module")
def fast_runs():
    """The hardest of the simulated traps: fast (140 and 170 BPM), small
    inner beats, rebound dips, a growing bounding box, lost frames. Per
    setting (nothing, the meter, the meter and the score's tempo): the F of
    each take and its tempo ratio (the median interval between the beats
    found over the conductor's: 2 is half tempo, 0.5 double)."""
    scores: dict[str, list[float]] = {"plain": [], "meter": [], "tempo": []}
    ratios: dict[str, list[float]] = {"plain": [], "meter": [], "tempo": []}
    for meter, bpm, seed in itertools.product(("2/4", "3/4", "4/4", "6/8"), (140, 170), range(4)):
        beats = meter_beats(meter)
        take = camera_take(HumanConducting(bpm=bpm, meter=meter, bars=8, rebound=0.4, normalise="bbox",
                                           shape=SMALL_INNER[beats], seed=seed))
        for name, settings in (("plain", {}), ("meter", {"meter": beats}),
                               ("tempo", {"meter": beats, "expected_bpm": float(bpm)})):
            f = follow(take, **settings)
            scores[name].append(score(take, f))
            ratios[name].append(float(np.median(np.diff([b.ictus for b in f.beats])) / (60.0 / bpm)))
    return scores, ratios


def test_no_half_or_double_tempo_on_the_traps(fast_runs):
    """Whatever the follower is told, none of the 32 takes is followed at
    half or double tempo (or on the way to it: the median interval within
    0.75-1.5 beats of the conductor's, and within 12 % for most)."""
    _, ratios = fast_runs
    for name, found in ratios.items():
        assert all(0.75 <= r <= 1.5 for r in found), name
        assert sum(abs(r - 1.0) <= 0.12 for r in found) >= 30, name


def test_the_meter_and_the_scores_tempo_help_on_the_traps(fast_runs):
    """Each place of the bar judged by its own strokes (the meter), and the
    tempo known from the first beat (the score's): a better mean F over the
    32 takes than without (measured: 0.844 told nothing, 0.851 the meter,
    0.862 the meter and the tempo)."""
    scores, _ = fast_runs
    assert np.mean(scores["plain"]) >= 0.835          # 0.809 while an extra bottom moved the last beat
    assert np.mean(scores["meter"]) >= np.mean(scores["plain"]) + 0.004
    assert np.mean(scores["tempo"]) >= np.mean(scores["plain"]) + 0.012
    assert min(scores["tempo"]) >= 0.65


def test_never_silent_for_more_than_a_beat_while_the_hand_beats(runs):
    """Between two beats found, after the first bar: one beat period more
    than the conductor's own interval at most, in 14 of the 15 takes (the
    other, 6/8 at 140 BPM, misses two small beats in a row once)."""
    long_gaps = 0
    for take, bpm, _, _, f in runs:
        found = np.array([b.ictus for b in f.beats])
        gaps = np.diff(found[found > take.beats[take.beats_per_bar]]) / (60.0 / bpm)
        long_gaps += int(gaps.max() > 2.2)
        assert gaps.max() <= 3.1, take.name
    assert long_gaps <= 1


def test_the_first_beat_within_two_gestures_of_a_cold_start(runs):
    for take, _, _, meter, prior in runs:
        for f in (meter, prior):
            assert f.beats and f.beats[0].ictus <= take.beats[1] + 0.07, take.name


def test_stopped_and_lost_with_the_meter():
    take = hard_take("3/4", 90, 0)
    f = follow(take, meter=3, expected_bpm=90.0)
    end = float(take.t[-1])
    rng = np.random.default_rng(0)
    still = end + np.arange(1, 61) / 30
    for t in still:                                   # the hand held still, the tracker still sees it
        f.sample(float(t), float(take.height[-1] + rng.normal(0, 0.001)))
    assert f.state(float(still[-1])) == "stopped"
    assert f.state(float(still[-1]) + 1.0) == "lost"  # then nothing arrives


def test_aria_beats_takes_the_meter_and_tempo(tmp_path):
    """The command line, as a user runs it on a recorded baton file: the
    score's meter and tempo find the small inner beats a plain follower
    misses; a bad meter is a usage error."""
    import json
    import subprocess
    import sys
    take = camera_take(HumanConducting(bpm=140, meter="4/4", bars=8, rebound=0.4, normalise="bbox",
                                       shape=SMALL_INNER[4], seed=3))
    path = tmp_path / "baton.csv"
    path.write_text("t,x,y,z\n" + "".join(f"{t:.5f},{x:.5f},{h:.5f},0\n"
                                          for t, x, h in zip(take.t, take.xy[:, 0], take.height)))

    def beats(*flags: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "aria", "beats", "--baton", f"csv:{path}", "--json", *flags],
                              capture_output=True, text=True, timeout=120)
    plain, told = beats(), beats("--meter", "4/4", "--tempo", "140")
    assert plain.returncode == told.returncode == 0
    f_plain = offset_free_f(take.beats, json.loads(plain.stdout)["beats"])[0]
    f_told = offset_free_f(take.beats, json.loads(told.stdout)["beats"])[0]
    assert f_plain < 0.85 and f_told >= 0.93
    bad = beats("--meter", "three")
    assert bad.returncode == 2 and "--meter: meter must look like 3/4" in bad.stderr


def test_the_meter_and_tempo_come_from_the_accompaniments_score(tmp_path, capsys):
    """``--accompany MIDI``: the file's time signature and tempo are the
    follower's meter and prior (the meter and its quarter-note tempo, as
    the shows conduct them: tests/conductor/test_beats_meter.py), and the
    command line still wins."""
    import argparse
    import json

    import mido

    from aria.commands import beats as beats_command
    from aria.commands.beats import _score_meter

    def midi(path, numerator: int, denominator: int, bpm: float) -> str:
        track = mido.MidiTrack([mido.MetaMessage("time_signature", numerator=numerator, denominator=denominator),
                                mido.MetaMessage("set_tempo", tempo=mido.bpm2tempo(bpm))])
        for k in range(8):
            track += [mido.Message("note_on", note=60 + k % 5, velocity=80, time=0 if k == 0 else 240),
                      mido.Message("note_off", note=60 + k % 5, velocity=0, time=240)]
        mido.MidiFile(tracks=[track]).save(str(path))
        return str(path)

    assert _score_meter(midi(tmp_path / "a.mid", 6, 8, 60)) == ((6, 8), pytest.approx(60.0))
    assert _score_meter(str(tmp_path / "missing.mid")) == (None, None)
    take = camera_take(HumanConducting(bpm=140, meter="4/4", bars=8, rebound=0.4, normalise="bbox",
                                       shape=SMALL_INNER[4], seed=3))
    baton = tmp_path / "baton.csv"
    baton.write_text("t,x,y,z\n" + "".join(f"{t:.5f},{x:.5f},{h:.5f},0\n"
                                           for t, x, h in zip(take.t, take.xy[:, 0], take.height)))
    right, wrong = midi(tmp_path / "right.mid", 4, 4, 140), midi(tmp_path / "wrong.mid", 3, 4, 60)

    def beats(score: str, *flags: str) -> float:
        parser = argparse.ArgumentParser()
        beats_command.add_arguments(parser)
        assert beats_command.run(parser.parse_args(["--baton", f"csv:{baton}", "--json", "--accompany", score,
                                                    "--wav", str(tmp_path / "out.wav"), *flags])) == 0
        summary, _ = json.JSONDecoder().raw_decode(capsys.readouterr().out)
        return offset_free_f(take.beats, summary["beats"])[0]
    told = beats(right)
    assert told >= 0.93 and beats(wrong) < told - 0.1      # the score's meter and tempo are used
    assert beats(wrong, "--meter", "4/4", "--tempo", "140") == told   # and the command line wins


def test_an_extra_bottom_does_not_move_the_last_beat():
    """A bottom the gate takes but the tempo sets aside as too soon (an
    extra) is no beat: the next bottom's timing is judged from the last
    real beat, not from the extra (it was, and the small inner beat after
    it was rejected as 'early')."""
    extras = 0
    for seed in range(4):
        take = camera_take(HumanConducting(bpm=140, meter="4/4", bars=8, rebound=0.4, normalise="bbox",
                                           shape=SMALL_INNER[4], seed=seed))
        f = BeatFollower(FollowerSettings(anticipation=0.0))
        for t, h in zip(take.t, take.height):
            f.sample(float(t), float(h))
            assert f.gate._last_beat is None or f.gate._last_beat == f.beats[-1].ictus
        extras += f.extra_beats
    assert extras > 0                                  # the case did come up
