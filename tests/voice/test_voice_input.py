"""Bad input a singer meets, through the CLI: a part without words, a word
nobody can read, notes out of the voice's range, a score with no voice."""

from __future__ import annotations

import numpy as np

from voice_fixtures import aria, f0_track, read_wav


def _score(tmp_path, name: str, part_name: str, pitches, lyrics=None):
    import music21 as m21
    part = m21.stream.Part()
    part.partName = part_name
    for i, p in enumerate(pitches):
        n = m21.note.Note(p, quarterLength=1)
        if lyrics is not None and lyrics[i]:
            n.lyric = lyrics[i]
        part.append(n)
    piano = m21.stream.Part()
    piano.partName = "Piano"
    piano.append([m21.chord.Chord(["C3", "E3", "G3"], quarterLength=4) for _ in range(len(pitches) // 4)])
    score = m21.stream.Score([part, piano])
    score.insert(0, m21.tempo.MetronomeMark(number=120))
    path = tmp_path / name
    score.write("musicxml", fp=str(path))
    return path


def _warnings(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "warning:" in line]


def test_a_voice_without_lyrics_is_sung_on_a_with_one_warning(tmp_path, aria_cache):
    path = _score(tmp_path, "wordless.musicxml", "Tenor", ["C4", "D4", "E4", "F4", "G4", "A4", "G4", "E4"])
    out = tmp_path / "w.wav"
    done = aria("sing", str(path), "-o", str(out), "--voice", "tenor")
    assert done.returncode == 0, done.stderr
    assert _warnings(done.stderr) == ["aria sing: warning: Giggio: part 'Tenor' has no lyrics: sung on \"a\""]
    x, rate = read_wav(out)
    f0, t = f0_track(x, rate)
    # eight beats at 120, sung (no treble-clef octave: the part is written where it sounds for the tenor)
    voiced = (f0[(t > 0.1) & (t < 3.9)] > 0).mean()
    assert voiced > 0.8


def test_a_word_without_vowels_is_named_with_its_bar(tmp_path, aria_cache):
    lyrics = ["Can", "ta", "re", "Hmm", "la", "lu", "na", "ve"]
    path = _score(tmp_path, "hum.musicxml", "Voice", ["C4", "D4", "E4", "F4", "G4", "A4", "G4", "E4"], lyrics)
    done = aria("sing", str(path), "-o", str(tmp_path / "h.wav"), "--voice", "tenor")
    assert done.returncode == 0, done.stderr
    assert _warnings(done.stderr) == ["aria sing: warning: Giggio: bar 1: cannot read 'Hmm': sung on its vowels"]


def test_notes_out_of_range_go_an_octave_over_with_a_warning(tmp_path, aria_cache):
    lyrics = ["la"] * 8
    # a tenor part with two notes far below the tenor's C3
    path = _score(tmp_path, "low.musicxml", "Voice", ["E2", "F2", "C3", "D3", "E3", "F3", "G3", "A3"], lyrics)
    out = tmp_path / "low.wav"
    done = aria("sing", str(path), "-o", str(out), "--voice", "tenor")
    assert done.returncode == 0, done.stderr
    (warning,) = _warnings(done.stderr)
    assert "2 notes outside the tenor's range (C3–C5) sung an octave up" in warning and "bar 1" in warning
    x, rate = read_wav(out)
    f0, t = f0_track(x, rate)
    first = np.median(f0[(t > 0.15) & (t < 0.4) & (f0 > 0)])       # E2 sung as E3
    assert 1200 * abs(np.log2(first / 164.81)) < 50


def test_a_score_with_no_voice_renders_the_accompaniment_and_says_so(tmp_path, aria_cache):
    import music21 as m21
    piano = m21.stream.Part()
    piano.partName = "Piano"
    piano.append([m21.chord.Chord(["C4", "E4", "G4"], quarterLength=4) for _ in range(4)])
    path = tmp_path / "piano.musicxml"
    m21.stream.Score([piano]).write("musicxml", fp=str(path))
    done = aria("render", str(path), "-o", str(tmp_path / "p.mp4"), "--seconds", "2", "--size", "96x54")
    assert done.returncode == 0, done.stderr
    assert "warning: no vocal part is cast to a singer: the accompaniment only" in done.stderr
    assert "voices none" in done.stderr
    sing = aria("sing", str(path), "-o", str(tmp_path / "p.wav"))
    assert sing.returncode == 1 and sing.stderr.strip() == f"{path}:0: no vocal part to sing (no part has " \
                                                           "lyrics or a singer's name)"
