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
    "aria.commands.sing",
    "aria.commands.perform",
    "aria.commands.kiosk",
    "aria.commands.export",
    "aria.commands.import_vrm",
)


# One rule for every command, shown at the end of every --help.
EXIT_STATUS = ("exit status: 0 done; 1 a bad file or device (one line: path:line: message); "
               "2 a usage error (bad or missing arguments, a name the file does not have); 130 interrupted")


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    parser = argparse.ArgumentParser(prog="aria", description="Aria: virtual singers that follow a conductor.",
                                     epilog=EXIT_STATUS)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = {}
    for name in COMMAND_MODULES:
        module = importlib.import_module(name)
        command = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP, epilog=EXIT_STATUS)
        module.add_arguments(command)
        command.set_defaults(command_parser=command)
        modules[module.NAME] = module
    return parser, modules


def main(argv: Sequence[str] | None = None) -> int:
    parser, modules = build_parser()
    args, extra = parser.parse_known_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if extra:
        # the command's own usage, not the top level's (argparse's default)
        args.command_parser.error("unrecognized arguments: " + " ".join(extra))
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
