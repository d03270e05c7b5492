"""Performance files: the two shipped ones, and broken ones that must say
``path:line: message`` for every mistake."""

from __future__ import annotations

import shutil
import textwrap

import pytest

from aria.cli import main
from aria.errors import FileError
from aria.intelligence.score.performance import (SCORES_DIR, find_performance, load_performance, parse_at)

from score_fixtures import REPO

MATTINATA = SCORES_DIR / "mattinata" / "performance.toml"
SERMENT = SCORES_DIR / "le-serment" / "performance.toml"

GOOD = """\
[score]
music = "song.mxl"
language = "it"

[timing]
anticipation = 0.15
when_beats_stop = "continue"

[[cast]]
actor = "giggio"
part = "Flute"
x = -0.5

[[cast]]
actor = "valquiria"
part = "none"

[[cue]]
at = "6:1"
actor = "giggio"
action = "feliz"
beats = 12

[[cue]]
at = "9:4"
camera = "face:Valquiria"

[[cue]]
at = "10:1"
actor = "Valquiria"
animation = "bow"
time_scale = 1.5

[[cue]]
at = "11:1"
actor = "valquiria"
group = "Emocoes"
transparency = 0.5

[[cue]]
at = "12:1"
actor = "giggio"
stop = "Emocoes"
note = "the smile fades"
"""


@pytest.fixture
def folder(tmp_path, score_cache, actors):
    shutil.copy(MATTINATA.parent / "mattinata.mxl", tmp_path / "song.mxl")
    return tmp_path


def write(folder, text: str):
    path = folder / "performance.toml"
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def problems(path, actors) -> list[str]:
    with pytest.raises(FileError) as info:
        load_performance(path, actors)
    return [str(p) for p in info.value.problems]


def test_shipped_performances_load(score_cache, actors):
    m = load_performance(MATTINATA, actors)
    assert m.title == "Mattinata" and m.language == "it"
    assert [(c.actor, c.part) for c in m.cast] == [("giggio", "Flute"), ("valquiria", None)]
    kinds = {c.kind for c in m.cues}
    assert kinds == {"action", "animation", "camera", "transparency"}
    groups = {c.group for c in m.cues if c.kind == "action"}
    assert {"Emocoes", "Olhos", "Cabeca"} <= groups                  # emotions, eyes, head
    assert [c.beat for c in m.cues] == sorted(c.beat for c in m.cues)
    s = load_performance(SERMENT, actors)
    assert s.language == "fr" and {c.part for c in s.cast} == {"Soprano", "Ténor"}
    assert {c.actor for c in s.cues if c.actor} == {"Giggio", "Valquiria"}
    for folder in ("mattinata", "le-serment"):
        sources = (SCORES_DIR / folder / "SOURCES.md").read_text(encoding="utf-8")
        assert "CC0" in sources and "OpenScore" in sources


def test_cues_are_placed_on_the_music(score_cache, actors):
    """Musically placed: the shipped cues fall on bar lines or beats, the
    body animations and camera changes on phrase starts and ends, not at
    random fractions of a beat."""
    from aria.intelligence.score.cache import load_score
    for path in (MATTINATA, SERMENT):
        p = load_performance(path, actors)
        score, _ = load_score(p.music, p.verse, p.language)
        for cue in p.cues:
            bar, beat, _ = score.bar_beat(cue.beat)
            assert beat == int(beat), cue
        # Valquiria wakes when he asks her to ("Metti anche tu", bar 24)
    m = load_performance(MATTINATA, actors)
    wake = [c for c in m.cues if c.actor == "Valquiria" and c.kind == "transparency"]
    assert [c.at for c in wake] == ["1:1", "24:1"] and [c.value for c in wake] == [0.6, 0.0]


def test_a_good_file(folder, actors):
    p = load_performance(write(folder, GOOD), actors)
    assert p.anticipation == 0.15 and p.when_beats_stop == "continue"
    assert p.actor_names == {"giggio": "Giggio", "valquiria": "Valquiria"}
    feliz, camera, bow, alpha, stop = p.cues
    assert stop.kind == "stop" and stop.group == "Emocoes" and stop.actor == "Giggio"
    assert feliz.group == "Emocoes" and feliz.beats == 12 and feliz.length == pytest.approx(6.0)  # eighths
    assert camera.beat == pytest.approx(8 * 3 + 1.5) and camera.name == "face:Valquiria"
    assert bow.kind == "animation" and bow.time_scale == 1.5 and bow.actor == "Valquiria"
    assert alpha.value == 0.5 and alpha.group == "Emocoes"
    stage = p.layout()
    assert stage.placements["Giggio"].x == -0.5 and stage.placements["Valquiria"].x == 0.0
    assert stage.camera("face:Valquiria").target[1] > 1.0


@pytest.mark.parametrize("edit, line, message", [
    (("part = \"Flute\"", "part = \"Tenor\""), 11, "no vocal part 'Tenor' (vocal parts: Flute)"),
    (("at = \"6:1\"", "at = \"6-1\""), 19, "at must look like \"bar:beat\""),
    (("at = \"6:1\"", "at = \"99:1\""), 19, "no bar 99 (bars 1–32)"),
    (("at = \"6:1\"", "at = \"6:9\""), 19, "bar 6 has beats 1–7 (6/8)"),
    (("at = \"6:1\"", "at = \"6:1@2\""), 19, "bar 6 is played 1 time, not 2"),
    (("action = \"feliz\"", "action = \"felix\""), 21, "actor Giggio has no action 'felix'"),
    (("action = \"feliz\"", "action = \"olhar_em_volta\""), 21, "is in groups Olhos and Cabeca"),
    (("camera = \"face:Valquiria\"", "camera = \"face:Nobody\""), 26, "no camera 'face:Nobody'"),
    (("animation = \"bow\"", "animation = \"moonwalk\""), 31, "no body animation 'moonwalk'"),
    (("transparency = 0.5", "transparency = 1.5"), 38, "transparency must be between 0 and 1"),
    (("group = \"Emocoes\"", "group = \"Emotions\""), 37, "no action group 'Emotions'"),
    (("actor = \"Valquiria\"", "actor = \"Carmen\""), 30, "actor 'Carmen' is not in the cast"),
    (("anticipation = 0.15", "anticipation = \"soon\""), 6, "anticipation must be a number"),
    (("when_beats_stop = \"continue\"", "when_beats_stop = \"panic\""), 7, "must be one of hold, continue"),
    (("x = -0.5", "x = -0.5\nvoice = \"tenor\""), 13, "unknown key 'voice' in [[cast]]"),
    (("music = \"song.mxl\"", "music = \"missing.mxl\""), 2, "music file 'missing.mxl' not found"),
    (("actor = \"valquiria\"", "actor = \"giggio\""), 15, "actor 'giggio' is cast twice"),
    (("actor = \"valquiria\"", "actor = \"nobody\""), 15, "actor 'nobody': no such actor"),
    (("beats = 12", "beats = 12\ntime_dur = 3"), 22, "give beats or time_dur, not both"),
    (("language = \"it\"", "language = \"it\"\nsources = \"NOPE.md\""), 4, "sources file 'NOPE.md' not found"),
    (("time_scale = 1.5", "time_scale = 1.5\ncamera = \"wide\""), 28, "a [[cue]] does one thing"),
    (("time_scale = 1.5", "time_scale = 1.5\nbeats = 4"), 33, "beats does not apply to an animation cue"),
    (("beats = 12", "beats = 12\ntime_scale = 2"), 23, "time_scale does not apply to an action cue"),
])
def test_broken_files_say_where(folder, actors, edit, line, message):
    old, new = edit
    assert old in GOOD
    path = write(folder, GOOD.replace(old, new, 1))
    found = problems(path, actors)
    assert any(p.startswith(f"{path}:{line}: ") and message in p for p in found), found


def test_every_problem_is_reported_at_once(folder, actors):
    text = GOOD.replace("part = \"Flute\"", "part = \"Tenor\"").replace("at = \"6:1\"", "at = \"0:0\"")
    text += "\n[lights]\ncolour = 1\n"
    found = problems(write(folder, text), actors)
    assert len(found) == 3
    assert "unknown section 'lights'" in found[-1]


def test_syntax_errors_and_missing_sections(folder, actors):
    found = problems(write(folder, "[score\nmusic = 1\n"), actors)
    assert found[0].startswith(f"{folder / 'performance.toml'}:1: TOML syntax")
    found = problems(write(folder, "[timing]\nanticipation = 0.1\n"), actors)
    assert any("[score] needs music" in p for p in found)
    assert any("at least one [[cast]]" in p for p in found)


def test_a_score_without_lyrics_is_reported_in_the_performance(folder, actors):
    import music21 as m21
    part = m21.stream.Part()
    part.append([m21.note.Note("C4", quarterLength=1) for _ in range(8)])
    m21.stream.Score([part]).write("musicxml", fp=str(folder / "mute.musicxml"))
    found = problems(write(folder, GOOD.replace("song.mxl", "mute.musicxml")), actors)
    assert any(p.startswith(f"{folder / 'mute.musicxml'}:0: no part has lyrics") for p in found), found


def test_aria_check_reads_performance_files(folder, capsys, score_cache):
    assert main(["check", str(MATTINATA), str(SERMENT)]) == 0
    assert "2 files OK" in capsys.readouterr().out
    broken = write(folder, GOOD.replace("action = \"feliz\"", "action = \"felix\""))
    assert main(["check", str(broken)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"{broken}:21: actor Giggio has no action 'felix'"]


def test_aria_check_reads_musicxml(tmp_path, capsys, score_cache):
    import music21 as m21
    assert main(["check", str(SCORES_DIR / "le-serment" / "le-serment.mxl")]) == 0
    part = m21.stream.Part()
    part.append([m21.note.Note("C4", quarterLength=1) for _ in range(8)])
    mute = tmp_path / "mute.musicxml"
    m21.stream.Score([part]).write("musicxml", fp=str(mute))
    capsys.readouterr()
    assert main(["check", str(mute)]) == 1
    assert capsys.readouterr().err.startswith(f"{mute}:0: no part has lyrics")


def test_find_performance_and_parse_at(tmp_path):
    assert find_performance(None) == MATTINATA
    assert find_performance("le-serment") == SERMENT
    assert find_performance(SCORES_DIR / "le-serment") == SERMENT
    with pytest.raises(FileError, match="no such score"):
        find_performance(tmp_path / "nothing")
    assert parse_at("17:1") == (17, 1.0, 1)
    assert parse_at(" 9 : 2.5 ") == (9, 2.5, 1)
    assert parse_at("23:1@2") == (23, 1.0, 2)
    with pytest.raises(ValueError):
        parse_at("bar 3")
    assert (REPO / "docs" / "scores.md").is_file()
