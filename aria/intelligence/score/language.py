"""The language a score's lyrics are in, from the file itself.

In order: ``xml:lang`` on the lyrics (MusicXML's own attribute), a
``language`` field in the work's metadata (``<miscellaneous-field>``), the
file name's prefix (``fr_…``, the OpenScore corpus' habit) and, last, the
lyrics' own words: the common short words of each language counted. Only
when none of these answers does a caller fall back (to Italian)."""

from __future__ import annotations

import re
import zipfile
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

XML_LANG = "{http://www.w3.org/XML/1998/namespace}lang"

# Frequent short words (articles, pronouns, prepositions): in a song's lyrics a
# handful of them decide the language; words two languages share count for both.
COMMON_WORDS: dict[str, frozenset[str]] = {
    "it": frozenset("il lo la le gli i di che e è non per un una del della dei mi ti si con al ma io tu "
                    "sei ho ha come più nel nella sul da dal se ed già".split()),
    "fr": frozenset("le la les de des et est un une je tu il elle que qui ne pas pour dans mon ma mes "
                    "ton ta tes sur vous nous au aux du en son sa ses ce cette toi moi".split()),
    "en": frozenset("the and of to a in is it that my i you me with for be his her was on all at "
                    "from we our thy thee they not".split()),
    "de": frozenset("der die das und ist ich du nicht ein eine mit zu den dem mein sich es wie so auf "
                    "dich mich wer was von im nur".split()),
    "es": frozenset("el la los las de y que en un una es no mi tu por con para se del al lo como "
                    "yo su".split()),
}
LANGUAGE_NAMES = {"italian": "it", "italiano": "it", "french": "fr", "français": "fr", "english": "en",
                  "german": "de", "deutsch": "de", "spanish": "es", "español": "es"}
MIN_HITS = 5          # fewer common words than this: too little text to tell
MARGIN = 1.5          # the winner needs this many times the runner-up's hits


@dataclass(frozen=True)
class Language:
    code: str          # ISO 639-1, lower case
    source: str        # where it was read: "xml:lang", "metadata", "file name", "lyrics' words"


def guess_from_words(words: Iterable[str]) -> str | None:
    """The language whose common words the text uses most, when it clearly
    does (``MIN_HITS`` and ``MARGIN``); None otherwise."""
    hits: Counter[str] = Counter()
    for word in words:
        for piece in re.split(r"[’'‿\s\-–]+", word.lower()):
            piece = piece.strip(".,;:!?\"“”«»()")
            for code, common in COMMON_WORDS.items():
                if piece in common:
                    hits[code] += 1
    ranked = hits.most_common(2)
    if not ranked or ranked[0][1] < MIN_HITS:
        return None
    if len(ranked) > 1 and ranked[0][1] < MARGIN * ranked[1][1]:
        return None
    return ranked[0][0]


def language_code(text: str) -> str | None:
    """``fr``, ``fr-FR`` or ``French`` → ``fr``; None for anything else."""
    text = text.strip().lower()
    m = re.fullmatch(r"([a-z]{2})(?:[-_][a-z0-9]+)*", text)
    if m:
        return m.group(1)
    return LANGUAGE_NAMES.get(text)


def language_from_name(path: Path) -> str | None:
    m = re.match(r"^([a-z]{2})_", path.name)
    return m.group(1) if m else None


def _root(path: Path) -> ElementTree.Element:
    """The score's XML root, from a plain file or a compressed .mxl (its
    container names the score inside)."""
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as archive:
            inner = None
            try:
                container = ElementTree.fromstring(archive.read("META-INF/container.xml"))
                inner = next((e.get("full-path") for e in container.iter() if e.tag.endswith("rootfile")), None)
            except KeyError:
                pass
            if inner is None:
                inner = next(n for n in archive.namelist() if not n.startswith("META-INF/"))
            return ElementTree.fromstring(archive.read(inner))
    return ElementTree.parse(path).getroot()


def _words(lyrics: list[ElementTree.Element]) -> list[str]:
    """Whole words of lyrics (syllables joined by their ``syllabic``)."""
    out, word = [], ""
    for lyric in lyrics:
        syllabic = lyric.findtext("syllabic") or "single"
        text = lyric.findtext("text") or ""
        word = text if syllabic in ("single", "begin") else word + text
        if syllabic in ("single", "end"):
            out.append(word)
            word = ""
    return out


def musicxml_language(path: str | Path) -> Language | None:
    """Where the file says (or shows) what language its lyrics are in; None
    when it does not, or cannot be read (the MusicXML reader reports that)."""
    path = Path(path)
    try:
        root = _root(path)
    except (OSError, ElementTree.ParseError, zipfile.BadZipFile, StopIteration, KeyError):
        root = ElementTree.Element("score-partwise")
    lyrics = list(root.iter("lyric"))
    tagged = Counter(language_code(e.get(XML_LANG)) for lyric in lyrics
                     for e in (lyric, lyric.find("text")) if e is not None and e.get(XML_LANG))
    tagged.pop(None, None)
    if tagged:
        return Language(tagged.most_common(1)[0][0], "xml:lang")
    for field in root.iter("miscellaneous-field"):
        if (field.get("name") or "").strip().lower() in ("language", "lyrics-language", "lyric-language"):
            code = language_code(field.text or "")
            if code:
                return Language(code, "metadata")
    by_name = language_from_name(path)
    if by_name:
        return Language(by_name, "file name")
    guessed = guess_from_words(_words(lyrics))
    return Language(guessed, "lyrics' words") if guessed else None
