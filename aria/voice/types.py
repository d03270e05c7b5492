"""Voice types: what an actor's singing voice is (range, formants, vibrato,
breathiness), from the ``[singing]`` table of its ``actor.toml`` over a
preset for its ``voice`` (tenor, soprano, …).

The vowel formants of the presets are the five-formant values for sung
vowels in the Csound manual's "Formant values" appendix (the CHANT/FOF
tradition of IRCAM): frequency and bandwidth of F1–F5 for /a e i o u/ per
voice. Baritone, mezzo and alto are not in that table: they are the nearest
voice's formants, scaled (see :data:`PRESETS`)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from types import MappingProxyType
from collections.abc import Mapping
from typing import Any

from aria.errors import FileError, Problem

VOWELS = ("a", "e", "i", "o", "u")
Formants = tuple[tuple[float, float], ...]      # ((F1, B1), … (F5, B5)), Hz

_CSOUND_TENOR: dict[str, Formants] = {
    "a": ((650, 80), (1080, 90), (2650, 120), (2900, 130), (3250, 140)),
    "e": ((400, 70), (1700, 80), (2600, 100), (3200, 120), (3580, 120)),
    "i": ((290, 40), (1870, 90), (2800, 100), (3250, 120), (3540, 120)),
    "o": ((400, 40), (800, 80), (2600, 100), (2800, 120), (3000, 120)),
    "u": ((350, 40), (600, 60), (2700, 100), (2900, 120), (3300, 120)),
}
_CSOUND_SOPRANO: dict[str, Formants] = {
    "a": ((800, 80), (1150, 90), (2900, 120), (3900, 130), (4950, 140)),
    "e": ((350, 60), (2000, 100), (2800, 120), (3600, 150), (4950, 200)),
    "i": ((270, 60), (2140, 90), (2950, 100), (3900, 120), (4950, 120)),
    "o": ((450, 70), (800, 80), (2830, 100), (3800, 130), (4950, 135)),
    "u": ((325, 50), (700, 60), (2700, 170), (3800, 180), (4950, 200)),
}
_CSOUND_BASS: dict[str, Formants] = {
    "a": ((600, 60), (1040, 70), (2250, 110), (2450, 120), (2750, 130)),
    "e": ((400, 40), (1620, 80), (2400, 100), (2800, 120), (3100, 120)),
    "i": ((250, 60), (1750, 90), (2600, 100), (3050, 120), (3340, 120)),
    "o": ((400, 40), (750, 80), (2400, 100), (2600, 120), (2900, 120)),
    "u": ((350, 40), (600, 80), (2400, 100), (2675, 120), (2950, 120)),
}


def _scaled(table: dict[str, Formants], k: float) -> dict[str, Formants]:
    return {v: tuple((f * k, b) for f, b in fs) for v, fs in table.items()}


@dataclass(frozen=True)
class VoiceType:
    """One singing voice. Pitches are MIDI numbers; ``formants`` maps each
    of /a e i o u/ to five (frequency, bandwidth) pairs in Hz."""

    name: str
    low: int                       # lowest note sung (lower ones go up an octave)
    high: int                      # highest note sung
    formants: Mapping[str, Formants]
    vibrato_rate: float = 5.5      # Hz
    vibrato_cents: float = 50.0    # ± cents at full depth
    vibrato_delay: float = 0.30    # s after a note's start before the vibrato begins
    breathiness: float = 0.06      # aspiration noise beside the voiced sound (0–1)
    tilt: float = 1.0              # source slope: harmonic k at k^-tilt (−6 dB/octave at 1)
    brightness: float = 9000.0     # Hz: no harmonic above this

    def vowel(self, name: str) -> Formants:
        return self.formants[name]


PRESETS: Mapping[str, VoiceType] = MappingProxyType({
    "tenor": VoiceType("tenor", 48, 72, MappingProxyType(_CSOUND_TENOR), 5.6, 50.0, 0.30, 0.05, 1.0),
    "soprano": VoiceType("soprano", 60, 84, MappingProxyType(_CSOUND_SOPRANO), 5.8, 55.0, 0.28, 0.08, 1.05,
                         11000.0),
    "bass": VoiceType("bass", 40, 64, MappingProxyType(_CSOUND_BASS), 5.2, 45.0, 0.35, 0.04, 0.95),
    # between the table's bass and tenor
    "baritone": VoiceType("baritone", 43, 67, MappingProxyType(_scaled(_CSOUND_TENOR, 0.96)), 5.4, 48.0, 0.32,
                          0.05, 1.0),
    # a lower soprano
    "mezzo": VoiceType("mezzo", 57, 79, MappingProxyType(_scaled(_CSOUND_SOPRANO, 0.95)), 5.7, 55.0, 0.28, 0.08,
                       1.05, 10000.0),
    "alto": VoiceType("alto", 53, 77, MappingProxyType(_scaled(_CSOUND_SOPRANO, 0.92)), 5.6, 52.0, 0.30, 0.08,
                      1.05, 10000.0),
})

_NOTE_NAMES = {"c": 0, "d": 2, "e": 4, "f": 5, "g": 7, "a": 9, "b": 11}
_SINGING_KEYS = {"preset", "range", "vibrato_rate", "vibrato_cents", "vibrato_delay", "breathiness", "tilt",
                 "brightness", "formants"}


def note_number(name: str) -> int:
    """``"C4"`` → 60, ``"F#3"`` → 54, ``"Bb4"`` → 70 (scientific pitch names)."""
    text = name.strip()
    if len(text) < 2 or text[0].lower() not in _NOTE_NAMES:
        raise ValueError(f"not a note name: {name!r} (like C4, F#3, Bb4)")
    pitch = _NOTE_NAMES[text[0].lower()]
    rest = text[1:]
    while rest and rest[0] in "#b":
        pitch += 1 if rest[0] == "#" else -1
        rest = rest[1:]
    try:
        octave = int(rest)
    except ValueError:
        raise ValueError(f"not a note name: {name!r} (like C4, F#3, Bb4)") from None
    return pitch + 12 * (octave + 1)


def preset(voice: str | None) -> VoiceType:
    """The preset for an actor's ``voice`` string (unknown or empty: tenor)."""
    return PRESETS.get((voice or "").strip().lower(), PRESETS["tenor"])


def parse_singing(table: Any, voice: str | None, path: str, line_of) -> VoiceType:
    """The voice type from an actor's ``[singing]`` table (``line_of(key)``
    gives a key's line for messages). Every mistake at once, as
    ``path:line: message``."""
    problems: list[Problem] = []
    if table is None:
        return preset(voice)
    if not isinstance(table, dict):
        raise FileError.single(path, line_of("singing"), "singing must be a table ([singing])")

    def bad(key: str, message: str) -> None:
        problems.append(Problem(path, line_of(key), f"singing.{key}: {message}"))

    for key in table:
        if key not in _SINGING_KEYS:
            bad(key, f"unknown key (expected one of: {', '.join(sorted(_SINGING_KEYS))})")
    name = table.get("preset", voice)
    if not isinstance(name, str) or name.strip().lower() not in PRESETS:
        bad("preset", f"no voice preset {name!r} (presets: {', '.join(PRESETS)})")
        name = voice
    base = preset(name)
    changes: dict[str, Any] = {}
    if "range" in table:
        value = table["range"]
        try:
            if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, str) for v in value)):
                raise ValueError('range must be two note names, like ["C3", "C5"]')
            low, high = (note_number(v) for v in value)
            if high - low < 12:
                raise ValueError("range must span at least an octave")
            changes.update(low=low, high=high)
        except ValueError as exc:
            bad("range", str(exc))
    limits = {"vibrato_rate": (0.0, 9.0), "vibrato_cents": (0.0, 150.0), "vibrato_delay": (0.0, 5.0),
              "breathiness": (0.0, 1.0), "tilt": (0.3, 2.5), "brightness": (2000.0, 20000.0)}
    for key, (lo, hi) in limits.items():
        if key in table:
            value = table[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
                bad(key, f"must be a number from {lo:g} to {hi:g}, not {value!r}")
            else:
                changes[key] = float(value)
    if "formants" in table:
        formants = dict(base.formants)
        given = table["formants"]
        if not isinstance(given, dict):
            bad("formants", "must be a table of vowels ([singing.formants])")
        else:
            for vowel, value in given.items():
                if vowel not in VOWELS:
                    bad("formants", f"unknown vowel {vowel!r} (vowels: {', '.join(VOWELS)})")
                    continue
                try:
                    formants[vowel] = _formant_list(value, formants[vowel])
                except ValueError as exc:
                    bad("formants", f"{vowel}: {exc}")
        changes["formants"] = MappingProxyType(formants)
    if problems:
        raise FileError(problems)
    return replace(base, **changes)


def _formant_list(value: Any, old: Formants) -> Formants:
    """``[F1, F2, …]`` (bandwidths kept) or ``[[F1, B1], …]``, rising, 1–5 of them."""
    if not isinstance(value, list) or not 1 <= len(value) <= 5:
        raise ValueError("give 1 to 5 formants: [F1, F2, …] or [[F1, B1], …] in Hz")
    out = list(old)
    for i, item in enumerate(value):
        pair = item if isinstance(item, list) else [item, old[i][1]]
        if len(pair) != 2 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in pair):
            raise ValueError(f"formant {i + 1} must be a frequency or [frequency, bandwidth]")
        f, b = float(pair[0]), float(pair[1])
        if not (80.0 <= f <= 8000.0 and 20.0 <= b <= 1000.0):
            raise ValueError(f"formant {i + 1}: frequency 80–8000 Hz, bandwidth 20–1000 Hz")
        out[i] = (f, b)
    if any(out[i][0] >= out[i + 1][0] for i in range(len(out) - 1)):
        raise ValueError("formant frequencies must rise")
    return tuple(out)

