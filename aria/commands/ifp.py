"""``aria ifp [--host H] [--port N] [COMMAND…]``: talk IFP/1.0 to a server.

With a command (``aria ifp GET Actors``) it sends that one request, prints
the response and exits 0 for 200, 1 otherwise; ``--wait`` then waits for the
actions it started to end. Without one it opens a prompt: each line is a
request (``IFP/1.0`` is added when missing), and notices such as
``Action 100042 ended.`` are printed as they arrive."""

from __future__ import annotations

import argparse
import getpass
import os
import re
import sys
import threading

from aria.commands.arguments import PORT, TIMEOUT
from aria.ifp.client import Client, IFPError, Response
from aria.ifp.protocol import DEFAULT_PORT, format_request

NAME = "ifp"
HELP = "send an IFP/1.0 request and print the response (no command: an interactive prompt)"
_ACTION_ID = re.compile(r"ActionId: ([0-9]+)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    # dest is not "command": aria.cli keeps the sub-command name there.
    parser.add_argument("request", nargs=argparse.REMAINDER, metavar="COMMAND",
                        help="the request's words, e.g. GET Actors")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=PORT, default=DEFAULT_PORT)
    parser.add_argument("--user", help="authenticate first (password from $ARIA_IFP_PASSWORD or a prompt)")
    parser.add_argument("--timeout", type=TIMEOUT, default=10.0, help="seconds to wait for a response")
    parser.add_argument("--wait", action="store_true",
                        help="after the response, wait for the actions it started to end")


def _print(response: Response) -> None:
    print(response, flush=True)
    print(flush=True)


def _authenticate(client: Client, user: str) -> bool:
    secret = os.environ.get("ARIA_IFP_PASSWORD")
    if secret is None:
        secret = getpass.getpass(f"IFP password for {user}: ")
    try:
        client.auth(user, secret)
    except IFPError as exc:
        print(f"aria ifp: AUTH failed: {exc.code} {exc.response.text}", file=sys.stderr)
        return False
    except ValueError as exc:
        print(f"aria ifp: {exc}", file=sys.stderr)
        return False
    return True


# The prompt's own "help" (no server has a HELP request): every request the
# server answers, in the forms docs/ifp.md describes.
PROMPT_HELP = """IFP/1.0 requests (IFP/1.0 at the end is added for you; docs/ifp.md has them all):
  GET Actors
  GET Actions <Actor>            GET ActionFile <Actor>
  GET Expressions <Actor>        GET ExpressionFile <Actor>
  GET Animations <Actor>
  GET Groups <Actor>             transparency, mode, default, active and queued actions
  ACTOR <Actor> ExecuteAction <Group> <Action> [Intensity v] [TimeStart s] [TimeIn s] [TimeDur s] [TimeOut s]
  ACTOR <Actor> ExecuteActionFromActionGroup <Group> [the same overrides]
  ACTOR <Actor> StopAction <ActionId>    ACTOR <Actor> StopAction <Group> <Action>
  ACTOR <Actor> StopActionGroup <Group>
  ACTOR <Actor> StopAll
  ACTOR <Actor> ExecuteAnimation <Animation> [TimeScale factor]
  ACTOR <Actor> SetTransparency <Group> <0..1>
  ACTOR <Actor> SetMode <Group> over|add
  ACTOR <Actor> SetOrder <Group> … (lowest priority first)
  AUTH <login> <secret>
  QUIT
help or ? shows this (answered here, not sent)."""


def _interactive(client: Client) -> int:
    print(f"IFP/1.0 at {client.host}:{client.port}. One request per line; help lists them; "
          "QUIT or end of input leaves.", file=sys.stderr)
    # A reader thread prints every message as it arrives, so "Action … ended."
    # shows up while the prompt waits; this thread only writes.
    answered = threading.Event()
    closed = threading.Event()
    last: list[Response] = []

    def reader() -> None:
        try:
            while True:
                message = client.next_message(timeout=None)
                print(message, flush=True)
                print(flush=True)
                if isinstance(message, Response):
                    last[:] = [message]
                    answered.set()
        except (ConnectionError, OSError, ValueError):
            closed.set()
            answered.set()

    threading.Thread(target=reader, name="ifp-console-reader", daemon=True).start()
    while not closed.is_set():
        try:
            line = input("ifp> ")
        except EOFError:
            return 0
        if not line.strip():
            continue
        if line.strip().lower() in ("help", "?"):
            print(PROMPT_HELP, flush=True)
            continue
        try:
            data = format_request(line)
        except ValueError as exc:
            print(f"aria ifp: {exc}", file=sys.stderr)
            continue
        answered.clear()
        try:
            client.send_raw(data)
        except OSError:
            break
        if not answered.wait(client.timeout):
            print("aria ifp: no response in time", file=sys.stderr)
        if line.split()[0].upper() == "QUIT" and last and last[0].ok:
            closed.wait(client.timeout)
            return 0
    print("aria ifp: the server closed the connection", file=sys.stderr)
    return 1


def run(args: argparse.Namespace) -> int:
    try:
        client = Client(args.host, args.port, timeout=args.timeout)
    except OSError as exc:
        print(f"aria ifp: cannot connect to {args.host}:{args.port}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    with client:
        try:
            if args.user and not _authenticate(client, args.user):
                return 1
            if not args.request:
                return _interactive(client)
            try:
                response = client.request(" ".join(args.request))
            except ValueError as exc:
                print(f"aria ifp: {exc}", file=sys.stderr)
                return 2
            _print(response)
            if args.wait and response.ok:
                ids = {int(m.group(1)) for line in response.body for m in [_ACTION_ID.search(line)] if m}
                if ids and not client.wait_ended(ids, timeout=3600):
                    print("aria ifp: gave up waiting for the actions to end", file=sys.stderr)
                    return 1
                for notice in client.notices:
                    print(notice, flush=True)
                    print(flush=True)
            return 0 if response.ok else 1
        except (ConnectionError, TimeoutError) as exc:
            print(f"aria ifp: {exc}", file=sys.stderr)
            return 1
