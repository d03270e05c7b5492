"""A score read once: parsed MusicXML and compiled lip-sync, pickled.

music21 takes most of a second on a real song; a performance that starts
again (a kiosk, a rehearsal, the tests) loads the pickle instead. The key
is the file's bytes, the options, whether espeak-ng is there, and the source
of the modules that produce the data, so editing the code or the score
never serves stale shapes. The folder is ``$ARIA_CACHE_DIR`` or
``~/.cache/aria`` (outside the repository); ``ARIA_CACHE_DIR=off``
disables it. Writes are atomic; an unreadable entry is rebuilt."""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import tempfile
from pathlib import Path

from aria.intelligence.score.lipsync import LipTrack, compile_score
from aria.intelligence.score.musicxml import Score, load_musicxml, require_lyrics
from aria.intelligence.score.phonemes import espeak_program

FORMAT = 1
_SOURCES = ("musicxml.py", "language.py", "phonemes.py", "visemes.py", "lipsync.py", "cache.py")


def cache_dir() -> Path | None:
    value = os.environ.get("ARIA_CACHE_DIR")
    if value is not None and value.strip().lower() in ("", "off", "0", "none"):
        return None
    root = Path(value) if value else Path.home() / ".cache" / "aria"
    return root / "scores"


@functools.cache
def _code_hash() -> str:
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in _SOURCES:
        h.update((here / name).read_bytes())
    # the accompaniment is pickled as aria.music's Note objects: their shape counts too
    from aria.music import notes
    h.update(Path(notes.__file__).read_bytes())
    return h.hexdigest()[:16]


def cache_key(path: Path, verse: int, language: str | None, use_espeak: bool) -> str:
    h = hashlib.sha256()
    h.update(path.read_bytes())
    h.update(repr((FORMAT, _code_hash(), verse, language, bool(use_espeak and espeak_program()))).encode())
    return h.hexdigest()[:32]


def load_score(path: str | Path, verse: int = 1, language: str | None = None, use_cache: bool = True,
               use_espeak: bool = True, strict: bool = True) -> tuple[Score, dict[str, LipTrack]]:
    """The score and one lip-sync track per vocal part, from the cache when
    possible. Raises :class:`aria.errors.FileError` for unreadable files
    and, when ``strict``, for a score without lyrics (see
    :func:`~aria.intelligence.score.musicxml.load_musicxml`)."""
    path = Path(path)
    folder = cache_dir() if use_cache else None
    entry = None
    if folder is not None and path.is_file():
        entry = folder / f"{cache_key(path, verse, language, use_espeak)}.pickle"
        try:
            with entry.open("rb") as f:
                score, tracks = pickle.load(f)
            # the pickle holds the path it was built from; a moved copy keeps its own
            if score.path != str(path):
                from dataclasses import replace
                score = replace(score, path=str(path))
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ValueError, TypeError):
            score = None
        if score is not None:
            if strict:
                require_lyrics(score)
            return score, tracks
    score = load_musicxml(path, verse, strict=False)
    tracks = compile_score(score, language, use_espeak)
    if entry is not None:
        try:
            entry.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=entry.parent, suffix=".tmp")
            with os.fdopen(fd, "wb") as f:
                pickle.dump((score, tracks), f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, entry)
        except OSError:
            pass          # a read-only home: slower next time, nothing worse
    if strict:
        require_lyrics(score)
    return score, tracks
