"""``aria beats``: beat and tempo following over a source, printed."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

from aria.commands.arguments import FINITE, SECONDS, bounded, same_file, writable_file
from aria.intelligence.conductor.follower import ANTICIPATION_RANGE, FollowerSettings
from aria.intelligence.conductor.meter import (NOTE_VALUES, QUARTERS, BeatGrid, BeatRule, meter_changes_grid, meter_grid,
                                               note_value_of, parse_meter)
from aria.intelligence.conductor.pattern import MOST_BEATS
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.devices.base import DeviceRunner
from aria.intelligence.devices.log import LogWriter, replay
from aria.intelligence.devices.profile import load_profile
from aria.intelligence.devices.sources import FileSource, SourceError, open_source

NAME = "beats"
HELP = "follow the conductor's beats and tempo from a baton, MIDI clock, OSC or a log, and print them"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--baton", required=True, metavar="SOURCE",
                        help="csv:FILE, log:FILE, video:FILE, serial:URL, midi:PORT, osc:PORT or camera:N "
                             "(a webcam; devices/camera-*.toml pick the tracker)")
    parser.add_argument("--profile", metavar="FILE", help="device profile (devices/*.toml)")
    parser.add_argument("--anticipation", type=bounded(float, *ANTICIPATION_RANGE), metavar="S",
                        help="seconds the conductor leads the sound (overrides the profile and a log's header)")
    parser.add_argument("--meter", type=_meter, metavar="N/D",
                        help="the score's meter (2/4, 3/4, 4/4, 6/8 …), conducted as the shows conduct it (6/8 in 2 "
                             "dotted quarters, slow in 6; N alone: N quarters): each ictus is that beat on the clock, "
                             "each place in the bar is judged by its own strokes (default: the --accompany MIDI "
                             "file's, else the profile's)")
    parser.add_argument("--tempo", type=bounded(float, 1.0, 1000.0), metavar="BPM",
                        help="the score's tempo mark, quarter notes a minute as a MIDI file's (in the beats of "
                             "--meter: a prior against half and double tempo; the printed tempos are those beats a "
                             "minute; default: the --accompany MIDI file's, else the profile's)")
    beat = parser.add_mutually_exclusive_group()
    beat.add_argument("--beat", choices=tuple(NOTE_VALUES), metavar="NOTE",
                      help="every beat this note value instead of the meter's rule, as a performance file's "
                           f"[conductor] beat ({', '.join(NOTE_VALUES)}; needs a meter)")
    beat.add_argument("--beats-per-bar", type=bounded(int, 1, MOST_BEATS), metavar="N",
                      help="every bar in N equal beats, as a performance file's [conductor] beats_per_bar "
                           "(needs a meter)")
    parser.add_argument("--json", action="store_true", help='print {"beats": [...], "tempo": [...], "dynamics": [...]}')
    parser.add_argument("--seconds", type=SECONDS, metavar="S", help="live sources: stop after S seconds")
    parser.add_argument("--speed", type=FINITE, metavar="X",
                        help="file sources: replay at X times live speed (default: as fast as possible, "
                             "on the log's own clock; the beats are the same either way)")
    parser.add_argument("--record", type=writable_file, metavar="FILE", help="also write every device event to a JSON-lines log")
    parser.add_argument("--accompany", metavar="MIDI", help="a MIDI file to play on the conducted clock …")
    parser.add_argument("--wav", metavar="FILE", help="… rendered offline to this WAV (FluidSynth or the built-in synth)")
    parser.add_argument("--play", action="store_true",
                        help="… or played live while following (FluidSynth, else the built-in synth, on the audio "
                             "device; a log or CSV is then replayed at live speed)")
    parser.add_argument("--soundfont", metavar="SF2", help="soundfont for FluidSynth (default $ARIA_SOUNDFONT)")


def _meter(text: str) -> tuple[int, int, bool]:
    """``--meter``: (numerator, denominator, whether it was a bare number of beats) from ``6/8`` (or ``3``)."""
    try:
        numerator, denominator = parse_meter(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return numerator, denominator, "/" not in text


@dataclasses.dataclass(frozen=True)
class _ScoreMeters:
    """What an accompaniment's MIDI file says of its meter and tempo, in quarter notes."""

    changes: tuple[tuple[float, int, int], ...]     # (position, numerator, denominator), each time signature
    tempos: tuple[tuple[float, float], ...]         # (position, quarter notes a minute), each set_tempo
    end: float                                      # where the file ends

    def meter(self) -> tuple[int, int] | None:
        return self.changes[0][1:] if self.changes else None

    def tempo(self) -> float | None:
        return self.tempos[0][1] if self.tempos else None

    def changing(self) -> bool:
        """Whether the meter changes (a time signature that repeats the last is none)."""
        return any(a[1:] != b[1:] for a, b in zip(self.changes, self.changes[1:]))


def _score_meters(path: str) -> _ScoreMeters | None:
    """The time signatures and tempo marks of the accompaniment's MIDI
    file, at their ticks over its ticks_per_beat; None where it cannot be
    read (reading it for the music says why)."""
    import mido
    try:
        midi = mido.MidiFile(path)
        messages = list(mido.merge_tracks(midi.tracks))
    except (OSError, EOFError, ValueError, KeyError, IndexError):
        return None
    if midi.ticks_per_beat <= 0:        # no time base: nothing to place the marks at
        return None
    changes, tempos = [], []
    tick = 0
    for message in messages:
        tick += message.time
        q = tick / midi.ticks_per_beat
        if message.type == "time_signature":
            try:
                meter = parse_meter(f"{message.numerator}/{message.denominator}")
            except ValueError:
                continue
            if changes and changes[-1][0] == q:     # two at one tick: the later one is the meter
                changes.pop()
            changes.append((q, *meter))
        elif message.type == "set_tempo" and message.tempo > 0:     # a zero tempo says nothing
            tempos.append((q, min(1000.0, max(1.0, mido.tempo2bpm(message.tempo)))))
    return _ScoreMeters(tuple(changes), tuple(tempos), tick / midi.ticks_per_beat)


def _score_meter(path: str) -> tuple[tuple[int, int] | None, float | None]:
    """The meter (numerator, denominator) and the tempo (quarter notes a
    minute) that the accompaniment's MIDI file opens with; (None, None)
    where it says nothing or cannot be read."""
    found = _score_meters(path)
    return (None, None) if found is None else (found.meter(), found.tempo())


def _told_the_score(settings: FollowerSettings, args: argparse.Namespace) -> tuple[FollowerSettings, str]:
    """The follower's beats and tempo prior: ``--meter``/``--tempo``, else
    the ``--accompany`` MIDI file's (every time signature at its bar, as a
    score's meter changes), else what the profile said; with a meter each
    ictus is the beat the shows give it
    (:func:`aria.intelligence.conductor.meter.conducted_beat`, under
    ``--beat``/``--beats-per-bar``) and the tempo is in those beats. Also
    the line that says how it is counted ("" without a meter). A ValueError
    is a usage error."""
    score = _score_meters(args.accompany) if args.accompany else None
    meter = args.meter[:2] if args.meter is not None else (score.meter() if score is not None else None)
    tempo = args.tempo if args.tempo is not None else (score.tempo() if score is not None else None)
    if meter is None:
        if args.beat is not None or args.beats_per_bar is not None:
            raise ValueError("--beat and --beats-per-bar need --meter N/D (or an --accompany MIDI file's time "
                             "signature)")
        return (settings if tempo is None else dataclasses.replace(settings, expected_bpm=tempo)), ""
    numerator, denominator = meter
    if args.meter is None and score.changing():
        grid = meter_changes_grid(score.changes, score.end, _scaled_marks(score, tempo), _beat_rule(args))
    else:
        grid = meter_grid(numerator, denominator, tempo, _beat_rule(args))
    # the meter is the grid's bars now (a profile's meter was a number of beats, without a score)
    settings = dataclasses.replace(settings, grid=grid, meter=None)
    if tempo is not None:
        settings = dataclasses.replace(settings, expected_bpm=min(1000.0, max(1.0, tempo / grid.step(0))))
    unit = note_value_of(grid.step(0))
    if unit is None:
        each = f"{grid.step(0):g} quarter notes"
    else:
        each = f"{'an' if unit[0] in 'aeiou' else 'a'} {unit.replace('-', ' ')}"
    later = _meter_changes_line(score, grid) if args.meter is None and score.changing() else ""
    return settings, (f"{numerator}/{denominator} in {grid.bar_beats[0]}, each beat {each}{later} "
                      "(the tempo column counts them a minute)")


def _meter_changes_line(score: _ScoreMeters, grid: BeatGrid) -> str:
    """``"; 6/8 in 2 from bar 3"`` for each change of meter after the first, its bar counted on ``grid``."""
    parts = []
    for (_, *before), (q, numerator, denominator) in zip(score.changes, score.changes[1:]):
        if [numerator, denominator] == before:
            continue
        beat = min(round(grid.count(q)), len(grid.places) - 1)
        bar = 1 + sum(1 for place in grid.places[:beat] if place == 0)
        parts.append(f"; {numerator}/{denominator} in {grid.bar_beats[beat]} from bar {bar}")
    return "".join(parts)


def _scaled_marks(score: _ScoreMeters, tempo: float | None) -> tuple[tuple[float, float], ...]:
    """The file's tempo marks, scaled so that the first is ``tempo`` (``--tempo``; None: as marked)."""
    first = score.tempo()
    if tempo is None or first is None:
        return score.tempos if tempo is None else ((0.0, tempo),)
    return tuple((q, bpm * tempo / first) for q, bpm in score.tempos)


def _beat_rule(args: argparse.Namespace) -> BeatRule:
    """The rule a meter is conducted by: ``--beat``, ``--beats-per-bar``, a
    bare ``--meter N`` (N beats a bar), else the meter's own."""
    bare = args.meter is not None and args.meter[2]
    per_bar = args.beats_per_bar if args.beats_per_bar is not None else (args.meter[0] if bare and args.beat is None
                                                                         else None)
    return BeatRule(beat=args.beat, beats_per_bar=per_bar)


def _recorded_beat(settings: FollowerSettings, args: argparse.Namespace) -> dict:
    """What a ``--record`` log's header says it was followed in (as ``aria
    perform``'s does): with a meter its rule, without one a quarter note an
    ictus. A header naming none is a log from before the meter was counted."""
    return (_beat_rule(args) if settings.grid is not None else QUARTERS).header()


def _usage_error(args: argparse.Namespace) -> str | None:
    if args.speed is not None and args.speed <= 0:
        return "--speed must be positive"
    if args.play and (not args.accompany or args.wav):
        return "--play needs --accompany MIDI (and no --wav)"
    if not args.play and bool(args.accompany) != bool(args.wav):
        return "--accompany and --wav go together"
    if args.record and same_file(args.record, args.baton.partition(":")[2]):
        return f"--record {args.record} is the --baton log: recording would overwrite it"
    return None


def _follow(args: argparse.Namespace, source, sink, live: "_LiveAccompaniment | None") -> tuple[int, bool]:
    """Feed the source's events to ``sink``: (malformed records, whether a device never opened)."""
    if isinstance(source, FileSource):
        if live is not None:
            # heard as it is conducted: live speed, on the clock the music plays by
            replay(source.events, sink, speed=1.0, restamp=True)
        else:
            replay(source.events, sink, speed=args.speed)
        return source.malformed, False
    runner = DeviceRunner(source, sink, on_status=lambda line: print(f"aria beats: {line}", file=sys.stderr,
                                                                     flush=True))
    end = None if args.seconds is None else time.monotonic() + args.seconds
    try:
        runner.run(until=lambda: end is not None and time.monotonic() >= end)
    except KeyboardInterrupt:
        pass
    return source.stats.malformed, not runner.ever_open


def _report(args: argparse.Namespace, conductor: Conductor, file_clock: bool) -> None:
    """The beats, tempo and dynamics (a table, or JSON), and --wav's render."""
    # a file's beats on the file's own clock; a live device's from its first event
    summary = conductor.summary(from_start=not file_clock)
    if args.json:
        print(json.dumps(summary))
    else:
        clock = "s, the source's clock" if file_clock else "s from the start"
        print(f"{'beat':>5} {'time (' + clock + ')':>10} {'tempo':>8} {'dynamics':>8}")
        for b, t, bpm, dyn in zip(conductor.beats, summary["beats"], summary["tempo"], summary["dynamics"]):
            print(f"{b.index:>5} {t:>10.3f} {bpm:>8.1f} {dyn:>8.2f}")
        print(f"{len(conductor.beats)} beats", file=sys.stderr)
    if args.wav:                 # (with --play the accompaniment was heard as it was conducted)
        from aria.music.fluid import render_best
        from aria.music.notes import read_midi_file
        from aria.music.synth import accompaniment_messages, write_wav
        notes = read_midi_file(args.accompany)
        samples, which = render_best(accompaniment_messages(notes, conductor.clock), start=conductor.origin or 0.0,
                                     soundfont=args.soundfont)
        write_wav(args.wav, samples)
        print(f"aria beats: {len(notes)} notes on the conducted clock → {args.wav} ({which})", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    problem = _usage_error(args)
    if problem is not None:
        print(f"aria beats: {problem}", file=sys.stderr)
        return 2
    profile = load_profile(args.profile) if args.profile else None
    settings = profile.conductor if profile is not None else FollowerSettings()
    if args.anticipation is not None:
        settings = dataclasses.replace(settings, anticipation=args.anticipation)
    try:
        settings, counted = _told_the_score(settings, args)
    except ValueError as exc:
        print(f"aria beats: {exc}", file=sys.stderr)
        return 2
    if counted:
        print(f"aria beats: {counted}", file=sys.stderr)
    try:
        source = open_source(args.baton, profile)
    except SourceError as exc:
        print(f"aria beats: {exc}", file=sys.stderr)
        return 2
    if (isinstance(source, FileSource) and args.anticipation is None and profile is None
            and isinstance(source.header.get("anticipation"), (int, float))):
        # a log that says how far its conductor leads (the bundled ones do)
        settings = dataclasses.replace(settings, anticipation=float(source.header["anticipation"]))
    writer = None
    if args.record:
        try:
            writer = LogWriter(args.record, {"source": args.baton, "recorded_by": "aria beats",
                                             **_recorded_beat(settings, args)})
        except OSError as exc:
            print(f"aria beats: cannot write {args.record}: {exc.strerror or exc}", file=sys.stderr)
            return 1
    conductor = Conductor(settings)
    live = _LiveAccompaniment.open(args, conductor) if args.play else None
    if args.play and live is None:
        if writer is not None:
            writer.close()
        return 1
    sink = conductor.handle if writer is None else (lambda e: (writer.write(e), conductor.handle(e)))
    try:
        malformed, never_opened = _follow(args, source, sink, live)
    finally:
        if writer is not None:
            writer.close()
        if live is not None:
            live.close()
    _report(args, conductor, isinstance(source, FileSource))
    if malformed or conductor.errors:
        print(f"aria beats: {malformed + conductor.errors} malformed records dropped", file=sys.stderr)
    if never_opened:
        print(f"aria beats: {args.baton} never opened ({source.stats.last_error})", file=sys.stderr)
        return 1
    return 0


class _LiveAccompaniment:
    """``--play``: the MIDI file on the conductor's clock, to live sound, in
    a thread of its own while the beats are followed."""

    def __init__(self, accompaniment, port, thread):
        self.accompaniment = accompaniment
        self.port = port
        self.thread = thread

    @classmethod
    def open(cls, args: argparse.Namespace, conductor: Conductor) -> "_LiveAccompaniment | None":
        import threading

        from aria.errors import FileError
        from aria.music.notes import read_midi_file
        from aria.music.scheduler import Accompaniment
        from aria.music.live import open_live_synth
        try:
            notes = read_midi_file(args.accompany)
        except FileError as exc:
            print(f"aria beats: {exc}", file=sys.stderr)
            return None
        port, what = open_live_synth(args.soundfont)
        if port is None:
            print(f"aria beats: no live sound: {what}", file=sys.stderr)
            return None
        print(f"aria beats: {len(notes)} notes to {what}, on the conducted clock", file=sys.stderr)
        acc = Accompaniment(notes, conductor.clock, port)
        # device events and restamped logs are on time.monotonic: the music reads the same clock
        thread = threading.Thread(target=acc.run, kwargs={"now": time.monotonic, "realtime": True},
                                  name="beats-accompaniment", daemon=True)
        thread.start()
        return cls(acc, port, thread)

    def close(self, tail: float = 0.5) -> None:
        time.sleep(tail)   # the last note's release
        self.accompaniment.stop()
        self.thread.join(2)
        self.port.close()
