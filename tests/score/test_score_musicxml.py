"""Reading real MusicXML: the five shared OpenScore files and small scores
built here for what they lack (D.C. al Fine, verses in a repeat, no lyrics)."""

from __future__ import annotations

import pytest

from aria.errors import FileError
from aria.intelligence.score.musicxml import clean_syllable, load_musicxml

from score_fixtures import SHARED


@pytest.mark.parametrize("name", sorted(SHARED))
def test_every_shared_score_loads_and_has_singers(loaded, name):
    score, tracks = loaded(name)
    assert score.vocal, name
    for part in score.vocal:
        assert part.syllable_count > 80, (name, part.name, part.syllable_count)
        assert tracks[part.name].syllables
        beats = [n.beat for n in part.notes]
        assert beats == sorted(beats)
        assert all(n.duration > 0 for n in part.notes)
    assert score.accompaniment, "the piano is the accompaniment"
    assert score.length > 0 and score.tempos[0][0] == 0.0


def test_vocal_parts_are_found_by_lyrics_not_names(loaded):
    score, _ = loaded("mattinata")
    assert [p.name for p in score.vocal] == ["Flute"]           # the tenor line is called "Flute"
    assert "Piano" in score.part_names and "Piano 2" in score.part_names
    duet, _ = loaded("serment")
    assert [p.name for p in duet.vocal] == ["Soprano", "Ténor"]
    mignon, _ = loaded("mignon")
    assert [p.name for p in mignon.vocal] == ["Mignon", "Harfner"]
    assert mignon.part("2").name == "Harfner" and mignon.part("harfner").name == "Harfner"
    with pytest.raises(KeyError, match="no vocal part 'Pianoforte'"):
        mignon.part("Pianoforte")


def test_accompaniment_is_the_other_parts_as_notes_in_beats(loaded):
    score, _ = loaded("mattinata")
    vocal_pitches = {n.pitch for n in score.vocal[0].notes}
    assert len(score.accompaniment) > 400
    assert {n.channel for n in score.accompaniment} == {0, 1}     # two piano staves
    # chords keep every pitch: several notes share onsets
    onsets = [n.beat for n in score.accompaniment]
    assert len(onsets) > len(set(onsets))
    assert max(n.beat + n.duration for n in score.accompaniment) <= score.length + 1e-6
    assert vocal_pitches                                         # and the voice is not among them by channel
    assert all(n.channel != 9 for n in score.accompaniment)


def test_repeats_and_endings_are_played_out(loaded):
    score, _ = loaded("home")
    # bars 18–29 are repeated, with first and second endings: 30 beats longer than printed
    assert score.length == pytest.approx(253.0)
    # the song (second movement) numbers its bars from 0 again: its bar 18
    # is the second bar 18 played, its repeat the third
    numbers = [b.number for b in score.bars]
    assert numbers.count(18) == 3 and numbers.count(28) == 2 and numbers.count(30) == 2
    first, again = score.beat_of(18, 1, 2), score.beat_of(18, 1, 3)
    assert again - first == pytest.approx(36.0)               # bars 18–29 of 6/8, 3 beats each
    # the voice sings both passes the same
    voice = score.vocal[0]
    one = [n.pitch for n in voice.notes if first <= n.beat < first + 27]
    two = [n.pitch for n in voice.notes if again <= n.beat < again + 27]
    assert one == two and len(one) > 10
    # first ending (bars 28–29) then the second (bar 30 follows the repeat of 18–27)
    assert score.bar(30, 2).beat == pytest.approx(score.bar(27, 3).beat + 3.0)


def test_several_tempo_and_meter_sections(loaded):
    score, _ = loaded("home")
    assert [bpm for _, bpm in score.tempos] == [80.0, 56.0, 80.0, 50.0, 100.0]
    assert {(b.numerator, b.denominator) for b in score.bars} == {(2, 4), (6, 8)}
    assert score.bpm_at(63.0) == 56.0 and score.bpm_at(200.0) == 100.0
    # bar:beat counts the meter's unit: eighths in 6/8
    six_eight = next(b for b in score.bars if b.denominator == 8 and b.length == 3.0)
    assert score.beat_of(six_eight.number, 4, six_eight.occurrence) == pytest.approx(six_eight.beat + 1.5)


def test_ties_are_merged_and_melismas_continue_the_syllable(loaded):
    score, _ = loaded("mattinata")
    notes = score.vocal[0].notes
    # "bian-" is sung on three notes (a melisma): two notes without a lyric follow it
    i = next(i for i, n in enumerate(notes) if n.text == "bian")
    assert [n.text for n in notes[i:i + 4]] == ["bian", None, None, "co"]
    # the held "tar" at bar 23 ties over the bar line: one note, longer than a bar of 6/8
    tar = next(n for n in notes if n.text == "tar")
    assert tar.duration >= 3.0
    mignon, _ = loaded("mignon")
    assert not any(n.text is None and n.duration == 0 for n in mignon.vocal[0].notes)


def test_elisions_and_stray_punctuation(loaded):
    score, _ = loaded("mattinata")
    texts = [n.text for n in score.vocal[0].notes if n.text]
    assert "de al" in texts and "se e" in texts and "da un" in texts      # no-break spaces in the file
    assert "L'au" in texts and "l'u" in texts                             # curly apostrophes straightened
    duet, _ = loaded("serment")
    tenor = [n.text for n in duet.part("Ténor").notes if n.text]
    assert "rai" in tenor and not any(t.startswith(("–", "-")) for t in tenor)
    assert not any(ch in t for t in tenor for ch in ".,;:!?")
    lost, _ = loaded("lost_chord")
    assert "men" in [n.text for n in lost.vocal[0].notes]                 # "-\u00a0men." in the file


@pytest.mark.parametrize("raw, clean", [
    ("–\u00a0rai", "rai"), ("-\u00a0men.", "men"), ("de\u00a0al", "de al"), ("no‿il", "no il"),
    ("L’au", "L'au"), ("roam,", "roam"), ("«Viens", "Viens"), ("ch'io", "ch'io"), ("—", None),
    ("", None), (None, None), ("sol!", "sol"), ("'Mid", "'Mid"), ("gan,'", "gan"),
])
def test_clean_syllable(raw, clean):
    assert clean_syllable(raw) == clean


def _write(stream, tmp_path, name):
    path = tmp_path / name
    stream.write("musicxml", fp=str(path))
    return path


def test_da_capo_al_fine_is_played_out(tmp_path):
    import music21 as m21
    part = m21.stream.Part()
    part.insert(0, m21.instrument.Vocalist())
    words = ["la", "li", "lo", "lu"]
    for i, word in enumerate(words):
        m = m21.stream.Measure(number=i + 1)
        if i == 0:
            m.append(m21.meter.TimeSignature("4/4"))
            m.insert(0, m21.tempo.MetronomeMark(number=90))
        n = m21.note.Note("C4", quarterLength=4)
        n.lyric = word
        m.append(n)
        if i == 1:
            m.append(m21.repeat.Fine())
        if i == 3:
            m.append(m21.repeat.DaCapoAlFine())
        part.append(m)
    score = m21.stream.Score([part])
    loaded = load_musicxml(_write(score, tmp_path, "dc.musicxml"))
    sung = [n.text for n in loaded.vocal[0].notes]
    assert sung == ["la", "li", "lo", "lu", "la", "li"]
    assert loaded.length == pytest.approx(24.0)
    assert [b.number for b in loaded.bars] == [1, 2, 3, 4, 1, 2]
    assert loaded.bar(1, 2).beat == pytest.approx(16.0)


def test_second_pass_of_a_repeat_sings_the_second_verse(tmp_path):
    import music21 as m21
    part = m21.stream.Part()
    for i in range(2):
        m = m21.stream.Measure(number=i + 1)
        if i == 0:
            m.append(m21.meter.TimeSignature("2/4"))
            m.leftBarline = m21.bar.Repeat(direction="start")
        for j in range(2):
            n = m21.note.Note("E4", quarterLength=1)
            n.addLyric(f"a{i}{j}")
            n.addLyric(f"b{i}{j}")
            m.append(n)
        if i == 1:
            m.rightBarline = m21.bar.Repeat(direction="end")
        part.append(m)
    path = _write(m21.stream.Score([part]), tmp_path, "verses.musicxml")
    sung = [n.text for n in load_musicxml(path).vocal[0].notes]
    assert sung == ["a00", "a01", "a10", "a11", "b00", "b01", "b10", "b11"]
    # verse 2 chosen: the first pass sings verse 2 as well
    assert [n.text for n in load_musicxml(path, verse=2).vocal[0].notes][:2] == ["b00", "b01"]


def test_musicxml_without_lyrics_is_a_clear_error(tmp_path):
    import music21 as m21
    part = m21.stream.Part()
    part.partName = "Voice"                   # named like a voice, but nothing to sing
    part.append([m21.note.Note("C4", quarterLength=1) for _ in range(8)])
    path = _write(m21.stream.Score([part]), tmp_path, "mute.musicxml")
    with pytest.raises(FileError) as info:
        load_musicxml(path)
    message = str(info.value)
    assert message.startswith(f"{path}:0: no part has lyrics")
    assert "found by their lyrics" in message


def test_unreadable_files_are_clear_errors(tmp_path):
    broken = tmp_path / "broken.musicxml"
    broken.write_text("<?xml version='1.0'?><score-partwise><part-list>", encoding="utf-8")
    with pytest.raises(FileError, match=r"broken\.musicxml:0: cannot read MusicXML"):
        load_musicxml(broken)
    with pytest.raises(FileError, match="no such MusicXML file"):
        load_musicxml(tmp_path / "missing.mxl")


def test_tenor_in_a_plain_treble_clef_sings_an_octave_lower(loaded):
    score, _ = loaded("mattinata")
    tenor = score.vocal[0]
    assert tenor.plain_treble and tenor.octave_shift("tenor") == -12 and tenor.octave_shift("soprano") == 0
    assert max(n.pitch for n in tenor.notes) == 81          # written A5, sung A4: a tenor's top
    duet, _ = loaded("serment")
    # this file marks the tenor's clef with its octave: the pitches already sound right
    assert not duet.part("Ténor").plain_treble and duet.part("Ténor").octave_shift("tenor") == 0
    assert duet.part("Soprano").octave_shift("soprano") == 0
