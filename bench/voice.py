"""The singing voice: how fast it synthesizes, and what it measures.

Speed, on one core (numpy's thread pools held to one thread):
- offline: Giggio's whole line of Mattinata (the shipped performance, at
  the printed tempo) rendered in 4096-sample blocks, as ``aria sing`` and
  ``aria render`` do — seconds of voice per second of wall time, beside the
  built-in accompaniment synthesizer (aria.music.synth) rendering the
  piano part of the same score, the baseline;
- live: the same line in the voice port's 512-sample blocks (11.6 ms at
  44.1 kHz) and in the accompaniment's 256, each block timed (the thread's
  CPU time, and wall time, which a shared machine's other jobs inflate):
  p50/p99 synthesis time as a share of the block's length (goal: p99 ≤ 25 %).
Measures (for docs/voice.md): the tenor's and the soprano's sustained
/a e i o u/ at three pitches, F1/F2 by Burg LPC (aria.voice.measure), the
nearest-centroid label against the Csound manual's "Formant values" table;
the tenor line's pitch error by WORLD (pyworld, when installed).

    .venv/bin/python bench/voice.py [--quick]

The last line is `voice x realtime 1 singer 1 core: X`."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from aria.voice.live import BLOCK as LIVE_BLOCK  # noqa: E402


def tenor_line():
    from aria.intelligence.score.lipsync import TempoMap
    from aria.intelligence.score.performance import find_performance
    from aria.intelligence.score.player import prepare
    from aria.actor import ActorCache
    from aria.voice.line import realized_line, singer_specs
    from aria.voice.sing import cast_voices

    path = find_performance("mattinata")
    actors = ActorCache()            # filled by prepare: each cast actor loaded once
    performance, score, tracks = prepare(path, actors)
    specs, _ = singer_specs(score, tracks, cast_voices(performance, actors)[:1])
    clock = TempoMap.of(score, performance.tempo)
    line = realized_line(specs[0], clock, performance.breath, score)
    end = clock.time_of(max(n.end for n in specs[0].part.notes)) + 1.0
    return line, clock, score, end


def synth_for(line, clock):
    from aria.voice.synth import VoiceSynth
    synth = VoiceSynth(line.spec.voice, seed=0)
    synth.extend(line.phones, line.tones(clock.time_of), line.breaths)
    return synth


def offline(line, clock, seconds: float) -> tuple[float, np.ndarray]:
    synth = synth_for(line, clock)
    total = int(seconds * 44100)
    out = np.zeros(total, np.float32)
    t0 = time.perf_counter()
    for s in range(0, total, 4096):
        out[s:s + 4096] = synth.render(min(4096, total - s))
    return seconds / (time.perf_counter() - t0), out


def live_blocks(line, clock, seconds: float, block: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Each block's synthesis time over its length: (CPU time of this
    thread, wall time — which also counts the other processes of a shared
    machine taking the core)."""
    synth = synth_for(line, clock)
    cpu, wall = [], []
    for _ in range(int(seconds * 44100) // block):
        c0, t0 = time.thread_time(), time.perf_counter()
        synth.render(block)
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - t0)
    return np.array(cpu) / (block / 44100), np.array(wall) / (block / 44100)


def accompaniment(score, clock, seconds: float) -> float:
    from aria.music.synth import render_accompaniment
    notes = [n for n in score.accompaniment if clock.time_of(n.beat) < seconds]

    class _Clock:              # the TempoMap as the accompaniment renderer asks a clock
        time_of = staticmethod(clock.time_of)
    t0 = time.perf_counter()
    render_accompaniment(notes, _Clock, 44100)
    return seconds / (time.perf_counter() - t0)


def vowels() -> list[str]:
    from aria.voice.measure import formants, nearest_vowel
    from aria.voice.synth import Phone, Tone, render_line
    from aria.voice.types import PRESETS
    rows = []
    for name, pitches in (("tenor", (48, 52, 57)), ("soprano", (64, 69, 74))):
        voice = PRESETS[name]
        centroids = {v: (fs[0][0], fs[1][0]) for v, fs in voice.formants.items()}
        right = 0
        cells = []
        for vowel in "aeiou":
            got = []
            for p in pitches:
                phones = [Phone(0.0, "", "rest"), Phone(0.1, vowel, "vowel"), Phone(1.7, "", "rest")]
                x = render_line(voice, phones, [Tone(0.1, p, 0.7, length=1.6)], 1.9)
                f = formants(x[int(0.4 * 44100):int(1.5 * 44100)], 44100, count=2, order=14)
                label = nearest_vowel(f, centroids)
                right += label == vowel
                got.append(f"{f[0]:4.0f}/{f[1]:4.0f}{'' if label == vowel else '→' + label}")
            cells.append(f"/{vowel}/ {' '.join(got)}")
        rows.append(f"{name:8s} F1/F2 Hz at MIDI {pitches}: " + "; ".join(cells)
                    + f"  — {right}/{5 * len(pitches)} labelled right")
    return rows


def pitch(line, clock, samples: np.ndarray) -> str | None:
    try:
        import pyworld
    except ImportError:
        return None
    x = samples.astype(np.float64)
    f0, t = pyworld.dio(x, 44100, f0_floor=70, f0_ceil=1300, frame_period=5.0)
    f0 = pyworld.stonemask(x, f0, t, 44100)
    errors, voiced = [], []
    tones = line.tones(clock.time_of)
    for i, tone in enumerate(tones):
        end = min(tone.start + tone.length, tones[i + 1].start if i + 1 < len(tones) else np.inf)
        if end - tone.start < 0.15 or end > len(x) / 44100:
            continue
        q = (end - tone.start) / 4
        f = f0[(t >= tone.start + q) & (t <= end - q)]
        hz = f[f > 0]
        voiced.append(len(hz) >= 0.5 * max(1, len(f)))
        if len(hz):
            errors.append(abs(1200 * np.log2(np.median(hz) / (440 * 2 ** ((tone.pitch - 69) / 12)))))
    e = np.array(errors)
    return (f"tenor line pitch (WORLD f0, middle half of {len(voiced)} notes ≥ 150 ms): median {np.median(e):.1f} "
            f"cents, p95 {np.percentile(e, 95):.1f} cents, worst {e.max():.1f}; voiced {100 * np.mean(voiced):.0f} %")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="30 s of the line, no vowel table")
    args = parser.parse_args()
    with threadpool_limits(1):
        line, clock, score, end = tenor_line()
        seconds = min(end, 30.0) if args.quick else end
        speed, samples = offline(line, clock, seconds)
        baseline = accompaniment(score, clock, seconds)
        cpu, wall = live_blocks(line, clock, min(seconds, 20.0), LIVE_BLOCK)
        small, _ = live_blocks(line, clock, min(seconds, 20.0), 256)
        print(f"offline: voice {speed:.1f}x real time ({seconds:.0f} s of Giggio's Mattinata); "
              f"built-in accompaniment synth {baseline:.1f}x on the same span (baseline)")
        print(f"live {LIVE_BLOCK}-sample blocks (the voice port's): synthesis CPU time p50 {100 * np.median(cpu):.1f} %, "
              f"p99 {100 * np.percentile(cpu, 99):.1f} % of the block's {LIVE_BLOCK / 44.1:.1f} ms (goal p99 ≤ 25 %); "
              f"wall time p50 {100 * np.median(wall):.1f} %, p99 {100 * np.percentile(wall, 99):.1f} %; "
              f"256-sample blocks: CPU p50 {100 * np.median(small):.1f} %, p99 {100 * np.percentile(small, 99):.1f} %")
        if not args.quick:
            for row in vowels():
                print(row)
        line_pitch = pitch(line, clock, samples)
        if line_pitch:
            print(line_pitch)
    print(f"voice x realtime 1 singer 1 core: {speed:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
