"""``aria render`` says at start-up how a log is replayed when its header
names no beat (recorded before the follower counted the score's meter: one
ictus a quarter note), with the same note ``aria perform`` gives it; a log
that names its beat gets no note."""

from __future__ import annotations

import json

from aria.performing.baton import recording_rule
from aria.performing.production import DEFAULT_LOG

from e2e_fixtures import aria


def old_log(tmp_path):
    """The bundled log as it was before logs said their beat."""
    lines = DEFAULT_LOG.read_text(encoding="utf-8").splitlines()
    header = json.loads(lines[0])
    del header["beat"]
    path = tmp_path / "old.jsonl"
    path.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n", encoding="utf-8")
    return path, header


def test_an_old_log_is_said_to_be_replayed_in_quarters(tmp_path, e2e_cache):
    path, header = old_log(tmp_path)
    spec = f"log:{path}"
    _, note = recording_rule(spec, header)          # what `aria perform` puts in its start-up line
    assert "one ictus a quarter note" in note
    small = ("--seconds", "0.1", "--fps", "10", "--size", "64x36", "--no-audio")
    done = aria("render", "-o", str(tmp_path / "old.mp4"), "--baton", spec, *small)
    lines = done.stderr.splitlines()
    said = [line for line in lines if note in line]
    assert said == [f"aria render: conductor: {spec} ({note})"], done.stderr
    # said before the frames are drawn: ahead of the progress bar and the summary
    assert lines.index(said[0]) < min(i for i, line in enumerate(lines) if "render [" in line or ".mp4:" in line)
    bundled = aria("render", "-o", str(tmp_path / "new.mp4"), *small)
    assert "conductor:" not in bundled.stderr and "ictus" not in bundled.stderr, bundled.stderr
