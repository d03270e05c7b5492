"""``aria serve [ACTOR|PERFORMANCE…] [--headless] [--port N] [--bind HOST] [--users FILE]``:
run actors with the IFP/1.0 server.

The frame loop runs in the main thread (``run_headless`` at ``--fps``) and
the server on its own asyncio loop in a thread, so IFP commands are queued and
applied at the next frame. Without actors named, the shipped Giggio and
Valquiria are on stage; a performance puts its cast on stage (the score
itself is not played: IFP clients drive the actors)."""

from __future__ import annotations

import argparse
import gc
import signal
import sys
import threading
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from aria.actor import ActorDefinition, find_actor_folder, load_actor
from aria.commands.arguments import FINITE, INTEGER, SECONDS, SEED, add_vmc_arguments, same_file
from aria.errors import FileError
from aria.ifp.auth import Users
from aria.ifp.protocol import DEFAULT_PORT
from aria.ifp.record import SessionRecorder, read_session, replay_session
from aria.ifp.server import IFPServer, Limits, ServerThread, check_bind
from aria.show import Show, run_headless

NAME = "serve"
HELP = "run actors with the IFP/1.0 server (other programs drive them over TCP)"
DEFAULT_ACTORS = ("giggio", "valquiria")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("actors", nargs="*", metavar="ACTOR_OR_PERFORMANCE",
                        help="actors (names or folders), or performances whose cast to put on stage "
                             "(default: giggio valquiria)")
    parser.add_argument("--actor", action="append", default=[], metavar="ACTOR",
                        help="add an actor (repeatable)")
    parser.add_argument("--headless", action="store_true",
                        help="no window: step the show in real time at --fps (kiosk controllers, tests)")
    parser.add_argument("--port", type=INTEGER, default=DEFAULT_PORT,
                        help=f"TCP port (default {DEFAULT_PORT}; 0 picks a free one)")
    parser.add_argument("--bind", default="127.0.0.1", metavar="HOST",
                        help="address to listen on (default 127.0.0.1; beyond loopback --users is required)")
    parser.add_argument("--users", type=Path, metavar="FILE",
                        help="users file (aria passwd): turns authentication on")
    parser.add_argument("--fps", type=FINITE, default=60.0,
                        help="frames per second headless (default 60; a window follows its display)")
    parser.add_argument("--seed", type=SEED, default=None, help="seed for everything random")
    parser.add_argument("--seconds", type=SECONDS, default=None, help="stop after this many seconds")
    parser.add_argument("--record", type=Path, metavar="FILE",
                        help="write every command that changes the show, time-stamped, to FILE (JSON lines)")
    parser.add_argument("--replay", type=Path, metavar="FILE",
                        help="replay a recorded session at its times (same actors and --seed: same show)")
    add_vmc_arguments(parser)
    parser.add_argument("--max-clients", type=INTEGER, default=Limits.max_clients, help="connections at once")
    parser.add_argument("--idle-timeout", type=FINITE, default=Limits.idle_timeout,
                        help="close a connection after this many seconds without a request")


def _is_actor(name: str) -> bool:
    try:
        find_actor_folder(name)
    except FileError:
        return False
    return True


def _load(name: str) -> list[ActorDefinition] | None:
    """An actor (by name or folder), or the cast of a performance (a score
    under scores/ or its folder); None when it is neither. Mistakes inside a
    file raise FileError (``path:line: message``)."""
    if _is_actor(name):
        return [load_actor(name)]
    from aria.intelligence.score.performance import find_performance, load_performance
    try:
        path = find_performance(name)
    except FileError:
        return None
    if path.suffix != ".toml":
        return None               # a bare MusicXML file has no cast
    performance = load_performance(path)            # validated against its score and actors
    return [load_actor(member.actor) for member in performance.cast]   # resolved as the performance does


def _open_window(show: Show) -> tuple[Any, str]:
    """The stage's window on ``show``, or None and why not (no display, no
    OpenGL, the stage not installed): then the show runs headless."""
    try:
        from aria.stage.window import StageWindow, WindowError
    except Exception as exc:      # glfw/moderngl missing or broken
        return None, f"the stage cannot load ({exc})"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")     # glfw warns before it fails; the reason is printed below
            window = StageWindow(show, title="Aria — IFP " + " ".join(a.name for a in show.actors))
    except WindowError as exc:
        return None, str(exc)
    # The operator console, a key (`) away: it drives the show through the same queued commands.
    from aria.console.attach import attach_console
    from aria.console.panels import ConsoleOverlay
    attach_console(window, ConsoleOverlay(window.ctx, show, visible=False))
    return window, ""


def _run_window(window: Any, seconds: float | None, should_stop: Callable[[], bool]) -> None:
    with window:      # should_stop: SIGTERM ends the show too
        window.run(seconds=seconds, should_stop=should_stop)


def _usage_error(args: argparse.Namespace) -> str | None:
    """What is wrong with the numbers and the bind address, if anything."""
    if not 1 <= args.fps <= 1000:
        return f"--fps must be between 1 and 1000, got {args.fps:g}"
    if not 0 <= args.port <= 65535:
        return f"--port must be between 0 and 65535, got {args.port}"
    if args.max_clients < 1 or args.idle_timeout <= 0:
        return "--max-clients and --idle-timeout must be positive"
    try:
        check_bind(args.bind, args.users, "--users FILE")
    except ValueError as exc:
        return str(exc)
    if args.record is not None and args.replay is not None and same_file(args.record, args.replay):
        return f"--record {args.record} is the --replay log: recording would overwrite it"
    return None


def _cast(args: argparse.Namespace) -> tuple[list[ActorDefinition], int]:
    """The actors named (actor folders, or a performance's cast), or an exit status."""
    names = list(args.actors) + list(args.actor) or list(DEFAULT_ACTORS)
    actors: list[ActorDefinition] = []
    by_hand: set[str] = set()
    for name in names:
        loaded = _load(name)
        if loaded is None:
            print(f"aria serve: {name}: neither an actor nor a performance (a name under actors/ or "
                  "scores/, or a folder with actor.toml or performance.toml)", file=sys.stderr)
            return [], 1        # no such file, as for every command
        single = _is_actor(name)
        for actor in loaded:
            if single and actor.name in by_hand:
                print(f"aria serve: actor {actor.name!r} named twice", file=sys.stderr)
                return [], 2
            if single:
                by_hand.add(actor.name)
            if all(a.name != actor.name for a in actors):   # a cast overlapping other actors just joins
                actors.append(actor)
    return actors, 0


def _replay(args: argparse.Namespace, show: Show, actors: list[ActorDefinition]) -> list[str]:
    """Queue the --replay session into ``show``; the lines to print about it."""
    notes: list[str] = []
    session = read_session(args.replay)          # FileError → path:line: message
    recorded = session.header.get("actors"), session.header.get("seed")
    if recorded != ([a.name for a in actors], args.seed):
        notes.append(f"aria serve: warning: {args.replay} was recorded with actors {recorded[0]} and seed "
                     f"{recorded[1]}; replaying with {[a.name for a in actors]} and {args.seed}")
    result = replay_session(show, session.commands)
    notes.append(f"aria serve: replaying {result.applied} commands from {args.replay}"
                 + (f" ({len(result.failed)} refused)" if result.failed else ""))
    if session.cut_line:
        notes.append(f"{args.replay}:{session.cut_line}: last line cut short (the recording was "
                     "interrupted); replaying the complete lines before it")
    notes += [f"{args.replay}:{command.line}: {code}: {why}" for command, code, why in result.failed[:5]]
    return notes


def _frames(args: argparse.Namespace, show: Show) -> None:
    """Step the show (in a window when there is one) until the time is up or SIGTERM."""
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        window = None
        if not args.headless:
            window, reason = _open_window(show)
            if window is None:
                print(f"aria serve: no window: {reason}; running headless", file=sys.stderr, flush=True)
        if window is not None:
            _run_window(window, args.seconds, stop.is_set)
        else:
            run_headless(show, args.fps, args.seconds, should_stop=stop.is_set)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(args: argparse.Namespace) -> int:
    problem = _usage_error(args)
    if problem is not None:
        print(f"aria serve: {problem}", file=sys.stderr)
        return 2
    actors, status = _cast(args)
    if status:
        return status
    show = Show(actors, seed=args.seed)
    vmc = []
    if args.vmc_out is not None:
        from aria.broadcast.vmc import stream_show
        vmc = stream_show(show, args.vmc_out, args.vmc_profile)
    # printed after the "listening" line, which scripts read first
    notes = _replay(args, show, actors) if args.replay is not None else []
    recorder = None
    if args.record is not None:
        try:
            recorder = SessionRecorder(args.record, {"actors": [a.name for a in actors], "seed": args.seed})
        except OSError as exc:
            print(f"aria serve: cannot write {args.record}: {exc.strerror or exc}", file=sys.stderr)
            return 1
    # The frame loop holds the GIL for a few milliseconds per frame; a shorter
    # switch interval lets the IFP thread answer in between (p99 latency).
    sys.setswitchinterval(0.001)
    users = Users(args.users) if args.users is not None else None
    limits = Limits(max_clients=args.max_clients, idle_timeout=args.idle_timeout)
    server = ServerThread(IFPServer(show, host=args.bind, port=args.port, users=users, limits=limits,
                                    recorder=recorder))
    try:
        server.start()
    except OSError as exc:
        print(f"aria serve: cannot listen on {args.bind}:{args.port}: {exc.strerror or exc}", file=sys.stderr)
        if recorder is not None:
            recorder.close()
        return 1
    # Everything loaded so far lives as long as the show: freeze it out of the
    # cyclic collector, whose full passes over it stalled every thread ~6 ms.
    gc.collect()
    gc.freeze()
    auth = f"auth on ({len(users.names())} users)" if users else "auth off (loopback)"
    print(f"aria serve: IFP/1.0 on {args.bind}:{server.port}, {auth}; actors "
          f"{' '.join(a.name for a in actors)}; {args.fps:g} fps", file=sys.stderr, flush=True)
    for note in notes:
        print(note, file=sys.stderr, flush=True)
    try:
        _frames(args, show)
    finally:
        server.stop()
        for sender in vmc:
            sender.close()
        if recorder is not None:
            recorder.close()
            print(f"aria serve: recorded {recorder.count} commands to {args.record}", file=sys.stderr)
    print("aria serve: stopped", file=sys.stderr)
    return 0
