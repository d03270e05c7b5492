"""``aria render`` speed: video-seconds rendered per wall-second.

The default performance (Mattinata, two actors, the performance's own
camera cues) conducted by the bundled baton log, at 1280x720 and 30 fps,
with the accompaniment rendered and muxed as AAC — everything ``aria
render`` does, timed from the call (performance loading, audio, drawing,
encoding, muxing) to the finished file.

Then the encoder alone: the same frames (kept, raw, in a temporary file as
the render hands them over) encoded again through the same writer with the
same settings (H.264, the preset, crf 23, one x264 thread), without the
drawing — how fast the render could be if only encoding cost time.

Run: .venv/bin/python bench/render.py [--seconds S] [--size WxH] [--fps N] [--preset P]
Both are also timed in CPU seconds (this process with all its threads, and
its ffmpeg children): the render needs its own CPU and its encoder's, the
encoder alone only its own, which bounds the ratio on a machine of this many
cores (printed before the last line).

``render video-s per wall-s: X`` (goal: ≥ 2 on two cores without a GPU) comes
before the last lines, ``render / encoder-alone ratio: X`` (goal: ≥ 0.9)."""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from aria.commands.arguments import parse_size  # noqa: E402
from aria.performing import encode  # noqa: E402
from aria.performing.encode import MuxedVideoWriter, probe  # noqa: E402
from aria.performing.render import RenderOptions, render  # noqa: E402


class KeptFrames:
    """While installed, every frame a video writer is given is also appended to ``path`` (raw, as given)."""

    def __init__(self, path: Path):
        self.path = path
        self.frames = 0
        self.bottom_up = False
        self._write = MuxedVideoWriter.write

    def __enter__(self) -> "KeptFrames":
        out = self.path.open("wb")
        kept, write = self, self._write

        def keep(writer: MuxedVideoWriter, image) -> None:
            write(writer, image)
            out.write(memoryview(np.ascontiguousarray(image)).cast("B"))
            kept.frames += 1
            kept.bottom_up = writer.bottom_up
        self._out = out
        encode.MuxedVideoWriter.write = keep
        return self

    def __exit__(self, *exc) -> None:
        encode.MuxedVideoWriter.write = self._write
        self._out.close()


def encode_alone(kept: KeptFrames, output: Path, size: tuple[int, int], fps: float, preset: str, crf: int) -> float:
    """Wall seconds to encode the kept frames with the render's settings (video only)."""
    w, h = size
    frame_bytes = w * h * 3
    began = time.perf_counter()
    with kept.path.open("rb") as raw, MuxedVideoWriter(output, size, fps, preset=preset, crf=crf,
                                                       bottom_up=kept.bottom_up) as video:
        for _ in range(kept.frames):
            video.write(np.frombuffer(raw.read(frame_bytes), np.uint8).reshape(h, w, 3))
    return time.perf_counter() - began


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


def bound_lines(frames: int, render_cpu: CpuTime, alone_cpu: CpuTime, cores: int) -> list[str]:
    """What the CPU times allow: the encoder alone needs a core for its own time; the
    render needs its own CPU and its encoder's, spread over ``cores`` at best."""
    own, encoder, alone = (x / frames * 1e3 for x in (render_cpu.own, render_cpu.children, alone_cpu.children))
    idle = alone / max(encoder, (own + encoder) / cores)
    return [f"CPU per frame: render process {own:.1f} ms (drawing, read-back, stepping, sound), its ffmpeg "
            f"{encoder:.1f} ms (the video, then the mux with the sound); the encoder alone {alone:.1f} ms",
            f"so the ratio can reach at most {idle:.2f} on {cores} idle cores, about {alone / (own + encoder):.2f} "
            f"when other work keeps every core busy"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="video seconds to render (default 30)")
    parser.add_argument("--size", type=parse_size, default=(1280, 720))
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--preset", default="superfast")
    parser.add_argument("--samples", type=int, default=0)
    parser.add_argument("--keep", metavar="FILE", help="keep the video here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.keep) if args.keep else Path(tmp) / "bench.mp4"
        # warm the score cache (a first run parses the MusicXML; the cache is what users have after that)
        render(None, Path(tmp) / "warm.mp4", RenderOptions(size=(64, 36), fps=5, seconds=0.4), progress=lambda *a: None)
        phases: dict[str, float] = {}
        options = RenderOptions(size=args.size, fps=args.fps, seconds=args.seconds, preset=args.preset,
                                samples=args.samples)
        with KeptFrames(Path(tmp) / "frames.rgb") as kept, CpuTime() as render_cpu:
            began = time.perf_counter()
            result = render(None, out, options,
                            progress=lambda done, total: phases.setdefault("first frame",
                                                                           time.perf_counter() - began))
            wall = time.perf_counter() - began
        with CpuTime() as alone_cpu:
            alone = encode_alone(kept, Path(tmp) / "alone.mp4", args.size, args.fps, options.preset, options.crf)
        info = probe(out)
        streams = ", ".join(f"{s['kind']} {s['codec']}" for s in info["streams"])
        print(f"{args.size[0]}x{args.size[1]} at {args.fps:g} fps, {result.frames} frames ({result.seconds:.1f} s), "
              f"two actors, audio {result.synth} ({result.notes} notes); file: {info['frames']} frames, {streams}")
        print(f"set-up (load, conduct) until the first frame: {phases.get('first frame', 0.0):.2f} s; "
              f"total wall {wall:.2f} s; {wall / result.frames * 1e3:.1f} ms per frame overall")
        print(f"render video-s per wall-s: {result.seconds / wall:.2f}")
        print(f"the same {kept.frames} frames encoded alone (same writer and settings, video only): {alone:.2f} s, "
              f"{result.seconds / alone:.2f} video-s per wall-s")
        for line in bound_lines(result.frames, render_cpu, alone_cpu, os.cpu_count() or 1):
            print(line)
        print(f"render / encoder-alone ratio: {alone / wall:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
