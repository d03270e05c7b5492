"""The singing voices live (``aria perform``): sung on the musical clock.

The score player tells :class:`LiveVoices` of every mouth shape, breath
and stop as it places them (a frame or two before they are due, with the
clock as it is then): the same placements the mouths get become the
voice's phones, so a syllable starts when the clock reaches its note and
its consonants lead it. The pitch of each note is taken from the clock as
the audio reaches it; a vowel lasts until its next consonant is placed, so
it stretches and shrinks with the tempo and, when the clock holds (a
fermata, a conductor who stops), it is held — one synthesizer running on,
no loops, no clicks.

It renders blocks for :class:`aria.music.stream.LiveSynthPort` (its own
player process beside the accompaniment's): sample F is the show's time
``F / rate + origin − latency``, so each phone sounds ``latency`` after
it was due, like the accompaniment's notes."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable

import numpy as np

from aria.voice.line import LineBuilder, SingerSpec, singer_specs
from aria.voice.synth import RATE, Phone, VoiceSynth

LOOKAHEAD = 0.2          # s: notes are handed to the synthesizer this far ahead of the audio
BLOCK = 512              # samples (11.6 ms) a block: well inside the port's 30 ms latency


class _Voice:
    def __init__(self, spec: SingerSpec, synth: VoiceSynth):
        self.spec = spec
        self.synth = synth
        self.builder = LineBuilder(spec)
        self.next_note = 0


class LiveVoices:
    """Every singer of the production on stage, mixed, a block at a time."""

    def __init__(self, rate: int = RATE, seed: int = 0, gain: float = 1.0):
        self.rate = int(rate)
        self.seed = seed
        self.gain = gain
        self.position = 0
        self.time_of_frame: Callable[[int], float] = lambda frame: frame / self.rate
        self._voices: dict[str, _Voice] = {}
        self._clock = None
        self._beats: list = []
        self._inbox: list[tuple[str, str, object]] = []
        self._lock = threading.Lock()
        self.warnings: list[str] = []

    # -- the production -------------------------------------------------------------
    def attach(self, production) -> None:
        """Sing ``production``'s cast from now on (a new performance replaces the old)."""
        from aria.voice.sing import cast_voices, input_warnings
        actors = {a.name: a for a in production.actors}
        specs, warnings = singer_specs(production.score, production.tracks,
                                       cast_voices(production.performance, actors))
        self.warnings = input_warnings(specs) + warnings
        voices = {}
        for i, spec in enumerate(specs):
            synth = VoiceSynth(spec.voice, self.rate, seed=self.seed * 1009 + i)
            voices[spec.actor] = _Voice(spec, synth)
        with self._lock:
            self._voices = voices
            self._clock = production.clock
            self._beats = production.conductor.beats
            self._inbox.clear()
        if self.hear not in production.player.listeners:
            production.player.listeners.append(self.hear)

    def hear(self, actor: str, kind: str, what) -> None:
        """The score player's listener (its frame thread): kept for the audio thread."""
        with self._lock:
            self._inbox.append((actor, kind, what))

    # -- the audio thread -------------------------------------------------------------
    def render(self, frames: int) -> np.ndarray:
        with self._lock:
            inbox, self._inbox = self._inbox, []
            voices, clock = self._voices, self._clock
        start = self.position
        self.position += frames
        t0 = self.time_of_frame(start)
        for actor, kind, what in inbox:
            v = voices.get(actor)
            if v is None:
                continue
            if kind == "shape":
                v.synth.extend([v.builder.add(what)])
            elif kind == "breath":
                v.synth.extend(breaths=[v.builder.add_breath(*what)])
            elif kind == "stop":
                v.synth.extend([Phone(float(what), "", "rest")])
        out = np.zeros(frames, np.float64)
        for v in voices.values():
            if clock is not None:
                self._tones(v, clock, t0 + frames / self.rate + LOOKAHEAD)
            # the synthesizer's own sample count follows ours: its timeline is the show's time
            v.synth.offset = t0 - v.synth.position / self.rate
            out += v.synth.render(frames)
        return (out * self.gain).astype(np.float32)

    def _tones(self, v: _Voice, clock, until: float) -> None:
        """Hand over the notes the clock reaches by ``until``."""
        notes = v.spec.part.notes
        onsets = v.builder.vowel_onsets()
        beats = self._beats
        added = []
        while v.next_note < len(notes):
            n = notes[v.next_note]
            start = onsets.get(n.beat, clock.time_of(n.beat))
            if not math.isfinite(start) or start > until:
                break
            gesture = beats[-1].dynamics if beats else 0.5      # the conductor's last stroke
            added.append(v.spec.tone(v.next_note, start, clock.time_of(n.end), gesture))
            v.next_note += 1
        if added:
            v.synth.extend(tones=added)


def open_live_voices(rate: int = RATE, seed: int = 0) -> tuple[object | None, LiveVoices, str]:
    """(a port playing the voices through a player program of their own —
    ``$ARIA_VOICE_PLAYER``, else the sound server's — the voices, what it
    is); the port None, with why, where there is no audio device."""
    from aria.music.live import open_builtin_synth
    voices = LiveVoices(rate, seed, gain=0.5)
    port, what = open_builtin_synth(rate, synth=voices, variable="ARIA_VOICE_PLAYER", block=BLOCK)
    if port is not None:
        voices.time_of_frame = port.time_of_frame
    return port, voices, what
