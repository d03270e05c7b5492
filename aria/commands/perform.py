"""``aria perform [SCORE]``: the main job — the performance live in a window,
following the conductor."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from aria.commands.arguments import (BAR, FRAMES, PORT, SECONDS, SEED, TIMEOUT, add_score_argument,
                                     add_vmc_arguments, parse_size, writable_path)

if TYPE_CHECKING:
    from aria.performing.live import LiveOptions, LiveShow

NAME = "perform"
HELP = "perform a score live in a window, following a conductor (baton, MIDI, OSC, mouse, taps or a log)"

NO_DISPLAY = ("aria perform: no display here ({why}); to see the performance without one, render it: "
              "aria render -o performance.mp4")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_score_argument(parser)
    parser.add_argument("--baton", metavar="SOURCE",
                        help="the conductor: serial:URL, hid:VID:PID, midi:PORT, osc:PORT, camera:N, log:FILE, "
                             "csv:FILE, video:FILE, mouse, tap, or score (no conductor: the score's tempo). Default: the first device "
                             "a profile in devices/ finds, else the mouse (drag) and the space bar (tap)")
    parser.add_argument("--profile", metavar="FILE", help="device profile for --baton (devices/*.toml)")
    parser.add_argument("--record", type=writable_path, metavar="FILE", help="record every device event to a JSON-lines log")
    parser.add_argument("--ifp", action="store_true", help="also serve IFP/1.0 (other programs drive the actors)")
    parser.add_argument("--port", type=PORT, default=2571, help="IFP port (default 2571; 0 picks a free one)")
    parser.add_argument("--bind", default="127.0.0.1", metavar="HOST", help="IFP address (default 127.0.0.1)")
    parser.add_argument("--users", type=Path, metavar="FILE", help="IFP users file (aria passwd): authentication on")
    add_vmc_arguments(parser)
    parser.add_argument("--midi-out", metavar="PORT", help="send the accompaniment to this MIDI output port")
    parser.add_argument("--no-audio", action="store_true", help="no live FluidSynth sound")
    parser.add_argument("--soundfont", metavar="SF2", help="soundfont for FluidSynth (default $ARIA_SOUNDFONT)")
    parser.add_argument("--size", type=parse_size, default=(1280, 720), metavar="WxH",
                        help="window size (default 1280x720)")
    parser.add_argument("--fullscreen", action="store_true", help="fill the primary monitor")
    parser.add_argument("--frames", type=FRAMES, metavar="N", help="close after N frames")
    parser.add_argument("--seconds", type=SECONDS, metavar="S", help="close after S seconds of show (counted from the first frame, not the start-up)")
    parser.add_argument("--seed", type=SEED, default=None, help="seed for everything random")
    parser.add_argument("--from", dest="start_bar", type=BAR, metavar="BAR", help="start at this bar")
    parser.add_argument("--camera", metavar="NAME",
                        help="one camera throughout (stage, wide, close, face:<actor>) instead of the cues'")
    parser.add_argument("--no-console", action="store_true", help="no operator console (` shows it otherwise)")
    parser.add_argument("--no-hud", action="store_true", help="start with the HUD hidden (H shows it)")
    parser.add_argument("--no-vsync", action="store_true", help="draw as fast as possible")
    parser.add_argument("--kiosk", action="store_true",
                        help="an unattended installation: fullscreen, the console only after typing the unlock "
                             "word, an attract loop when nobody conducts, back to the start after each performance")
    parser.add_argument("--idle", type=TIMEOUT, default=None, metavar="S",
                        help="kiosk: seconds without conducting before the attract loop (default: the kiosk "
                             "profile's, else 30)")
    parser.add_argument("--kiosk-profile", type=Path, metavar="FILE",
                        help="kiosk: the installation's profile (captions, language, state folder; "
                             "docs/perform.md)")
    parser.add_argument("--attract", type=Path, metavar="LOG",
                        help="kiosk: the log the attract loop replays (default devices/logs/baton-default.jsonl)")
    parser.add_argument("--unlock", default="aria", metavar="WORD",
                        help="kiosk: typing this word shows or hides the console (default: aria)")
    parser.add_argument("--windowed", action="store_true", help="kiosk: in a window, not fullscreen")


def _options(args: argparse.Namespace) -> "tuple[LiveOptions | None, int]":
    """The live show's options from the arguments, or an exit status (after saying why)."""
    from aria.performing.live import LiveOptions
    if args.frames is not None and args.frames < 1 or args.seconds is not None and args.seconds <= 0:
        print("aria perform: --frames and --seconds must be positive", file=sys.stderr)
        return None, 2
    kiosk_profile = None
    if args.kiosk_profile is not None:
        from aria.errors import FileError
        from aria.performing.kiosk_profile import load_kiosk_profile
        try:
            kiosk_profile = load_kiosk_profile(args.kiosk_profile)
        except FileError as exc:
            print(exc, file=sys.stderr)
            return None, 1
    if args.idle is None:
        args.idle = kiosk_profile.idle if kiosk_profile is not None and kiosk_profile.idle else 30.0
    if args.idle <= 0:
        print("aria perform: --idle must be positive", file=sys.stderr)
        return None, 2
    if args.attract is not None and not args.attract.is_file():
        print(f"{args.attract}:0: no such log file", file=sys.stderr)
        return None, 1
    if args.ifp:
        from aria.ifp.server import check_bind
        try:
            check_bind(args.bind, args.users, "--users FILE")
        except ValueError as exc:
            print(f"aria perform: {exc}", file=sys.stderr)
            return None, 2
        # the IFP thread shares the interpreter with the frame loop: a switch interval
        # shorter than the default 5 ms lets it answer between numpy calls
        sys.setswitchinterval(0.0005)
    return LiveOptions.from_args(args, kiosk_profile=kiosk_profile), 0


def _open(args: argparse.Namespace, options: "LiveOptions") -> "tuple[LiveShow | None, int]":
    """The live show with its window and parts started, or an exit status."""
    from aria.intelligence.devices.profile import load_profile
    from aria.intelligence.devices.sources import SourceError
    from aria.performing.baton import open_baton
    from aria.performing.live import LiveShow
    from aria.show import RealTimeClock

    profile = load_profile(args.profile) if args.profile else None      # FileError → path:line: message
    live = None
    try:
        clock = RealTimeClock()
        baton = open_baton(args.baton, profile, clock=clock.now)
        live = LiveShow(args.score, baton, options, clock=clock)
        cameras = [c.name for c in live.production.layout().cameras]
        if args.camera is not None and args.camera not in cameras:
            print(f"aria perform: no camera {args.camera!r} (cameras: {', '.join(cameras)})", file=sys.stderr)
            return None, 2
        try:
            from aria.stage.window import WindowError
            live.open_window()
        except WindowError as exc:
            print(NO_DISPLAY.format(why=str(exc)), file=sys.stderr)
            return None, 1
        p = live.production
        live.say(f"{p.performance.title}: {' '.join(a.name for a in p.actors)}; conductor: {baton.spec}"
                 + (f" ({baton.note})" if baton.note else "")
                 + ("; kiosk" if args.kiosk else "; Esc or Q quits, ` the console, C cameras, space taps"))
        live.start_parts()
    except SourceError as exc:
        print(f"aria perform: {exc}", file=sys.stderr)
        return None, 2
    except (RuntimeError, OSError) as exc:
        print(f"aria perform: {exc}", file=sys.stderr)
        if live is not None:
            live.close()
        return None, 1
    return live, 0


def run(args: argparse.Namespace) -> int:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        print(NO_DISPLAY.format(why="DISPLAY is not set"), file=sys.stderr)
        return 1
    options, status = _options(args)
    if options is None:
        return status
    live, status = _open(args, options)
    if live is None:
        return status
    previous = signal.signal(signal.SIGTERM, lambda *_: live.stop_event.set())
    try:
        drawn = live.run()
    except KeyboardInterrupt:
        drawn = live.window.frames if live.window is not None else 0
    finally:
        signal.signal(signal.SIGTERM, previous)
    extra = ""
    if args.record is not None and live.hub.writer is not None:
        extra = f"; recorded {live.hub.writer.count} events to {args.record}"
    p = live.production
    now = live.clock.now()
    beat = p.clock.beat_at(now)
    live.say(f"stopped after {drawn} frames at beat {beat:.1f} (bar {p.score.bar_at(beat).number}), "
             f"{len(p.conductor.beats)} beats conducted{extra}")
    return 0
