"""Argument types shared by several ``aria`` sub-commands."""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from aria.limits import MAX_RUN_SECONDS, MAX_SEED


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` (``1280x720``, ``640 × 360``): even sizes between 16×16 and
    7680×4320, which every window and H.264 encoder accepts."""
    m = re.fullmatch(r"\s*([0-9]+)\s*[xX×]\s*([0-9]+)\s*", text)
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
    try:
        blocking = next((p for p in (parent, *parent.parents) if p.exists() and not p.is_dir()), None)
        if blocking is not None:
            return f"{blocking}: is a file, not a folder (the output {path} goes inside it)"
        parent.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as exc:        # ValueError: a NUL in the name
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        return f"{parent}: cannot make the output folder: {why}"
    return None


def bounded(kind: type, low: float, high: float, *, above: bool = False) -> Callable[[str], Any]:
    """An argparse type: ``kind`` (int or float) from ``text``, finite, at least
    ``low`` (more than ``low`` when ``above``) and at most ``high``; a usage
    error naming the range otherwise."""
    noun = "an integer" if kind is int else "a number"
    where = f"more than {low:g}" if above else f"at least {low:g}"
    wanted = f"a finite {noun[3:] if kind is int else 'number'}" if math.isinf(low) and math.isinf(high) \
        else f"{where} and at most {high:g}"

    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {noun}, not {text[:40]!r}") from None
        if not (math.isfinite(value) and (value > low if above else value >= low) and value <= high):
            raise argparse.ArgumentTypeError(f"must be {wanted}, not {text[:40]!r}")
        return value

    parse.__name__ = kind.__name__      # argparse names the type in its own messages
    parse.bounds = (low, high)          # type: ignore[attr-defined]  (the arguments test reads them)
    return parse


# Flags whose range the command checks itself (with its own one-line message) only refuse nan and inf here.
FINITE = bounded(float, -math.inf, math.inf)
INTEGER = bounded(int, -math.inf, math.inf)
SECONDS = bounded(float, 0.0, MAX_RUN_SECONDS, above=True)
SEED = bounded(int, 0, MAX_SEED)
FPS = bounded(float, 0.0, 1000.0, above=True)
PORT = bounded(int, 0, 65535)
TIMEOUT = bounded(float, 0.0, 86_400.0, above=True)
FRAMES = bounded(int, 1, 10**9)
SAMPLES = bounded(int, 0, 16)
BAR = bounded(int, 0, 100_000)


def vmc_target(text: str) -> tuple[str, int]:
    """An argparse type for ``--vmc-out HOST:PORT``."""
    from aria.broadcast.vmc import parse_target
    try:
        return parse_target(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_score_argument(parser: argparse.ArgumentParser) -> None:
    """The optional SCORE of the commands that perform one."""
    parser.add_argument("score", nargs="?", default=None, metavar="SCORE",
                        help="a score under scores/, a performance.toml or a MusicXML file (default: mattinata)")


def add_vmc_arguments(parser: argparse.ArgumentParser) -> None:
    """``--vmc-out`` and ``--vmc-profile``, the same for every command that streams VMC."""
    parser.add_argument("--vmc-out", type=vmc_target, metavar="HOST:PORT",
                        help="send every actor as VMC each frame: blendshapes (ARKit, VRM 1.0, VRM 0.x), root "
                             "and humanoid bones (actor i to PORT + i)")
    parser.add_argument("--vmc-profile", choices=("bundled", "messages"), default="bundled",
                        help="VMC packing: OSC bundles (default) or one datagram per message")


def writable_file(text: str) -> str:
    """An argparse type for an output file: refused at once (before any work)
    when it cannot be written: a folder, a file in the way of its folder,
    /proc or /sys, no permission. Missing folders are made (``out/`` on a
    fresh clone), as the commands would; a file made for the test is removed."""
    problem = prepare_output(text)
    if problem:
        raise argparse.ArgumentTypeError(f"cannot write {text[:80]!r}: {problem}")
    path = Path(text)
    try:
        existed = os.path.lexists(path)
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NONBLOCK, 0o644)
        os.close(fd)
        if not existed:
            path.unlink(missing_ok=True)
    except (OSError, ValueError) as exc:        # ValueError: a NUL in the name
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise argparse.ArgumentTypeError(f"cannot write {text[:80]!r}: {why}") from None
    return text


def writable_path(text: str) -> Path:
    """:func:`writable_file` as a Path."""
    return Path(writable_file(text))


def same_file(a: str | Path, b: str | Path) -> bool:
    """True when two paths name one existing file (an output about to
    overwrite the input it is made from)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False
