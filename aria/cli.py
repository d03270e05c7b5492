"""The ``aria`` command: one sub-command per module in :mod:`aria.commands`.

Each command module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``. Errors in user files print as ``path:line: message``
lines and exit 1; no traceback for a user's mistake."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from aria.errors import FileError

# Listed by hand so `aria --help` is quick and the order is the tour's order.
COMMAND_MODULES: tuple[str, ...] = (
    "aria.commands.trace",
    "aria.commands.check",
    "aria.commands.serve",
    "aria.commands.ifp",
    "aria.commands.passwd",
    "aria.commands.beats",
    "aria.commands.devices",
    "aria.commands.show",
    "aria.commands.edit",
    "aria.commands.lipsync",
    "aria.commands.render",
    "aria.commands.perform",
    "aria.commands.kiosk",
)


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    parser = argparse.ArgumentParser(prog="aria", description="Aria: virtual singers that follow a conductor.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = {}
    for name in COMMAND_MODULES:
        module = importlib.import_module(name)
        command = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(command)
        modules[module.NAME] = module
    return parser, modules


def main(argv: Sequence[str] | None = None) -> int:
    parser, modules = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(modules[args.command].run(args) or 0)
    except FileError as exc:
        for problem in exc.problems:
            print(problem, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
