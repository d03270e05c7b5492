"""Every flag of every ``aria`` command against hostile values (issue 15):
a usage error (exit 2) or a value inside the flag's documented range, never a
traceback; and the outputs that cannot be written are refused before any work."""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import subprocess
import sys
import time

import pytest

from aria.cli import build_parser, main
from aria.commands.arguments import writable_file

from core_fixtures import PROJECT

HOSTILE = ["nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e7", "-1", "0", "-0", "1e-308", "", " ", "x",
           "9" * 40, "0x10", "1_0", "١", "/proc/x.csv", "/", "/proc/nonexistent/x", "/dev/null/x", "\x00", "é" * 300]


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser, _ = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _positionals(name: str) -> list[str]:
    """The least each command needs before its flags parse."""
    return {"trace": ["giggio"], "check": ["x"], "passwd": ["someone"], "show": ["giggio"], "edit": ["giggio"],
            "lipsync": ["mattinata"]}.get(name, [])


def _flag_cases():
    for name, parser in _subcommands().items():
        for action in parser._actions:
            if action.option_strings and action.nargs != 0 and not isinstance(action, argparse._HelpAction):
                yield name, action


def _parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace | int:
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            return parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.mark.parametrize("name, action", list(_flag_cases()), ids=lambda v: getattr(v, "dest", v))
def test_every_flag_takes_any_value_without_a_traceback(name, action, tmp_path):
    parser = _subcommands()[name]
    required = [] if name != "render" or action.dest == "output" else ["-o", str(tmp_path / "x.mp4")]
    if name == "beats" and action.dest != "baton":
        required += ["--baton", "log:x"]
    bounds = getattr(action.type, "bounds", None)
    for value in HOSTILE:
        got = _parse(parser, _positionals(name) + required + [action.option_strings[-1], value])
        if isinstance(got, int):
            assert got == 2, (action.option_strings, value)
            continue
        parsed = getattr(got, action.dest)
        if bounds is not None:
            values = parsed if isinstance(parsed, list) else [parsed]
            assert all(math.isfinite(v) and bounds[0] <= v <= bounds[1] for v in values), (action.dest, value)


def test_no_number_flag_is_a_bare_int_or_float():
    """A bare ``type=float`` takes nan, inf and 1e308: every number flag goes
    through aria.commands.arguments.bounded, which states its range."""
    bare = [f"{name} {a.option_strings[-1]}" for name, a in _flag_cases() if a.type in (int, float)]
    assert bare == []


@pytest.mark.parametrize("text, reason", [("/proc/x.csv", "No such file"), ("/", "Is a directory"),
                                          ("/proc/x/y.mp4", "No such file"),
                                          ("/dev/null/dir/x.mp4", "/dev/null: is a file, not a folder")])
def test_an_output_that_cannot_be_written_is_refused(text, reason):
    with pytest.raises(argparse.ArgumentTypeError, match=reason):
        writable_file(text)


def test_a_writable_output_is_left_as_it_was(tmp_path):
    fresh = tmp_path / "new.csv"
    assert writable_file(str(fresh)) == str(fresh) and not fresh.exists()
    nested = tmp_path / "out" / "renders" / "x.mp4"
    assert writable_file(str(nested)) == str(nested) and nested.parent.is_dir() and not nested.exists()
    kept = tmp_path / "kept.csv"
    kept.write_text("data")
    writable_file(str(kept))
    assert kept.read_text() == "data"


def aria(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aria", *args], capture_output=True, text=True, cwd=PROJECT,
                          timeout=timeout)


@pytest.mark.parametrize("argv, words", [
    (["render", "-o", "/dev/null/dir/x.mp4"], "cannot write '/dev/null/dir/x.mp4'"),
    (["render", "-o", "/proc/dir/x.mp4"], "cannot write '/proc/dir/x.mp4'"),
    (["render", "-o", "OUT/x.mp4", "--seconds", "nan"], "--seconds: must be more than 0"),
    (["render", "-o", "OUT/x.mp4", "--seed", "-1"], "--seed: must be at least 0"),
    (["trace", "giggio", "--seconds", "nan"], "--seconds: must be a finite number"),
    (["trace", "giggio", "--seconds", "1e7"], "--seconds × --fps must be at most 1000000 frames"),
    (["trace", "giggio", "--csv", "/proc/x.csv"], "cannot write '/proc/x.csv'"),
    (["trace", "giggio", "--png", "OUT"], "Is a directory"),
    (["serve", "--seed", "-1", "--headless"], "--seed: must be at least 0"),
    (["ifp", "--timeout", "-1", "GET", "Actors"], "--timeout: must be more than 0"),
    (["ifp", "--timeout", "nan", "GET", "Actors"], "--timeout: must be more than 0"),
    (["lipsync", "mattinata", "-o", "/proc/x.tsv"], "cannot write"),
    (["passwd", "someone", "--users", "OUT"], "Is a directory"),
])
def test_bad_arguments_are_one_usage_line_before_any_work(argv, words, tmp_path, capsys):
    """In-process (the same parser and run() as the command line): exit 2, the
    reason, no traceback, nothing written."""
    argv = [a.replace("OUT", str(tmp_path)) for a in argv]
    start = time.monotonic()
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err, err
    assert words in err, err
    assert time.monotonic() - start < 30 and list(tmp_path.iterdir()) == [], "no work, no output"


def test_the_command_line_says_it_in_one_usage_error(tmp_path):
    """One real process: `aria render -o` where no file can be made fails at once."""
    start = time.monotonic()
    done = aria("render", "-o", "/proc/dir/x.mp4")
    assert done.returncode == 2 and done.stderr.strip().splitlines()[-1].startswith("aria render: error: argument")
    assert "cannot write '/proc/dir/x.mp4'" in done.stderr and time.monotonic() - start < 20


@pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning")
def test_run_level_values_never_raise(tmp_path, capsys):
    """The flags that reach run() with odd but valid values: one line, no traceback."""
    for argv in (["trace", "giggio", "--seconds", "0.05", "--fps", "1000"],
                 ["trace", "giggio", "--seconds", "1e-300"],
                 ["beats", "--baton", "log:/nonexistent.jsonl"],
                 ["beats", "--baton", "csv:/proc/self/status"],
                 ["beats", "--baton", "osc:99999", "--seconds", "0.1"],
                 ["beats", "--baton", "osc:-5", "--seconds", "0.1"],
                 ["beats", "--baton", "wobble:1"],
                 ["check", "/proc/self/status", str(tmp_path)],
                 ["check", "--actor", "nobody", "actors/giggio/actions.txt"],
                 ["serve", "--headless", "--port", "0", "--seconds", "0.1", "--users", "/proc/self/status"],
                 ["serve", "--headless", "--port", "0", "--seconds", "0.1", "--replay", "/", "--record", "/"],
                 ["beats", "--baton", "csv:/"], ["beats", "--baton", "log:x", "--profile", "/"],
                 ["beats", "--baton", "serial:\x00", "--seconds", "0.1"],
                 ["trace", "giggio", "--actions", "/"], ["trace", "/"],
                 ["lipsync", "mattinata", "--part", "\x00"], ["lipsync", "/"],
                 ["ifp", "--host", "\x00", "--timeout", "1", "GET", "Actors"],
                 ["ifp", "--port", "1", "--timeout", "0.5", "GET", "Actors"]):
        code = main(argv)
        err = capsys.readouterr().err
        assert code in (0, 1, 2) and "Traceback" not in err, (argv, err)
        assert code == 0 or err.strip(), f"{argv}: a failure says why"
