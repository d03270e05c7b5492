"""Lyrics → phonemes (IPA), one tuple of phonemes per sung syllable.

Italian is built in: its spelling is regular enough for rules (c/g before
e/i, gli, gn, sc, silent h, double consonants, apostrophes, vowel
sequences). Other languages go through the ``espeak-ng`` *program* (GPL: run
as a separate process, never imported), phonemizing whole words — one batch
for the whole score — and splitting the result at vowel groups onto the
score's syllables. Without espeak-ng a letter-based fallback is used, with
one clear warning per process."""

from __future__ import annotations

import functools
import logging
import shutil
import subprocess
import unicodedata
from collections.abc import Sequence

log = logging.getLogger(__name__)

Phonemes = tuple[str, ...]

VOWEL_LETTERS = set("aeiouɑɐæɛəɜɞɪɨʉʊʌɔœøɒɤɯɵɘʏɚɝɶy")
_DIACRITICS_DROP = "ˈˌːˑ\u200d\u0361\u035c-'"


def is_vowel(phoneme: str) -> bool:
    base = unicodedata.normalize("NFD", phoneme)
    base = "".join(ch for ch in base if ch not in _DIACRITICS_DROP and not unicodedata.combining(ch))
    return bool(base) and base[0] in VOWEL_LETTERS


# ---------------------------------------------------------------------------
# Italian

_IT_VOWELS = {"a": "a", "à": "a", "á": "a", "e": "e", "é": "e", "è": "ɛ", "i": "i", "ì": "i",
              "í": "i", "î": "i", "o": "o", "ó": "o", "ò": "ɔ", "u": "u", "ù": "u", "ú": "u"}
_IT_SIMPLE = {"b": "b", "d": "d", "f": "f", "l": "l", "m": "m", "n": "n", "p": "p", "r": "r",
              "s": "s", "t": "t", "v": "v", "z": "ts", "j": "j", "k": "k", "w": "w", "y": "i"}


class _ItalianLetters:
    """A word's letters, each with its syllable, and the context the rules read."""

    _FRONT = ("e", "é", "è", "i", "ì", "í", "î")
    _I = ("i", "ì", "í")

    def __init__(self, syllables: Sequence[str]):
        # apostrophes vanish: "ch'io" reads as "chio", "l'alba" as "lalba"
        self.letters = [(ch, index) for index, syllable in enumerate(syllables)
                        for ch in syllable.lower() if ch.isalpha() or ch == " "]

    def at(self, i: int) -> str:
        return self.letters[i][0] if 0 <= i < len(self.letters) else ""

    def front(self, i: int) -> bool:     # e or i (with accents) at i
        return self.at(i) in self._FRONT

    def vowel(self, i: int) -> bool:
        return self.at(i) in _IT_VOWELS

    def same_syllable(self, i: int, j: int) -> bool:
        return 0 <= j < len(self.letters) and self.letters[i][1] == self.letters[j][1]

    def velar(self, i: int) -> tuple[tuple[str, ...], int]:
        """c or g at ``i``: (phonemes, letters read)."""
        ch, at = self.at(i), self.at
        hard, soft = ("k", "tʃ") if ch == "c" else ("ɡ", "dʒ")
        if ch == "g" and at(i + 1) == "n":
            return ("ɲ",), 2
        if ch == "g" and at(i + 1) == "l" and at(i + 2) in self._I:
            # gli + vowel: the i only marks the ʎ ("figlio" → fiʎo)
            return ("ʎ",), 3 if self.vowel(i + 3) else 2
        if ch == "c" and at(i + 1) == "q":     # acqua: a geminate k
            return ("k",), 1
        if at(i + 1) == ch:
            # cc/gg: a geminate; before e/i its first half is the stop of tʃ/dʒ
            return (("t" if ch == "c" else "d") if self.front(i + 2) else hard,), 1
        if at(i + 1) == "h":
            return (hard,), 2
        if self.front(i + 1):
            # ci/gi + vowel: the i only softens ("cielo", "giorno", "ghiaccio")
            return (soft,), 2 if at(i + 1) == "i" and self.vowel(i + 2) else 1
        return (hard,), 1

    def sc(self, i: int) -> tuple[tuple[str, ...], int] | None:
        """s c at ``i`` before h or e/i; None: the s reads alone."""
        if self.at(i + 2) == "h":
            return ("s", "k"), 3
        if self.front(i + 2):
            return ("ʃ",), 3 if self.at(i + 2) == "i" and self.vowel(i + 3) else 2
        return None

    def vowel_sound(self, i: int) -> str:
        """The vowel at ``i``, or the glide it is. An unstressed i/u before
        another vowel of the same syllable is a glide: "chiaro" kjaro,
        "buono" bwɔno, "qua" kwa ("schiu" skju, "più" pju); u before i stays
        a vowel ("lui", "fui") except after q and g ("qui" kwi, "guida" gwida)."""
        ch, at = self.at(i), self.at
        glide = self.vowel(i + 1) and self.same_syllable(i, i + 1)
        if ch == "i" and glide and at(i + 1) not in self._I:
            return "j"
        if ch == "u" and glide and (at(i + 1) not in ("i", "ì", "í", "u") or at(i - 1) in ("q", "g")):
            return "w"
        if ch == "u" and at(i - 1) == "q" and self.vowel(i + 1):
            return "w"
        return _IT_VOWELS[ch]

    def read(self, i: int) -> tuple[tuple[str, ...], int]:
        """The phonemes the letters from ``i`` give, and how many letters they take."""
        ch = self.at(i)
        if ch in (" ", "h"):
            return (), 1                            # h is silent
        if ch in ("c", "g"):
            return self.velar(i)
        if ch == "s" and self.at(i + 1) == "c":
            found = self.sc(i)
            if found is not None:
                return found
        if ch == "q":
            return ("k",), 1
        if ch == "x":
            return ("k", "s"), 1
        if ch in _IT_VOWELS:
            return (self.vowel_sound(i),), 1
        if ch in _IT_SIMPLE:
            return (_IT_SIMPLE[ch],), 1
        # a letter Italian does not use (a foreign name): spell it out
        return tuple(_letters_word(ch)), 1


def italian_syllables(syllables: Sequence[str]) -> list[Phonemes]:
    """Phonemes of one Italian word given as its sung syllables ("gno", "cchi").

    Rules act on the whole word (a ``c`` at the end of one syllable reads
    the next one's vowel) and every phoneme stays with the syllable of the
    letter that starts it, so "cit"+"tà" gives (tʃ i t)(t a)."""
    word = _ItalianLetters(syllables)
    out: list[list[str]] = [[] for _ in syllables]
    i = 0
    while i < len(word.letters):
        phonemes, taken = word.read(i)
        out[word.letters[i][1]].extend(phonemes)
        i += taken
    return [tuple(p) for p in out]


def italian_word(word: str) -> Phonemes:
    """Phonemes of one Italian word (no syllable split)."""
    return italian_syllables([word])[0]


# ---------------------------------------------------------------------------
# letter-based fallback (any language, no program needed)

_FALLBACK_MULTI = (("sch", ("ʃ",)), ("tch", ("tʃ",)), ("ch", ("ʃ",)), ("sh", ("ʃ",)), ("th", ("θ",)),
                   ("ph", ("f",)), ("qu", ("k", "w")), ("ck", ("k",)), ("ng", ("ŋ",)), ("ou", ("u",)),
                   ("oo", ("u",)), ("ee", ("i",)), ("ea", ("i",)), ("ai", ("e",)), ("ay", ("e",)),
                   ("ei", ("aɪ",)), ("au", ("o",)), ("eu", ("ø",)), ("oi", ("w", "a")), ("ie", ("i",)),
                   ("wh", ("w",)), ("gn", ("ɲ",)))
_FALLBACK_SINGLE = {"a": "a", "à": "a", "â": "a", "á": "a", "ä": "ɛ", "e": "e", "é": "e", "è": "ɛ",
                    "ê": "ɛ", "ë": "e", "i": "i", "î": "i", "ï": "i", "í": "i", "ì": "i", "o": "o",
                    "ô": "o", "ó": "o", "ò": "ɔ", "ö": "ø", "u": "u", "û": "u", "ù": "u", "ú": "u",
                    "ü": "y", "y": "i", "b": "b", "c": "k", "ç": "s", "d": "d", "f": "f", "g": "ɡ",
                    "h": "", "j": "ʒ", "k": "k", "l": "l", "m": "m", "n": "n", "ñ": "ɲ", "p": "p",
                    "q": "k", "r": "r", "s": "s", "ß": "s", "t": "t", "v": "v", "w": "w", "x": "ks",
                    "z": "z", "œ": "ø", "æ": "e"}


def _letters_word(text: str) -> Phonemes:
    s = text.lower()
    out: list[str] = []
    i = 0
    while i < len(s):
        for multi, phs in _FALLBACK_MULTI:
            if s.startswith(multi, i):
                out.extend(phs)
                i += len(multi)
                break
        else:
            ch = s[i]
            ph = _FALLBACK_SINGLE.get(ch)
            if ph is None:
                ph = _FALLBACK_SINGLE.get(unicodedata.normalize("NFD", ch)[0], "")
            if ph == "ks":
                out.extend(("k", "s"))
            elif ph:
                out.append(ph)
            i += 1
    return tuple(out)


def letter_syllables(syllables: Sequence[str], language: str = "") -> list[Phonemes]:
    """Spelling read letter by letter, per syllable. French final
    consonants are mostly silent ("doux", "tout", "viens"), so they go."""
    out = [_letters_word(s) for s in syllables]
    if language == "fr" and syllables:
        last = syllables[-1].lower().rstrip("'")
        trimmed = last.rstrip("sxtdzp")
        if trimmed != last and any(ch in "aeiouyéèêàâîôûœ" for ch in trimmed):
            out[-1] = _letters_word(trimmed)
    return out


# ---------------------------------------------------------------------------
# espeak-ng as a separate program

ESPEAK_VOICES = {"fr": "fr", "en": "en-gb", "de": "de", "es": "es", "pt": "pt", "la": "la",
                 "ru": "ru", "cs": "cs", "it": "it"}


@functools.cache
def espeak_program() -> str | None:
    return shutil.which("espeak-ng")


_warned: set[str] = set()


def _warn_once(key: str, message: str) -> None:
    if key not in _warned:
        _warned.add(key)
        log.warning(message)


def espeak_words(words: Sequence[str], language: str, program: str | None = None) -> list[Phonemes] | None:
    """IPA phonemes of each word, one espeak-ng run for all of them; None
    when the program is missing or fails."""
    program = program or espeak_program()
    if program is None or not words:
        return None if program is None else []
    voice = ESPEAK_VOICES.get(language, language)
    text = "\n".join(w.replace("\n", " ") for w in words) + "\n"
    try:
        proc = subprocess.run([program, "-q", "--ipa", "--sep=_", "-v", voice], input=text,
                              capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if proc.returncode != 0:
        return None
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    if len(lines) != len(words):
        return None           # espeak joined or split clauses: the caller goes word by word
    return [_parse_espeak(line) for line in lines]


def _parse_espeak(line: str) -> Phonemes:
    out: list[str] = []
    # language-switch markers such as "(en)" are not sounds
    clean, depth = [], 0
    for ch in line:
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth = max(0, depth - 1)
        elif depth == 0:
            clean.append(ch)
    for token in "".join(clean).replace(" ", "_").split("_"):
        token = "".join(ch for ch in token if ch not in _DIACRITICS_DROP).replace("g", "ɡ")
        if token:
            out.append(token)
    return tuple(out)


def _vowel_groups(phonemes: Phonemes) -> list[tuple[int, int]]:
    """(start, end) index ranges of runs of vowels."""
    groups: list[tuple[int, int]] = []
    i = 0
    while i < len(phonemes):
        if is_vowel(phonemes[i]):
            j = i
            while j < len(phonemes) and is_vowel(phonemes[j]):
                j += 1
            groups.append((i, j))
            i = j
        else:
            i += 1
    return groups


def split_at_vowels(phonemes: Phonemes, count: int) -> list[Phonemes] | None:
    """Share a word's phonemes among ``count`` syllables, one vowel group
    each (consonants before a group go with it, the last coda with the last
    syllable; extra groups join the last syllable). None when the word has
    fewer vowel groups than syllables."""
    groups = _vowel_groups(phonemes)
    if count <= 0 or len(groups) < count:
        return None
    out: list[Phonemes] = []
    start = 0
    for k in range(count):
        if k == count - 1:
            out.append(tuple(phonemes[start:]))
        else:
            end = groups[k][1]
            # consonants between two groups open the next syllable
            out.append(tuple(phonemes[start:end]))
            start = end
    return out


class Phonemizer:
    """Turns words (lists of sung syllables) into phonemes per syllable."""

    def __init__(self, language: str, use_espeak: bool = True):
        self.language = (language or "it").lower()[:2]
        self.program = espeak_program() if use_espeak else None
        self.method = "rules" if self.language == "it" else ("espeak-ng" if self.program else "letters")
        if self.method == "letters":
            _warn_once(self.language, f"espeak-ng not found: {self.language!r} lyrics are read letter by "
                                      f"letter, so mouth shapes will be rough (install espeak-ng)")

    def words(self, words: Sequence[Sequence[str]]) -> list[list[Phonemes]]:
        if self.method == "rules":
            return [italian_syllables(w) for w in words]
        if self.method == "letters":
            return [letter_syllables(w, self.language) for w in words]
        texts = [" ".join(w) if any(" " in s for s in w) else "".join(w) for w in words]
        whole = espeak_words(texts, self.language, self.program)
        if whole is None:
            whole = [espeak_words([t], self.language, self.program) or [()] for t in texts]
            whole = [w[0] if w else () for w in whole]
        result: list[list[Phonemes] | None] = []
        redo: list[int] = []
        for i, (w, ph) in enumerate(zip(words, whole)):
            parts = split_at_vowels(ph, len(w))
            result.append(parts)
            if parts is None:
                redo.append(i)
        if redo:
            # fewer vowels than sung syllables (French mute e, "t'ai-me-rai"):
            # phonemize those words syllable by syllable, in one more batch
            syllables = [s for i in redo for s in words[i]]
            each = espeak_words(syllables, self.language, self.program)
            if each is None:
                each = [(espeak_words([s], self.language, self.program) or [()])[0] for s in syllables]
            k = 0
            for i in redo:
                parts = []
                for s in words[i]:
                    ph = each[k]
                    k += 1
                    if not any(is_vowel(p) for p in ph):
                        ph = _letters_word(s) or ph
                    parts.append(ph)
                result[i] = parts
        return [r if r is not None else letter_syllables(w, self.language) for r, w in zip(result, words)]
