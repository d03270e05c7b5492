"""``aria edit ACTOR``: the Expression Creation module (thesis 3.2.2, 5.2.2).

One slider per basic-library channel (and the actor's extra channels),
−5..+5 with typed values beyond; the face follows the sliders live, with the
camera on it; a menu of the actor's created expressions loads one into the
sliders; Save writes the sliders under a name into the actor's expressions
file (atomically, keeping its other entries and comments); Neutral; Undo and
Redo (also Ctrl+Z, Ctrl+Y)."""

from __future__ import annotations

import argparse
import sys

from aria.commands.arguments import FRAMES, SAMPLES, parse_size, writable_file

NAME = "edit"
HELP = "the Expression Creation module: sliders over ACTOR's basic library, save created expressions"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("actor", metavar="ACTOR", help="actor name (under actors/) or folder")
    parser.add_argument("--load", metavar="NAME", help="start with this created expression in the sliders")
    parser.add_argument("--size", type=parse_size, default=(1280, 720), help="window size, e.g. 1280x720")
    parser.add_argument("--samples", type=SAMPLES, default=4, help="multisampling (0 is fastest on a CPU renderer)")
    parser.add_argument("--frames", type=FRAMES, help="close after this many frames")
    parser.add_argument("--png", type=writable_file, metavar="FILE", help="no window: render the editor offscreen once to FILE")


def run(args: argparse.Namespace) -> int:
    from aria.actor import load_actor
    from aria.console.editor import EditorOverlay, ExpressionEditor, PreviewShow, editor_layout

    actor = load_actor(args.actor)        # FileError → path:line: message (aria.cli)
    editor = ExpressionEditor(actor)
    if args.load:
        if args.load not in editor.table:
            print(f"aria edit: {actor.expressions_path}: no expression {args.load!r}", file=sys.stderr)
            return 2
        editor.load(args.load)
    show = PreviewShow(actor, editor)
    layout, camera = editor_layout(actor.name)
    if args.png:
        from aria.stage.offscreen import OffscreenStage, save_png
        with OffscreenStage([actor], size=args.size, layout=layout, samples=args.samples) as stage:
            overlay = EditorOverlay(stage.ctx, editor)
            frame = show.step(0.0)
            stage.render(frame, camera, overlay=overlay)      # the first ImGui frame lays windows out
            save_png(args.png, stage.render(frame, camera, overlay=overlay))
            overlay.release()
        print(f"wrote {args.png}")
        return 0
    from aria.console.attach import attach_console
    from aria.stage.window import StageWindow, WindowError
    try:
        window = StageWindow(show, size=args.size, samples=args.samples, layout=layout, camera=camera,
                             hud=False, title=f"Aria — expressions of {actor.name}")
    except WindowError as exc:
        print(f"aria edit: {exc}", file=sys.stderr)
        return 1
    with window:
        attach_console(window, EditorOverlay(window.ctx, editor))
        window.run(frames=args.frames)
    return 0
