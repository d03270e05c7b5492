"""``aria render [SCORE] -o out.mp4``: the performance offscreen (EGL),
conducted by a recorded log, to an MP4 with the accompaniment as AAC."""

from __future__ import annotations

import argparse
import sys

from aria.commands.arguments import (BAR, FPS, SAMPLES, SECONDS, SEED, add_score_argument, add_vmc_arguments,
                                     bounded, parse_size, writable_file)
from aria.performing.production import DEFAULT_LOG

NAME = "render"
HELP = "render a performance offscreen to an MP4 video with sound, conducted by a recorded log"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_score_argument(parser)
    parser.add_argument("-o", "--output", required=True, type=writable_file, metavar="FILE.mp4", help="the video to write")
    parser.add_argument("--baton", default=f"log:{DEFAULT_LOG}", metavar="SOURCE",
                        help="the recorded conductor: log:FILE or csv:FILE (default: the bundled "
                             "devices/logs/baton-default.jsonl, simulated)")
    parser.add_argument("--size", type=parse_size, default=(1280, 720), metavar="WxH",
                        help="frame size (default 1280x720)")
    parser.add_argument("--fps", type=FPS, default=30.0, help="frames per second (default 30)")
    parser.add_argument("--seconds", type=SECONDS, metavar="S",
                        help="render only the first S seconds (default: the whole performance)")
    parser.add_argument("--seed", type=SEED, default=0, help="seed for everything random (default 0)")
    parser.add_argument("--from", dest="start_bar", type=BAR, metavar="BAR",
                        help="start the performance at this bar (the conductor's first beat is its downbeat)")
    parser.add_argument("--cast", dest="recast", type=cast_role, action="append", default=[], metavar="ROLE=ACTOR",
                        help="put ACTOR (a name under actors/ or a folder, e.g. an imported VRM) in the role the "
                             "performance casts ROLE in (its [[cast]] actor, e.g. giggio=tenor_vrm); repeatable")
    parser.add_argument("--camera", metavar="NAME",
                        help="one camera throughout (stage, wide, close, face:<actor>) instead of the cues'")
    parser.add_argument("--samples", type=SAMPLES, default=0,
                        help="multisampling (default 0: a CPU renderer's budget; 4 is smooth)")
    parser.add_argument("--melody", action="store_true", help="play the singers' lines on the synthesizer too")
    parser.add_argument("--soundfont", metavar="SF2", help="soundfont for FluidSynth (default $ARIA_SOUNDFONT)")
    parser.add_argument("--no-audio", action="store_true", help="video only")
    parser.add_argument("--no-voices", action="store_true", help="the accompaniment without the singing voices")
    parser.add_argument("--stems", metavar="DIR",
                        help="also write each singer's voice, the accompaniment and the mix as WAVs in DIR "
                             "(from the video's first frame)")
    parser.add_argument("--preset", default="superfast",
                        help="libx264 preset (ultrafast … veryslow; default superfast)")
    add_vmc_arguments(parser)
    parser.add_argument("--crf", type=bounded(int, 0, 51), default=23, help="libx264 quality, lower is better (default 23)")


def cast_role(text: str) -> tuple[str, str]:
    """``ROLE=ACTOR`` (``giggio=tenor_vrm``, ``valquiria=actors/my_vrm``)."""
    role, equals, actor = text.partition("=")
    if not equals or not role.strip() or not actor.strip():
        raise argparse.ArgumentTypeError(f"--cast takes ROLE=ACTOR (like giggio=tenor_vrm), not {text!r}")
    return role.strip(), actor.strip()


def _baton_note(spec: str) -> str:
    """What ``aria perform`` says at start-up about how this recording is
    replayed (a log whose header names no beat: one ictus a quarter note),
    or ""; a source that cannot be opened raises SourceError, as render would."""
    from aria.performing.baton import open_baton
    if not spec.startswith("log:"):
        return ""           # only an Aria log's header can lack its beat (a live source: render refuses it)
    return open_baton(spec).note


def run(args: argparse.Namespace) -> int:
    from aria.intelligence.devices.sources import SourceError
    from aria.performing.encode import EncodeError
    from aria.performing.render import RenderOptions, render

    if not 1 <= args.fps <= 240:
        print(f"aria render: --fps must be between 1 and 240, got {args.fps:g}", file=sys.stderr)
        return 2
    if args.seconds is not None and args.seconds <= 0:
        print("aria render: --seconds must be positive", file=sys.stderr)
        return 2
    if not args.output.lower().endswith((".mp4", ".m4v", ".mov", ".mkv")):
        print(f"aria render: {args.output}: the output must be an .mp4 (or .mov/.mkv) file", file=sys.stderr)
        return 2
    options = RenderOptions(size=args.size, fps=args.fps, seconds=args.seconds, seed=args.seed, baton=args.baton,
                            start_bar=args.start_bar, camera=args.camera, samples=args.samples,
                            melody=args.melody, soundfont=args.soundfont, audio=not args.no_audio,
                            preset=args.preset, crf=args.crf, voices=not args.no_voices, stems=args.stems,
                            vmc_out=args.vmc_out, vmc_profile=args.vmc_profile, recast=tuple(args.recast))
    try:
        note = _baton_note(args.baton)
        if note:
            print(f"aria render: conductor: {args.baton} ({note})", file=sys.stderr, flush=True)
        result = render(args.score, args.output, options)
    except SourceError as exc:
        print(f"aria render: {exc}", file=sys.stderr)
        return 2
    except KeyError as exc:
        print(f"aria render: {exc.args[0]}", file=sys.stderr)
        return 2
    except EncodeError as exc:
        print(f"aria render: {exc}", file=sys.stderr)
        return 1
    except RuntimeError as exc:        # no EGL context
        print(f"aria render: {exc}", file=sys.stderr)
        return 1
    sung = result.voices
    voices = (f", voices {', '.join(sung.singers) or 'none'}, {sung.lufs:.1f} LUFS, peak {sung.peak_dbfs:.1f} dBFS"
              if sung is not None else "")
    print(f"aria render: {result.path}: {result.frames} frames, {result.seconds:.2f} s at {args.fps:g} fps, "
          f"{args.size[0]}x{args.size[1]}, audio {result.synth} ({result.notes} notes){voices}; "
          f"{result.wall:.1f} s wall ({result.speed:.2f} video-s per wall-s)", file=sys.stderr)
    return 0
