"""The singing synthesizer on its own: vowels recognisable by their
formants, consonants where their noise should be, blocks that do not
change the sound, voice types from actor.toml."""

from __future__ import annotations

import numpy as np
import pytest

from aria.errors import FileError
from aria.voice.measure import formants, nearest_vowel
from aria.voice.synth import RATE, Phone, Tone, VoiceSynth, render_line
from aria.voice.types import PRESETS, note_number, parse_singing

# Centroids: F1/F2 of sung vowels, tenor, from the "Formant values" table of
# the Csound manual (Appendix: formant values for FOF synthesis, after the
# IRCAM CHANT data for male and female singers).
TENOR_CENTROIDS = {"a": (650, 1080), "e": (400, 1700), "i": (290, 1870), "o": (400, 800), "u": (350, 600)}


def _sustained(voice, vowel: str, pitch: float, seconds: float = 1.6) -> np.ndarray:
    phones = [Phone(0.0, "", "rest"), Phone(0.1, vowel, "vowel"), Phone(0.1 + seconds, "", "rest")]
    return render_line(voice, phones, [Tone(0.1, pitch, 0.7, length=seconds)], seconds + 0.3)


def test_tenor_vowels_are_recognised_by_their_measured_formants():
    tenor = PRESETS["tenor"]
    results = []
    for pitch in (48, 52, 55, 57):           # C3 E3 G3 A3
        for vowel in "aeiou":
            x = _sustained(tenor, vowel, pitch)
            middle = x[int(0.4 * RATE):int(1.5 * RATE)]
            measured = formants(middle, RATE, count=2, ceiling=5000.0, order=14)
            results.append((vowel, nearest_vowel(measured, TENOR_CENTROIDS), measured))
    right = sum(v == got for v, got, _ in results)
    assert right / len(results) >= 0.8, [(v, g, np.round(m)) for v, g, m in results if v != g]
    # and the open vowel's F1 is where the voice put it, within 15 %
    a = [m for v, _, m in results if v == "a"]
    assert np.median([m[0] for m in a]) == pytest.approx(650, rel=0.15)


def _band_energy(x: np.ndarray, lo: float, hi: float) -> float:
    spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x)))) ** 2
    freqs = np.fft.rfftfreq(len(x), 1 / RATE)
    return float(spectrum[(freqs >= lo) & (freqs < hi)].sum())


def test_consonants_put_their_noise_where_they_should():
    tenor = PRESETS["tenor"]
    out = {}
    for c in ("s", "ʃ", "m", "t"):
        phones = [Phone(0.0, "a", "vowel"), Phone(0.4, c, "consonant"), Phone(0.55, "a", "vowel"),
                  Phone(1.0, "", "rest")]
        x = render_line(tenor, phones, [Tone(0.0, 52, 0.7, length=1.0)], 1.1)
        out[c] = x[int(0.42 * RATE):int(0.53 * RATE)]
    vowel = _sustained(tenor, "a", 52)[int(0.5 * RATE):int(0.61 * RATE)]
    high = {k: _band_energy(out[k], 4500, 10000) / _band_energy(out[k], 50, 10000) for k in ("s", "ʃ")}
    assert high["s"] > 0.5                                # /s/ is hiss above 4.5 kHz
    assert _band_energy(out["ʃ"], 2000, 4500) > _band_energy(out["ʃ"], 4500, 10000) * 0.8   # /ʃ/ lower
    assert high["s"] > 10 * _band_energy(vowel, 4500, 10000) / _band_energy(vowel, 50, 10000)
    # a nasal murmur is voiced and quieter than the vowel; a stop's closure is near silence
    rms = {k: float(np.sqrt(np.mean(v ** 2))) for k, v in out.items()}
    assert rms["m"] < float(np.sqrt(np.mean(vowel ** 2)))
    assert _band_energy(out["m"], 50, 500) > _band_energy(out["m"], 500, 10000)
    closure = out["t"][:int(0.06 * RATE)]
    assert float(np.sqrt(np.mean(closure ** 2))) < 0.05 * float(np.sqrt(np.mean(vowel ** 2)))


def test_blocks_do_not_change_the_samples_and_seeds_fix_the_noise():
    tenor = PRESETS["tenor"]
    phones = [Phone(0.0, "s", "consonant"), Phone(0.1, "a", "vowel"), Phone(0.5, "t", "consonant"),
              Phone(0.58, "o", "vowel"), Phone(1.2, "", "rest")]
    tones = [Tone(0.1, 50, 0.7, length=0.5), Tone(0.58, 57, 0.8, glide=True, length=0.7)]
    whole = render_line(tenor, phones, tones, 1.4, seed=3, block=1 << 20)
    synth = VoiceSynth(tenor, seed=3)
    synth.extend(phones, tones)
    sizes = [100, 256, 1000, 37, 4096]
    parts, i = [], 0
    while sum(len(p) for p in parts) < len(whole):
        parts.append(synth.render(min(sizes[i % len(sizes)], len(whole) - sum(len(p) for p in parts))))
        i += 1
    # the same samples, to well under a 16-bit step (harmonics under 1e-6 are skipped per block)
    np.testing.assert_allclose(np.concatenate(parts), whole, rtol=0, atol=2e-5)
    again = render_line(tenor, phones, tones, 1.4, seed=3)
    assert np.array_equal(again, render_line(tenor, phones, tones, 1.4, seed=3))
    assert not np.array_equal(again, render_line(tenor, phones, tones, 1.4, seed=4))


def test_voice_types_come_from_actor_toml(giggio, valquiria):
    assert giggio.singing.name == "tenor" and (giggio.singing.low, giggio.singing.high) == (48, 72)
    assert valquiria.singing.name == "soprano" and valquiria.singing.low == note_number("C4")
    assert 5.0 <= giggio.singing.vibrato_rate <= 6.0 and 40 <= giggio.singing.vibrato_cents <= 60
    lines = {"range": 3, "vibrato_rate": 4, "formants": 5, "colour": 6}
    with pytest.raises(FileError) as err:
        parse_singing({"range": ["C3", "X9"], "vibrato_rate": 40, "formants": {"a": [900, 700]}, "colour": 1},
                      "tenor", "actors/x/actor.toml", lambda key: lines.get(key, 2))
    text = str(err.value)
    assert "actors/x/actor.toml:3: singing.range: not a note name: 'X9'" in text
    assert "actors/x/actor.toml:4: singing.vibrato_rate" in text
    assert "actors/x/actor.toml:5: singing.formants: a: formant frequencies must rise" in text
    assert "actors/x/actor.toml:6: singing.colour: unknown key" in text
