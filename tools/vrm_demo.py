#!/usr/bin/env python3
"""An imported VRM avatar sings a shipped score (docs/vrm.md's figure):

    .venv/bin/python tools/vrm_demo.py [--png docs/vrm-sings.png] [--work out/vrm-demo]

Exports Giggio as VRM 1.0 (`aria export`), imports the file back as the actor
``tenor_vrm`` (`aria import`), writes a copy of Mattinata's performance file
that casts the tenor line to it, renders two seconds from bar 7 (`aria
render`, silent) and keeps the last frame as a PNG. Every step is the CLI."""

from __future__ import annotations

import argparse
import re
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
    aria("import", str(work / "giggio.vrm"), "--name", "tenor_vrm", "--actors", str(work / "actors"))
    score = work / "mattinata"
    shutil.rmtree(score, ignore_errors=True)
    shutil.copytree(ROOT / "scores" / "mattinata", score)
    text = (score / "performance.toml").read_text(encoding="utf-8")
    text = text.replace('actor = "giggio"', f'actor = "{work / "actors" / "tenor_vrm"}"')
    text = re.sub(r"face:Giggio", "face:tenor_vrm", text)
    (score / "performance.toml").write_text(text, encoding="utf-8")
    video = work / "sings.mp4"
    aria("render", str(score / "performance.toml"), "-o", str(video), "--from", "7", "--seconds", "2",
         "--size", "640x360", "--camera", "stage", "--no-audio")
    import imageio_ffmpeg
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-loglevel", "error", "-y", "-sseof", "-0.1", "-i", str(video),
                    "-frames:v", "1", args.png], check=True)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
