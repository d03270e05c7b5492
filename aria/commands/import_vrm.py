"""``aria import FILE.vrm --name NAME``: a VRM 1.0 or 0.x avatar as an actor folder."""

from __future__ import annotations

import argparse
import sys

NAME = "import"
HELP = "make an actor folder from a VRM avatar (1.0 or 0.x): expressions, head and eyes, shipped clips, actions"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE.vrm")
    parser.add_argument("--name", required=True, help="the actor's name (its folder under --actors)")
    parser.add_argument("--actors", default="actors", metavar="DIR", help="where actor folders live (default actors/)")
    parser.add_argument("--voice", default="tenor", choices=("tenor", "soprano", "baritone", "mezzo", "alto", "bass"),
                        help="the singing voice's preset (default tenor; docs/voice.md)")


def run(args: argparse.Namespace) -> int:
    from aria.stage.vrm import vrm_problems
    from aria.stage.vrm_import import import_vrm
    try:
        folder = import_vrm(args.file, args.name, args.actors, args.voice)
    except ValueError as exc:
        if hasattr(exc, "problems"):
            raise
        print(f"aria import: {exc}", file=sys.stderr)
        return 2
    for problem in vrm_problems(args.file):
        print(f"warning: {problem}", file=sys.stderr)
    print(f"aria import: {folder}: actor {args.name!r} (aria show {folder})")
    return 0
