"""``aria render`` speed: video-seconds rendered per wall-second.

The default performance (Mattinata, two actors, the performance's own
camera cues) conducted by the bundled baton log, at 1280x720 and 30 fps,
with the accompaniment rendered and muxed as AAC — everything ``aria
render`` does, timed from the call (performance loading, audio, drawing,
encoding, muxing) to the finished file.

Then the encoder alone: the same frames (kept, raw, from a first render
that is not timed, as the render hands them over: the frames of identical
inputs are identical) encoded again through the same writer with the same
settings (the same pixel format, H.264, the preset, crf 23, one x264
thread), without the drawing — how fast the render could be if only
encoding cost time. ``--rounds`` pairs of (encoder alone, render) run one
after the other, so that both sides of a pair meet the same load from other
work; each pair gives a ratio and the summary is their median.

Run: .venv/bin/python bench/render.py [--seconds S] [--rounds N] [--size WxH] [--fps N] [--preset P]
Both are also timed in CPU seconds (this process with all its threads, and
its ffmpeg children): the render needs its own CPU and its encoder's, the
encoder alone only its own, which bounds the ratio on a machine of this many
cores (printed before the last line), and the render's own CPU is split by
thread (the main thread: stepping the show, GL commands and llvmpipe's
vertex work; llvmpipe's rasteriser threads; the writer thread feeding the
pipe; the rest: the sound's thread and set-up).

``render video-s per wall-s: X`` (goal: ≥ 2 on two cores without a GPU) comes
before the last lines, ``render / encoder-alone ratio: X`` (goal: ≥ 0.9)."""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from aria.commands.arguments import parse_size  # noqa: E402
from aria.performing import encode  # noqa: E402
from aria.performing.encode import MuxedVideoWriter, probe  # noqa: E402
from aria.performing.render import RenderOptions, render  # noqa: E402
from aria.stage.offscreen import OffscreenStage  # noqa: E402


class KeptFrames:
    """While installed, every frame a video writer is given is also appended to ``path`` (raw, as given)."""

    def __init__(self, path: Path):
        self.path = path
        self.frames = 0
        self.bottom_up = False
        self.pixels = "rgb24"
        self._write = MuxedVideoWriter.write

    def __enter__(self) -> "KeptFrames":
        out = self.path.open("wb")
        kept, write = self, self._write

        def keep(writer: MuxedVideoWriter, image, pooled: bool = False) -> None:
            out.write(memoryview(np.ascontiguousarray(image)).cast("B"))    # before a pooled buffer goes back
            write(writer, image, pooled)
            kept.frames += 1
            kept.bottom_up, kept.pixels = writer.bottom_up, writer.pixels
        self._out = out
        encode.MuxedVideoWriter.write = keep
        return self

    def __exit__(self, *exc) -> None:
        encode.MuxedVideoWriter.write = self._write
        self._out.close()


def encode_alone(kept: KeptFrames, output: Path, size: tuple[int, int], fps: float, preset: str, crf: int) -> float:
    """Wall seconds to encode the kept frames with the render's settings (video only)."""
    began = time.perf_counter()
    with MuxedVideoWriter(output, size, fps, preset=preset, crf=crf, bottom_up=kept.bottom_up,
                          pixels=kept.pixels) as video, kept.path.open("rb", buffering=0) as raw:
        for _ in range(kept.frames):
            frame = video.frame_buffer()
            raw.readinto(frame)
            video.write(frame, pooled=True)
    return time.perf_counter() - began


class ThreadTimes:
    """CPU seconds of this process's threads by role, read from /proc just
    before the stage (and its rasteriser threads) goes: llvmpipe's threads and
    the main thread's; the video writer's thread counts its own as it ends.
    The rest is what threads that ended earlier (the sound's) used."""

    def __init__(self):
        self.seconds: dict[int, tuple[str, float]] = {}
        self._release, self._pump = OffscreenStage.release, MuxedVideoWriter._pump

    def __enter__(self) -> "ThreadTimes":
        times, release, pump = self, self._release, self._pump

        def snapshot(stage: OffscreenStage) -> None:
            times.seconds.update(thread_seconds())
            release(stage)

        def counted(writer: MuxedVideoWriter) -> None:
            pump(writer)
            times.seconds[-threading.get_native_id()] = ("writer", time.thread_time())
        OffscreenStage.release, MuxedVideoWriter._pump = snapshot, counted
        return self

    def __exit__(self, *exc) -> None:
        OffscreenStage.release, MuxedVideoWriter._pump = self._release, self._pump


def thread_seconds() -> dict[int, tuple[str, float]]:
    """Every thread of this process now: its id, its role and its CPU seconds so far."""
    tick = os.sysconf("SC_CLK_TCK")
    seconds: dict[int, tuple[str, float]] = {}
    for tid in map(int, os.listdir("/proc/self/task")):
        try:
            with open(f"/proc/self/task/{tid}/comm") as f:
                comm = f.read().strip()
            with open(f"/proc/self/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        role = "main" if tid == os.getpid() else "rasteriser" if comm.startswith("llvmpipe") else "other"
        seconds[tid] = (role, (int(fields[11]) + int(fields[12])) / tick)
    return seconds


class CpuTime:
    """CPU seconds used meanwhile by this process (all its threads: Python, the
    rasteriser's, the sound's) and by its finished children (ffmpeg)."""

    def __enter__(self) -> "CpuTime":
        self._began = self._now()
        return self

    def __exit__(self, *exc) -> None:
        now = self._now()
        self.own, self.children = now[0] - self._began[0], now[1] - self._began[1]

    @staticmethod
    def _now() -> tuple[float, float]:
        own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return own.ru_utime + own.ru_stime, children.ru_utime + children.ru_stime


def bound_lines(frames: int, render_cpu: "CpuTime", alone_cpu: "CpuTime", cores: int) -> list[str]:
    """What the CPU times allow: the encoder alone needs a core for its own time; the
    render needs its own CPU and its encoder's, spread over ``cores`` at best."""
    own, encoder, alone = (x / frames * 1e3 for x in (render_cpu.own, render_cpu.children, alone_cpu.children))
    idle = alone / max(encoder, (own + encoder) / cores)
    return [f"CPU per frame: render process {own:.1f} ms (drawing, read-back, stepping, sound), its ffmpeg "
            f"{encoder:.1f} ms (the video, then the mux with the sound); the encoder alone {alone:.1f} ms",
            f"so the ratio can reach at most {idle:.2f} on {cores} idle cores, about {alone / (own + encoder):.2f} "
            f"when other work keeps every core busy"]


def thread_line(frames: int, render_cpu: "CpuTime", threads: dict, before: dict) -> str:
    """The render process's CPU a frame by thread (each thread's time less what it had before the render)."""
    ms: dict[str, float] = {}
    for tid, (role, seconds) in threads.items():
        if role != "other":
            ms[role] = ms.get(role, 0.0) + (seconds - before.get(tid, (role, 0.0))[1]) / frames * 1e3
    rest = render_cpu.own / frames * 1e3 - sum(ms.values())
    return (f"render process CPU per frame by thread: main {ms.get('main', 0.0):.1f} ms (stepping, GL commands, "
            f"llvmpipe's vertex work, set-up), rasteriser {ms.get('rasteriser', 0.0):.1f} ms, writer "
            f"{ms.get('writer', 0.0):.1f} ms, the rest (sound) {rest:.1f} ms")


class Round:
    """One pair: the encoder alone, then the render, timed in wall and CPU seconds."""

    def __init__(self, kept: KeptFrames, tmp: Path, args, options: RenderOptions):
        with CpuTime() as self.alone_cpu:
            self.alone = encode_alone(kept, tmp / "alone.mp4", args.size, args.fps, options.preset, options.crf)
        self.phases: dict[str, float] = {}
        before = thread_seconds()
        with ThreadTimes() as threads, CpuTime() as self.render_cpu:
            began = time.perf_counter()
            self.result = render(None, tmp / "bench.mp4", options, progress=self._progress(began))
            self.wall = time.perf_counter() - began
        self.threads, self.before = threads.seconds, before

    def _progress(self, began: float):
        def progress(done: int, total: int) -> None:
            now = time.perf_counter() - began
            self.phases.setdefault("first frame", now)
            if done == total:
                self.phases["last frame"] = now
        return progress

    @property
    def ratio(self) -> float:
        return self.alone / self.wall

    def frame_ms(self) -> float:
        """Wall ms a frame from the first frame to the last (without set-up, the sound's mux)."""
        frames = self.result.frames
        return (self.phases["last frame"] - self.phases["first frame"]) / max(1, frames - 1) * 1e3


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="video seconds to render (default 30)")
    parser.add_argument("--size", type=parse_size, default=(1280, 720))
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--preset", default="superfast")
    parser.add_argument("--samples", type=int, default=0)
    parser.add_argument("--keep", metavar="FILE", help="keep the video here")
    parser.add_argument("--rounds", type=int, default=3, help="pairs of (encoder alone, render); default 3")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # warm the score cache (a first run parses the MusicXML; the cache is what users have after that)
        render(None, tmp / "warm.mp4", RenderOptions(size=(64, 36), fps=5, seconds=0.4), progress=lambda *a: None)
        options = RenderOptions(size=args.size, fps=args.fps, seconds=args.seconds, preset=args.preset,
                                samples=args.samples)
        # the frames for the encoder alone, from a render that is not timed (the same frames as every render's)
        with KeptFrames(tmp / "frames.raw") as kept:
            render(None, tmp / "kept.mp4", options, progress=lambda *a: None)
        rounds = [Round(kept, tmp, args, options) for _ in range(max(1, args.rounds))]
        if args.keep:
            Path(args.keep).write_bytes((tmp / "bench.mp4").read_bytes())
        info = probe(tmp / "bench.mp4")
        report(args, rounds, info, kept)
    return 0


def report(args, rounds: list[Round], info: dict, kept: KeptFrames) -> None:
    middle = sorted(rounds, key=lambda r: r.ratio)[len(rounds) // 2]     # the median pair
    result, wall, alone = middle.result, middle.wall, middle.alone
    streams = ", ".join(f"{s['kind']} {s['codec']}" for s in info["streams"])
    print(f"{args.size[0]}x{args.size[1]} at {args.fps:g} fps, {result.frames} frames ({result.seconds:.1f} s), "
          f"two actors, audio {result.synth} ({result.notes} notes); file: {info['frames']} frames, {streams}; "
          f"frames handed over as {kept.pixels}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("pairs (encoder alone s, render s, ratio): "
          + "; ".join(f"{r.alone:.2f}, {r.wall:.2f}, {r.ratio:.2f}" for r in rounds) + "; the median pair follows")
    print(f"set-up (load, conduct) until the first frame: {middle.phases.get('first frame', 0.0):.2f} s; "
          f"total wall {wall:.2f} s; {wall / result.frames * 1e3:.1f} ms per frame overall, "
          f"{middle.frame_ms():.1f} ms per frame from the first frame to the last")
    print(f"render video-s per wall-s: {result.seconds / wall:.2f}")
    print(f"the same {kept.frames} frames encoded alone (same writer and settings, video only): {alone:.2f} s, "
          f"{result.seconds / alone:.2f} video-s per wall-s, {alone / kept.frames * 1e3:.1f} ms per frame "
          f"(frames only: {alone / kept.frames * 1e3 / middle.frame_ms():.2f} of the render's frame rate)")
    for line in bound_lines(result.frames, middle.render_cpu, middle.alone_cpu, os.cpu_count() or 1):
        print(line)
    print(thread_line(result.frames, middle.render_cpu, middle.threads, middle.before))
    print(f"render / encoder-alone ratio: {statistics.median(r.ratio for r in rounds):.2f}")


if __name__ == "__main__":
    sys.exit(main())
