"""Several live devices at once through the hub, recorded, then the log
replayed twice: identical beats, tempo and actions."""

from __future__ import annotations

import time

import pytest
from pythonosc.udp_client import SimpleUDPClient

from aria.intelligence.conductor.follower import FollowerSettings
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.conductor.simulate import Conducting, simulate
from aria.intelligence.devices.hub import DeviceHub
from aria.intelligence.devices.log import read_log
from aria.intelligence.devices.osc_input import OscInput
from aria.intelligence.devices.serial_tracker import SerialTracker


def test_live_devices_recorded_and_replayed_identically(tmp_path):
    actions = []
    live = Conductor(FollowerSettings(anticipation=0.1), forward=actions.append)
    path = tmp_path / "show.jsonl"
    hub = DeviceHub(live, record=path, header={"show": "test"})
    osc = OscInput(0)
    tracker = SerialTracker("loop://", "csv")
    hub.add(osc)
    hub.add(tracker)
    hub.start()
    end = time.monotonic() + 3
    while (osc.bound_port is None or tracker._port is None) and time.monotonic() < end:
        time.sleep(0.01)
    client = SimpleUDPClient("127.0.0.1", osc.bound_port)
    perf = simulate(Conducting(bpm=150, bars=2, rate_hz=100, rest=0.2, seed=5))
    t0 = time.monotonic()
    for k, (t, p) in enumerate(zip(perf.t, perf.pos)):
        while time.monotonic() < t0 + t:
            time.sleep(0.0005)
        tracker._port.write(f"{p[0]:.5f},{p[1]:.5f},{p[2]:.5f}\n".encode())
        if k % 60 == 0:
            client.send_message("/aria/action", ["Giggio", "emocoes", "feliz", 0.5])
    time.sleep(0.3)
    hub.stop()
    assert len(live.beats) >= len(perf.sound_beats) - 1
    assert len(actions) == len(range(0, len(perf.t), 60))
    log = read_log(path)
    assert log.header["show"] == "test" and log.malformed == 0
    assert len(log.events) == hub.events
    results = []
    for _ in range(2):
        forwarded = []
        again = Conductor(FollowerSettings(anticipation=0.1), forward=forwarded.append)
        DeviceHub(again).replay(path)
        results.append((again.summary(), [e.data for e in forwarded], again.clock.segments()))
    assert results[0] == results[1]
    assert results[0][0] == live.summary()
    assert results[0][1] == [e.data for e in actions]


def test_a_log_replayed_live_conducts_a_show_running_now():
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / "devices" / "logs" / "baton-default.jsonl"
    now = [1000.0]

    def sleep(s):
        now[0] += s

    fast = Conductor(FollowerSettings(anticipation=0.12))
    DeviceHub(fast).replay(path)
    live = Conductor(FollowerSettings(anticipation=0.12))
    DeviceHub(live, clock=lambda: now[0]).replay(path, live=True, sleep=sleep)
    first = read_log(path).events[0].t
    shifted = [b.time - 1000.0 + first for b in live.beats]
    assert shifted == pytest.approx([b.time for b in fast.beats], abs=1e-6)
    assert live.clock.time_of(10) - 1000.0 + first == pytest.approx(fast.clock.time_of(10), abs=1e-6)
