#!/usr/bin/env python3
"""Conductor benchmark: beat F-measure on REAL recordings of human
conducting and on simulated conductors, each beside a naive lowest-point
detector; beat delays; MIDI scheduling jitter against the musical clock.

Real takes (webcam-tracked wrists of people conducting 2/4, 3/4, 4/4 with
the beats marked on a key; ``devices/logs/real/SOURCE.md``) are read from
``devices/logs/real/conducting-tutor/`` — not redistributable, so fetched by
``tools/fetch_real_conducting.py`` — and scored at ±70 ms after removing
each take's constant offset (a key press lags the ictus). Without them the
real rows say so and the last line reads ``n/a``. The camera-like simulated
takes (:func:`~aria.intelligence.conductor.simulate.camera_take`) are
scored the same way; they are SIMULATED and never stand in for the real set.

A condition is a conducting style at a tracker rate, run over 24
performances (6 tempi × 4 meters). Its F is computed over all of their
beats together (matches, reference and estimated beats summed), the way a
beat tracker is scored over a data set; the worst single performance is
printed beside it, since a 40 BPM run has only 12–36 beats and one beat
conducted 60 ms off (the untrained style's 18 ms jitter at 3.3 σ) costs it
0.056.

    .venv/bin/python bench/conductor.py [--quick] [--real DIR]

Goals: real takes mean F ≥ 0.90 and ≥ 0.15 above the naive detector, none
below 0.7; simulated conditions F ≥ 0.98 (worst run ≥ 0.95); median delay
≤ 30 ms at 100 Hz; jitter ≤ 2 ms. The last line is ``conductor real-motion
F: X (naive Y)``, the real takes' mean F of the follower and of the naive
detector."""

from __future__ import annotations

import argparse
import itertools
import math
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from aria.clock import MusicalClock  # noqa: E402
from aria.intelligence.conductor.fmeasure import f_from_counts, match_beats  # noqa: E402
from aria.intelligence.conductor.follower import BeatFollower, FollowerSettings  # noqa: E402
from aria.intelligence.conductor.simulate import Conducting, HumanConducting, camera_take, simulate  # noqa: E402
from aria.intelligence.conductor.takes import Take, naive_lowest_points, offset_free_f, read_takes  # noqa: E402
from aria.music.notes import Note  # noqa: E402
from aria.music.scheduler import Accompaniment, CaptureOutput  # noqa: E402

STYLES = {
    # name: (lead, jitter, rubato, noise, dropout, burst)
    "clean": (0.10, 0.008, 0.0, 0.001, 0.0, 0.0),
    "trained+rubato": (0.15, 0.012, 0.12, 0.002, 0.0, 0.0),
    "untrained": (0.05, 0.018, 0.05, 0.002, 0.0, 0.0),
    "dropouts": (0.10, 0.012, 0.08, 0.002, 0.05, 0.12),
}


def condition(bpm: float, meter: str, rate: float, style: str,
              seed: int) -> tuple[float, float, float, tuple[int, int, int], tuple[int, int, int]]:
    lead, jitter, rubato, noise, dropout, burst = STYLES[style]
    c = Conducting(bpm=bpm, meter=meter, rate_hz=rate, lead=lead, jitter=jitter, rubato=rubato, noise=noise,
                   dropout=dropout, burst=burst, bars=max(6, int(bpm / 8)), seed=seed)
    perf = simulate(c)
    f = BeatFollower(FollowerSettings(anticipation=lead))
    t0 = time.perf_counter()
    for t, pos in zip(perf.t, perf.pos):
        f.sample(float(t), float(pos[1]))
    per_sample = (time.perf_counter() - t0) / max(1, len(perf.t))
    estimated = [b.time for b in f.beats]
    delay = statistics.median(b.detected_at - b.ictus for b in f.beats) if f.beats else float("nan")
    counts = (len(match_beats(perf.sound_beats, estimated)), len(perf.sound_beats), len(estimated))
    naive = naive_lowest_points(perf.t, perf.pos[:, 1])   # scored against the true bottoms (it knows no anticipation)
    naive_counts = (len(match_beats(perf.ictus, naive)), len(perf.ictus), len(naive))
    return f_from_counts(*counts), delay, per_sample, counts, naive_counts


REAL = Path(__file__).resolve().parent.parent / "devices" / "logs" / "real" / "conducting-tutor"


def follower_on(take: Take, **settings) -> BeatFollower:
    f = BeatFollower(FollowerSettings(anticipation=0.0, **settings))
    for t, h in zip(take.t, take.height):
        f.sample(float(t), float(h))
    return f


def follow_take(take: Take, window: float = 0.07, **settings) -> tuple[float, float, list[float]]:
    """Follower F and naive F on one take (offset removed), and the
    follower's delays from its ictus to the sample that confirmed it."""
    f = follower_on(take, **settings)
    score = offset_free_f(take.beats, [b.ictus for b in f.beats], window)[0]
    naive = offset_free_f(take.beats, naive_lowest_points(take.t, take.height), window)[0]
    return score, naive, [b.detected_at - b.ictus for b in f.beats]


def oracle_f(take: Take, window: float = 0.07) -> float:
    """F of the lowest points nearest to each reference beat (and no others)."""
    lows = np.array(naive_lowest_points(take.t, take.height))
    if lows.size == 0:
        return 0.0
    chosen = sorted({float(lows[np.argmin(np.abs(lows - b))]) for b in take.beats})
    return offset_free_f(take.beats, chosen, window)[0]


def true_delays(take: Take) -> list[float]:
    """Simulated takes know the true ictus: from it to the beat event (the
    sample that confirmed it; the wait for the camera's next frame is in
    it)."""
    f = follower_on(take)
    ictus = np.array(take.beats)
    return [b.detected_at - ictus[np.argmin(np.abs(ictus - b.ictus))] for b in f.beats
            if np.min(np.abs(ictus - b.ictus)) < 0.07]


def press_spread(take: Take) -> tuple[float, float]:
    """How the key presses sit on the hand's lowest points: the median and
    the standard deviation (ms) of press − nearest lowest point, over the
    presses with a lowest point within 250 ms."""
    lows = np.array(naive_lowest_points(take.t, take.height))
    diffs = np.array([b - lows[np.argmin(np.abs(lows - b))] for b in take.beats]) if lows.size else np.array([])
    diffs = diffs[np.abs(diffs) < 0.25]
    return (1000 * float(np.median(diffs)), 1000 * float(np.std(diffs))) if diffs.size else (math.nan, math.nan)


def tempo_ratio(take: Take, f: BeatFollower) -> float:
    """The follower's median beat interval over the presses' (1: the tempo
    the conductor beat; 2: half tempo; 0.5: double)."""
    ours = np.diff([b.ictus for b in f.beats])
    return float(np.median(ours) / np.median(np.diff(take.beats))) if ours.size else math.nan


REAL_COLUMNS = ("F", "F+meter", "naive", "oracle", "F@150", "naive@150", "oracle@150")


def real_row(take: Take) -> dict[str, float]:
    """One take's figures: F at ±70 ms without and with the take's meter,
    the naive detector's and the oracle's; the same at ±150 ms; the tempo
    ratio; the presses' lag and spread."""
    meter = take.beats_per_bar
    f = follower_on(take, meter=meter)
    row = {"F": follow_take(take)[0], "F+meter": offset_free_f(take.beats, [b.ictus for b in f.beats])[0],
           "naive": follow_take(take)[1], "oracle": oracle_f(take),
           "F@150": offset_free_f(take.beats, [b.ictus for b in f.beats], 0.15)[0],
           "naive@150": follow_take(take, 0.15)[1], "oracle@150": oracle_f(take, 0.15),
           "tempo": tempo_ratio(take, f)}
    row["lag"], row["spread"] = press_spread(take)
    row["delays"] = [b.detected_at - b.ictus for b in f.beats]
    return row


def real_section(folder: Path) -> tuple[float, float] | None:
    takes = read_takes(folder)
    if not takes:
        print(f"real takes: none in {folder} (run tools/fetch_real_conducting.py where there is a network)")
        return None
    print(f"REAL human conducting: {len(takes)} takes from {folder.relative_to(folder.parents[3]) if len(folder.parents) > 3 else folder}"
          " (webcam pose tracker, wrist, 30 frames/s, growing bounding box; beats = key presses)")
    print(f"  {'take':<34} {'beats':>5} " + " ".join(f"{c:>10}" for c in REAL_COLUMNS)
          + f" {'tempo':>6} {'press lag':>9} {'spread':>6}")
    rows = []
    for take in takes:
        row = real_row(take)
        rows.append((take, row))
        print(f"  {take.name:<34} {len(take.beats):>5} " + " ".join(f"{row[c]:>10.3f}" for c in REAL_COLUMNS)
              + f" {row['tempo']:>6.2f} {row['lag']:>6.0f} ms {row['spread']:>3.0f} ms")
    groups = [(f"mean, {m}", [r for t, r in rows if t.meter == m]) for m in sorted({t.meter for t in takes})]
    groups.append(("mean, all", [r for _, r in rows]))
    # takes whose key presses the hand's lowest points do not explain even at ±150 ms (the wrist at the
    # edge of the box, a hand that hardly moves): the follower cannot be judged on them
    groups.append(("mean, oracle@150 >= 0.6", [r for _, r in rows if r["oracle@150"] >= 0.6]))
    for label, chosen in groups:
        print(f"  {label:<34} {len(chosen):>5} " + " ".join(f"{np.mean([r[c] for r in chosen]):>10.3f}"
                                                           for c in REAL_COLUMNS))
    scores = [r["F+meter"] for _, r in rows]
    mean, nmean = float(np.mean(scores)), float(np.mean([r["naive"] for _, r in rows]))
    delays = [d for _, r in rows for d in r["delays"]]
    at_tempo = sum(1 for _, r in rows if abs(r["tempo"] - 1.0) <= 0.1)
    print("  F: the follower (F+meter: told the take's meter); naive: every lowest point; oracle: for each key press the")
    print("  lowest point nearest to it, nothing else (how far the presses agree with the hand's lowest points at all);")
    print("  @150: within ±150 ms instead of ±70. tempo: the follower's median beat interval over the presses' (2 = half")
    print("  tempo, 0.5 = double); press lag and spread: press − nearest lowest point, median and standard deviation.")
    print(f"  mean F {mean:.3f} (naive {nmean:.3f}, {mean - nmean:+.3f}; oracle {np.mean([r['oracle'] for _, r in rows]):.3f}); "
          f"worst take {min(scores):.3f}; at the presses' tempo (±10 %) in {at_tempo} of {len(rows)} takes; "
          f"delay ictus→event median {1000 * np.median(delays):.0f} ms, p95 {1000 * np.percentile(delays, 95):.0f} ms "
          f"(from the follower's own ictus: the true one is not known)")
    return mean, nmean


HARD = {2: (1.0, 0.3), 3: (1.0, 0.25, 0.3), 4: (1.0, 0.22, 0.25, 0.3), 6: (1.0, 0.2, 0.2, 0.3, 0.2, 0.25)}


def pattern_section() -> None:
    """SIMULATED takes made to trap a follower into half or double tempo:
    fast (140 and 170 BPM), inner beats a quarter of the downbeat's stroke,
    rebounds that dip again by up to 0.4 of the next stroke, a growing
    bounding box and lost frames (tests/conductor/test_conductor_pattern.py
    asserts on the same 32); the follower told nothing, the meter, or the
    meter and the score's tempo."""
    print("SIMULATED half/double-tempo traps (camera_take at 140 and 170 BPM: inner beats 0.2-0.3 of the downbeat,")
    print("rebound dips, growing box, lost frames), F after offset removal, and takes at their own tempo (±10 %):")
    print(f"  {'meter':<6} {'runs':>4} {'F':>6} {'+meter':>7} {'+tempo':>7} {'naive':>6}   at tempo: plain / +meter / +tempo")
    for meter in ("2/4", "3/4", "4/4", "6/8"):
        beats = int(meter[0])
        scores: dict[str, list[float]] = {"plain": [], "meter": [], "tempo": [], "naive": []}
        right: dict[str, int] = {"plain": 0, "meter": 0, "tempo": 0}
        for bpm, seed in itertools.product((140, 170), range(4)):
            take = camera_take(HumanConducting(bpm=bpm, meter=meter, bars=8, rebound=0.4, normalise="bbox",
                                               shape=HARD[beats], seed=seed))
            for name, settings in (("plain", {}), ("meter", {"meter": beats}),
                                   ("tempo", {"meter": beats, "expected_bpm": float(bpm)})):
                f = follower_on(take, **settings)
                scores[name].append(offset_free_f(take.beats, [b.ictus for b in f.beats])[0])
                right[name] += int(abs(tempo_ratio(take, f) - 1.0) <= 0.1)
            scores["naive"].append(offset_free_f(take.beats, naive_lowest_points(take.t, take.height))[0])
        runs = len(scores["plain"])
        print(f"  {meter:<6} {runs:>4} {np.mean(scores['plain']):>6.3f} {np.mean(scores['meter']):>7.3f} "
              f"{np.mean(scores['tempo']):>7.3f} {np.mean(scores['naive']):>6.3f}   "
              f"{right['plain']} / {right['meter']} / {right['tempo']} of {runs}")


def camera_section(quick: bool) -> None:
    tempi = (70, 110, 150) if quick else (60, 80, 100, 120, 140, 160)
    print("SIMULATED camera-like human conducting (camera_take: 30 frames/s, perspective, drift, stroke sizes over 2.5x,")
    print("rebound dips, lost frames and bursts; frame fractions / pixels / growing box), F after offset removal:")
    print(f"  {'normalisation':<14} {'runs':>4} {'F':>6} {'worst':>6} {'naive':>6}")
    delays = []
    seed = 500
    for normalise in ("frame", "pixels", "bbox"):
        scores, naives = [], []
        for bpm, meter in itertools.product(tempi, ("2/4", "3/4", "4/4", "6/8")):
            seed += 1
            take = camera_take(HumanConducting(bpm=bpm, meter=meter, normalise=normalise, bars=10, seed=seed))
            score, naive, _ = follow_take(take)
            scores.append(score)
            naives.append(naive)
            if normalise == "frame":
                delays += true_delays(take)
        print(f"  {normalise:<14} {len(scores):>4} {np.mean(scores):>6.3f} {min(scores):>6.3f} {np.mean(naives):>6.3f}")
    print(f"  beat delay at 30 frames/s, true ictus to event: median {1000 * np.median(delays):.0f} ms, "
          f"p95 {1000 * np.percentile(delays, 95):.0f} ms (a camera that delivers a frame one frame time after "
          f"exposing it adds 33 ms)")


def video_section() -> None:
    """A camera source end to end: a SIMULATED baton-tip video with known
    ictus times (rendered), decoded and tracked through OpenCV (video:FILE)."""
    import tempfile

    from aria.intelligence.conductor.session import Conductor
    from aria.intelligence.conductor.simulate import render_dot_video
    from aria.intelligence.devices.camera import read_video_file
    perf = simulate(Conducting(bpm=100, bars=8, rate_hz=240, lead=0.1, seed=5))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "baton.avi"
        render_dot_video(str(path), perf, fps=30.0, size=(320, 240))
        source = read_video_file(path)
    c = Conductor(FollowerSettings(anticipation=0.0))
    for e in source.events:
        c.handle(e)
    nearest = [perf.ictus[np.argmin(np.abs(perf.ictus - b.ictus))] for b in c.beats]
    delays = np.array([b.detected_at - n for b, n in zip(c.beats, nearest)])
    f = f_from_counts(len(match_beats(perf.ictus, [b.ictus for b in c.beats])), len(perf.ictus), len(c.beats))
    print(f"camera source (video:FILE, 30 fps, bright tracker, rendered baton tip with known ictus): F {f:.3f}, "
          f"beat delay median {1000 * np.median(delays):.0f} ms, p95 {1000 * np.percentile(delays, 95):.0f} ms "
          "(goal: median <= 60 ms, the wait for the next frame included)")


def pooled_f(counts: list[tuple[int, int, int]]) -> float:
    """F over the beats of many performances together: (matches, reference, estimated) summed."""
    return f_from_counts(*(sum(c[i] for c in counts) for i in range(3)))


PROBE = r"""
import json, os, sys, time
try:   # ahead of any busy process, so only a pause of the whole machine makes it late
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))
except (AttributeError, OSError):
    pass
due = json.loads(sys.stdin.readline())
late = []
for d in due:
    while d - time.perf_counter() > 0.0015:
        time.sleep(max(0.0, min(0.002, d - time.perf_counter() - 0.0015)))   # (the time moved on since the test)
    while time.perf_counter() < d:
        pass
    late.append(time.perf_counter() - d)
print(json.dumps(late))
"""


def thirty_seconds(seconds: float) -> tuple[MusicalClock, list[float]]:
    """A clock at 132 BPM setting off 0.3 s from now, and the beats of
    ``seconds`` of thirty-second notes on it."""
    clock = MusicalClock()
    start = time.perf_counter() + 0.3
    clock.start(start - 0.3, period=60.0 / 132, at=start)
    return clock, [k / 8 for k in range(int(seconds * 132 / 60 * 8))]


def play_in_thread(acc: Accompaniment, load: int = 0, **run: object) -> None:
    """Play ``acc`` to the end in a thread of its own (a real-time priority
    stays with the thread that asked for it) while ``load`` busy processes
    compete for the cores."""
    import subprocess
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(load)]
    try:
        player = threading.Thread(target=acc.run, kwargs=run)
        player.start()
        player.join()
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


def scheduling_jitter(seconds: float = 10.0, realtime: bool = False, probe: bool = False,
                      load: int = 0) -> dict[str, float]:
    """Thirty-second notes at 132 BPM in real time; lateness of each send
    against the time the clock says its beat is (ms). With ``probe`` a
    separate process wakes at the same instants with the plainest possible
    loop: where it is late too, the machine itself was paused (a virtual
    machine's host taking the CPUs), which no scheduler can help. ``load``
    busy processes compete for the cores."""
    import json
    import subprocess
    clock, beats = thirty_seconds(seconds)
    checker = None
    if probe:
        checker = subprocess.Popen([sys.executable, "-c", PROBE], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                   text=True)
        checker.stdin.write(json.dumps([clock.time_of(b) for b in beats]) + "\n")
        checker.stdin.flush()
    woke = [0.0]

    def sleep(seconds: float) -> None:
        time.sleep(seconds)
        woke[0] = time.perf_counter()   # when the thread could act again

    sends: list[tuple[float, float]] = []   # (sent, last woken before it)
    acc = Accompaniment([Note(b, 0.05, 60 + k % 7) for k, b in enumerate(beats)], clock, CaptureOutput(),
                        on_send=lambda msg, now, beat: sends.append((time.perf_counter(), woke[0]))
                        if msg.type == "note_on" else None)
    play_in_thread(acc, load, realtime=realtime, sleep=sleep)
    due = np.array([clock.time_of(b) for b in beats])
    sent = np.array([t for t, _ in sends])
    late = (sent - due) * 1000
    # the scheduler's own part: from the due time, or from when the OS let
    # the thread run again if that was later, to the send
    own = (sent - np.maximum(due, [w for _, w in sends])) * 1000
    result = {"median": float(np.median(np.abs(late))), "p99": float(np.percentile(np.abs(late), 99)),
              "max": float(np.max(np.abs(late))), "priority": acc.priority, "notes": int(late.size),
              "own_p99": float(np.percentile(np.abs(own), 99)), "woke_late": int(np.sum(late - own > 2.0))}
    if checker is not None:
        try:
            reference = np.array(json.loads(checker.communicate(timeout=30)[0])) * 1000
        except (ValueError, subprocess.TimeoutExpired):
            checker.kill()
            reference = np.array([math.nan])
        result["probe_p99"] = float(np.percentile(reference, 99))
        result["probe_late"] = int(np.sum(reference > 2.0))
    return result


def live_synth_jitter(seconds: float = 6.0, load: int = 0) -> dict[str, float]:
    """Notes through the built-in live synthesizer into a real player
    process: where each note-on landed in the samples against the frame of
    its due time plus the port's latency (ms)."""
    import tempfile

    from aria.music.stream import LiveSynthPort, PlayerSink
    clock, beats = thirty_seconds(seconds)
    with tempfile.TemporaryDirectory() as folder:
        port = LiveSynthPort(PlayerSink(["sh", "-c", f"cat > '{folder}/out.f32'"]), latency=0.03)
        placed: list[int] = []
        schedule = port.synth.schedule

        def record(frame: int, msg) -> None:
            if msg.type == "note_on":
                placed.append(max(frame, port.synth.position))   # where it lands: a late one plays at once
            schedule(frame, msg)

        port.synth.schedule = record
        try:
            play_in_thread(Accompaniment([Note(b, 0.05, 60 + k % 7) for k, b in enumerate(beats)], clock, port),
                           load, realtime=True)
        finally:
            port.close()
    error = (np.array(placed) - np.array([port.frame_of(clock.time_of(b)) for b in beats])) / port.rate * 1000
    return {"p99": float(np.percentile(np.abs(error), 99)), "max": float(np.max(np.abs(error))),
            "late": int(np.sum(error > 0.5)), "notes": int(error.size), "latency": 1000 * port.latency}


def live_fluidsynth_jitter(seconds: float = 6.0, load: int = 0) -> dict[str, float] | None:
    """Notes through live FluidSynth (its file driver, which renders at a
    sound card's pace): the sequencer tick each note-on was given against
    its due time, relative to the first note (ms). None without FluidSynth."""
    import tempfile

    from aria.music.fluid import fluidsynth_available, find_soundfont
    if not fluidsynth_available():
        return None
    from aria.music.fluid_port import FluidSynthPort
    clock, beats = thirty_seconds(seconds)
    with tempfile.TemporaryDirectory() as folder:
        port = FluidSynthPort(find_soundfont(), "file", file=f"{folder}/out.raw")
        ticks: list[int] = []
        schedule = port._schedule

        def record(msg, tick: int) -> None:
            if msg.type == "note_on":
                ticks.append(tick)
            schedule(msg, tick)

        port._schedule = record
        try:
            play_in_thread(Accompaniment([Note(b, 0.05, 60 + k % 7) for k, b in enumerate(beats)], clock, port),
                           load, realtime=True)
        finally:
            port.close()
    due = np.array([clock.time_of(b) for b in beats]) * 1000
    error = (np.array(ticks) - ticks[0]) - (due - due[0])
    return {"p99": float(np.percentile(np.abs(error), 99)), "max": float(np.max(np.abs(error))),
            "notes": int(error.size)}


def clock_accuracy(seeds: int = 6) -> tuple[float, float, float]:
    """How close the accompaniment's beats (the clock) land to the sound
    beats of a trained conductor with rubato: median, p95, max in ms."""
    errors = []
    for seed in range(seeds):
        c = Conducting(bpm=92, meter="4/4", bars=16, rate_hz=100, lead=0.12, jitter=0.012, rubato=0.08, seed=seed)
        perf = simulate(c)
        f = BeatFollower(FollowerSettings(anticipation=c.lead))
        for t, pos in zip(perf.t, perf.pos):
            f.sample(float(t), float(pos[1]))
        errors += [f.clock.time_of(k) - perf.sound_beats[k] for k in range(4, len(perf.sound_beats) - 1)]
    e = np.abs(errors) * 1000
    return float(np.median(e)), float(np.percentile(e, 95)), float(np.max(e))


def tempo_step_error() -> float:
    """Worst |clock − conductor| from the third beat after a ±20 % step, ms."""
    worst = 0.0
    for factor in (1.2, 0.8):
        c = Conducting(bpm=100, rate_hz=100, bars=10, jitter=0.003, noise=0.001, steps=((16, factor),), seed=3)
        perf = simulate(c)
        f = BeatFollower(FollowerSettings(anticipation=c.lead))
        for t, pos in zip(perf.t, perf.pos):
            f.sample(float(t), float(pos[1]))
        worst = max(worst, max(abs(f.clock.time_of(k) - perf.sound_beats[k]) for k in range(19, len(perf.sound_beats) - 1)))
    return 1000 * worst


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="conductor benchmark")
    parser.add_argument("--quick", action="store_true", help="fewer conditions")
    parser.add_argument("--real", type=Path, default=REAL, metavar="DIR", help="folder of real takes (*.csv)")
    args = parser.parse_args(argv)
    real = real_section(args.real)
    camera_section(args.quick)
    pattern_section()
    video_section()
    tempi = (40, 90, 140, 180) if args.quick else (40, 60, 90, 120, 150, 180)
    meters = ("2/4", "3/4", "4/4", "6/8")
    rates = (30, 100, 240) if args.quick else (30, 60, 100, 240)
    print("SIMULATED conductors (metres, 30-240 Hz), pooled F per condition:")
    print(f"{'condition':<34} {'F':>6} {'worst run':>9} {'delay ms':>9} {'naive':>6}")
    worst = 1.0
    rows = []
    per_sample = []
    seed = 0
    for style in STYLES:
        for rate in rates:
            scores, delays, counts, naive_counts = [], [], [], []
            for bpm, meter in itertools.product(tempi, meters):
                seed += 1
                score, delay, cost, count, naive_count = condition(bpm, meter, rate, style, seed)
                naive_counts.append(naive_count)
                scores.append(score)
                delays.append(delay)
                counts.append(count)
                per_sample.append(cost)
                if score < 0.98:
                    print(f"  run below 0.98: {style} {rate} Hz {bpm} BPM {meter}: F={score:.3f} "
                          f"({count[1] - count[0]} of {count[1]} beats missed, {count[2] - count[0]} extra)")
            pooled = pooled_f(counts)
            worst = min(worst, pooled)
            name = f"{style} @ {rate} Hz ({len(scores)} runs)"
            rows.append((style, rate, pooled, statistics.median(delays)))
            print(f"{name:<34} {pooled:>6.3f} {min(scores):>9.3f} {1000 * statistics.median(delays):>9.1f} "
                  f"{pooled_f(naive_counts):>6.3f}")
    at100 = [d for s, r, f, d in rows if r == 100]
    print(f"median ictus-to-event delay at 100 Hz: {1000 * statistics.median(at100):.1f} ms (goal ≤ 30)")
    print(f"follower cost: {1e6 * statistics.median(per_sample):.1f} µs per sample")
    med_c, p95_c, max_c = clock_accuracy()
    print(f"clock vs sound beats, trained conductor with rubato: median {med_c:.1f} ms, p95 {p95_c:.1f} ms, "
          f"max {max_c:.1f} ms")
    print(f"±20 % tempo step: worst clock error from two beats after the change: {tempo_step_error():.1f} ms (goal ≤ 30)")
    print("MIDI scheduling jitter against the clock (goal ≤ 2 ms), 32nd notes at 132 BPM for 8 s. 'own' is the")
    print("scheduler's part: from the due time, or from when the OS let its thread run again if later, to the send.")
    print("The probe is the plainest wake-up loop, in another process at real-time priority, at the same instants.")
    for label, realtime, load in (("quiet machine", False, 0), ("quiet machine", True, 0),
                                  ("two busy processes", False, 2), ("two busy processes", True, 2)):
        r = scheduling_jitter(seconds=8.0, realtime=realtime, probe=True, load=load)
        print(f"  {label}, {r['priority']}: median {r['median']:.2f} ms, p99 {r['p99']:.2f} ms, "
              f"max {r['max']:.2f} ms; own p99 {r['own_p99']:.2f} ms; the OS woke it > 2 ms late for "
              f"{r['woke_late']} of {r['notes']} notes; probe p99 {r['probe_p99']:.1f} ms, "
              f"> 2 ms late at {r['probe_late']}")
    for label, load in (("quiet machine", 0), ("two busy processes", 2)):
        r = live_synth_jitter(load=load)
        print(f"built-in live synthesizer, {label}: note onsets in the samples against due time + "
              f"{r['latency']:.0f} ms: p99 {r['p99']:.2f} ms, max {r['max']:.2f} ms "
              f"({r['late']} of {r['notes']} notes came after their frame was rendered)")
    for label, load in (("quiet machine", 0), ("two busy processes", 2)):
        r = live_fluidsynth_jitter(load=load)
        if r is None:
            print("live FluidSynth: not installed here")
            break
        print(f"live FluidSynth, {label}: each note's sequencer tick against its due time (relative to the first): "
              f"p99 {r['p99']:.2f} ms, max {r['max']:.2f} ms over {r['notes']} notes (ticks are 1 ms)")
    print(f"conductor beat F-measure (simulated, worst condition): {worst:.4f}")
    if real is None:
        print("conductor real-motion F: n/a (naive n/a)")
    else:
        print(f"conductor real-motion F: {real[0]:.3f} (naive {real[1]:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
