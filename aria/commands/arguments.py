"""Argument types shared by several ``aria`` sub-commands."""

from __future__ import annotations

import argparse
import re
from pathlib import Path


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` (``1280x720``, ``640 × 360``): even sizes between 16×16 and
    7680×4320, which every window and H.264 encoder accepts."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"size must look like 1280x720, not {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (16 <= w <= 7680 and 16 <= h <= 4320) or w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"size must be even numbers between 16x16 and 7680x4320, not {text!r}")
    return w, h


def prepare_output(path: str | Path) -> str | None:
    """Make the folders an output file goes in (``out/`` on a fresh clone);
    the reason, as one line naming the path, when they cannot be made."""
    parent = Path(path).parent
    blocking = next((p for p in (parent, *parent.parents) if p.exists() and not p.is_dir()), None)
    if blocking is not None:
        return f"{blocking}: is a file, not a folder (the output {path} goes inside it)"
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"{parent}: cannot make the output folder: {exc.strerror or exc}"
    return None
