"""``aria lipsync``: the three export formats, parts, tempo, errors."""

from __future__ import annotations

import json

import pytest

from aria.cli import main
from aria.commands.lipsync import export
from aria.intelligence.score.lipsync import MouthCue
from aria.intelligence.score.visemes import SHAPES

from score_fixtures import shared


def test_tsv_of_the_default_performance(tmp_path, score_cache, capsys):
    out = tmp_path / "m.tsv"
    assert main(["lipsync", "mattinata", "-o", str(out)]) == 0
    assert "for Flute (it, rules)" in capsys.readouterr().err
    rows = [line.split("\t") for line in out.read_text(encoding="utf-8").splitlines()]
    times = [float(t) for t, _ in rows]
    assert times == sorted(times) and rows[0] == ["0.000", "rest"] and rows[-1][1] == "rest"
    assert {s for _, s in rows} <= set(SHAPES)
    # "L'au-" on the pickup to bar 7 at 80 BPM: beat 17.5 → 13.125 s, its L just before
    assert ["13.125", "AI"] in rows
    i = rows.index(["13.125", "AI"])
    assert rows[i - 1][1] == "L" and 13.125 - float(rows[i - 1][0]) == pytest.approx(0.08)


def test_json_of_a_part_of_a_shared_file_at_another_tempo(tmp_path, score_cache):
    out = tmp_path / "tenor.json"
    assert main(["lipsync", str(shared("serment")), "--part", "Ténor", "--tempo", "46", "-o", str(out)]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["metadata"]["part"] == "Ténor" and doc["metadata"]["language"] == "fr"
    cues = doc["mouthCues"]
    assert all(c["end"] > c["start"] for c in cues)
    assert all(a["end"] == b["start"] for a, b in zip(cues, cues[1:]))
    assert {c["value"] for c in cues} <= set(SHAPES)
    # half the printed tempo (92): twice as long
    normal = tmp_path / "normal.json"
    assert main(["lipsync", str(shared("serment")), "--part", "2", "-o", str(normal)]) == 0
    fast = json.loads(normal.read_text(encoding="utf-8"))
    assert doc["metadata"]["duration"] == pytest.approx(2 * fast["metadata"]["duration"], rel=1e-3)


def test_moho_dat(tmp_path, score_cache):
    out = tmp_path / "s.dat"
    assert main(["lipsync", "le-serment", "--fps", "30", "--format", "dat", "-o", str(out)]) == 0
    lines = out.read_text(encoding="utf-8").splitlines()
    assert lines[0] == "MohoSwitch1" and lines[1] == "1 rest"
    frames = [int(line.split()[0]) for line in lines[1:]]
    assert frames == sorted(frames) and len(set(frames)) == len(frames)


def test_export_formats_from_cues():
    cues = [MouthCue(0.0, 1.0, "rest", "rest"), MouthCue(1.0, 1.08, "MBP", "consonant"),
            MouthCue(1.08, 1.5, "AI", "vowel"), MouthCue(1.5, 2.0, "rest", "rest")]
    assert export(cues, "tsv") == "0.000\trest\n1.000\tMBP\n1.080\tAI\n1.500\trest\n2.000\trest\n"
    assert export(cues, "dat", fps=24) == "MohoSwitch1\n1 rest\n25 MBP\n26 AI\n37 rest\n"
    # two shapes in one frame: the later shows
    assert export(cues, "dat", fps=10) == "MohoSwitch1\n1 rest\n11 AI\n16 rest\n"
    assert json.loads(export(cues, "json"))["mouthCues"][1] == {"start": 1.0, "end": 1.08, "value": "MBP"}


def test_errors(tmp_path, score_cache, capsys):
    assert main(["lipsync", "mattinata", "--part", "Piano"]) == 2        # a part the file does not have
    err = capsys.readouterr().err
    assert "mattinata.mxl: no vocal part 'Piano' (vocal parts: Flute)" in err
    assert main(["lipsync", str(tmp_path / "nothing.mxl")]) == 1
    assert "no such score" in capsys.readouterr().err
    assert main(["lipsync", "mattinata", "--fps", "0"]) == 2
