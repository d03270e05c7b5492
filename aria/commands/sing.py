"""``aria sing SCORE -o voice.wav``: one vocal part sung alone, on the
score's tempo, in the voice of the actor cast to it."""

from __future__ import annotations

import argparse
import sys

from aria.commands.arguments import SEED, add_score_argument, bounded, writable_file
from aria.limits import TEMPO_RANGE

NAME = "sing"
HELP = "sing one vocal part of a score to a WAV file (the synthesized voice alone)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_score_argument(parser)
    parser.add_argument("-o", "--output", required=True, type=writable_file, metavar="FILE.wav", help="the WAV file to write")
    parser.add_argument("--part", metavar="P",
                        help="the vocal part: its name, MusicXML id or number (default: the first singer's)")
    parser.add_argument("--tempo", type=bounded(float, *TEMPO_RANGE), metavar="BPM",
                        help="quarter-note BPM of the first tempo mark (the others follow)")
    parser.add_argument("--voice", metavar="TYPE",
                        help="a voice preset (tenor, soprano, baritone, mezzo, alto, bass) instead of the actor's")
    parser.add_argument("--seed", type=SEED, default=0, help="seed for the breath and consonant noise (default 0)")


def run(args: argparse.Namespace) -> int:
    from aria.voice.mix import mix
    from aria.music.synth import write_wav
    from aria.voice.sing import sing
    from aria.voice.types import PRESETS

    if args.tempo is not None and not 10 <= args.tempo <= 400:
        print(f"aria sing: --tempo must be between 10 and 400 BPM, got {args.tempo:g}", file=sys.stderr)
        return 2
    if args.voice is not None and args.voice.lower() not in PRESETS:
        print(f"aria sing: no voice {args.voice!r} (voices: {', '.join(PRESETS)})", file=sys.stderr)
        return 2
    if not args.output.lower().endswith(".wav"):
        print(f"aria sing: {args.output}: the output must be a .wav file", file=sys.stderr)
        return 2
    try:
        sung = sing(args.score, args.part, args.tempo, args.seed, args.voice)
    except KeyError as exc:
        print(f"aria sing: {exc.args[0]}", file=sys.stderr)
        return 2
    for warning in sung.warnings:
        print(f"aria sing: warning: {warning}", file=sys.stderr)
    (actor, samples), = sung.stems.items()
    result = mix(None, {actor: samples}, sung.rate)
    try:
        write_wav(args.output, result.samples, sung.rate)
    except OSError as exc:
        print(f"aria sing: {args.output}: cannot write: {exc.strerror or exc}", file=sys.stderr)
        return 1
    line = sung.lines[actor]
    print(f"aria sing: {args.output}: {actor} ({line.spec.voice.name}) sings {line.spec.part.name!r}, "
          f"{len(samples) / sung.rate:.1f} s, {result.lufs:.1f} LUFS, peak {result.peak_dbfs:.1f} dBFS",
          file=sys.stderr)
    return 0
