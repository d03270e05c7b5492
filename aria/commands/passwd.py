"""``aria passwd USER [--users FILE] [--delete]``: add an IFP user or change
its password (salted scrypt hash; the file never holds the password).

On a terminal the password is asked twice without echo; otherwise the first
line of standard input is the password (scripts, CI)."""

from __future__ import annotations

import argparse
import getpass
import os
import sys
from pathlib import Path

from aria.commands.arguments import writable_path
from aria.ifp.auth import delete_user, set_password, valid_user_name

NAME = "passwd"
HELP = "add an IFP user or change its password in a users file (salted scrypt hashes)"


def default_users_file() -> Path:
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "aria" / "ifp-users"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("user", metavar="USER")
    parser.add_argument("--users", type=writable_path, default=None, metavar="FILE",
                        help=f"users file (default {default_users_file()})")
    parser.add_argument("--delete", action="store_true", help="remove the user instead")


def _read_password(user: str) -> str | None:
    if sys.stdin.isatty():
        first = getpass.getpass(f"Password for {user}: ")
        second = getpass.getpass("Again: ")
        if first != second:
            print("aria passwd: the passwords differ; nothing changed", file=sys.stderr)
            return None
        return first
    line = sys.stdin.readline()
    return line[:-1] if line.endswith("\n") else line


def run(args: argparse.Namespace) -> int:
    path: Path = args.users or default_users_file()
    if not valid_user_name(args.user):
        print(f"aria passwd: bad user name {args.user!r}: use 1-64 letters, digits or _ . @ + -", file=sys.stderr)
        return 2
    if args.delete:
        if delete_user(path, args.user):
            print(f"aria passwd: removed {args.user} from {path}", file=sys.stderr)
            return 0
        print(f"aria passwd: {path}: no user {args.user!r}", file=sys.stderr)
        return 1
    password = _read_password(args.user)
    if password is None:
        return 1
    if not password:
        print("aria passwd: the password must not be empty; nothing changed", file=sys.stderr)
        return 1
    if any(c.isspace() for c in password):
        # IFP requests split on whitespace: AUTH login secret IFP/1.0
        print("aria passwd: the password must not contain spaces (AUTH sends it as one word)", file=sys.stderr)
        return 1
    new = set_password(path, args.user, password)
    print(f"aria passwd: {'added' if new else 'changed password of'} {args.user} in {path}", file=sys.stderr)
    return 0
