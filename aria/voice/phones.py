"""Phonemes (IPA, as the lip-sync's phonemizer writes them) → what the
synthesizer does with them: formant targets and voicing for vowels and
sonorants, noise bands for fricatives and bursts, closures for stops.

Values are textbook acoustic phonetics (Stevens, *Acoustic Phonetics*;
Ladefoged & Johnson, *A Course in Phonetics*): /s/ is noise above 4 kHz,
/ʃ/ from 2 kHz, /f/ weak and flat; stops are a closure and a burst whose
place sits low for /p/, mid for /k/, high for /t/; nasals a low murmur
with the upper formants damped; /l/ low F1 with F2 near 1.3 kHz; the
Italian /r/ a voiced tap or two."""

from __future__ import annotations

import unicodedata
from dataclasses import dataclass

from aria.voice.types import Formants, VoiceType

# noise bands: (low Hz, high Hz) of a band-pass filter, and a level — a
# sibilant some 10 dB (RMS) under a loud vowel, bursts and /f/ weaker still
BANDS: dict[str, tuple[float, float, float]] = {
    "s": (4200.0, 9500.0, 0.17),
    "sh": (1900.0, 6000.0, 0.14),
    "f": (1200.0, 9000.0, 0.05),
    "h": (600.0, 5500.0, 0.05),
    "x": (1300.0, 4200.0, 0.08),
    "p": (250.0, 1800.0, 0.12),
    "t": (2800.0, 8500.0, 0.14),
    "k": (1300.0, 3600.0, 0.15),
}
BAND_NAMES: tuple[str, ...] = tuple(BANDS)


@dataclass(frozen=True)
class Part:
    """A constant stretch of one phone: a fraction of its length, what the
    voice does (``voicing`` 0–1, formants or None for the neighbouring
    vowel's, a noise band and its level) and a burst when it ends."""

    share: float
    voicing: float
    formants: Formants | None = None
    band: str | None = None
    noise: float = 0.0
    burst: str | None = None      # a stop released at the end of this part
    taps: int = 0                 # a trilled /r/: the voicing dips this many times


# vowels: blends of the voice's five table vowels (weights), F2 scaled for
# rounded front vowels (ø, y) and central ones
_VOWEL_MIX: dict[str, tuple[dict[str, float], float]] = {
    "a": ({"a": 1.0}, 1.0), "ɑ": ({"a": 0.8, "o": 0.2}, 1.0), "ɐ": ({"a": 0.7, "e": 0.3}, 1.0),
    "æ": ({"a": 0.6, "e": 0.4}, 1.0), "ʌ": ({"a": 0.6, "o": 0.4}, 1.0), "ɒ": ({"a": 0.4, "o": 0.6}, 1.0),
    "e": ({"e": 1.0}, 1.0), "ɛ": ({"e": 0.55, "a": 0.45}, 1.0), "ɪ": ({"i": 0.55, "e": 0.45}, 1.0),
    "i": ({"i": 1.0}, 1.0), "ə": ({"e": 0.4, "a": 0.3, "o": 0.3}, 1.0), "ɜ": ({"e": 0.5, "a": 0.3, "o": 0.2}, 0.95),
    "ɚ": ({"e": 0.5, "o": 0.5}, 0.9), "ɘ": ({"e": 0.6, "o": 0.4}, 1.0), "ɨ": ({"i": 0.6, "u": 0.4}, 1.0),
    "o": ({"o": 1.0}, 1.0), "ɔ": ({"o": 0.6, "a": 0.4}, 1.0), "ø": ({"e": 0.7, "o": 0.3}, 0.82),
    "œ": ({"e": 0.5, "a": 0.3, "o": 0.2}, 0.85), "ɵ": ({"o": 0.6, "e": 0.4}, 0.95), "ɤ": ({"o": 0.7, "e": 0.3}, 1.0),
    "u": ({"u": 1.0}, 1.0), "ʊ": ({"u": 0.6, "o": 0.4}, 1.0), "y": ({"i": 1.0}, 0.8), "ʏ": ({"i": 0.6, "e": 0.4}, 0.82),
    "ʉ": ({"u": 0.6, "i": 0.4}, 1.0), "ɯ": ({"u": 0.7, "e": 0.3}, 1.0),
}

# sonorant formants (tenor-ish, scaled by the voice's /a/ F1 ratio)
_NASAL = {"m": (280, 1100, 2300), "n": (280, 1600, 2600), "ɲ": (280, 2000, 2800), "ŋ": (280, 2300, 2900),
          "ɱ": (280, 1200, 2400)}
_LIQUID = {"l": (360, 1300, 2700), "ʎ": (300, 2000, 2800), "ɫ": (380, 900, 2600), "r": (450, 1300, 1800),
           "ɾ": (450, 1300, 1800), "ɹ": (400, 1100, 1600), "ʁ": (500, 1200, 2300), "ʀ": (500, 1200, 2300)}
_GLIDE = {"j": "i", "w": "u", "ɥ": "i", "ʋ": "u"}

_MULTI = ("tʃ", "dʒ", "ts", "dz", "tɕ", "dʑ", "pf")      # affricates written as one token
_DROP = "ˈˌːˑ\u200d\u0361\u035c-'ʰʲʷ̃"


def base(phoneme: str) -> str:
    decomposed = unicodedata.normalize("NFD", phoneme)
    return "".join(ch for ch in decomposed if not unicodedata.combining(ch) and ch not in _DROP)


def split(token: str) -> list[str]:
    """One placed token (a merged geminate "tt", a cluster "nt", an
    affricate "tʃ") → its phonemes."""
    text = base(token).replace("g", "ɡ")
    out: list[str] = []
    i = 0
    while i < len(text):
        for multi in _MULTI:
            if text.startswith(multi, i):
                out.append(multi)
                i += len(multi)
                break
        else:
            out.append(text[i])
            i += 1
    return out


def is_vowel(phoneme: str) -> bool:
    b = base(phoneme)
    return bool(b) and b[0] in _VOWEL_MIX


def vowel_formants(voice: VoiceType, phoneme: str) -> Formants:
    """The formants of a vowel for ``voice`` (a diphthong: its first part;
    an unknown vowel: /a/)."""
    b = base(phoneme)
    mix, f2 = _VOWEL_MIX.get(b[:1], ({"a": 1.0}, 1.0))
    out = []
    for i in range(5):
        f = sum(w * voice.formants[v][i][0] for v, w in mix.items())
        bw = sum(w * voice.formants[v][i][1] for v, w in mix.items())
        out.append((f * (f2 if i == 1 else 1.0), bw))
    return tuple(out)


def vowel_label(phoneme: str) -> str:
    """The nearest of the five table vowels (for tests and reports)."""
    mix, _ = _VOWEL_MIX.get(base(phoneme)[:1], ({"a": 1.0}, 1.0))
    return max(mix, key=mix.get) if mix else "a"


def _sonorant(voice: VoiceType, f123: tuple[float, float, float], bw: tuple[float, float, float]) -> Formants:
    scale = voice.formants["a"][0][0] / 650.0 * 0.5 + 0.5       # a soprano's tract is shorter
    upper = voice.formants["a"][3:]
    return tuple((f * scale, b) for f, b in zip(f123, bw)) + tuple((f, b * 2.5) for f, b in upper)


def parts(voice: VoiceType, phoneme: str) -> tuple[Part, ...]:
    """What one consonant phoneme is, as parts of its length."""
    p = base(phoneme).replace("g", "ɡ")
    voiceless_stops = {"p": "p", "t": "t", "k": "k", "c": "k", "q": "k", "ʔ": None}
    voiced_stops = {"b": "p", "d": "t", "ɡ": "k", "ɟ": "k"}
    bar = _sonorant(voice, (200, 900, 2400), (80, 400, 600))     # the voice bar under a voiced closure
    if p in voiceless_stops:
        return (Part(1.0, 0.0, burst=voiceless_stops[p]),)
    if p in voiced_stops:
        return (Part(1.0, 0.22, bar, burst=voiced_stops[p]),)
    affricates = {"tʃ": ("t", "sh", 0.0), "dʒ": ("t", "sh", 0.3), "ts": ("t", "s", 0.0), "dz": ("t", "s", 0.3),
                  "tɕ": ("t", "sh", 0.0), "dʑ": ("t", "sh", 0.3), "pf": ("p", "f", 0.0)}
    if p in affricates:
        stop, band, voiced = affricates[p]
        return (Part(0.45, voiced * 0.7, bar if voiced else None, burst=stop),
                Part(0.55, voiced, bar if voiced else None, band, 1.0))
    # voiced fricatives: a weak murmur under the noise (some 10 dB under a vowel)
    fricatives = {"s": ("s", 0.0), "z": ("s", 0.3), "ʃ": ("sh", 0.0), "ʒ": ("sh", 0.3), "f": ("f", 0.0),
                  "v": ("f", 0.32), "θ": ("f", 0.0), "ð": ("f", 0.3), "h": ("h", 0.0), "x": ("x", 0.0),
                  "ç": ("sh", 0.0), "χ": ("x", 0.0), "ɣ": ("x", 0.3), "ɕ": ("sh", 0.0), "ʑ": ("sh", 0.3),
                  "β": ("f", 0.35)}
    if p in fricatives:
        band, voiced = fricatives[p]
        level = 0.6 if voiced else 1.0
        formants = None if p == "h" else (bar if voiced else None)
        return (Part(1.0, voiced, formants, band, level),)
    if p in _NASAL:
        return (Part(1.0, 0.55, _sonorant(voice, _NASAL[p], (90, 300, 350))),)
    if p in ("r", "ɾ", "ʀ"):
        return (Part(1.0, 0.75, _sonorant(voice, _LIQUID[p], (100, 180, 250)), taps=2 if p == "r" else 1),)
    if p in _LIQUID:
        return (Part(1.0, 0.75, _sonorant(voice, _LIQUID[p], (90, 150, 250))),)
    if p in _GLIDE:
        return (Part(1.0, 0.85, vowel_formants(voice, _GLIDE[p])),)
    if p and p[0] in _VOWEL_MIX:
        return (Part(1.0, 1.0, vowel_formants(voice, p)),)
    return (Part(1.0, 0.5, _sonorant(voice, (400, 1500, 2500), (120, 250, 300))),)

