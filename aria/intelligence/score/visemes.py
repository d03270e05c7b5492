"""Phonemes (IPA) → Preston Blair mouth shapes.

The ten shapes are the actors' created expressions of the same names (built
from ``ahh``, ``ohh``, ``smile_*`` and ``doubt_*``) and the actions of their
``Labial`` group: AI, E, O, U, etc, L, WQ, MBP, FV, rest. Rhubarb Lip Sync's
letters are the same set (A = MBP, B = etc, C = E, D = AI, E = O, F = U,
G = FV, H = L, X = rest). The table covers Italian, English, French and
German as espeak-ng and the Italian rules write them."""

from __future__ import annotations

import unicodedata

SHAPES: tuple[str, ...] = ("AI", "E", "O", "U", "etc", "L", "WQ", "MBP", "FV", "rest")
VOWEL_SHAPES = frozenset({"AI", "E", "O", "U"})
# how open a vowel shape is: the most open vowel of a syllable is the held one
OPENNESS = {"AI": 3, "O": 2, "E": 1, "U": 0}
RHUBARB = {"MBP": "A", "etc": "B", "E": "C", "AI": "D", "O": "E", "U": "F", "FV": "G", "L": "H", "rest": "X",
           "WQ": "F"}

_VOWELS = {
    # open and central: the wide "ahh"
    "a": "AI", "ɑ": "AI", "ɐ": "AI", "æ": "AI", "ʌ": "AI", "ɒ": "O", "ɶ": "AI",
    # front: spread lips
    "e": "E", "ɛ": "E", "i": "E", "ɪ": "E", "ə": "E", "ɜ": "E", "ɘ": "E", "ɨ": "E", "ɚ": "E", "ɝ": "E",
    "ɞ": "O",
    # back rounded
    "o": "O", "ɔ": "O", "ɵ": "O", "ø": "O", "œ": "O", "ɤ": "O",
    "u": "U", "ʊ": "U", "y": "U", "ʏ": "U", "ʉ": "U", "ɯ": "U",
}
_CONSONANTS = {
    "p": "MBP", "b": "MBP", "m": "MBP", "ɱ": "FV",
    "f": "FV", "v": "FV", "ʋ": "FV",
    "w": "WQ", "ʍ": "WQ", "ɥ": "WQ",
    "l": "L", "ɫ": "L", "ʎ": "L", "ɭ": "L", "θ": "L", "ð": "L",
}
# everything else (t d k ɡ s z ʃ ʒ tʃ dʒ ts dz n ɲ ŋ r ɾ ʁ ʀ ɹ j h x ç ʔ …) is "etc"


def _base(phoneme: str) -> str:
    decomposed = unicodedata.normalize("NFD", phoneme)
    return "".join(ch for ch in decomposed if not unicodedata.combining(ch) and ch not in "ˈˌːˑ\u200d\u0361")


def shape_of(phoneme: str) -> str:
    """The Preston Blair shape of one IPA phoneme; a diphthong (aɪ, eɪ, aʊ)
    takes its first, held part."""
    base = _base(phoneme)
    if not base:
        return "rest"
    if base in _CONSONANTS:
        return _CONSONANTS[base]
    if base[0] in _VOWELS:
        return _VOWELS[base[0]]
    if base[0] in _CONSONANTS:          # affricates and clusters written as one token
        return _CONSONANTS[base[0]]
    return "etc"


def diphthong_tail(phoneme: str) -> str | None:
    """The shape a diphthong glides to ("aɪ" → E, "aʊ" → U), when it differs."""
    base = _base(phoneme)
    if len(base) >= 2 and base[0] in _VOWELS and base[-1] in _VOWELS:
        tail = _VOWELS[base[-1]]
        return tail if tail != _VOWELS[base[0]] else None
    return None


def is_vowel_shape(shape: str) -> bool:
    return shape in VOWEL_SHAPES


def is_plosive(phoneme: str) -> bool:
    """Stops close the mouth first, so they get the full lead time."""
    return _base(phoneme)[:1] in ("p", "b", "t", "d", "k", "ɡ", "g", "c", "ʔ", "q")
