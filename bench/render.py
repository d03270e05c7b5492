"""``aria render`` speed: video-seconds rendered per wall-second.

The default performance (Mattinata, two actors, the performance's own
camera cues) conducted by the bundled baton log, at 1280x720 and 30 fps,
with the accompaniment rendered and muxed as AAC — everything ``aria
render`` does, timed from the call (performance loading, audio, drawing,
encoding, muxing) to the finished file.

Run: .venv/bin/python bench/render.py [--seconds S] [--size WxH] [--fps N] [--preset P]
The last line is ``render video-s per wall-s: X`` (goal: ≥ 2 on two cores without a GPU)."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aria.commands.arguments import parse_size  # noqa: E402
from aria.performing.encode import probe  # noqa: E402
from aria.performing.render import RenderOptions, render  # noqa: E402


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
        began = time.perf_counter()
        result = render(None, out, RenderOptions(size=args.size, fps=args.fps, seconds=args.seconds,
                                                 preset=args.preset, samples=args.samples),
                        progress=lambda done, total: phases.setdefault("first frame", time.perf_counter() - began))
        wall = time.perf_counter() - began
        info = probe(out)
        streams = ", ".join(f"{s['kind']} {s['codec']}" for s in info["streams"])
        print(f"{args.size[0]}x{args.size[1]} at {args.fps:g} fps, {result.frames} frames ({result.seconds:.1f} s), "
              f"two actors, audio {result.synth} ({result.notes} notes); file: {info['frames']} frames, {streams}")
        print(f"set-up (load, conduct, audio) until the first frame: {phases.get('first frame', 0.0):.2f} s; "
              f"total wall {wall:.2f} s; {wall / result.frames * 1e3:.1f} ms per frame overall")
        print(f"render video-s per wall-s: {result.seconds / wall:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
