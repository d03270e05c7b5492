"""Sung syllables → Preston Blair mouth shapes, timed like a singer.

Two steps, so that the conductor can change the tempo at any moment:

1. :func:`compile_part` (beats only): syllables found from the notes (a note
   without a lyric continues the vowel: a melisma), words phonemized, each
   syllable split into the consonants sung *before* its onset (the previous
   syllable's coda and its own onset), its vowel shapes, and rests long
   enough to close the mouth. Vowel onsets are beats, consonant lengths are
   milliseconds. The result is immutable and cacheable.
2. :class:`MouthPlacer` (seconds): given the clock's ``time_of(beat)`` *at
   the moment of placing*, puts the vowel on the note's onset, the
   consonants back to back before it (about 70–100 ms each, squeezed — never
   below 40 ms — only where the previous vowel needs its minimum, dropping
   the least visible when even that does not fit), diphthong tails and
   elided vowels around the held vowel, and the rest shape on rests. The
   score player calls it event by event just before each is due;
   :func:`realize` runs it over a whole track for export and tests.

Singing practice (UTAU/OpenUtau, Rhubarb's timing rules): the vowel starts
on the note; consonants go before it; no shape shorter than ~70 ms except
squeezed consonants and notes that are themselves shorter; pauses under
120 ms hold the mouth, longer ones relax it."""

from __future__ import annotations

import dataclasses
import math
import unicodedata
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from aria.intelligence.score.musicxml import Score, SungNote, VocalPart
from aria.intelligence.score.phonemes import Phonemes, Phonemizer, is_vowel
from aria.intelligence.score.visemes import OPENNESS, diphthong_tail, is_plosive, shape_of

MIN_SHAPE = 0.070          # s: the shortest shape anyone can read
MIN_CONSONANT = 0.040      # s: a consonant squeezed by fast notes
PLOSIVE_MS = 95.0          # stops close first: the full lead
CONSONANT_MS = 80.0
GLIDE_S = 0.085            # an elided vowel or a diphthong's tail
REST_HOLD = 0.120          # s: shorter pauses hold the mouth as it is
_PRIORITY = {"MBP": 4, "FV": 3, "WQ": 3, "L": 2, "etc": 1}
# the vowel a shape stands for, where a syllable made by hand names no phonemes
SHAPE_SOUND = {"AI": "a", "E": "e", "O": "o", "U": "u", "etc": "ə"}


@dataclass(frozen=True)
class Consonant:
    shape: str
    ms: float               # nominal length, milliseconds
    phoneme: str = ""


@dataclass(frozen=True)
class Syllable:
    """A sung syllable: the vowel starts at ``beat`` and holds to ``end``
    (through ties and melismas); ``lead`` is sung before ``beat``."""

    beat: float
    end: float
    text: str
    phonemes: Phonemes
    lead: tuple[Consonant, ...]
    vowels: tuple[str, ...]      # vowel shapes in order (elided vowels, diphthong tails)
    held: int                    # which of them is held
    notes: tuple[float, ...]     # onsets of its notes (more than one: a melisma)
    bar: int
    sounds: tuple[str, ...] = ()  # the vowel phoneme of each of ``vowels`` (what the voice sings)

    kind = "syllable"


@dataclass(frozen=True)
class Silence:
    """A rest long enough to close the mouth; ``lead`` is the coda before it."""

    beat: float
    end: float
    lead: tuple[Consonant, ...]

    kind = "silence"


Event = Syllable | Silence


@dataclass(frozen=True)
class LipTrack:
    part: str
    language: str
    method: str                  # rules, espeak-ng or letters
    events: tuple[Event, ...]

    @property
    def syllables(self) -> tuple[Syllable, ...]:
        return tuple(e for e in self.events if isinstance(e, Syllable))


@dataclass(frozen=True)
class Placed:
    """One mouth shape on the timeline, seconds."""

    shape: str
    start: float
    kind: str                    # consonant, vowel, rest
    event: int                   # index of the event it belongs to
    phoneme: str = ""            # what is sung there (IPA): the voice reads the same placements


@dataclass(frozen=True)
class MouthCue:
    start: float
    end: float
    value: str
    kind: str


# ---------------------------------------------------------------------------
# step 1: beats


def _words(notes: Sequence[SungNote]) -> list[list[int]]:
    """Indices of syllable-bearing notes grouped into words by ``syllabic``."""
    words: list[list[int]] = []
    open_word = False
    for i, n in enumerate(notes):
        if not n.text:
            continue
        s = n.syllabic or "single"
        if s in ("begin", "single") or not open_word or not words:
            words.append([i])
        else:
            words[-1].append(i)
        open_word = s in ("begin", "middle")
    return words


def _consonants(phonemes: Sequence[str]) -> list[Consonant]:
    return [Consonant(shape_of(p), PLOSIVE_MS if is_plosive(p) else CONSONANT_MS, p) for p in phonemes]


def _merge(consonants: Sequence[Consonant]) -> tuple[Consonant, ...]:
    """Equal neighbouring shapes read as one (a geminate, "nt" → etc)."""
    out: list[Consonant] = []
    for c in consonants:
        if out and out[-1].shape == c.shape:
            prev = out[-1]
            out[-1] = Consonant(c.shape, min(100.0, max(prev.ms, c.ms) + 15.0), prev.phoneme + c.phoneme)
        else:
            out.append(c)
    return tuple(out)


def letter_vowels(text: str) -> list[str]:
    """The vowels a word's letters spell (accents dropped): what is sung of
    a word the phonemizer cannot read."""
    plain = unicodedata.normalize("NFD", text.lower())
    return [ch for ch in plain if ch in "aeiou"] or ["ə"]     # none at all ("Hmm"): a hum


def unreadable(track: LipTrack) -> list[Syllable]:
    """The syllables whose phonemes have no vowel (sung on their letters' vowels)."""
    return [e for e in track.syllables if e.text and not split_syllable(e.phonemes)[1]]


def split_syllable(phonemes: Phonemes) -> tuple[list[str], list[str], list[str]]:
    """(onset consonants, vowels, coda consonants); consonants between two
    vowels of one syllable (rare: an elision over a consonant) are dropped
    from the shapes, the vowels kept."""
    idx = [i for i, p in enumerate(phonemes) if is_vowel(p)]
    if not idx:
        return list(phonemes), [], []
    return list(phonemes[:idx[0]]), [phonemes[i] for i in idx], list(phonemes[idx[-1] + 1:])


def vowel_shapes(vowels: Sequence[str]) -> tuple[tuple[str, ...], int]:
    """Shapes of a syllable's vowels (diphthong tails added, equal
    neighbours merged) and the index of the held one: the most open."""
    shapes, _, held = vowel_sounds(vowels)
    return shapes, held


def vowel_sounds(vowels: Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...], int]:
    """:func:`vowel_shapes` with the phoneme sung on each shape (a
    diphthong's tail: its last vowel)."""
    shapes: list[str] = []
    sounds: list[str] = []
    for v in vowels:
        tail = diphthong_tail(v)
        letters = [ch for ch in v if unicodedata.category(ch) == "Ll"]
        for s, sound in ((shape_of(v), v), (tail, letters[-1] if tail and letters else "")):
            if s and (not shapes or shapes[-1] != s):
                shapes.append(s)
                sounds.append(sound)
    if not shapes:
        shapes, sounds = ["etc"], ["ə"]     # a syllable with no vowel ("hm"): a half-open mouth
    held = max(range(len(shapes)), key=lambda i: (OPENNESS.get(shapes[i], -1), -i))
    return tuple(shapes), tuple(sounds), held


def compile_part(part: VocalPart, phonemizer: Phonemizer, bpm_at: Callable[[float], float],
                 rest_hold: float = REST_HOLD) -> LipTrack:
    """The lip-sync events of one vocal part, in beats. A part without any
    lyric is sung on "a", a note a syllable; a syllable the phonemizer finds
    no vowel in is sung on the vowels of its letters."""
    notes = part.notes
    if notes and not any(n.text for n in notes):
        notes = tuple(dataclasses.replace(n, text="a", syllabic="single") for n in notes)
    words = _words(notes)
    texts = [[notes[i].text or "" for i in w] for w in words]
    phon = phonemizer.words(texts)
    by_note: dict[int, Phonemes] = {}
    for w, ph in zip(words, phon):
        for i, p in zip(w, ph):
            by_note[i] = p

    # syllables over notes: a lyric starts one; a note without a lyric
    # continues it if it follows without a gap, else re-sings its vowel
    groups: list[tuple[int, list[int]]] = []      # (index of the lyric note or -1, note indices)
    for i, n in enumerate(notes):
        if n.text:
            groups.append((i, [i]))
        elif groups and abs(notes[groups[-1][1][-1]].end - n.beat) < 1e-6:
            groups[-1][1].append(i)
        elif groups:
            groups.append((-1, [i]))
        # a lyric-less note before any lyric: an instrumental cue note, not sung

    events: list[Event] = []
    prev_coda: list[str] = []
    prev_end: float | None = None
    last_shapes: tuple[tuple[str, ...], tuple[str, ...], int] = (("AI",), ("a",), 0)
    for lyric_index, members in groups:
        first, last = notes[members[0]], notes[members[-1]]
        if prev_end is not None and first.beat - prev_end > 1e-6:
            gap_s = (first.beat - prev_end) * 60.0 / bpm_at(prev_end)
            if gap_s >= rest_hold:
                events.append(Silence(prev_end, first.beat, _merge(_consonants(prev_coda))))
                prev_coda = []
        if lyric_index >= 0:
            ph = by_note.get(lyric_index, ())
            onset, vowels, coda = split_syllable(ph)
            if not vowels:
                vowels = letter_vowels(notes[lyric_index].text or "")
            shapes, sounds, held = vowel_sounds(vowels) if vowels else last_shapes
            text = notes[lyric_index].text or ""
        else:
            ph, onset, coda = (), [], []
            shapes, sounds, held = last_shapes
            text = ""
        lead = _merge(_consonants(prev_coda + onset))
        events.append(Syllable(first.beat, last.end, text, tuple(ph), lead, shapes, held,
                               tuple(notes[m].beat for m in members), first.bar, sounds))
        last_shapes = (shapes, sounds, held)
        prev_coda = coda
        prev_end = last.end
    if prev_end is not None:
        events.append(Silence(prev_end, prev_end, _merge(_consonants(prev_coda))))
    return LipTrack(part.name, phonemizer.language, phonemizer.method, tuple(events))


def compile_score(score: Score, language: str | None = None, use_espeak: bool = True) -> dict[str, LipTrack]:
    phonemizer = Phonemizer(language or score.language or "it", use_espeak)
    return {p.name: compile_part(p, phonemizer, score.bpm_at) for p in score.vocal}


# ---------------------------------------------------------------------------
# step 2: seconds (pure timing math)


def fit_consonants(consonants: Sequence[Consonant], onset: float, earliest: float) -> list[tuple[str, float]]:
    """Consonants back to back ending at ``onset``, none starting before
    ``earliest``: nominal lengths when they fit, else shortened in
    proportion but never below 40 ms, dropping the least visible (and,
    among equals, the farthest from the vowel) when even that is too long.
    Returns (shape, start) pairs in order."""
    return [(c.shape, t) for c, t in fit_consonant_list(consonants, onset, earliest)]


def fit_consonant_list(consonants: Sequence[Consonant], onset: float,
                       earliest: float) -> list[tuple[Consonant, float]]:
    """:func:`fit_consonants` with the consonants themselves (their phonemes)."""
    cons = list(consonants)
    room = onset - earliest
    while cons:
        total = sum(c.ms for c in cons) / 1000.0
        if room >= total - 1e-12:
            lengths = [c.ms / 1000.0 for c in cons]
            break
        scale = room / total if room > 0 else 0.0
        if min(c.ms for c in cons) / 1000.0 * scale >= MIN_CONSONANT - 1e-12:
            lengths = [c.ms / 1000.0 * scale for c in cons]
            break
        drop = min(range(len(cons)), key=lambda i: (_PRIORITY.get(cons[i].shape, 0), i))
        del cons[drop]
    else:
        return []
    out: list[tuple[Consonant, float]] = []
    t = onset
    for c, length in zip(reversed(cons), reversed(lengths)):
        t -= length
        out.append((c, t))
    out.reverse()
    return out


class MouthPlacer:
    """Places a track's events one at a time with the clock as it is at
    that moment: :meth:`lead` (the consonants before event k, and the tail
    of event k − 1 that fits before them) then :meth:`body` (event k's
    vowels or rest). Call them in order: lead(0), body(0), lead(1), …"""

    def __init__(self, track: LipTrack):
        self.track = track
        self._held_start: float | None = None   # held vowel (or rest) of the previous event
        self._held_min = 0.0
        self._tail: tuple[tuple[str, str], ...] = ()   # (shape, phoneme) after the held one, not yet placed
        self._last_start = -math.inf            # start of the last placed shape

    def lead(self, k: int, time_of: Callable[[float], float], commit: bool = True) -> list[Placed]:
        """The shapes before event k; ``commit=False`` only looks (the player
        asks when they are due before placing them)."""
        e = self.track.events[k]
        onset = time_of(e.beat)
        if not math.isfinite(onset):
            return []
        earliest = -math.inf if self._held_start is None else self._held_start + self._held_min
        placed = [Placed(c.shape, t, "consonant", k, c.phoneme)
                  for c, t in fit_consonant_list(e.lead, onset, earliest)]
        # the previous syllable's tail (diphthong end, elided vowel) just before
        # these consonants, if the held vowel keeps its minimum
        stop = placed[0].start if placed else onset
        tail: list[Placed] = []
        if self._tail and self._held_start is not None:
            room = stop - (self._held_start + max(MIN_SHAPE, self._held_min))
            n = min(len(self._tail), int(room // GLIDE_S + 1e-9))
            for j, (shape, sound) in enumerate(self._tail[len(self._tail) - n:]):
                tail.append(Placed(shape, stop - (n - j) * GLIDE_S, "vowel", k - 1, sound))
        out = tail + placed
        if commit:
            self._tail = ()
            if out:
                self._last_start = out[-1].start
        return out

    def body(self, k: int, time_of: Callable[[float], float]) -> list[Placed]:
        e = self.track.events[k]
        onset = time_of(e.beat)
        if not math.isfinite(onset):
            return []
        if isinstance(e, Silence):
            self._held_start, self._held_min, self._tail = onset, MIN_SHAPE, ()
            self._last_start = onset
            return [Placed("rest", onset, "rest", k)]
        end = time_of(e.end)
        sung = end - onset if math.isfinite(end) else math.inf
        sounds = e.sounds if len(e.sounds) == len(e.vowels) else tuple(SHAPE_SOUND.get(v, "ə") for v in e.vowels)
        pre = e.vowels[:e.held]
        # elided vowels before the held one, when the note leaves the held
        # vowel its minimum; else the held vowel alone, on the onset
        if pre and sung >= len(pre) * GLIDE_S + MIN_SHAPE:
            out = [Placed(s, onset + j * GLIDE_S, "vowel", k, sounds[j]) for j, s in enumerate(pre)]
            held_start = onset + len(pre) * GLIDE_S
        else:
            out = []
            held_start = onset
        out.append(Placed(e.vowels[e.held], held_start, "vowel", k, sounds[e.held]))
        self._held_start = held_start
        self._held_min = min(MIN_SHAPE, max(0.0, sung - (held_start - onset)))
        if len(e.notes) > 1:
            # the last note of a melisma is sung on the vowel too: the next
            # consonants may not start before it has had its minimum
            last = time_of(e.notes[-1])
            if math.isfinite(last) and math.isfinite(end):
                keep = last + min(MIN_SHAPE, end - last) - held_start
                self._held_min = max(self._held_min, keep)
        self._tail = tuple(zip(e.vowels[e.held + 1:], sounds[e.held + 1:]))
        self._last_start = held_start
        return out


def realize(track: LipTrack, time_of: Callable[[float], float]) -> list[Placed]:
    """Every shape of a track, placed with one beat → seconds map."""
    placer = MouthPlacer(track)
    out: list[Placed] = []
    for k in range(len(track.events)):
        out.extend(placer.lead(k, time_of))
        out.extend(placer.body(k, time_of))
    return out


def cues(placed: Sequence[Placed], end: float | None = None) -> list[MouthCue]:
    """Shapes with their ends (the next shape's start), equal neighbours
    merged, starting with the closed mouth at 0 as Rhubarb's files do."""
    out: list[MouthCue] = []
    items = sorted(placed, key=lambda p: p.start)
    if not items or items[0].start > 0:
        items.insert(0, Placed("rest", 0.0, "rest", -1))
    for i, p in enumerate(items):
        stop = items[i + 1].start if i + 1 < len(items) else (end if end is not None else p.start + 0.5)
        if out and out[-1].value == p.shape:
            out[-1] = MouthCue(out[-1].start, stop, p.shape, out[-1].kind)
            continue
        if stop - p.start <= 1e-9:
            continue
        out.append(MouthCue(max(0.0, p.start), stop, p.shape, p.kind))
    return out


# ---------------------------------------------------------------------------
# the score's own tempo: beats ↔ seconds at the printed marks


@dataclass(frozen=True)
class TempoMap:
    """Piecewise-constant tempo from (beat, bpm) marks; ``scale`` multiplies
    every tempo (``--tempo`` sets the first mark's BPM, the rest follow)."""

    marks: tuple[tuple[float, float], ...]

    @classmethod
    def of(cls, score: Score, tempo: float | None = None) -> "TempoMap":
        marks = score.tempos or ((0.0, 100.0),)
        if tempo:
            ratio = tempo / marks[0][1]
            marks = tuple((b, bpm * ratio) for b, bpm in marks)
        return cls(tuple(marks))

    def time_of(self, beat: float) -> float:
        t = 0.0
        for i, (b, bpm) in enumerate(self.marks):
            nxt = self.marks[i + 1][0] if i + 1 < len(self.marks) else math.inf
            if beat <= nxt:
                return t + (beat - b) * 60.0 / bpm
            t += (nxt - b) * 60.0 / bpm
        return t

    def beat_at(self, t: float) -> float:
        acc = 0.0
        for i, (b, bpm) in enumerate(self.marks):
            nxt = self.marks[i + 1][0] if i + 1 < len(self.marks) else math.inf
            span = (nxt - b) * 60.0 / bpm
            if t <= acc + span:
                return b + (t - acc) * bpm / 60.0
            acc += span
        return self.marks[-1][0]
