"""Chasing cues: starting a performance part-way (``--from BAR``, a
transport jump) puts the stage in the state the earlier cues left it in,
as a sequencer chases controllers on a locate. The camera, each group's
transparency, each group's running action and each actor's body clip are
what they would have been had the performance played from the top.

Pure functions over the parsed cues and the tempo plan; the score player
fires what they choose."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from aria.intelligence.score.performance import Cue

EPS = 1e-9


def seconds_between(tempo: Sequence[tuple[float, float]], start: float, end: float, bpm: float) -> float:
    """Seconds from beat ``start`` to beat ``end`` (quarter notes, ``start`` ≤
    ``end``) at the tempo plan ``tempo``: (beat, bpm) changes in beat order,
    ``bpm`` before the first. A change to bpm 0 (a held fermata, which waits
    for the conductor) adds no time."""
    if end <= start:
        return 0.0
    current = bpm
    for beat, value in tempo:
        if beat <= start + EPS and value > 0:
            current = value
    seconds = 0.0
    position = start
    for beat, value in tempo:
        if beat <= start + EPS or value <= 0:
            continue
        if beat >= end - EPS:
            break
        seconds += (beat - position) * 60.0 / current
        position, current = beat, value
    return seconds + (end - position) * 60.0 / current


def standing_cues(cues: Iterable[Cue], beat: float) -> tuple[Cue, ...]:
    """The cues before ``beat`` whose effect may still stand there, in score
    order: the last camera; the last transparency of each group; the last
    action or stop of each group (a later one supersedes it); the last body
    clip of each actor. Whether an action or a clip has ended by ``beat``
    depends on its definition: the caller decides."""
    last: dict[tuple, Cue] = {}
    for cue in cues:
        if cue.beat >= beat - EPS:
            break
        if cue.kind == "camera":
            key: tuple = ("camera",)
        elif cue.kind == "transparency":
            key = ("transparency", cue.actor, cue.group)
        elif cue.kind in ("action", "stop"):
            key = ("group", cue.actor, cue.group)
        elif cue.kind == "animation":
            key = ("animation", cue.actor)
        else:
            continue
        last.pop(key, None)        # re-inserted: the dict keeps score order
        last[key] = cue
    return tuple(sorted(last.values(), key=lambda c: c.beat))
