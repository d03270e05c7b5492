"""A small built-in synthesizer in numpy, so there is always sound: every
note is a few decaying harmonics under an attack/release envelope, mixed
and soft-limited. It renders offline (to WAV): :class:`SynthOutput` is a
mido-style output that records what the scheduler sends on its clock, and
:func:`render` turns those messages into samples."""

from __future__ import annotations

import wave
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mido
import numpy as np

from aria.music.scheduler import CaptureOutput

if TYPE_CHECKING:
    from aria.clock import MusicalClock
    from aria.music.notes import Note


@dataclass(frozen=True)
class Voice:
    harmonics: tuple[float, ...] = (1.0, 0.5, 0.25, 0.12)
    attack: float = 0.008
    decay: float = 1.2           # seconds for the partials to fall by 1/e
    release: float = 0.12
    gain: float = 0.18


def midi_hz(pitch: int) -> float:
    return 440.0 * 2.0 ** ((pitch - 69) / 12.0)


def render_note(pitch: int, velocity: int, length: float, rate: int, voice: Voice = Voice()) -> np.ndarray:
    """One note of ``length`` seconds (plus its release)."""
    n = max(1, int(round((length + voice.release) * rate)))
    return note_samples(pitch, velocity, np.arange(n) / rate, length, rate, voice)


def note_samples(pitch: int, velocity: int, t: np.ndarray, length: float, rate: int,
                 voice: Voice = Voice()) -> np.ndarray:
    """A note's samples at times ``t`` (seconds from its onset, any slice of
    them): the offline renderer takes them all at once, the live one a block
    at a time with ``length`` infinite until the note-off comes."""
    f = midi_hz(pitch)
    wave_ = np.zeros(t.shape)
    for k, amp in enumerate(voice.harmonics, 1):
        if f * k < rate / 2:   # nothing above Nyquist: no aliasing
            wave_ += amp * np.sin(2 * np.pi * f * k * t) * np.exp(-t * k / voice.decay)
    env = np.minimum(1.0, t / voice.attack) if voice.attack > 0 else np.ones(t.shape)
    after = t > length
    env[after] *= np.maximum(0.0, 1.0 - (t[after] - length) / voice.release)
    return (voice.gain * velocity / 127.0) * wave_ * env


def render(timed: Iterable[tuple[float, mido.Message]], rate: int = 44100, start: float | None = None,
           tail: float = 0.5, voice: Voice = Voice()) -> np.ndarray:
    """(time, message) pairs → mono float32 samples in [-1, 1] from ``start``
    (default: the first message)."""
    timed = sorted(timed, key=lambda x: x[0])
    if not timed:
        return np.zeros(0, dtype=np.float32)
    origin = timed[0][0] if start is None else start
    on: dict[tuple[int, int], tuple[float, int]] = {}
    spans: list[tuple[float, float, int, int]] = []
    for t, msg in timed:
        key = (getattr(msg, "channel", 0), getattr(msg, "note", -1))
        if msg.type == "note_on" and msg.velocity > 0:
            if key in on:
                s, v = on.pop(key)
                spans.append((s, t, key[1], v))
            on[key] = (t, msg.velocity)
        elif msg.type in ("note_off", "note_on"):
            if key in on:
                s, v = on.pop(key)
                spans.append((s, t, key[1], v))
        elif msg.type == "control_change" and msg.control in (120, 123):
            for k in [k for k in on if k[0] == msg.channel]:
                s, v = on.pop(k)
                spans.append((s, t, k[1], v))
    end = timed[-1][0]
    for (_, pitch), (s, v) in on.items():
        spans.append((s, end, pitch, v))
    total = int((end - origin + tail + voice.release) * rate) + 1
    out = np.zeros(total)
    for s, e, pitch, v in spans:
        i = int(round((s - origin) * rate))
        if i < 0:
            continue
        note = render_note(pitch, v, max(0.0, e - s), rate, voice)
        j = min(total, i + note.size)
        out[i:j] += note[: j - i]
    return np.tanh(out).astype(np.float32)   # soft limit: chords never clip hard


class SynthOutput(CaptureOutput):
    """What the scheduler sends, kept with times from ``clock``, to render."""

    def render(self, rate: int = 44100, start: float | None = None) -> np.ndarray:
        return render(self.messages, rate, start)


def write_wav(path: str | Path, samples: np.ndarray, rate: int = 44100) -> None:
    """Mono 16-bit PCM."""
    pcm = (np.clip(samples, -1.0, 1.0) * 32767.0).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(pcm.tobytes())


def accompaniment_messages(notes: Iterable["Note"], clock: "MusicalClock") -> list[tuple[float, mido.Message]]:
    """Where every note-on and note-off fell on a (finished) clock: the
    offline path for a conducted performance (a replayed log), with the
    same note-off-before-note-on order as the live scheduler."""
    from aria.music.scheduler import note_events
    out: list[tuple[float, mido.Message]] = []
    for e in note_events(notes):
        t = clock.time_of(e.beat)
        if not np.isfinite(t):
            continue   # the performance held or ended before this beat
        out.append((t, mido.Message(e.kind, note=e.pitch, velocity=e.velocity, channel=e.channel)))
    out.sort(key=lambda x: x[0])
    return out


def render_accompaniment(notes: Iterable["Note"], clock: "MusicalClock", rate: int = 44100,
                         start: float = 0.0) -> np.ndarray:
    """Samples of ``notes`` played on ``clock``'s timeline from ``start`` seconds."""
    return render(accompaniment_messages(notes, clock), rate, start=start)
