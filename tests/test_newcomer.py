"""A newcomer's papercuts (issue 12): output folders made, one exit-code
rule for every command, the CLI's small answers."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from aria.cli import EXIT_STATUS, main

from core_fixtures import PROJECT


def test_outputs_go_into_folders_that_do_not_exist_yet(tmp_path, capsys):
    deep = tmp_path / "out" / "traces" / "t.csv"
    assert main(["trace", "giggio", "--seconds", "1", "--fps", "10", "--csv", str(deep)]) == 0
    rows = deep.read_text(encoding="utf-8").splitlines()
    assert len(rows) == 1 + 10 and rows[0].startswith("t,")
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder", encoding="utf-8")
    capsys.readouterr()
    # an output that cannot be written is a usage error (exit 2), said before any work
    with pytest.raises(SystemExit) as done:
        main(["trace", "giggio", "--seconds", "1", "--csv", str(blocker / "t.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert done.value.code == 2 and err[-1].startswith("aria trace: error: argument --csv:")
    assert err[-1].endswith(f"{blocker}: is a file, not a folder (the output {blocker / 't.csv'} goes inside it)")


def run_aria(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aria", *args], capture_output=True, text=True, cwd=PROJECT,
                          timeout=120)


def test_devices_holds_back_the_midi_libraries_own_lines():
    # without an ALSA sequencer or a JACK server their C libraries print on fd 2
    for args in ((), ("--api", "jack")):
        done = run_aria("devices", *args)
        assert done.returncode == 0 and done.stderr == "", done.stderr
        assert "MIDI inputs:" in done.stdout
        assert "ALSA lib" not in done.stdout and "Cannot connect to server" not in done.stdout
    report = json.loads(run_aria("devices", "--json", "--api", "jack").stdout)
    if "error" in report["midi"]:          # a machine with no JACK server running: its lines are kept there
        assert report["midi"]["library_messages"]


@pytest.mark.parametrize("argv, code, says", [
    # 2: the arguments are wrong
    (["lipsync", "mattinata", "--fps", "0"], 2, "--fps must be positive"),
    (["lipsync", "mattinata", "--part", "Piano"], 2, "no vocal part 'Piano' (vocal parts: Flute)"),
    (["lipsync", "scores/mattinata/SOURCES.md", "scores/le-serment/SOURCES.md"], 2, "one score at a time, not 2"),
    (["trace", "giggio", "--run", "Emocoes/alegre@1"], 2, "(actions: Espirro triste feliz MedoBarata assobio)"),
    (["trace", "giggio", "--seconds", "0"], 2, "--seconds must be a positive number"),
    (["render", "-o", "x.txt"], 2, "the output must be an .mp4"),
    (["beats", "--baton", "osc:port"], 2, "osc: needs a UDP port number"),
    (["serve", "--headless", "--fps", "0"], 2, "--fps must be between 1 and 1000"),
    (["lipsync", "mattinata", "--no-such-option"], 2, "aria lipsync: error: unrecognized arguments"),
    # 1: a file or a device is bad or missing
    (["lipsync", "no-such-score"], 1, "no-such-score:0: no such score"),
    (["trace", "nobody"], 1, "nobody:0: no such actor"),
    (["serve", "--headless", "nobody"], 1, "nobody: neither an actor nor a performance"),
    (["beats", "--baton", "log:/no/such.jsonl"], 1, "/no/such.jsonl:0: no such log file"),
    (["check", "README.md"], 1, "README.md:"),
    (["ifp", "--port", "1", "GET", "Actors"], 1, "cannot connect to 127.0.0.1:1"),
])
def test_one_exit_code_rule_for_every_command(argv, code, says, capsys, aria_cache, monkeypatch):
    monkeypatch.chdir(PROJECT)
    try:
        got = main(argv)
    except SystemExit as exc:          # argparse's own usage errors
        got = exc.code
    err = capsys.readouterr().err
    assert got == code and says in err, (got, err)
    assert "Traceback" not in err


def test_every_help_states_the_exit_status(capsys):
    for argv in (["--help"], ["render", "--help"], ["lipsync", "--help"], ["devices", "--help"]):
        with pytest.raises(SystemExit):
            main(argv)
        text = " ".join(capsys.readouterr().out.split())
        assert EXIT_STATUS in text, argv


def test_lipsync_of_a_score_folders_files_reads_its_performance(tmp_path, aria_cache, capsys, monkeypatch):
    monkeypatch.chdir(PROJECT)
    files = sorted(str(p.relative_to(PROJECT)) for p in (PROJECT / "scores" / "mattinata").iterdir())
    assert len(files) == 3              # what the shell makes of scores/mattinata/*
    out = tmp_path / "m.tsv"
    assert main(["lipsync", *files, "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "reading scores/mattinata/performance.toml (of the 3 files given)" in err
    assert "13.125\tAI" in out.read_text(encoding="utf-8")
