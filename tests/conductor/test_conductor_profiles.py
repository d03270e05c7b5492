"""Every bundled profile loads and makes its adapter; bad profiles are
rejected with file and line."""

from __future__ import annotations

from pathlib import Path

import pytest

from aria.errors import FileError
from aria.intelligence.devices.camera import CameraBaton
from aria.intelligence.devices.hid_input import GenericHid, ScriptedHid, WiiRemote
from aria.intelligence.devices.midi_input import MidiInput
from aria.intelligence.devices.osc_input import OscInput
from aria.intelligence.devices.profile import load_profile
from aria.intelligence.devices.registry import adapter_from_profile
from aria.intelligence.devices.serial_tracker import SerialTracker

DEVICES = Path(__file__).resolve().parents[2] / "devices"
KINDS = {"serial": SerialTracker, "midi": MidiInput, "osc": OscInput, "camera": CameraBaton}


@pytest.mark.parametrize("path", sorted(DEVICES.glob("*.toml")), ids=lambda p: p.name)
def test_bundled_profiles_load(path):
    p = load_profile(path)
    adapter = adapter_from_profile(p, transport=ScriptedHid([]))
    if p.adapter == "hid":
        assert isinstance(adapter, (WiiRemote, GenericHid))
    else:
        assert isinstance(adapter, KINDS[p.adapter])
    assert 0.0 <= p.conductor.anticipation <= 0.2


def test_there_are_profiles_for_every_adapter():
    kinds = {load_profile(p).adapter for p in DEVICES.glob("*.toml")}
    assert kinds == {"serial", "hid", "midi", "osc", "camera"}


def test_fastrak_profile_axes_turn_inches_into_metres_up():
    p = load_profile(DEVICES / "fastrak-ascii.toml")
    assert p.axes.to_aria((10.0, 0.0, -20.0)) == pytest.approx([0.254, 0.508, 0.0])


@pytest.mark.parametrize("text,line,what", [
    ('[device]\nadapter = "carrier-pigeon"\n', 2, "adapter must be"),
    ('[device]\nadapter = "serial"\n[axes]\nunits = "furlong"\n', 3, "units"),
    ('[device]\nadapter = "serial"\n[conductor]\nanticipation = 0.1\nlead = 2\n', 5, "unknown conductor setting"),
    ('[device]\nadapter = "serial"\n[conductor]\ncatch_up_after_change = "one"\n', 4, "catch_up_after_change must be"),
    ('[device]\nadapter = "serial"\n[conductor]\ncatch_up = 0\n', 4, "catch_up must be"),
    ('[device]\nadapter = "midi"\n[[mapping]]\ninput = "note"\nnumber = 200\nevent = "tap"\n', 3, "number"),
    ('[device\n', 1, "TOML"),
    ('name = "x"\n', 1, "[device]"),
])
def test_bad_profiles_say_file_and_line(tmp_path, text, line, what):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(FileError) as info:
        load_profile(path)
    problem = info.value.problems[0]
    assert problem.line == line and what in problem.message and problem.path == str(path)
