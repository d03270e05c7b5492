"""MIDI input (clock with jitter, transport, song position, mapped notes and
controllers, MIDI-learn) through real mido message streams, and OSC over
real UDP on loopback."""

from __future__ import annotations

import random
import socket
import time

import mido
import numpy as np
import pytest
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder
from pythonosc.udp_client import SimpleUDPClient

from aria.intelligence.conductor.follower import FollowerSettings
from aria.intelligence.conductor.midiclock import MidiClockTracker, fit_ticks
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.devices.base import DeviceLost, DeviceRunner
from aria.intelligence.devices.midi_input import MidiInput, MidiLearn, add_mapping_to_profile
from aria.intelligence.devices.osc_input import OscInput, osc_to_events
from aria.intelligence.devices.profile import load_profile


class QueueInput(mido.ports.BaseInput):
    """A loopback MIDI input: messages put here come out of poll()."""

    def put(self, msg: mido.Message) -> None:
        self._messages.append(msg)

    def _receive(self, block=True):
        return None


class VirtualTime:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t

    def sleep(self, s):
        self.t += s


def test_fit_ticks_is_least_squares():
    a, b = fit_ticks([1.0, 1.5, 2.0, 2.5], [0, 1, 2, 3])
    assert (a, b) == pytest.approx((1.0, 0.5))


def _clock_stream(bpm: float, beats: int, jitter: float, seed: int, start: float = 1.0):
    rng = random.Random(seed)
    tick = 60.0 / bpm / 24
    times = [start + 0.01 + i * tick + rng.gauss(0, jitter) for i in range(24 * beats + 1)]
    return [(start, "start")] + [(t, "clock") for t in sorted(times)]


@pytest.mark.parametrize("bpm", [60, 120, 175])
def test_midi_clock_with_jitter_gives_tempo_and_beats(bpm):
    port = QueueInput()
    vt = VirtualTime()
    midi = MidiInput("loop", opener=lambda n: port, clock=vt, sleep=vt.sleep)
    conductor = Conductor(FollowerSettings(anticipation=0.0))
    runner = DeviceRunner(midi, conductor, sleep=vt.sleep)
    for t, what in _clock_stream(bpm, 12, 0.0015, seed=bpm):
        vt.t = t
        port.put(mido.Message(what))
        runner.step()
    beats = conductor.beats
    assert [b.index for b in beats] == list(range(13))
    first = 1.01
    truth = first + np.arange(13) * 60.0 / bpm
    got = np.array([b.time for b in beats])
    assert np.max(np.abs(got[2:] - truth[2:])) < 0.002      # the fit removes most of the jitter
    assert beats[-1].bpm == pytest.approx(bpm, rel=0.01)
    assert conductor.clock.bpm_at(got[-1] + 0.01) == pytest.approx(bpm, rel=0.02)


def test_midi_stop_song_position_continue():
    tr = MidiClockTracker()
    tr.start(0.0)
    for i in range(48):
        tr.clock(0.01 + i * 0.02)
    tr.stop(1.0)
    tr.song_position(16)          # bar 2 in 4/4, in sixteenths
    tr.resume(2.0)
    beat = tr.clock(2.01)
    assert beat is not None and beat.index == 4
    tr.song_position(0)           # ignored while running
    assert tr.position_beats == 4.0


def test_midi_notes_and_ccs_through_mappings(tmp_path):
    profile = tmp_path / "keys.toml"
    profile.write_text('''
[device]
name = "keys"
adapter = "midi"
port = "loop"

[[mapping]]
input = "note"
number = 60
event = "action"
actor = "Giggio"
group = "emocoes"
action = "feliz"

[[mapping]]
input = "cc"
channel = 2
number = 7
event = "transparency"
actor = "Giggio"
group = "emocoes"

[[mapping]]
input = "note"
number = 36
event = "tap"

[[mapping]]
input = "note"
number = 40
event = "mouth"
actor = "Giggio"
shape = "MBP"
''')
    p = load_profile(profile)
    port = QueueInput()
    midi = MidiInput("loop", p.mappings, opener=lambda n: port)
    midi.open()
    for m in (mido.Message("note_on", note=60, velocity=127), mido.Message("note_off", note=60),
              mido.Message("control_change", channel=1, control=7, value=64),
              mido.Message("control_change", channel=0, control=7, value=64),   # other channel: raw only
              mido.Message("note_on", note=36, velocity=90), mido.Message("note_on", note=40, velocity=50),
              mido.Message("note_on", note=40, velocity=0), mido.Message("pitchwheel", pitch=100)):
        port.put(m)
    events = midi.read(0.01)
    kinds = [e.kind for e in events if e.kind not in ("note", "cc")]
    assert kinds == ["action", "stop_action", "transparency", "tap", "mouth", "mouth"]
    action = next(e for e in events if e.kind == "action")
    assert action.data == {"actor": "Giggio", "group": "emocoes", "action": "feliz", "intensity": 1.0}
    transparency = next(e for e in events if e.kind == "transparency")
    assert transparency.data["value"] == pytest.approx(64 / 127)
    assert [e.data["shape"] for e in events if e.kind == "mouth"] == ["MBP", "rest"]
    assert midi.stats.malformed == 0


def test_midi_garbage_bytes_and_a_port_that_closes():
    port = QueueInput()
    midi = MidiInput("loop", opener=lambda n: port)
    midi.open()
    events = midi.decode_bytes(bytes([0xF8, 0x13, 0x90, 60, 100, 0xFA, 0xFF, 0xB0]), 1.0)
    assert [e.kind for e in events][:3] == ["clock", "note", "start"]
    port.close()
    with pytest.raises(DeviceLost):
        midi.read(0.01)
    bad = MidiInput("missing", opener=lambda n: (_ for _ in ()).throw(OSError("no such port")))
    with pytest.raises(DeviceLost):
        bad.open()


def test_midi_learn_writes_the_profile(tmp_path):
    path = tmp_path / "lightning.toml"
    path.write_text('[device]\nname = "Buchla Lightning"\nadapter = "midi"\n')
    port = QueueInput()
    midi = MidiInput("loop", opener=lambda n: port)
    midi.open()
    learn = MidiLearn({"event": "action", "actor": "Valquiria", "group": "cabeca", "action": "sim"})
    port.put(mido.Message("note_off", note=70, channel=3))   # releases are not learned
    port.put(mido.Message("note_on", note=71, velocity=80, channel=3))
    learned = [m for e in midi.read(0.01) if (m := learn.feed(e))]
    assert learned == [{"input": "note", "channel": 4, "number": 71, "event": "action",
                        "actor": "Valquiria", "group": "cabeca", "action": "sim"}]
    add_mapping_to_profile(path, learned[0])
    p = load_profile(path)
    assert p.mappings[0]["number"] == 71
    again = MidiInput("loop", p.mappings, opener=lambda n: port)
    again.open()
    port.put(mido.Message("note_on", note=71, velocity=127, channel=3))
    assert [e.kind for e in again.read(0.01)] == ["note", "action"]


def test_learning_edits_the_profile_and_keeps_its_comments(tmp_path):
    path = tmp_path / "pads.toml"
    path.write_text('# my pads\n[device]\nadapter = "midi"   # the USB one\n\n'
                    '# kick pad: lips closed\n[[mapping]]\ninput = "note"\nnumber = 36\nevent = "mouth"\n'
                    'actor = "Giggio"\nshape = "MBP"\n\n'
                    '[[mapping]]\ninput = "cc"\nnumber = 7\nevent = "transparency"\nactor = "Giggio"\n'
                    'group = "All"\n\n[conductor]\nanticipation = 0.0\n')
    add_mapping_to_profile(path, {"input": "cc", "number": 7, "event": "dynamics"})        # replaces the cc 7 one
    add_mapping_to_profile(path, {"input": "note", "number": 38, "event": "tap"})          # a new one
    text = path.read_text()
    assert text.startswith('# my pads\n[device]\nadapter = "midi"   # the USB one\n')
    assert "# kick pad: lips closed\n[[mapping]]\ninput = \"note\"\nnumber = 36" in text
    p = load_profile(path)
    assert [(m["input"], m["number"], m["event"]) for m in p.mappings] == [
        ("note", 36, "mouth"), ("cc", 7, "dynamics"), ("note", 38, "tap")]
    assert p.conductor.anticipation == 0.0 and text.count("[conductor]") == 1


# -- OSC ------------------------------------------------------------------------
def test_osc_to_events_rejects_bad_messages():
    for address, args in (("/aria/tempo", ["fast"]), ("/aria/action", ["Giggio"]),
                          ("/aria/transparency", ["a", "g", 2.0]), ("/aria/nope", [])):
        with pytest.raises((ValueError, IndexError)):
            osc_to_events(address, args, 0.0, "osc", {}, {}, None)


def _free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_osc_over_udp_keeps_order_and_counts_garbage():
    osc = OscInput(0, vmc_actor="Giggio")
    osc.open()
    try:
        client = SimpleUDPClient("127.0.0.1", osc.bound_port)
        client.send_message("/aria/tempo", 96.0)
        for i in range(50):
            client.send_message("/aria/beat", [i, 96.0])
        client.send_message("/aria/action", ["Giggio", "emocoes", "feliz", 0.8, 0.2, 1.0, 0.3])
        client.send_message("/aria/stop-action", ["Giggio", "emocoes", "feliz"])
        client.send_message("/aria/transparency", ["Giggio", "emocoes", 0.25])
        client.send_message("/aria/order", ["Giggio", "base", "emocoes"])
        client.send_message("/aria/phoneme", ["Giggio", "a", 0.12])
        client.send_message("/aria/mouth", ["Valquiria", "MBP"])
        client.send_message("/aria/tempo", "not a number")
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        raw.sendto(b"\x00\x01garbage", ("127.0.0.1", osc.bound_port))
        bundle = OscBundleBuilder(IMMEDIATELY)
        for name, value in (("jawOpen", 0.5), ("eyeBlinkLeft", 1.0), ("unknown", 1.0)):
            m = OscMessageBuilder("/VMC/Ext/Blend/Val")
            m.add_arg(name)
            m.add_arg(value)
            bundle.add_content(m.build())
        bundle.add_content(OscMessageBuilder("/VMC/Ext/Blend/Apply").build())
        raw.sendto(bundle.build().dgram, ("127.0.0.1", osc.bound_port))
        client.send_message("/aria/stop", [])
        events = []
        end = time.monotonic() + 3
        while time.monotonic() < end and not any(e.kind == "stop" for e in events):
            events += osc.read(0.05)
    finally:
        osc.close()
    beats = [e.data["index"] for e in events if e.kind == "beat"]
    assert beats == list(range(50))
    kinds = [e.kind for e in events if e.kind != "beat"]
    assert kinds == ["tempo", "action", "stop_action", "transparency", "order", "phoneme", "mouth",
                     "channels", "stop"]
    action = next(e for e in events if e.kind == "action")
    assert action.data["time_out"] == pytest.approx(0.3)
    channels = next(e for e in events if e.kind == "channels")
    assert channels.data == {"actor": "Giggio", "values": {"ahh": 0.5, "blink_left": 1.0}}
    assert osc.stats.malformed == 2


def test_osc_port_in_use_is_a_device_loss():
    first = OscInput(0)
    first.open()
    try:
        second = OscInput(first.bound_port)
        with pytest.raises(DeviceLost):
            second.open()
    finally:
        first.close()


def test_an_unplugged_midi_port_is_noticed_and_reopened():
    present = {"Lightning"}
    ports = []

    def opener(name):
        ports.append(QueueInput())
        return ports[-1]

    vt = VirtualTime()
    midi = MidiInput("Lightning", opener=opener, names=lambda: sorted(present), clock=vt, sleep=vt.sleep,
                     check_every=0.5)
    got = []
    runner = DeviceRunner(midi, got.append, first=0.1, sleep=vt.sleep)
    runner.step()
    ports[-1].put(mido.Message("note_on", note=1, velocity=1))
    runner.step()
    present.clear()                   # unplugged: the port falls silent
    for _ in range(40):
        runner.step()
    assert midi.stats.losses == 1 and not runner.is_open
    present.add("Lightning")          # plugged back in
    for _ in range(10):
        runner.step()
    ports[-1].put(mido.Message("note_on", note=2, velocity=1))
    runner.step()
    assert [e.data["number"] for e in got] == [1, 2]
    assert midi.stats.reconnects == 1 and len(ports) == 2


def test_beats_from_a_midi_port_that_is_not_there_runs_and_reports(capsys):
    import argparse
    import json
    from aria.commands import beats
    parser = argparse.ArgumentParser()
    beats.add_arguments(parser)
    # it runs its time, then says the port never opened (exit 1: a missing device, issue 15)
    assert beats.run(parser.parse_args(["--baton", "midi:no such port", "--json", "--seconds", "0.3"])) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out) == {"beats": [], "tempo": [], "dynamics": []}
    assert "midi:no such port never opened" in captured.err
