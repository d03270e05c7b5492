import csv
import subprocess
import sys

import numpy as np
import pytest

from aria.cli import main
from aria.expressions import BASIC_CHANNELS

from core_fixtures import DATA, PROJECT


def aria(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "aria", *args], capture_output=True, text=True,
                          cwd=cwd or PROJECT, timeout=120)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_trace_csv_and_png(tmp_path):
    out_csv, out_png = tmp_path / "t.csv", tmp_path / "t.png"
    result = aria("trace", "giggio", "--run", "Emocoes/Espirro@1", "--no-defaults", "--seconds", "12",
                  "--fps", "20", "--seed", "3", "--csv", str(out_csv), "--png", str(out_png))
    assert result.returncode == 0, result.stderr
    header, rows = read_csv(out_csv)
    assert header == ["t", *BASIC_CHANNELS]
    assert rows.shape == (240, 18)
    np.testing.assert_allclose(rows[:, 0], np.arange(240) / 20)
    head_x = rows[:, header.index("head_x")]
    assert np.all(head_x[rows[:, 0] < 1.0] == 0) and head_x[rows[:, 0] == 4.5][0] == pytest.approx(1.0, abs=1e-3)
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out_png.stat().st_size > 10000
    assert "channels moved" in result.stdout and "head_x" in result.stdout


def test_trace_stop_transparency_and_seed(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    common = ["trace", "valquiria", "--run", "Emocoes/feliz@0", "--stop", "Emocoes/feliz@3",
              "--transparency", "Emocoes=0.5", "--seconds", "6", "--seed", "9"]
    assert aria(*common, "--csv", str(a)).returncode == 0
    assert aria(*common, "--csv", str(b)).returncode == 0
    assert a.read_text() == b.read_text()           # the same seed, the same frames
    header, rows = read_csv(a)
    smile = rows[:, header.index("smile_left")]
    assert np.abs(smile[(rows[:, 0] > 1.0) & (rows[:, 0] < 3.0)]).max() > 0.05
    assert np.all(smile[rows[:, 0] >= 4.0] == 0)    # stopped at 3 s with tout 1 s


def test_trace_replacement_action_file(tmp_path):
    out = tmp_path / "i3.csv"
    result = aria("trace", "giggio", "--actions", str(DATA / "tabela_I3.txt"), "--run", "Emocoes/assobio",
                  "--seconds", "2", "--csv", str(out))
    assert result.returncode == 0, result.stderr
    header, rows = read_csv(out)
    assert np.abs(rows[:, header.index("head_z")]).max() > 0


@pytest.mark.parametrize("args, message", [
    (["--run", "Nope/feliz"], "no action group 'Nope' (groups: NaoIntencionais Emocoes"),
    (["--run", "Emocoes/nope"], "no action 'nope' in Emocoes (actions: Espirro triste feliz"),
])
def test_trace_bad_names(args, message):
    # a name the actor's file does not have: the argument is wrong (2), the file is fine
    result = aria("trace", "giggio", "--seconds", "1", *args)
    assert result.returncode == 2 and message in result.stderr
    assert "Traceback" not in result.stderr


def test_trace_bad_arguments(capsys):
    with pytest.raises(SystemExit):
        main(["trace", "giggio", "--run", "feliz"])
    assert "GROUP/ACTION" in capsys.readouterr().err
    assert main(["trace", "giggio", "--fps", "0"]) == 2


def test_check_good_and_bad_files(tmp_path):
    good = aria("check", "actors/giggio/actor.toml", "actors/giggio/expressions.toml",
                "actors/giggio/actions.txt", "actors/valquiria/actions.txt")
    assert good.returncode == 0 and "4 files OK" in good.stdout
    bad = tmp_path / "bad.actions"
    bad.write_text("ActionGroup G\nAction a 1 1 1\n  feliz 0 0 0 0 wobble\n  sorrir 0 0 0 0 constante\n"
                   "Action b 1 -1 1\n", encoding="utf-8")
    result = aria("check", "--actor", "giggio", str(bad))
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert [line.split(": ", 1)[0] for line in lines] == [f"{bad}:3", f"{bad}:4", f"{bad}:5"]
    assert "unknown curve 'wobble'" in lines[0] and "unknown expression 'sorrir'" in lines[1]
    # without an actor, expression names are not checked
    syntax = aria("check", str(bad))
    assert [line.split(": ", 1)[0] for line in syntax.stderr.strip().splitlines()] == [f"{bad}:3", f"{bad}:5"]
    missing = aria("check", str(tmp_path / "none.txt"))
    assert missing.returncode == 1 and "no such file" in missing.stderr


def test_check_finds_the_actor_folder_a_file_sits_in(tmp_path):
    folder = tmp_path / "giggio"
    folder.mkdir()
    for name in ("actor.toml", "expressions.toml"):
        (folder / name).write_text((PROJECT / "actors" / "giggio" / name).read_text(encoding="utf-8"),
                                   encoding="utf-8")
    (folder / "actions.txt").write_text("ActionGroup G\nAction a 1 1 1\n  feliz 0 0 0 0 constante\n"
                                        "  zangado 0 0 0 0 constante\n", encoding="utf-8")
    result = aria("check", str(folder / "actions.txt"))
    assert result.returncode == 1 and "actions.txt:4: unknown expression 'zangado'" in result.stderr
    result = aria("check", str(folder / "actor.toml"))
    assert result.returncode == 1 and "zangado" in result.stderr   # an actor is checked with its files
    bad_expr = folder / "expressions.toml"
    bad_expr.write_text("[x]\nsmile = 1\n", encoding="utf-8")
    result = aria("check", str(bad_expr))
    assert result.returncode == 1 and f"{bad_expr}:2: expression 'x': unknown channel 'smile'" in result.stderr


def test_check_device_profiles_and_performances(tmp_path):
    good = aria("check", *sorted(str(p) for p in (PROJECT / "devices").glob("*.toml")))
    assert good.returncode == 0, good.stderr
    bad = tmp_path / "baton.toml"
    bad.write_text('[device]\nadapter = "telepathy"\n', encoding="utf-8")
    result = aria("check", str(bad))
    assert result.returncode == 1 and result.stderr.startswith(f"{bad}:2:")


def test_check_models_and_clips(tmp_path):
    good = aria("check", "actors/giggio/giggio.glb", "actors/valquiria/clips.toml")
    assert good.returncode == 0, good.stderr
    junk = tmp_path / "junk.glb"
    junk.write_bytes(b"not a glTF file at all")
    result = aria("check", str(junk))
    assert result.returncode == 1 and result.stderr.startswith(f"{junk}:0:")
    loose = tmp_path / "clips.toml"
    loose.write_text((PROJECT / "actors" / "giggio" / "clips.toml").read_text(encoding="utf-8"), encoding="utf-8")
    result = aria("check", str(loose))
    assert result.returncode == 1 and "checked against its actor" in result.stderr
    assert aria("check", "--actor", "giggio", str(loose)).returncode == 0
