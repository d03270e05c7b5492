"""The voices live: sung block by block on the musical clock as the score
player places the mouths, the way ``aria perform`` plays them."""

from __future__ import annotations

import numpy as np
import pytest

from aria.performing.production import Production
from aria.voice.live import LiveVoices
from aria.voice.measure import band_envelope, vowel_onset
from aria.voice.phones import base

from voice_fixtures import f0_track

FPS = 60.0
BLOCK = 256
RATE = 44100
OBSTRUENTS = set("ptkbdɡgszʃʒfvθðh")


def _perform(seconds: float, speed: float = 1.0, hold: tuple[float, float] | None = None):
    """Mattinata from bar 7 without a conductor, frame by frame; the audio a
    block at a time just behind the frames. ``speed`` scales the tempo;
    ``hold`` = (beat, seconds): the clock holds at that beat that long."""
    production = Production(None, seed=0, fps=FPS, conducted=False, start_bar=7)
    voices = LiveVoices(RATE, seed=0)
    voices.attach(production)
    production.start_autonomous(0.0)
    clock = production.clock
    if speed != 1.0:
        clock.set_tempo(0.0, 1.0 / (clock.rate_at(0.0) * speed))
    blocks = []
    held_at = None
    for i in range(int(seconds * FPS)):
        t = i / FPS
        if hold is not None:
            if held_at is None and clock.beat_at(t + 0.05) >= hold[0]:
                clock.hold(t, hold[0])
                held_at = clock.time_of(hold[0])
            elif held_at is not None and t >= held_at + hold[1] and not clock.running(t):
                production.player.resume(t)
        production.player.frame(t)
        while voices.time_of_frame(voices.position + BLOCK) <= t - 0.005:
            blocks.append(voices.render(BLOCK))
    return np.concatenate(blocks).astype(np.float64), voices, production, held_at


def _syllable_onsets(voices):
    (voice,) = voices._voices.values()
    placed = voice.builder.placed
    out = []
    for i, p in enumerate(placed):
        if p.kind != "vowel" or i == 0 or p.event in {q.event for q in placed[:i] if q.kind == "vowel"}:
            continue
        before = placed[i - 1]
        if before.kind == "rest" or (before.kind == "consonant" and base(before.phoneme)[-1:] in OBSTRUENTS):
            out.append((p.event, voice.spec.track.events[p.event].beat))
    return out


@pytest.fixture(scope="module")
def normal():
    return _perform(9.0)


def test_each_syllable_starts_when_the_clock_reaches_its_note(normal):
    x, voices, production, _ = normal
    env, times = band_envelope(x, RATE)
    late = []
    onsets = _syllable_onsets(voices)
    for _, beat in onsets:
        due = production.clock.time_of(beat)
        if due > len(x) / RATE - 0.2:
            continue
        got = vowel_onset(env, times, due)
        if got is None or abs(got - due) > 1 / 30:
            late.append((beat, round(due, 3), got))
    assert len(onsets) >= 10
    assert not late, late


def _vowel_length(x, voices, production, beat):
    """From the vowel's onset to where the band falls under half its level."""
    env, times = band_envelope(x, RATE)
    start = vowel_onset(env, times, production.clock.time_of(beat))
    level = np.median(env[(times > start + 0.04) & (times < start + 0.1)])
    after = np.flatnonzero((times > start + 0.05) & (env < 0.5 * level))
    return times[after[0]] - start


def test_vowels_stretch_with_the_tempo(normal):
    x, voices, production, _ = normal
    slow = _perform(14.0, speed=0.5)
    beat = 21.5               # "ta" of "vestita", a dotted quarter
    a = _vowel_length(x, voices, production, beat)
    b = _vowel_length(*slow[:3], beat)
    assert a > 0.3
    assert b / a == pytest.approx(2.0, rel=0.12)


def test_a_hold_sustains_the_vowel_without_a_break_or_a_click():
    beat = 22.0               # the middle of "ta" (beat 21.5 to 23)
    x, voices, production, held_at = _perform(9.0, hold=(beat, 2.5))
    assert held_at is not None
    during = x[int((held_at + 0.1) * RATE):int((held_at + 2.3) * RATE)]
    f0, _ = f0_track(during, RATE)
    assert (f0 > 0).mean() > 0.97                               # voiced all along
    want = 440 * 2 ** ((66 - 12 - 69) / 12)                     # F#4 written, F#3 sung
    cents = 1200 * np.log2(f0[f0 > 0] / want)
    assert abs(np.median(cents)) < 25 and np.percentile(np.abs(cents), 95) < 80   # the note, with its vibrato
    env, times = band_envelope(x, RATE)
    held = env[(times > held_at + 0.1) & (times < held_at + 2.3)]
    assert held.min() > 0.6 * np.median(held)                   # no gap, no restart
    # no clicks: no jump between samples beyond what the sung vowel itself has
    steady = x[int((held_at - 0.25) * RATE):int((held_at - 0.05) * RATE)]
    assert np.abs(np.diff(during)).max() < 1.5 * np.abs(np.diff(steady)).max()
