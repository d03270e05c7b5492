"""The kiosk says at start-up, on stderr, how its attract log is followed
when the log's header names no beat (one ictus a quarter note), in the
words ``aria perform`` uses for such a log; a log that names its beat gets
no note."""

from __future__ import annotations

import json
from pathlib import Path

from aria.performing.baton import Baton, recording_rule
from aria.performing.kiosk_profile import KioskProfile
from aria.performing.live import LiveOptions, LiveShow
from aria.performing.production import DEFAULT_LOG
from aria.performing.soak import VirtualClock


def _log_without_beat(folder: Path) -> Path:
    lines = DEFAULT_LOG.read_text().splitlines()
    header = json.loads(lines[0])
    del header["beat"]
    path = folder / "old-baton.jsonl"
    path.write_text("\n".join([json.dumps(header)] + lines[1:]) + "\n")
    return path


def _kiosk_start(attract: Path, folder: Path) -> None:
    opts = LiveOptions(kiosk=True, idle=1.0, audio=False, console=False, ifp=False, attract=attract,
                       kiosk_profile=KioskProfile(state_dir=folder))
    live = LiveShow(None, Baton("scripted", "window"), opts, clock=VirtualClock())     # says it on sys.stderr
    try:
        live.begin()            # the kiosk starts (before the first frame)
    finally:
        live.close()


def test_an_attract_log_without_its_beat_is_named_at_start_up(tmp_path, capsys):
    old = _log_without_beat(tmp_path)
    _kiosk_start(old, tmp_path)
    err = capsys.readouterr().err.splitlines()
    note = recording_rule(f"log:{old}", json.loads(old.read_text().splitlines()[0]))[1]
    assert note.startswith("the log's header names no beat: one ictus a quarter note")
    said = [line for line in err if note in line]
    assert said == [f"aria perform: kiosk: attract log old-baton.jsonl ({note})"], err


def test_an_attract_log_that_names_its_beat_gets_no_note(tmp_path, capsys):
    assert json.loads(DEFAULT_LOG.read_text().splitlines()[0])["beat"] == "quarter"
    _kiosk_start(DEFAULT_LOG, tmp_path)
    err = capsys.readouterr().err
    assert "names no beat" not in err and "kiosk: waiting" in err, err
