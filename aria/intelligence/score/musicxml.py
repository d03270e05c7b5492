"""Reading real MusicXML with music21 into plain, immutable data in beats.

Real files are messy (see ``shared/scores/SOURCES.md``): vocal parts are named
"Flute" or nothing, lyrics carry stray dashes and punctuation, elisions are
one syllable with a space, a no-break space or "‿", repeats and endings must
be played out. So:

- a part is *vocal* when its notes carry lyrics, whatever its name;
- repeats, endings, D.C. and D.S. are played out by music21's expander, so
  every offset here is a position in the performance, not on the page;
- tied notes are merged; a note without a lyric continues the previous
  syllable (a melisma — music21 does not read ``<extend>``);
- in a repeated passage, the n-th pass sings verse n when the note has it.

Beats are quarter notes from the start of the played-out score, the unit of
the musical clock and of :class:`aria.music.notes.Note`."""

from __future__ import annotations

import re
import signal
import threading
import time
import warnings
import zipfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from aria.errors import FileError
from aria.intelligence.score.language import musicxml_language
from aria.limits import MAX_MUSICXML_BYTES, MAX_MXL_UNCOMPRESSED, MUSICXML_PARSE_SECONDS, TEMPO_RANGE, in_range
from aria.music.notes import Note

# punctuation sung by nobody: stripped from both ends of every word piece
_STRIP = "-–—_‐‑.,;:!?¡¿«»\"“”„()[]{}…*/\\|~"
# what joins two words sung on one note (an elision)
_ELISION = re.compile(r"[\s\u00a0\u202f‿_]+")
_APOSTROPHES = str.maketrans({"’": "'", "‘": "'", "`": "'", "ʼ": "'"})


@dataclass(frozen=True)
class SungNote:
    """One note of a vocal line; ``text`` None continues the previous syllable."""

    beat: float
    duration: float
    pitch: int
    bar: int
    text: str | None          # cleaned syllable ("de al" for an elision)
    syllabic: str | None      # single, begin, middle, end
    fermata: bool = False
    slur: bool = False        # slurred to the next note (a leap under it is sung with portamento)
    dynamic: float | None = None   # the loudness mark in force (0–1, music21's volume scale), None: unmarked

    @property
    def end(self) -> float:
        return self.beat + self.duration


@dataclass(frozen=True)
class VocalPart:
    name: str          # as the file names it (made unique), e.g. "Flute"
    part_id: str       # the MusicXML part id, e.g. "P1"
    index: int         # position among all parts
    notes: tuple[SungNote, ...]
    plain_treble: bool = False   # written in a treble clef with no octave mark

    def octave_shift(self, voice: str | None) -> int:
        """Semitones from written to sung pitch for a singer of ``voice``:
        a tenor (or a lower voice) reading a plain treble clef sings an octave
        lower — the octave mark real files leave out."""
        low = (voice or "").lower() in ("tenor", "baritone", "bass")
        return -12 if low and self.plain_treble else 0

    @property
    def syllable_count(self) -> int:
        return sum(1 for n in self.notes if n.text)


@dataclass(frozen=True)
class Bar:
    """A bar as played: its printed number, the how-many-th time a bar of
    that number is played (1 the first time; repeats, D.C. and a second
    movement that numbers its bars again make more), where it starts
    (beats), its length (beats) and its meter."""

    number: int
    occurrence: int
    beat: float
    length: float
    numerator: int
    denominator: int

    @property
    def beat_unit(self) -> float:
        """Quarter notes per counted beat (the meter's denominator: 0.5 in 6/8)."""
        return 4.0 / self.denominator


@dataclass(frozen=True)
class Score:
    path: str
    title: str
    part_names: tuple[str, ...]
    vocal: tuple[VocalPart, ...]
    accompaniment: tuple[Note, ...]
    tempos: tuple[tuple[float, float], ...]   # (beat, quarter-note BPM), first at beat 0
    bars: tuple[Bar, ...]
    length: float                              # beats
    language: str | None                       # what the file says or shows (language.musicxml_language)
    fermatas: tuple[float, ...] = ()            # beats where any part has a fermata

    def part(self, name: str | int | None = None) -> VocalPart:
        """A vocal part by name, MusicXML id, 1-based number among the vocal
        parts, or the first one (``None``/"auto")."""
        if name is None or name == "auto":
            return self.vocal[0]
        if isinstance(name, int) or (isinstance(name, str) and name.isdigit()):
            i = int(name)
            if 1 <= i <= len(self.vocal):
                return self.vocal[i - 1]
            raise KeyError(f"vocal part {i}: the score has {len(self.vocal)}")
        for p in self.vocal:
            if name in (p.name, p.part_id) or p.name.casefold() == str(name).casefold():
                return p
        raise KeyError(f"no vocal part {name!r} (vocal parts: {', '.join(p.name for p in self.vocal)})")

    def bar(self, number: int, occurrence: int = 1) -> Bar:
        for b in self.bars:
            if b.number == number and b.occurrence == occurrence:
                return b
        passes = sum(1 for b in self.bars if b.number == number)
        if passes:
            raise KeyError(f"bar {number} is played {passes} time{'s' if passes > 1 else ''}, not {occurrence}")
        numbers = [b.number for b in self.bars]
        raise KeyError(f"no bar {number} (bars {min(numbers)}–{max(numbers)})")

    def beat_of(self, bar: int, beat: float = 1.0, occurrence: int = 1) -> float:
        """Beats from the start of ``bar:beat`` (beat 1 is the bar's start,
        counted in the meter's unit: eighths in 6/8; the n-th pass through a
        repeated bar with ``occurrence``)."""
        b = self.bar(bar, occurrence)
        if beat < 1 or (beat - 1) * b.beat_unit > b.length + 1e-9:
            raise KeyError(f"bar {bar} has beats 1–{1 + b.length / b.beat_unit:g} ({b.numerator}/{b.denominator})")
        return b.beat + (beat - 1) * b.beat_unit

    def bar_at(self, beat: float) -> Bar:
        """The bar being played at a position in beats."""
        found = self.bars[0]
        for b in self.bars:
            if b.beat <= beat + 1e-9:
                found = b
            else:
                break
        return found

    def bar_beat(self, beat: float) -> tuple[int, float, int]:
        """(bar number, beat in bar, occurrence) of a position in beats."""
        found = self.bar_at(beat)
        return found.number, 1 + (beat - found.beat) / found.beat_unit, found.occurrence

    def bpm_at(self, beat: float) -> float:
        bpm = self.tempos[0][1]
        for b, v in self.tempos:
            if b <= beat + 1e-9:
                bpm = v
            else:
                break
        return bpm


def clean_syllable(raw: str | None) -> str | None:
    """The sung letters of one lyric syllable: stray dashes and punctuation
    gone, curly apostrophes straight, elided words joined by one space.
    None when nothing singable is left."""
    if not raw:
        return None
    text = raw.translate(_APOSTROPHES)
    pieces = [p.strip(_STRIP + "'") if _only_edge_apostrophe(p) else p.strip(_STRIP)
              for p in _ELISION.split(text)]
    pieces = [p for p in pieces if any(ch.isalpha() for ch in p)]
    return " ".join(pieces) if pieces else None


def _only_edge_apostrophe(piece: str) -> bool:
    # "'Mid" keeps its apostrophe (ch'io, l'u: inside); a quote mark around a
    # whole word ("'tis'") is punctuation — keep leading ones, drop trailing
    return piece.endswith("'") and not piece.startswith("'")


def _fermata(n) -> bool:
    return any(type(x).__name__ == "Fermata" for x in getattr(n, "expressions", ()))


def _lyric_text(lyric) -> str | None:
    comps = getattr(lyric, "components", None)
    if comps:
        return " ".join(c.text or "" for c in comps)
    return lyric.text


def _pick_lyric(n, verse: int, occurrence: int):
    """The lyric of ``n`` for this pass: verse + pass − 1 when the note has
    it (second time through a repeat sings the second verse), else the
    chosen verse, else the first lyric (a refrain engraved once for all
    verses)."""
    lyrics = [ly for ly in n.lyrics if ly is not None]
    if not lyrics:
        return None
    by_number = {ly.number: ly for ly in lyrics}
    for want in (verse + occurrence - 1, verse):
        if want in by_number:
            return by_number[want]
    return min(lyrics, key=lambda ly: ly.number or 0)


def check_musicxml_size(path: Path) -> None:
    """Refuse, before any parsing, a file larger than MAX_MUSICXML_BYTES or a
    compressed ``.mxl`` whose members would expand past MAX_MXL_UNCOMPRESSED
    (a zip bomb took 3 GB before failing). zipfile reads a member only up to
    its declared size, so the declared sizes bound the memory."""
    try:
        size = path.stat().st_size
        if zipfile.is_zipfile(path):
            with zipfile.ZipFile(path) as archive:
                expanded = sum(info.file_size for info in archive.infolist())
            if expanded > MAX_MXL_UNCOMPRESSED:
                raise FileError.single(path, 0, f"compressed MusicXML expands to {expanded} bytes, more than the "
                                                f"{MAX_MXL_UNCOMPRESSED >> 20} MiB limit")
        elif size > MAX_MUSICXML_BYTES:
            raise FileError.single(path, 0, f"MusicXML file of {size} bytes, more than the "
                                            f"{MAX_MUSICXML_BYTES >> 20} MiB limit")
    except (OSError, zipfile.BadZipFile, ValueError) as exc:     # a corrupt central directory
        if isinstance(exc, FileError):
            raise
        raise FileError.single(path, 0, f"cannot read MusicXML: {exc}") from None


class _ParseTimeout(BaseException):
    """Raised by the parse budget's alarm; a BaseException so that no
    ``except Exception`` inside music21 swallows it."""


@contextmanager
def _time_budget(seconds: float):
    """Interrupt the block after ``seconds`` (main thread only: elsewhere
    signals cannot reach it and the size limits alone bound the parse). An
    alarm already set by the caller is restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    def expire(signum, frame):
        raise _ParseTimeout()
    previous = signal.signal(signal.SIGALRM, expire)
    outer, _ = signal.setitimer(signal.ITIMER_REAL, seconds)
    start = time.monotonic()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if outer:
            signal.setitimer(signal.ITIMER_REAL, max(1e-3, outer - (time.monotonic() - start)))


def _parse(path: Path, time_budget: float):
    """(the score as printed, as played: repeats expanded) by music21."""
    import music21 as m21
    try:
        with warnings.catch_warnings(), _time_budget(time_budget):
            warnings.simplefilter("ignore")
            parsed = m21.converter.parse(str(path), format="musicxml", forceSource=True)
    except _ParseTimeout:
        raise FileError.single(path, 0, f"MusicXML took more than {time_budget:g} s to parse") from None
    except Exception as exc:  # music21 raises many kinds; all mean "not readable"
        raise FileError.single(path, 0, f"cannot read MusicXML: {type(exc).__name__}: {exc}") from None
    if not hasattr(parsed, "parts") or not len(parsed.parts):
        raise FileError.single(path, 0, "MusicXML has no parts")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # the expander copies every bar: only worth it when there is something to play out
            played = parsed.expandRepeats() if _has_repeats(parsed) else parsed
    except Exception as exc:
        # a repeat structure music21 cannot follow: sing it as printed
        warnings.warn(f"{path}: repeats left as printed ({exc})", stacklevel=3)
        played = parsed
    return parsed, played


@dataclass
class _Parts:
    """The parts read: the sung ones, the accompaniment's notes, tempo marks and fermatas."""

    vocal: list[VocalPart] = field(default_factory=list)
    accompaniment: list[Note] = field(default_factory=list)
    tempos: dict[float, float] = field(default_factory=dict)
    fermatas: set[float] = field(default_factory=set)


def _read_parts(path: Path, played, part_names: list[str], occurrence_at, verse: int) -> _Parts:
    out = _Parts()
    channel = 0
    for index, part in enumerate(played.parts):
        all_notes = list(part.recurse().notes)
        sung = sum(1 for n in all_notes if any(clean_syllable(_lyric_text(ly)) for ly in n.lyrics))
        is_vocal = sung >= 4 and sung >= 0.2 * len(all_notes)
        try:
            events = _part_events(part, occurrence_at, verse, vocal=is_vocal)
        except ValueError as exc:
            raise FileError.single(path, 0, f"part {part_names[index]!r}: {exc}") from None
        if is_vocal and not any(n.text for n in events.notes):
            raise FileError.single(path, 0, f"part {part_names[index]!r}: none of its sung notes has a length "
                                            "(grace or zero-length notes only: nothing to sing)")
        for beat, bpm in events.tempos:
            out.tempos.setdefault(round(beat, 6), bpm)
        out.fermatas.update(n.beat for n in events.notes if n.fermata)
        if is_vocal:
            clefs = list(part.recurse().getElementsByClass("Clef"))
            plain = bool(clefs) and clefs[0].sign == "G" and not (clefs[0].octaveChange or 0)
            out.vocal.append(VocalPart(part_names[index], str(part.id), index, tuple(events.notes), plain))
        else:
            midi_channel = channel if channel < 9 else channel + 1      # leave the GM drum channel alone
            channel += 1
            out.accompaniment.extend(Note(n.beat, n.duration, n.pitch, 72, min(midi_channel, 15))
                                     for n in events.notes)
    if not out.vocal:
        # no lyrics anywhere: the parts named like voices are sung without words
        for index, part in enumerate(played.parts):
            if _VOICE_NAME.search(str(part_names[index])):
                events = _part_events(part, occurrence_at, verse, vocal=True)
                out.vocal.append(VocalPart(part_names[index], str(part.id), index, tuple(events.notes), False))
                # every part went to the accompaniment, the index-th on this channel: out of it
                channel = min(index if index < 9 else index + 1, 15)
                out.accompaniment = [n for n in out.accompaniment if n.channel != channel]
    return out


def _tempo_list(tempos: dict[float, float]) -> list[tuple[float, float]]:
    """(beat, bpm) marks in order, one per beat (the first: parts repeat the
    same mark), starting at beat 0; 100 bpm when the score has none."""
    if not tempos:
        tempos = {0.0: 100.0}
    marks = sorted(tempos.items())
    if marks[0][0] > 0:
        marks.insert(0, (0.0, marks[0][1]))
    return marks


def load_musicxml(path: str | Path, verse: int = 1, strict: bool = True,
                  time_budget: float = MUSICXML_PARSE_SECONDS) -> Score:
    """Read a MusicXML file (.musicxml, .xml, .mxl) into a :class:`Score`.

    Raises :class:`FileError` for unreadable files and, when ``strict``,
    for scores with no lyrics at all (nothing for a singer to sing; see
    :func:`require_lyrics`). Otherwise such a score's parts named like
    voices ("Voice", "Tenor", "Soprano" …) are its vocal parts, without
    words (the singers sing them on "a"), and a score with none of those
    has no vocal part (the accompaniment plays alone)."""
    path = Path(path)
    if not path.is_file():
        raise FileError.single(path, 0, "no such MusicXML file")
    check_musicxml_size(path)
    parsed, played = _parse(path, time_budget)
    part_names = _unique_names([p.partName or p.id or f"Part {i + 1}" for i, p in enumerate(played.parts)])
    bars = _bars(played.parts[0])
    parts = _read_parts(path, played, part_names, _passes(played.parts[0]), verse)
    length = max((b.beat + b.length for b in bars), default=0.0)
    language = musicxml_language(path)
    score = Score(str(path), _title(parsed, path), tuple(part_names), tuple(parts.vocal),
                  tuple(sorted(parts.accompaniment)), tuple(_tempo_list(parts.tempos)), tuple(bars), length,
                  language.code if language else None, tuple(sorted(parts.fermatas)))
    if strict:
        require_lyrics(score)
    return score


def require_lyrics(score: Score) -> None:
    """FileError unless some part of ``score`` has lyrics."""
    if not any(n.text for p in score.vocal for n in p.notes):
        raise FileError.single(score.path, 0, "no part has lyrics: nothing to sing "
                               "(vocal parts are found by their lyrics, not their names)")


# a part named like a singer (used only when no part has lyrics)
_VOICE_NAME = re.compile(r"\b(voice|vocals?|voce|voix|stimme|gesang|canto|chant|singer|soprano|sopran|mezzo|alto|"
                         r"contralto|tenor|ténor|tenore|baritone?|bariton|bass|basso|basse)\b", re.IGNORECASE)



def _has_repeats(parsed) -> bool:
    for part in parsed.parts:
        for _ in part.recurse().getElementsByClass(("Repeat", "RepeatExpression", "RepeatBracket")):
            return True
    return any(True for _ in parsed.spannerBundle.getByClass("RepeatBracket"))


def _title(parsed, path: Path) -> str:
    md = getattr(parsed, "metadata", None)
    for attr in ("title", "movementName"):
        value = getattr(md, attr, None) if md is not None else None
        if value:
            return str(value)
    return path.stem


def _unique_names(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if seen[n] == 1 else f"{n} {seen[n]}")
    return out


def _passes(part) -> dict[float, int]:
    """Offset of each played bar → which pass through its printed bar this
    is (1, then 2 on the way back from a repeat sign or a D.C.). Copies made
    by the repeat expander lead back to the printed bar through their
    derivation; bar numbers alone cannot tell (they restart in a second
    movement, and a bar split across a system shares its number)."""
    seen: dict[int, int] = {}
    out: dict[float, int] = {}
    for m in part.getElementsByClass("Measure"):
        root = getattr(m.derivation, "rootDerivation", None) or m
        key = id(root)
        seen[key] = seen.get(key, 0) + 1
        out[float(m.offset)] = seen[key]
    return out


def _bars(part) -> list[Bar]:
    out: list[Bar] = []
    passes: dict[int, int] = {}
    num, den = 4, 4
    for m in part.getElementsByClass("Measure"):
        ts = m.timeSignature
        if ts is not None:
            num, den = ts.numerator, ts.denominator
        # the printed number: the repeat expander renumbers what D.C./D.S. copy
        root = getattr(m.derivation, "rootDerivation", None)
        number = int((root.number if root is not None and getattr(root, "number", None) is not None
                      else m.number) or 0)
        passes[number] = passes.get(number, 0) + 1
        length = float(m.duration.quarterLength) or num * 4.0 / den
        out.append(Bar(number, passes[number], float(m.offset), length, num, den))
    return out


@dataclass
class _Events:
    notes: list[SungNote]
    tempos: list[tuple[float, float]]


def _part_events(part, occurrence_at: dict[float, int], verse: int, vocal: bool) -> _Events:
    """Notes of one part in performance order, ties merged; for a vocal
    line one note per onset with the chosen lyric, for an instrument every
    pitch of every chord and voice; the part's tempo marks."""
    notes: list[SungNote] = []
    tempos: list[tuple[float, float]] = []
    open_ties: dict[int, int] = {}        # pitch → index in notes of a note a tie continues
    dynamic: float | None = None
    for m in part.getElementsByClass("Measure"):
        m_off = float(m.offset)
        occurrence = occurrence_at.get(m_off, 1)
        number = int(m.number or 0)
        for mm in m.recurse().getElementsByClass("MetronomeMark"):
            try:
                bpm = mm.getQuarterBPM()
            except Exception:
                bpm = None
            if bpm:
                if not in_range(float(bpm), *TEMPO_RANGE):    # every cue at 0.000 (1e308) or time running back
                    raise ValueError(f"bar {number}: tempo {float(bpm):g} quarter notes per minute is outside "
                                     f"{TEMPO_RANGE[0]:g}…{TEMPO_RANGE[1]:g}")
                tempos.append((m_off + float(mm.getOffsetInHierarchy(m)), float(bpm)))
        flat = m.flatten()
        marks = sorted((float(d.offset), d) for d in flat.getElementsByClass("Dynamic")) if vocal else []
        if vocal:
            chosen: dict[float, object] = {}
            for n in flat.notes:
                off = round(float(n.offset), 6)
                # one note per onset: the one with a lyric, else the highest (top of a divisi)
                best = chosen.get(off)
                if best is None or (bool(n.lyrics) and not best.lyrics) or \
                        (bool(n.lyrics) == bool(best.lyrics) and _top(n) > _top(best)):
                    chosen[off] = n
            items = [(off, chosen[off], _top(chosen[off]), chosen[off].tie) for off in sorted(chosen)]
        else:
            items = []
            for n in flat.notes:
                off = round(float(n.offset), 6)
                if hasattr(n, "notes") and n.isChord:
                    items.extend((off, n, int(p.pitch.midi), p.tie or n.tie) for p in n.notes)
                else:
                    items.append((off, n, int(n.pitch.midi), n.tie))
            items.sort(key=lambda x: (x[0], x[2]))
        for _, n, pitch, tie_obj in items:
            dur = float(n.duration.quarterLength)
            if dur <= 0:
                continue                      # grace notes: no time of their own
            beat = m_off + float(n.offset)
            tie = tie_obj.type if tie_obj is not None else None
            lyric = _pick_lyric(n, verse, occurrence) if vocal else None
            text = clean_syllable(_lyric_text(lyric)) if lyric is not None else None
            if tie in ("stop", "continue") and pitch in open_ties and text is None:
                i = open_ties[pitch]
                prev = notes[i]
                if abs(prev.end - beat) < 1e-6:
                    notes[i] = SungNote(prev.beat, beat + dur - prev.beat, prev.pitch, prev.bar, prev.text,
                                        prev.syllabic, prev.fermata or _fermata(n), _slurred(n) if vocal else False,
                                        prev.dynamic)
                    if tie == "stop":
                        del open_ties[pitch]
                    continue
            syllabic = (lyric.syllabic or "single") if text else None
            while marks and marks[0][0] <= float(n.offset) + 1e-6:
                dynamic = _volume(marks.pop(0)[1], dynamic)
            notes.append(SungNote(beat, dur, pitch, number, text, syllabic, _fermata(n), _slurred(n), dynamic))
            if tie in ("start", "continue"):
                open_ties[pitch] = len(notes) - 1
            else:
                open_ties.pop(pitch, None)
    notes.sort(key=lambda s: (s.beat, s.pitch))
    return _Events(notes, tempos)


def _slurred(n) -> bool:
    """Is ``n`` under a slur that goes on past it?"""
    try:
        sites = n.getSpannerSites()
    except Exception:
        return False
    return any("Slur" in sp.classes and not sp.isLast(n) for sp in sites)


def _volume(mark, current: float | None) -> float | None:
    """A dynamic mark's loudness (music21's 0–1 volume scale: p ≈ 0.36, f ≈ 0.78)."""
    try:
        value = mark.volumeScalar
    except Exception:
        return current
    return float(value) if value is not None else current


def _top(n) -> int:
    if hasattr(n, "pitches") and n.pitches:
        return int(max(p.midi for p in n.pitches))
    return int(n.pitch.midi)
