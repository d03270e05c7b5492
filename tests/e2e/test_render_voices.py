"""``aria render`` with the singing voices: the voice and the mouths come
from one placement, the mix is loudness-normalised, the stems start with
the video and come out the same for the same input."""

from __future__ import annotations

import numpy as np
import pytest

from aria.performing.render import RenderOptions, render
from aria.voice.measure import band_envelope, loudness, peak_dbfs, vowel_onset
from aria.voice.phones import base

from e2e_fixtures import audio_samples

FPS = 30
SECONDS = 10.0
OBSTRUENTS = set("ptkbdɡgszʃʒfvθðh")


@pytest.fixture(scope="module")
def sung_render(tmp_path_factory, e2e_cache):
    """Bars 7 on (Giggio sings from the first beat), 10 s, small frames."""
    folder = tmp_path_factory.mktemp("voices")
    options = RenderOptions(size=(160, 90), fps=FPS, seconds=SECONDS, start_bar=7, stems=str(folder / "stems"))
    result = render(None, folder / "m.mp4", options)
    return result, folder


def _wav(path):
    import wave
    with wave.open(str(path), "rb") as w:
        return np.frombuffer(w.readframes(w.getnframes()), "<i2").astype(np.float64) / 32767.0, w.getframerate()


def test_the_voice_sings_each_vowel_where_the_video_opens_the_mouth(sung_render):
    result, folder = sung_render
    assert result.voices.singers == ["Giggio"]
    voice, rate = _wav(folder / "stems" / "giggio.wav")
    assert len(voice) == int(round(SECONDS * rate))          # from the video's first frame, as long
    line = result.voices.lines["Giggio"]
    mouths = [m for m in result.mouths if m.actor == "Giggio"]
    # one timeline: the voice's phones are the video's mouth shapes, time for time
    assert [(round(p.start, 9), p.kind) for p in line.placed] == [(round(m.time, 9), m.kind) for m in mouths]
    # and in the audio: each syllable's vowel starts within a frame of its mouth shape
    env, times = band_envelope(voice, rate)
    placed = line.placed
    checked, late = 0, []
    for i, p in enumerate(placed):
        if p.kind != "vowel" or i == 0 or p.event in {q.event for q in placed[:i] if q.kind == "vowel"}:
            continue                                   # a syllable's first vowel only
        before = placed[i - 1]
        landmark = before.kind == "rest" or (before.kind == "consonant" and base(before.phoneme)[-1:] in OBSTRUENTS)
        if not landmark or p.start > SECONDS - 0.2:
            continue                                   # after l, m, n, r the vowel has no sharp onset to time
        onset = vowel_onset(env, times, p.start)
        checked += 1
        if onset is None or abs(onset - p.start) > 1.0 / FPS:
            late.append((round(p.start, 3), p.phoneme, onset))
    assert checked >= 8
    assert not late, late


def test_the_mix_is_at_minus_16_lufs_under_minus_1_dbfs(sung_render):
    result, folder = sung_render
    audio = audio_samples(result.path).astype(np.float64)        # the video's own sound (AAC)
    assert loudness(audio, 44100) == pytest.approx(-16.0, abs=1.0)
    assert peak_dbfs(audio) <= -1.0
    mix, rate = _wav(folder / "stems" / "mix.wav")
    assert loudness(mix, rate) == pytest.approx(-16.0, abs=0.2) and peak_dbfs(mix) <= -2.0 + 0.01   # room for AAC
    acc, _ = _wav(folder / "stems" / "accompaniment.wav")
    voice, _ = _wav(folder / "stems" / "giggio.wav")
    # the stems add up to the mix (to 16-bit rounding)
    assert np.max(np.abs(acc + voice - mix)) < 1e-4
    assert loudness(voice, rate) > loudness(acc, rate)          # the singer in front of the piano


def test_the_same_render_sings_the_same_samples(sung_render, tmp_path):
    from aria.intelligence.conductor.meter import recorded_rule
    from aria.performing.production import Production
    from aria.performing.render import open_recording
    from aria.voice.sing import sing_production

    result, folder = sung_render
    events, header = open_recording(RenderOptions().baton)
    production = Production(None, seed=0, fps=FPS, conducted=True, start_bar=7,
                            anticipation=header.get("anticipation"),
                            beat_rule=recorded_rule(header))        # as `aria render` reads the log
    again = sing_production(production, events, SECONDS, FPS, seed=0).stems["Giggio"]
    first = sing_production(production, events, SECONDS, FPS, seed=0).stems["Giggio"]
    assert np.array_equal(again, first)
    # the stem as the render wrote it is this voice, scaled by the mix's gain
    # (one number where the limiter leaves it alone)
    written, _ = _wav(folder / "stems" / "giggio.wav")
    gain = written[np.abs(again) > 0.05] / again[np.abs(again) > 0.05]
    assert np.percentile(gain, 75) == pytest.approx(np.percentile(gain, 25), rel=1e-3)
