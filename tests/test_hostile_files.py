"""Files a hostile but fair user may hand to ``aria`` (issue 15): each is
refused with ``path:line: message`` and exit 1 by ``aria check`` and by the
command that would have run it, never a traceback, a hang or a frozen show."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import time

import numpy as np
import pytest

from aria.actions.actionfile import load_action_file
from aria.cli import main
from aria.commands.check import check
from aria.errors import FileError
from aria.expressions import ExpressionTable
from aria.intelligence.score.musicxml import load_musicxml
from aria.ifp import set_password
from aria.limits import (MAX_MUSICXML_BYTES, MAX_MXL_UNCOMPRESSED, MAX_TEXT_FILE_BYTES, MAX_TOML_DEPTH,
                         MUSICXML_PARSE_SECONDS)
from aria.stage.clips import load_clips_file
from aria.tomlfile import TomlDocument

from core_fixtures import PROJECT


def aria(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aria", *args], capture_output=True, text=True,
                          cwd=PROJECT, timeout=timeout)


def one_problem(result: subprocess.CompletedProcess, path, line: int, words: str) -> None:
    """Exit 1 and exactly one ``path:line: message`` line on stderr."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 1 and len(lines) == 1, result.stderr
    assert lines[0].startswith(f"{path}:{line}: ") and words in lines[0], lines[0]


def test_a_trigger_too_fast_to_scan_is_refused_before_the_show(tmp_path):
    actions = (PROJECT / "actors/giggio/actions.txt").read_text(encoding="utf-8")
    path = tmp_path / "fast.txt"
    path.write_text(actions + "\nActionGroup Probe\nAction a 0 5 0\n"
                    "  feliz 0 0 1 0 constante 1 triggered_by seno 1e-300 1\n", encoding="utf-8")
    line = len(path.read_text(encoding="utf-8").splitlines())
    one_problem(aria("check", "--actor", "giggio", str(path), timeout=60), path, line, "period must be at least")
    one_problem(aria("trace", "giggio", "--actions", str(path), "--seconds", "1", timeout=60), path, line,
                "period must be at least")


def _load_seconds(load, text_for, path, n: int) -> float:
    path.write_text(text_for(n), encoding="utf-8")
    start = time.perf_counter()
    load(path)
    return time.perf_counter() - start


@pytest.mark.parametrize("kind", ["expressions", "actions", "clips"])
def test_loading_is_linear(tmp_path, giggio, kind):
    """Issue 15: one line lookup per entry scanned the whole file (4000
    expressions took 20 s). 8× the entries (1000 and 8000; clips 250 and 2000) must take about 8× the time; a
    quadratic loader takes 64×. The best of three runs of each size, side by
    side in one run, so a busy machine skews both alike."""
    known = lambda e: giggio.expressions.resolve(e) is not None     # noqa: E731
    loaders = {
        "expressions": (lambda p: ExpressionTable.load(p, giggio.channels),
                        lambda n: "".join(f'alias{i} = "e{i}"\n' for i in range(n))
                        + "".join(f"[e{i}]\nhead_x = 1.0\nhead_y = 0.5\n" for i in range(n))),
        "actions": (lambda p: load_action_file(p, known),
                    lambda n: "ActionGroup G\n" + "".join(f"Action a{i} 0 1 0\n  feliz 0 0 1 0 seno 1 0.5\n"
                                                          for i in range(n))),
        "clips": (lambda p: load_clips_file(p, giggio.rig),
                  lambda n: "".join(f'[[clip]]\nname = "c{i}"\n[[clip.track]]\nnode = "head"\n'
                                    f"rotation = [[0, 0, 0, 0], [1, 10, 0, 0]]\n" for i in range(n))),
    }
    load, text_for = loaders[kind]
    n = 250 if kind == "clips" else 1000        # a clip costs more than a line: fewer of them
    path = tmp_path / ("clips.toml" if kind == "clips" else f"{kind}.toml")
    small = min(_load_seconds(load, text_for, path, n) for _ in range(3))
    large = min(_load_seconds(load, text_for, path, 8 * n) for _ in range(3))
    assert large / small < 20, f"{kind}: {n} entries {small:.3f} s, {8 * n} entries {large:.3f} s"


SERIAL = '[device]\nname = "probe"\nadapter = "serial"\nurl = "loop://"\nformat = "fastrak-ascii"\n'


@pytest.mark.parametrize("extra, line, words", [
    ("init = 5\n", 6, "device init must be a list of ASCII strings"),
    ("baudrate = -115200\n", 6, "device baudrate must be an integer from 50 to 4000000"),
    ("station = 99\n", 6, "device station must be an integer from 1 to 16"),
    ("stations = 1\n", 6, "unknown serial device field 'stations'"),
    ('format = "morse"\n', 5, "unknown record format 'morse'"),
    ("\n[conductor]\nanticipation = nan\n", 8, "anticipation must be a number from -1 to 1"),
    ("\n[conductor]\nrefractory = -1\n", 8, "refractory must be a number from 0 to 5"),
])
def test_a_profile_that_would_break_at_run_time_fails_its_check(tmp_path, extra, line, words):
    """`aria check` and the command that uses the profile refuse it alike
    (`aria beats` died with a TypeError; NaN anticipation gave 504 NaN beats)."""
    text = SERIAL.replace('format = "fastrak-ascii"\n', extra) if extra.startswith("format") else SERIAL + extra
    path = tmp_path / "probe.toml"
    path.write_text(text, encoding="utf-8")
    problems = check([str(path)])
    assert [(p.line, words in p.message) for p in problems] == [(line, True)], problems
    assert main(["beats", "--baton", "serial:loop://", "--profile", str(path), "--seconds", "0.1"]) == 1


@pytest.mark.parametrize("keys, words", [
    ("[[0, nan, 0, 0], [1, 10, 0, 0]]", "finite numbers"),
    ("[[0, 0, 0, 0], [inf, 10, 0, 0]]", "finite numbers"),
    ("[[0, 0, 0, 0], [1, 1e300, 0, 0]]", "finite numbers"),
    ("[[-5, 0, 0, 0], [1, 10, 0, 0]]", "key times must be from 0"),
])
def test_clips_with_keys_past_the_limits_fail_their_check(tmp_path, giggio, keys, words):
    path = tmp_path / "clips.toml"
    path.write_text(f'[[clip]]\nname = "probe"\n[[clip.track]]\nnode = "head"\nrotation = {keys}\n', encoding="utf-8")
    problems = check([str(path)], "giggio")
    assert [(p.line, words in p.message) for p in problems] == [(2, True)], problems
    with pytest.raises(FileError):
        load_clips_file(path, giggio.rig)


def musicxml(tempo: str = "100", duration: str = "1") -> str:
    """A one-bar song of four sung quarter notes under a tempo mark."""
    notes = "".join(f"<note><pitch><step>C</step><octave>5</octave></pitch><duration>{duration}</duration>"
                    "<type>quarter</type><lyric number=\"1\"><syllabic>single</syllabic><text>la</text></lyric></note>"
                    for _ in range(4))
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<score-partwise version="3.1"><part-list>'
            '<score-part id="P1"><part-name>Voice</part-name></score-part></part-list><part id="P1">'
            '<measure number="1"><attributes><divisions>1</divisions><time><beats>4</beats><beat-type>4</beat-type>'
            '</time><clef><sign>G</sign><line>2</line></clef></attributes><direction><direction-type><metronome>'
            f'<beat-unit>quarter</beat-unit><per-minute>{tempo}</per-minute></metronome></direction-type>'
            f'<sound tempo="{tempo}"/></direction>{notes}</measure></part></score-partwise>')


@pytest.mark.parametrize("tempo, duration, words", [
    ("-120", "1", "tempo -120 quarter notes per minute is outside 10…1000"),
    ("1e308", "1", "tempo 1e+308 quarter notes per minute is outside"),
    ("100", "0", "none of its sung notes has a length"),
])
def test_a_score_that_would_sing_nothing_fails_its_check(tmp_path, tempo, duration, words):
    """A negative or 1e308 tempo put every cue at 0.000; zero-length notes sang only "rest"."""
    path = tmp_path / "song.musicxml"
    path.write_text(musicxml(tempo, duration), encoding="utf-8")
    problems = check([str(path)])
    assert len(problems) == 1 and problems[0].line == 0 and words in problems[0].message, problems
    with pytest.raises(FileError) as caught:
        load_musicxml(path)
    assert words in str(caught.value)
    good = tmp_path / "good.musicxml"
    good.write_text(musicxml(), encoding="utf-8")
    assert load_musicxml(good).tempos == ((0.0, 100.0),)


def test_a_zip_bomb_score_is_refused_before_it_expands(tmp_path):
    """Issue 15: a 510 KB .mxl whose member expands to 500 MB took 3.1 GB.
    The declared sizes are summed first; the child's peak memory stays under 300 MiB."""
    import zipfile
    bomb = tmp_path / "bomb.mxl"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("META-INF/container.xml", '<container><rootfiles><rootfile full-path="s.xml"/>'
                                                   "</rootfiles></container>")
        with archive.open("s.xml", "w", force_zip64=True) as member:
            member.write(b'<?xml version="1.0"?><score-partwise><!--')
            block = b" " * (1 << 20)
            for _ in range((MAX_MXL_UNCOMPRESSED >> 20) + 8):
                member.write(block)
            member.write(b"--></score-partwise>")
    assert bomb.stat().st_size < 1 << 20
    start = time.monotonic()
    one_problem(aria("check", str(bomb)), bomb, 0, "expands to")
    assert time.monotonic() - start < 30
    # the same check in a child that reports its own peak memory
    # (VmHWM, not ru_maxrss: Linux carries the forking parent's peak across exec into ru_maxrss)
    code = ("import re, sys\nfrom aria.cli import main\ncode = main(['check', sys.argv[1]])\n"
            "status = open('/proc/self/status').read()\n"
            "print(code, re.search(r'VmHWM:\\s+([0-9]+) kB', status).group(1))")
    done = subprocess.run([sys.executable, "-c", code, str(bomb)], capture_output=True, text=True, cwd=PROJECT,
                          timeout=60)
    code, peak_kib = map(int, done.stdout.split())
    assert code == 1 and peak_kib < 300 * 1024, f"peak {peak_kib} KiB"
    with pytest.raises(FileError, match="limit"):
        load_musicxml(bomb)


def test_toml_nested_too_deep_is_a_line_not_a_recursion_error(tmp_path):
    deep = tmp_path / "expressions.toml"
    deep.write_text("x = 1\nnested = " + "[" * 1000 + "]" * 1000 + "\n", encoding="utf-8")
    one_problem(aria("check", str(deep)), deep, 2, f"nested more than {MAX_TOML_DEPTH} deep")
    fine = "a = " + "[" * (MAX_TOML_DEPTH - 2) + "1" + "]" * (MAX_TOML_DEPTH - 2) + "\n"
    assert TomlDocument(tmp_path / "ok.toml", fine).data["a"]


def test_a_saved_file_keeps_its_mode_and_leaves_no_temporary(tmp_path, monkeypatch, giggio):
    path = tmp_path / "expressions.toml"
    path.write_text("[feliz]\nsmile_left = 1.0\n", encoding="utf-8")
    os.chmod(path, 0o644)
    stale = tmp_path / ".expressions.toml.abc123.tmp"     # a save killed half-way, long ago
    stale.write_text("[feliz]\nmou", encoding="utf-8")
    os.utime(stale, (time.time() - 3600, time.time() - 3600))
    synced: list[bool] = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(stat.S_ISDIR(os.fstat(fd).st_mode)), real_fsync(fd)))
    table = ExpressionTable.load(path, giggio.channels)
    table.save(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644, "the mode survives a save"
    assert not stale.exists() and [p.name for p in tmp_path.iterdir()] == ["expressions.toml"]
    assert synced == [False, True], "the file, then its folder"
    users = tmp_path / "users"
    synced.clear()
    set_password(users, "maestro", "s3cret-Baton", n=2 ** 10)
    assert stat.S_IMODE(users.stat().st_mode) == 0o600 and synced == [False, True]


def test_files_past_their_size_limit_are_refused_unread(tmp_path, giggio):
    big = tmp_path / "expressions.toml"
    with big.open("w", encoding="utf-8") as out:
        out.write("# padding\n" * ((MAX_TEXT_FILE_BYTES // 10) + 1))
    with pytest.raises(FileError, match=f"larger than the {MAX_TEXT_FILE_BYTES >> 20} MiB limit"):
        ExpressionTable.load(big, giggio.channels)
    actions = big.with_name("actions.txt")
    big.rename(actions)
    with pytest.raises(FileError, match="MiB limit"):
        load_action_file(actions)
    score = tmp_path / "score.musicxml"
    with score.open("wb") as out:
        out.truncate(MAX_MUSICXML_BYTES + 1)          # sparse: no time spent writing it
    with pytest.raises(FileError, match=f"more than the {MAX_MUSICXML_BYTES >> 20} MiB limit"):
        load_musicxml(score)


def test_a_score_that_parses_too_long_is_cut_off(tmp_path):
    """Valid XML around a huge comment parsed for minutes: the parse has a
    budget (MUSICXML_PARSE_SECONDS; a short one here, the same code)."""
    song = musicxml()
    at = song.index("<part id")
    slow = tmp_path / "slow.musicxml"
    slow.write_text(song[:at] + "<!--" + " " * (8 << 20) + "-->" + song[at:], encoding="utf-8")
    start = time.monotonic()
    with pytest.raises(FileError, match="took more than 0.3 s to parse"):
        load_musicxml(slow, time_budget=0.3)
    assert time.monotonic() - start < 3
    fine = tmp_path / "fine.musicxml"
    fine.write_text(song, encoding="utf-8")
    assert load_musicxml(fine, time_budget=30).tempos == ((0.0, 100.0),)
    assert MUSICXML_PARSE_SECONDS >= 10, "real scores parse in under a second: room for slow machines"


def test_a_model_animation_with_a_bad_fade_fails_its_check(tmp_path):
    """A glTF animation's extras fade becomes the clip's crossfade; a negative or NaN one broke every pose."""
    from aria.stage.gltf import GlbWriter
    writer = GlbWriter()
    writer.add_node("root")
    writer.add_animation("nod", [("root", "translation", "LINEAR", np.array([0.0, 1.0]), np.zeros((2, 3)))],
                         extras={"fade": -1})
    model = tmp_path / "model.glb"
    model.write_bytes(writer.to_bytes())
    one_problem(aria("check", str(model)), model, 0, "extras fade must be a number of seconds")


FALLS_AS_IT_STARTS = """ActionGroup G 0 a
  Action a 0 0 1
    rotx 0 0 1 0 constante 1
"""


def test_a_default_action_that_falls_as_it_starts_is_refused(tmp_path):
    """It fell the instant it started and its group's default returned in the
    same instant, forever: aria trace hung and a show's frame loop froze."""
    path = tmp_path / "actions.txt"
    path.write_text(FALLS_AS_IT_STARTS)
    done = aria("trace", "giggio", "--actions", str(path), "--seconds", "1", timeout=60)
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines() == [
        f"{path}:2: default action 'a' of group 'G' falls as it starts (tin + tdur is 0): give it a rise or "
        "hold, or make all three times 0 (runs until stopped)"]


def test_the_compositor_does_not_restart_such_a_default_in_the_same_instant():
    """An ActionFile built in code passes no parser: the compositor itself must
    not loop. In a child process with a time limit, so a regression fails
    instead of hanging the suite."""
    code = f"""
import dataclasses
from aria.actions.actionfile import parse_action_file
from aria.actions.compositor import Compositor
from aria.expressions import ExpressionTable
from aria.expressions.created import CreatedExpression
from aria.expressions.library import ChannelSet
text = {FALLS_AS_IT_STARTS.replace('Action a 0 0 1', 'Action a 0 1 1')!r}
parsed = parse_action_file(text)
group = parsed.groups[0]
falling = dataclasses.replace(group.actions[0], tdur=0.0)
file = dataclasses.replace(parsed, groups=(dataclasses.replace(group, actions=(falling,)),))
comp = Compositor(seed=1)
channels = ChannelSet()
comp.add_actor("A", file, ExpressionTable(channels, [CreatedExpression("rotx", {{"head_x": 1.0}})]))
levels = [comp.evaluate(t / 10) is not None for t in range(30)]
print("frames", len(levels))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=PROJECT, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["frames", "30"]
