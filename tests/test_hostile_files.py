"""Files a hostile but fair user may hand to ``aria`` (issue 15): each is
refused with ``path:line: message`` and exit 1 by ``aria check`` and by the
command that would have run it, never a traceback, a hang or a frozen show."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from aria.actions.actionfile import load_action_file
from aria.expressions import ExpressionTable
from aria.stage.clips import load_clips_file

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
