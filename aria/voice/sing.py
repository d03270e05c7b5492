"""Singing a score offline: ``aria sing`` (one part on the score's tempo)
and the voices of ``aria render`` (every cast singer on the recorded
conductor's clock, placed frame by frame as the video's mouths are)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aria.errors import FileError
from aria.voice.line import LineBuilder, SingerSpec, conducted_lines, gesture_of, realized_line, singer_specs
from aria.voice.synth import RATE, VoiceSynth
from aria.voice.types import VoiceType, preset

BLOCK = 4096


@dataclass
class Sung:
    """Voices rendered: a stem per singer (actor → samples at ``rate``)."""

    stems: dict[str, np.ndarray]
    rate: int
    warnings: list[str] = field(default_factory=list)
    lines: dict[str, LineBuilder] = field(default_factory=dict)


def cast_voices(performance, actors: dict) -> list[tuple[str, str, VoiceType, str]]:
    """(actor name, part, voice type, lip-sync group) of each singer cast."""
    out = []
    for member in performance.singers():
        name = performance.actor_names.get(member.actor, member.actor)
        definition = actors.get(member.actor) or next((a for a in actors.values() if a.name == name), None)
        voice = getattr(definition, "singing", None) or preset(getattr(definition, "voice", None))
        out.append((name, member.part, voice, member.lipsync_group))
    return out


def input_warnings(specs: Sequence[SingerSpec]) -> list[str]:
    """A part without lyrics (sung on "a"), words the phonemizer could not
    read (sung on their vowels), one line each."""
    from aria.intelligence.score.lipsync import unreadable
    out = []
    for s in specs:
        if not any(n.text for n in s.part.notes):
            out.append(f"{s.actor}: part {s.part.name!r} has no lyrics: sung on \"a\"")
            continue
        for syllable in unreadable(s.track):
            out.append(f"{s.actor}: bar {syllable.bar}: cannot read {syllable.text!r}: sung on its vowels")
    return out


def render_lines(lines: Sequence[LineBuilder], time_of, seconds: float, seed: int = 0, gesture=None,
                 rate: int = RATE) -> dict[str, np.ndarray]:
    """Each line's samples from time 0 for ``seconds``."""
    total = int(round(seconds * rate))
    stems: dict[str, np.ndarray] = {}
    for i, line in enumerate(lines):
        synth = VoiceSynth(line.spec.voice, rate, seed=seed * 1009 + i)
        synth.extend(line.phones, line.tones(time_of, gesture), line.breaths)
        out = np.zeros(total, np.float32)
        for s in range(0, total, BLOCK):
            out[s:s + BLOCK] = synth.render(min(BLOCK, total - s))
        stems[line.spec.actor] = out
    return stems


def sing(score: str | Path | None, part: str | None = None, tempo: float | None = None, seed: int = 0,
         voice: str | None = None) -> Sung:
    """One vocal part (default: the first cast singer's, else the first
    vocal part) on the score's tempo marks (``tempo``: the first mark's
    BPM), in the voice of the actor cast to it (``voice``: a preset name
    instead)."""
    from aria.intelligence.score.lipsync import TempoMap
    from aria.intelligence.score.performance import find_performance
    from aria.intelligence.score.player import prepare
    from aria.actor import ActorCache

    path = find_performance(score)
    actors = ActorCache()            # filled by prepare: each cast actor loaded once
    performance, parsed, tracks = prepare(path, actors)
    cast = cast_voices(performance, actors)
    if not parsed.vocal:
        raise FileError.single(parsed.path, 0, "no vocal part to sing (no part has lyrics or a singer's name)")
    if part is None:
        chosen = cast[0] if cast else ("singer", parsed.vocal[0].name, preset("tenor"), "Labial")
    else:
        name = parsed.part(part).name            # KeyError names the parts there are
        chosen = next((c for c in cast if parsed.part(c[1]).name == name), ("singer", name, preset("tenor"), "Labial"))
    if voice is not None:
        chosen = (chosen[0], chosen[1], preset(voice), chosen[3])
    specs, warnings = singer_specs(parsed, tracks, [chosen])
    warnings = input_warnings(specs) + warnings
    clock = TempoMap.of(parsed, tempo or performance.tempo)
    line = realized_line(specs[0], clock, performance.breath, parsed)
    end = max((n.end for n in specs[0].part.notes), default=0.0)
    seconds = clock.time_of(end) + 1.0
    stems = render_lines([line], clock.time_of, seconds, seed)
    return Sung(stems, RATE, warnings, {specs[0].actor: line})


def sing_production(production, events, seconds: float, fps: float, seed: int = 0) -> Sung:
    """The voices of a render: every singer placed frame by frame on the
    recorded events (as the video's mouths are), rendered for ``seconds``."""
    actors = {a.name: a for a in production.actors}
    cast = cast_voices(production.performance, actors)
    specs, warnings = singer_specs(production.score, production.tracks, cast)
    warnings = input_warnings(specs) + warnings
    if not specs:
        return Sung({}, RATE, warnings)
    frames = max(1, int(round(seconds * fps)))
    lines, conductor = conducted_lines(specs, events, production.settings, fps, frames, production.start_beat,
                                       production.performance.breath, production.score)
    stems = render_lines(lines, conductor.clock.time_of, seconds, seed, gesture_of(conductor))
    return Sung(stems, RATE, warnings, {line.spec.actor: line for line in lines})


@dataclass
class RenderVoices:
    """What the voices of a render came to."""

    singers: list[str]
    lufs: float
    peak_dbfs: float
    warnings: list[str]
    stems: list[Path]
    lines: dict[str, LineBuilder]


def mix_render(production, events, accompaniment: np.ndarray, seconds: float, fps: float, seed: int = 0,
               stems: str | Path | None = None, voices: bool = True, stream=None
               ) -> tuple[np.ndarray, RenderVoices]:
    """The render's sound: the voices sung on the recorded conductor with
    the accompaniment, loudness-normalised; with ``stems`` a WAV per singer,
    the accompaniment and the mix there. Warnings go to ``stream``."""
    from aria.voice.mix import mix, write_stems

    stream = stream if stream is not None else sys.stderr
    sung = sing_production(production, events, seconds, fps, seed) if voices else Sung({}, RATE)
    warnings = list(sung.warnings)
    if voices and not sung.stems:
        warnings.append("no vocal part is cast to a singer: the accompaniment only")
    result = mix(accompaniment, sung.stems, RATE)
    written = write_stems(stems, result, RATE) if stems is not None else []
    for w in warnings:
        stream.write(f"aria render: warning: {w}\n")
    return result.samples, RenderVoices(list(sung.stems), result.lufs, result.peak_dbfs, warnings, written,
                                        sung.lines)
