"""Files a hostile but fair user may hand to ``aria`` (issue 15): each is
refused with ``path:line: message`` and exit 1 by ``aria check`` and by the
command that would have run it, never a traceback, a hang or a frozen show."""

from __future__ import annotations

import subprocess
import sys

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
