"""``aria beats`` on live sources: a tracker streaming csv over socket://,
taps over real UDP OSC; ``aria devices`` lists what is there."""

from __future__ import annotations

import argparse
import json
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pythonosc.udp_client import SimpleUDPClient

from aria.commands import beats as beats_command
from aria.commands import devices as devices_command
from aria.intelligence.conductor.fmeasure import f_measure
from aria.intelligence.conductor.simulate import Conducting, simulate

DEVICES = Path(__file__).resolve().parents[2] / "devices"


def run_command(module, argv):
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)
    return module.run(parser.parse_args(argv))


def test_beats_from_a_live_serial_tracker(capsys):
    c = Conducting(bpm=132, bars=2, rate_hz=100, lead=0.1, rest=0.3, seed=4)
    perf = simulate(c)
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    sent_at = []

    def serve():
        conn, _ = server.accept()
        t0 = time.monotonic()
        for t, p in zip(perf.t, perf.pos):
            delay = t0 + t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            # t,x,y,z: the tracker's own times, so a busy machine delaying
            # delivery does not move the beats (x,y,z lines are tested on a pty)
            conn.sendall(f"{t:.4f},{p[0]:.5f},{p[1]:.5f},{p[2]:.5f}\n".encode())
        sent_at.append(t0)
        conn.close()
        server.close()

    threading.Thread(target=serve, daemon=True).start()
    assert run_command(beats_command, ["--baton", f"serial:socket://127.0.0.1:{port}",
                                       "--profile", str(DEVICES / "baton-csv.toml"), "--json",
                                       "--seconds", str(perf.t[-1] + 0.5)]) == 0
    out = json.loads(capsys.readouterr().out)
    # times are from the first sample's arrival; the reference from the simulator's t = 0
    assert f_measure(perf.sound_beats - perf.t[0], out["beats"], window=0.07) >= 0.9
    assert len(out["beats"]) >= len(perf.sound_beats) - 1


def test_beats_from_osc_taps_over_udp(capsys):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    sent = []

    def tap():
        time.sleep(0.3)
        client = SimpleUDPClient("127.0.0.1", port)
        client.send_message("/aria/tempo", 150.0)
        for _ in range(6):
            sent.append(time.monotonic())
            client.send_message("/aria/tap", [])
            time.sleep(0.4)

    threading.Thread(target=tap, daemon=True).start()
    assert run_command(beats_command, ["--baton", f"osc:{port}", "--json", "--seconds", "3.2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["beats"]) == 6
    # taps are stamped on arrival: the beats keep the sender's spacing, up
    # to what a busy shared 2-core machine does to a datagram's delivery
    # (tens of ms at worst; the bench measures timing on a quiet machine)
    got = np.diff(out["beats"])
    want = np.diff(sent)
    assert np.max(np.abs(got - want)) < 0.060
    assert out["tempo"][-1] == pytest.approx(60.0 / np.median(want), rel=0.15)


def test_devices_lists_profiles_and_ports(capsys):
    assert run_command(devices_command, ["--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {"serial", "hid", "midi", "cameras", "profiles"}
    names = {Path(p["file"]).name for p in report["profiles"]}
    assert {"fastrak-ascii.toml", "osc.toml", "wiimote-ir.toml"} <= names
    assert all("error" not in p for p in report["profiles"])
    assert isinstance(report["hid"], list) and isinstance(report["midi"]["inputs"], list)
    assert run_command(devices_command, []) == 0
    assert "Device profiles:" in capsys.readouterr().out
