"""A newcomer's first commands on a plain clone: the committed repository
cloned into an empty folder (no ``../shared`` beside it, no ``out/``), the
README's main command run there, the README's test command's tests found and
the ones that read real scores passing there, the package built without
setuptools warnings.

The clone runs on this interpreter with ``PYTHONPATH`` at the clone (its own
``aria`` package, actors and scores), not through a fresh ``scripts/setup.sh``:
that installs Debian packages and a virtual environment (a minute and a
package index). The full suite in the clone would take as long as the suite
itself; collecting all of it finds every import or file a test module needs
at load time, and the tests that read files from outside the repository (the
five real scores) run there in full."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from aria.performing.encode import probe

from e2e_fixtures import ROOT

# two of the tests that read real scores once kept in ../shared/scores: the one
# a newcomer saw fail, and one on a score that is test data only (parsing all
# five from scratch in the clone's own cache would double this test's time)
REAL_SCORE_TESTS = (
    "tests/score/test_score_cli.py::test_json_of_a_part_of_a_shared_file_at_another_tempo",
    "tests/score/test_score_player.py::test_a_bare_musicxml_gets_a_default_performance",
)


def readme_commands() -> tuple[str, str]:
    """The README's first two indented commands: the main job and the tests."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    main_job, tests = re.findall(r"^    (\S.*)$", text, flags=re.M)[:2]
    return main_job, tests


def as_here(command: str) -> list[str]:
    """A README command line after its ``bash scripts/setup.sh &&``, on this
    interpreter: ``.venv/bin/aria`` is ``python -m aria``, ``.venv/bin/python``
    is this Python."""
    setup = "bash scripts/setup.sh && "
    assert command.startswith(setup), command
    words = command[len(setup):].split()
    if words[0] == ".venv/bin/aria":
        return [sys.executable, "-m", "aria", *words[1:]]
    assert words[0] == ".venv/bin/python", command
    return [sys.executable, *words[1:]]


@pytest.fixture(scope="module")
def clone(tmp_path_factory) -> Path:
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip(f"{ROOT} is not a git checkout")
    folder = tmp_path_factory.mktemp("newcomer") / "aria"
    subprocess.run(["git", "clone", "-q", "--no-checkout", str(ROOT), str(folder)], check=True, timeout=60)
    subprocess.run(["git", "-C", str(folder), "checkout", "-q", head.stdout.strip()], check=True, timeout=60)
    assert not (folder.parent / "shared").exists() and not (folder / "out").exists()
    return folder


def in_clone(clone: Path, argv: list[str], timeout: float = 180) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(clone)}
    env.pop("PYTEST_ADDOPTS", None)
    return subprocess.run(argv, cwd=clone, env=env, capture_output=True, text=True, timeout=timeout)


def test_the_readme_main_command_makes_its_video_in_a_fresh_clone(clone, e2e_cache):
    main_job, _ = readme_commands()
    argv = as_here(main_job)
    output = Path(argv[argv.index("-o") + 1])
    assert not output.is_absolute() and output.parts[0] == "out", "the README writes into out/"
    done = in_clone(clone, [*argv, "--seconds", "2", "--size", "320x180"])
    assert done.returncode == 0, done.stderr[-2000:]
    video = clone / output
    assert video.is_file(), done.stderr[-2000:]
    info = probe(video)
    assert info["frames"] == 60 and ("video", "h264") in {(s["kind"], s["codec"]) for s in info["streams"]}
    # and it ran the clone's own package, not this checkout's
    where = in_clone(clone, [sys.executable, "-c", "import aria; print(aria.__file__)"])
    assert Path(where.stdout.strip()).is_relative_to(clone)


def test_the_readme_test_command_collects_every_test_and_the_real_score_tests_pass_in_a_fresh_clone(
        clone, e2e_cache, monkeypatch):
    """One run of the README's test command with ``-k``: it collects (imports)
    every test module and runs only the tests that read the real scores."""
    _, tests = readme_commands()
    argv = as_here(tests)
    assert argv[1:3] == ["-m", "pytest"]
    monkeypatch.syspath_prepend(str(ROOT / "tests" / "score"))
    from score_fixtures import SHARED
    # every real score the tests read is in the repository, so in the clone
    assert all((clone / path.relative_to(ROOT)).is_file() for path in SHARED.values())
    names = " or ".join(name.split("::")[1] for name in REAL_SCORE_TESTS)
    ran = in_clone(clone, [*argv, "-p", "no:cacheprovider", "-rs", "-k", names])
    summary = ran.stdout.strip().splitlines()[-1]
    assert ran.returncode == 0, ran.stdout[-3000:]
    # both, none skipped, no collection error, everything else deselected
    m = re.fullmatch(r"2 passed, (\d+) deselected in [\d.]+s", summary)
    assert m and int(m.group(1)) > 500, summary


def test_the_package_builds_without_setuptools_warnings(clone, tmp_path):
    done = in_clone(clone, [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", ".", "-w", str(tmp_path)])
    if done.returncode != 0 and "No matching distribution" in done.stderr:
        pytest.skip("no package index for the build's setuptools: " + done.stderr.strip().splitlines()[-1])
    assert done.returncode == 0, done.stderr[-2000:]
    noise = [line for line in done.stderr.splitlines()
             if "Warning" in line or "deprecated" in line.lower()]
    noise = [line for line in noise if "Location 'file:" not in line]     # pip's note on a missing local index
    assert noise == []
    import zipfile
    (wheel,) = tmp_path.glob("aria-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        metadata = archive.read(next(n for n in archive.namelist() if n.endswith(".dist-info/METADATA")))
        tops = {n.split("/")[0] for n in archive.namelist()}
    assert b"License-Expression: MIT" in metadata and b"License-File: LICENSE" in metadata
    assert {t for t in tops if not t.endswith(".dist-info")} == {"aria"}
