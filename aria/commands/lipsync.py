"""``aria lipsync SCORE_OR_MUSICXML``: a vocal part's mouth shapes for animators.

At the score's own tempo marks (or ``--tempo``), in the Preston Blair names
the actors use: ``tsv`` is Rhubarb's ``seconds<TAB>shape``, ``json`` is
Rhubarb's ``{"mouthCues": [{"start", "end", "value"}]}``, ``dat`` is a Moho
switch file (``MohoSwitch1`` then ``frame shape``, frame = 1 + int(fps·t))."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from aria.commands.arguments import FINITE, bounded, writable_file

NAME = "lipsync"
HELP = "export a vocal part's mouth shapes (Preston Blair) as tsv, json or Moho dat"
FORMATS = ("tsv", "json", "dat")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("score", nargs="+", metavar="SCORE_OR_MUSICXML",
                        help="a score name under scores/, its folder or performance.toml, or a MusicXML file "
                             "(a folder's files, scores/NAME/*, read as its performance.toml)")
    parser.add_argument("--part", default="auto",
                        help="vocal part: its name, MusicXML id or number (default auto: the first one sung)")
    parser.add_argument("--tempo", type=FINITE, metavar="BPM",
                        help="quarter-note tempo of the first mark (later marks keep their ratio)")
    parser.add_argument("--fps", type=FINITE, default=24.0, help="frames per second of a dat file (default 24)")
    parser.add_argument("--format", choices=FORMATS, help="output format (default: from -o's suffix, else tsv)")
    parser.add_argument("-o", "--output", type=writable_file, metavar="FILE", help="write here (default: standard output)")
    parser.add_argument("--language", help="lyrics language, e.g. it, fr, en, de (default: the performance's, "
                                           "else the MusicXML's xml:lang or metadata, its file name's it_/fr_… "
                                           "prefix or its lyrics' words, else it)")
    parser.add_argument("--verse", type=bounded(int, 1, 100), default=None, help="lyric verse (default 1)")
    parser.add_argument("--no-cache", action="store_true", help="read the MusicXML again even if cached")


def export(cues, fmt: str, fps: float = 24.0, metadata: dict | None = None) -> str:
    """The text of an export in ``fmt`` from :class:`~aria.intelligence.score.lipsync.MouthCue` s."""
    if fmt == "tsv":
        lines = [f"{c.start:.3f}\t{c.value}" for c in cues]
        if cues:
            lines.append(f"{cues[-1].end:.3f}\trest")
        return "\n".join(lines) + "\n"
    if fmt == "json":
        doc = {"metadata": metadata or {},
               "mouthCues": [{"start": round(c.start, 3), "end": round(c.end, 3), "value": c.value} for c in cues]}
        return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"
    if fmt == "dat":
        frames: list[tuple[int, str]] = []
        for c in cues:
            frame = 1 + int(fps * c.start + 1e-9)
            if frames and frames[-1][0] == frame:
                frames[-1] = (frame, c.value)       # two shapes in one frame: the later shows
            elif not frames or frames[-1][1] != c.value:
                frames.append((frame, c.value))
        return "MohoSwitch1\n" + "".join(f"{f} {v}\n" for f, v in frames)
    raise ValueError(f"unknown format {fmt!r}")


def pick_score(given: list[str]) -> str | None:
    """The one score among the words given: itself when one; of several files
    (a folder's ``*``), the one performance file, else the one MusicXML file;
    None when that does not say which."""
    from aria.intelligence.score.performance import MUSICXML_SUFFIXES, PERFORMANCE_FILE
    if len(given) == 1:
        return given[0]
    for chosen in ([g for g in given if Path(g).name == PERFORMANCE_FILE],
                   [g for g in given if Path(g).suffix.lower() in MUSICXML_SUFFIXES]):
        if len(chosen) == 1:
            return chosen[0]
        if chosen:
            return None
    return None


def run(args: argparse.Namespace) -> int:
    from aria.intelligence.score.cache import load_score
    from aria.intelligence.score.lipsync import TempoMap, cues, realize
    from aria.intelligence.score.language import musicxml_language
    from aria.intelligence.score.performance import MUSICXML_SUFFIXES, find_performance, load_performance

    fmt = args.format
    if fmt is None:
        suffix = Path(args.output).suffix.lower().lstrip(".") if args.output else ""
        fmt = suffix if suffix in FORMATS else "tsv"
    if args.fps <= 0:
        print("aria lipsync: --fps must be positive", file=sys.stderr)
        return 2
    if args.tempo is not None and not 10 <= args.tempo <= 400:
        print("aria lipsync: --tempo must be between 10 and 400 BPM", file=sys.stderr)
        return 2
    score = pick_score(args.score)
    if score is None:
        print(f"aria lipsync: one score at a time, not {len(args.score)}: {' '.join(args.score)} "
              "(give its name, its folder, its performance.toml or one MusicXML file)", file=sys.stderr)
        return 2
    if len(args.score) > 1:
        print(f"aria lipsync: reading {score} (of the {len(args.score)} files given)", file=sys.stderr)
    path = find_performance(score)
    part = args.part
    tempo = args.tempo
    use_cache = not args.no_cache
    if path.suffix.lower() in MUSICXML_SUFFIXES:
        music, verse = path, args.verse or 1
        found = None if args.language else musicxml_language(path)
        language = args.language or (found.code if found else None)
        if found is not None and found.source == "lyrics' words":
            print(f"aria lipsync: {path}: the file names no language; its lyrics' words read as {found.code!r} "
                  "(use --language to say otherwise)", file=sys.stderr)
        if language is None:
            print(f"aria lipsync: {path}: no language given or found; reading the lyrics as Italian "
                  "(use --language)", file=sys.stderr)
            language = "it"
    else:
        performance = load_performance(path, use_cache=use_cache)
        music, verse = performance.music, args.verse or performance.verse
        language = args.language or performance.language
        tempo = tempo or performance.tempo
        if part == "auto" and performance.singers():
            part = performance.singers()[0].part
    score, tracks = load_score(music, verse, language, use_cache)
    try:
        vocal = score.part(None if part == "auto" else part)
    except KeyError as exc:          # a part the file does not have: the argument is wrong
        print(f"aria lipsync: {music}: {exc.args[0]}", file=sys.stderr)
        return 2
    track = tracks[vocal.name]
    tempo_map = TempoMap.of(score, tempo)
    end = tempo_map.time_of(score.length)
    result = cues(realize(track, tempo_map.time_of), end)
    metadata = {"source": str(music), "part": vocal.name, "language": track.language,
                "phonemes": track.method, "duration": round(end, 3),
                "tempo": round(tempo_map.marks[0][1], 3)}
    text = export(result, fmt, args.fps, metadata)
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"{len(result)} mouth cues for {vocal.name} ({track.language}, {track.method}) → {args.output}",
              file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0
