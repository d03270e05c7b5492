"""HID adapters on a scripted fake transport: Wii Remote IR baton and
accelerometer strokes, a generic report map, a device that errors."""

from __future__ import annotations


import pytest

from aria.intelligence.conductor.fmeasure import f_measure
from aria.intelligence.conductor.follower import FollowerSettings
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.conductor.simulate import Conducting, simulate
from aria.intelligence.devices.base import DeviceRunner
from aria.intelligence.devices.hid_input import (GenericHid, HidAxis, HidButton, ScriptedHid, WiiRemote,
                                                 WiiSettings, wii_ir_dots)


class Ticker:
    def __init__(self, step: float):
        self.t = 0.0
        self.step = step

    def __call__(self):
        return self.t


def ir_report(x: int, y: int, buttons: int = 0, size: int = 5) -> bytes:
    dot = bytes([x & 0xFF, y & 0xFF, ((y >> 8) & 3) << 6 | ((x >> 8) & 3) << 4 | size])
    none = b"\xff\xff\xff"
    return bytes([0x33, buttons & 0xFF, buttons >> 8, 0x80, 0x80, 0x9A]) + dot + none * 3


def test_ir_dot_decoding():
    assert wii_ir_dots(ir_report(1000, 700)[6:18]) == [(1000, 700, 5)]
    assert wii_ir_dots(b"\xff" * 12) == []


def test_wiimote_ir_baton_is_a_tracker_and_sends_the_init_sequence():
    c = Conducting(bpm=100, rate_hz=100, bars=6, lead=0.1, noise=0.0005, seed=2)
    perf = simulate(c)
    m = 0.002
    reports = [ir_report(int(512 + p[0] / m), int(767 - p[1] / m - 200)) for p in perf.pos]
    fake = ScriptedHid(reports)
    clock = Ticker(0.01)
    wii = WiiRemote(fake, WiiSettings(mode="ir", metres_per_pixel=m), clock=clock)
    conductor = Conductor(FollowerSettings(anticipation=0.1))
    runner = DeviceRunner(wii, conductor)
    for t in perf.t:
        clock.t = float(t)
        runner.step()
    assert fake.written[0] == bytes([0x13, 0x04]) and fake.written[-1] == bytes([0x12, 0x04, 0x33])
    assert wii.stats.records == len(perf.t)
    assert f_measure(perf.sound_beats, [b.time for b in conductor.beats]) >= 0.98


def test_wiimote_accelerometer_strokes_and_buttons_become_taps_and_transport():
    fake = ScriptedHid([])
    wii = WiiRemote(fake, WiiSettings(mode="accel"))
    wii.open()
    assert fake.written == [bytes([0x12, 0x04, 0x31])]
    quiet = bytes([0x31, 0, 0, 0x80, 0x80, 0x9A])
    strike = bytes([0x31, 0, 0, 0xF0, 0x80, 0xF0])
    a_button = bytes([0x31, 0x00, 0x08, 0x80, 0x80, 0x9A])
    events = []
    for t, r in ((0.0, quiet), (0.1, strike), (0.15, strike), (0.5, strike), (0.6, a_button), (0.7, a_button),
                 (0.8, bytes([0x31, 0x04, 0x80, 0x80, 0x80, 0x9A]))):
        events += [(t, e.kind) for e in wii.decode(r, t)]
    # the second strike is inside the refractory time; A held down taps once; B and HOME
    assert events == [(0.1, "tap"), (0.5, "tap"), (0.6, "tap"), (0.8, "stop")]


def test_generic_hid_report_map():
    dev = GenericHid(0x1234, 0x5678, [HidAxis(axis=1, byte=1, size=2, signed=True, scale=0.001)],
                     [HidButton(byte=3, bit=0, event="tap")], report_id=1, transport=ScriptedHid([]))
    (sample,) = dev.decode(bytes([1, 0x18, 0xFC, 0]), 0.0)      # -1000 counts
    assert sample.data["pos"] == [0.0, -1.0, 0.0]
    assert [e.kind for e in dev.decode(bytes([1, 0, 0, 1]), 0.1)] == ["sample", "tap"]
    assert [e.kind for e in dev.decode(bytes([1, 0, 0, 1]), 0.2)] == ["sample"]
    assert dev.decode(bytes([2, 0, 0, 0]), 0.3) is None            # another report id
    assert dev.decode(bytes([1, 0]), 0.3) is None                   # too short


def test_generic_hid_from_profile_table():
    dev = GenericHid.from_profile({"vendor_id": 0x16C0, "product_id": 0x05DF, "name": "baton",
                                   "axis": [{"axis": "y", "byte": 0, "scale": 0.01}],
                                   "button": [{"byte": 1, "bit": 7, "event": "start"}]},
                                  transport=ScriptedHid([]))
    assert [e.kind for e in dev.decode(bytes([50, 0x80]), 0.0)] == ["sample", "start"]
    assert dev.decode(bytes([50, 0]), 0.1)[0].data["pos"][1] == pytest.approx(0.5)


def test_a_hid_device_that_errors_is_reopened_and_garbage_is_counted():
    script = [bytes([0x31, 0, 0, 0x80, 0x80, 0x9A]), b"\x99\x01", bytes([0x33, 0, 0]), None,
              OSError("device disconnected"), bytes([0x31, 0, 0, 0x80, 0x80, 0x9A])]
    fake = ScriptedHid(script, open_failures=1)
    wii = WiiRemote(fake, WiiSettings(mode="accel"))
    lost = []
    sleeps = []
    runner = DeviceRunner(wii, lambda e: None, first=0.01, sleep=sleeps.append, on_lost=lambda: lost.append(1))
    for _ in range(12):
        runner.step()
    assert fake.opens == 3                      # failed once, opened, reopened after the error
    assert sleeps == [0.01]
    assert lost == [1] and wii.stats.reconnects == 1
    assert wii.stats.records == 2 and wii.stats.malformed == 2
