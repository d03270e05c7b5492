"""``aria show ACTOR…``: the stage with those actors idling (breathing,
blinking, their default clip), for artists checking an actor."""

from __future__ import annotations

import argparse

from aria.commands.arguments import FRAMES, SAMPLES, SECONDS, SEED, parse_size, writable_file

NAME = "show"
HELP = "open the stage with ACTORs idling (keys: C camera, H HUD, F fullscreen, R reload, Esc quit)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("actors", nargs="+", metavar="ACTOR", help="actor names (under actors/) or folders")
    parser.add_argument("--size", type=parse_size, default=(1280, 720), help="window size, e.g. 1280x720")
    parser.add_argument("--fullscreen", action="store_true", help="fill the primary monitor (kiosks)")
    parser.add_argument("--camera", default="stage", help="first camera: stage, wide, close or face:<actor>")
    parser.add_argument("--samples", type=SAMPLES, default=None,
                        help="multisampling (default: 4 on a GPU, 0 on a CPU renderer such as llvmpipe)")
    parser.add_argument("--no-vsync", action="store_true", help="draw as fast as possible")
    parser.add_argument("--no-hud", action="store_true", help="start with the HUD hidden (H shows it)")
    parser.add_argument("--clip", help="play this body clip once the stage is up")
    parser.add_argument("--frames", type=FRAMES, help="close after this many frames")
    parser.add_argument("--seconds", type=SECONDS, help="close after this many seconds")
    parser.add_argument("--png", type=writable_file, metavar="FILE",
                        help="no window: render one frame offscreen (at --seconds, default 1) to FILE")
    parser.add_argument("--seed", type=SEED, help="seed for the actors' noise (reproducible idling)")


def run(args: argparse.Namespace) -> int:
    import sys

    from aria.actor import load_actor
    from aria.show import Show

    actors = [load_actor(a) for a in args.actors]
    names = [a.name for a in actors]
    if len(set(names)) != len(names):
        print("aria show: the same actor twice", file=sys.stderr)
        return 2
    show = Show(actors, seed=args.seed)
    if args.clip:
        for actor in actors:
            if args.clip not in show.body.animation_names(actor.name):
                print(f"aria show: {actor.folder}: no clip {args.clip!r} (has: "
                      f"{', '.join(show.body.animation_names(actor.name)) or 'none'})", file=sys.stderr)
                return 2
            show.body.play(actor.name, args.clip)
    if args.png:
        return _png(show, actors, args)
    from aria.stage.window import StageWindow, WindowError
    try:
        window = StageWindow(show, size=args.size, fullscreen=args.fullscreen, vsync=not args.no_vsync,
                             samples=args.samples, camera=args.camera, hud=not args.no_hud,
                             title="Aria — " + ", ".join(names))
    except KeyError:
        print(f"aria show: no camera {args.camera!r}", file=sys.stderr)
        return 2
    except WindowError as exc:
        print(f"aria show: {exc}", file=sys.stderr)
        return 1
    with window:
        frames = window.run(frames=args.frames, seconds=args.seconds)
    print(f"{frames} frames")
    return 0


def _png(show, actors, args) -> int:
    import sys

    from aria.stage.hud import Hud
    from aria.stage.offscreen import OffscreenStage, save_png

    seconds = args.seconds if args.seconds is not None else 1.0
    samples = 4 if args.samples is None else args.samples     # a still picture: smooth edges
    with OffscreenStage(actors, size=args.size, samples=samples) as stage:
        if args.camera not in [c.name for c in stage.layout.cameras]:
            print(f"aria show: no camera {args.camera!r}", file=sys.stderr)
            return 2
        hud = None
        if not args.no_hud:
            hud = Hud(stage.ctx)
            hud.set_text([f"t {seconds:.2f} s", f"camera {args.camera}"])
        frame = show.step(0.0)
        fps = 30.0
        for i in range(1, int(round(seconds * fps)) + 1):    # step through, so actions and clips evolve
            frame = show.step(i / fps)
        save_png(args.png, stage.render(frame, args.camera, overlay=hud))
    print(f"wrote {args.png}")
    return 0
