"""``aria export ACTOR -o FILE.vrm``: an actor as a VRM 1.0 avatar (for three-vrm, VSeeFace, …)."""

from __future__ import annotations

import argparse
import sys

from aria.commands.arguments import writable_file

NAME = "export"
HELP = "write an actor (giggio, valquiria) as a VRM 1.0 avatar: humanoid, baked expressions, lookAt, meta"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("actor", metavar="ACTOR", help="an actor name under actors/ or a folder")
    parser.add_argument("-o", "--output", required=True, type=writable_file, metavar="FILE.vrm")


def run(args: argparse.Namespace) -> int:
    from aria.stage.vrm_export import export_vrm
    if not args.output.lower().endswith(".vrm"):
        print(f"aria export: {args.output}: the output must be a .vrm file", file=sys.stderr)
        return 2
    path = export_vrm(args.actor, args.output)
    print(f"aria export: {path}: VRM 1.0, {path.stat().st_size} bytes")
    return 0
