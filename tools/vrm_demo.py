#!/usr/bin/env python3
"""An imported VRM avatar sings a shipped score (docs/vrm.md's figure):

    .venv/bin/python tools/vrm_demo.py [--png docs/vrm-sings.png] [--work out/vrm-demo]

Exports Giggio as VRM 1.0 (`aria export`), imports the file back as the actor
``tenor_vrm`` (`aria import`), renders two seconds of Mattinata from bar 7
with it in Giggio's role (`aria render --cast giggio=…`, silent) and keeps
the last frame as a PNG. Every step is the CLI."""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def aria(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "aria", *args], cwd=ROOT, check=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--png", default=str(ROOT / "docs" / "vrm-sings.png"))
    parser.add_argument("--work", default=str(ROOT / "out" / "vrm-demo"))
    args = parser.parse_args()
    work = Path(args.work).resolve()
    work.mkdir(parents=True, exist_ok=True)
    aria("export", "giggio", "-o", str(work / "giggio.vrm"))
    actor = work / "actors" / "tenor_vrm"
    shutil.rmtree(actor, ignore_errors=True)          # aria import refuses a name that is taken
    aria("import", str(work / "giggio.vrm"), "--name", "tenor_vrm", "--actors", str(work / "actors"))
    video = work / "sings.mp4"
    aria("render", "mattinata", "--cast", f"giggio={actor}", "-o", str(video), "--from", "7", "--seconds", "2",
         "--size", "640x360", "--camera", "stage", "--no-audio")
    import imageio_ffmpeg
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-loglevel", "error", "-y", "-sseof", "-0.1", "-i", str(video),
                    "-frames:v", "1", args.png], check=True)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
