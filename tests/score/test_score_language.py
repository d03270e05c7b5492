"""The lyrics' language read from the MusicXML file: xml:lang, the work's
metadata, the file name, the lyrics' own words; and ``aria lipsync`` on a
bare file that names no language."""

from __future__ import annotations

import json
import shutil

import pytest

from aria.cli import main
from aria.intelligence.score.language import guess_from_words, musicxml_language

from score_fixtures import SHARED

LYRIC = """<note><pitch><step>C</step><octave>5</octave></pitch><duration>1</duration><type>quarter</type>
<lyric{attr}><syllabic>single</syllabic><text>{word}</text></lyric></note>"""


def read(path):
    found = musicxml_language(path)
    return (found.code, found.source) if found else None


def small_score(words: list[str], lang: str | None = None, field: str | None = None) -> str:
    """A one-part MusicXML file singing ``words``, a note each; ``lang`` on
    every lyric as xml:lang, ``field`` as a metadata language field."""
    attr = f' xml:lang="{lang}"' if lang else ""
    notes = "".join(LYRIC.format(attr=attr, word=w) for w in words)
    ident = (f'<identification><miscellaneous><miscellaneous-field name="language">{field}'
             "</miscellaneous-field></miscellaneous></identification>") if field else ""
    return ('<?xml version="1.0" encoding="UTF-8"?><score-partwise version="3.1">' + ident +
            '<part-list><score-part id="P1"><part-name>Voice</part-name></score-part></part-list>'
            '<part id="P1"><measure number="1"><attributes><divisions>1</divisions></attributes>'
            + notes + "</measure></part></score-partwise>")


@pytest.mark.parametrize("name", sorted(SHARED))
def test_each_real_score_reads_as_its_language_from_its_words_alone(tmp_path, name):
    # a copy under a name that says nothing: only the lyrics' words are left to tell
    copy = tmp_path / "song.mxl"
    shutil.copyfile(SHARED[name], copy)
    expected = {"mattinata": "it", "serment": "fr", "lost_chord": "en", "home": "en", "mignon": "de"}[name]
    assert read(copy) == (expected, "lyrics' words")


def test_xml_lang_and_metadata_come_before_the_name_and_the_words(tmp_path):
    italian = "il sole e la luna di che non per un mi ti".split()
    tagged = tmp_path / "en_song.musicxml"
    tagged.write_text(small_score(italian, lang="fr-FR"), encoding="utf-8")
    assert read(tagged) == ("fr", "xml:lang")
    field = tmp_path / "en_other.musicxml"
    field.write_text(small_score(italian, field="Klingon"), encoding="utf-8")
    assert read(field) == ("en", "file name"), "a language it cannot name is not taken"
    for written in ("de", "de-AT", "German"):
        field.write_text(small_score(italian, field=written), encoding="utf-8")
        assert read(field) == ("de", "metadata"), written
    bare = tmp_path / "song.musicxml"
    bare.write_text(small_score(italian), encoding="utf-8")
    assert read(bare) == ("it", "lyrics' words")


def test_too_few_or_mixed_words_are_no_guess():
    assert guess_from_words(["la", "la", "la"]) is None                  # under MIN_HITS
    assert guess_from_words("the and of to il di che non".split()) is None   # 4 against 4
    assert guess_from_words("the and of to a in is il".split()) == "en"


def test_lipsync_of_the_french_file_reads_french_without_language(tmp_path, score_cache, capsys):
    out = tmp_path / "serment.json"
    assert main(["lipsync", str(SHARED["serment"]), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "read as 'fr'" in err and "Italian" not in err
    assert json.loads(out.read_text(encoding="utf-8"))["metadata"]["language"] == "fr"
