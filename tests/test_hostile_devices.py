"""Devices that never open, or go away mid-show, are reported (issue 15):
one clear line each, the console shows it, and the runner keeps trying."""

from __future__ import annotations

import os
import pty

from aria.cli import main
from aria.console.logic import device_status
from aria.intelligence.devices.base import DeviceRunner
from aria.intelligence.devices.serial_tracker import SerialTracker


def test_a_baton_that_never_opens_is_a_line_and_exit_1(capsys):
    assert main(["beats", "--baton", "serial:/dev/nonexistent", "--seconds", "0.3"]) == 1
    err = capsys.readouterr().err.splitlines()
    failed = [line for line in err if "cannot open /dev/nonexistent" in line and "retrying" in line]
    assert len(failed) == 1, err            # once per failing streak, not once per retry
    assert any("never opened" in line for line in err)


def test_a_port_lost_mid_show_is_reported_and_retried():
    master, slave = pty.openpty()
    lines: list[str] = []
    events = []
    runner = DeviceRunner(SerialTracker(os.ttyname(slave), "csv"), events.append, sleep=lambda s: None,
                          on_status=lines.append)
    try:
        for _ in range(3):
            os.write(master, b"0.1,0.2,0.3\n")
            runner.step()
        assert events and runner.is_open and lines == []
        os.close(master)
        os.close(slave)                      # the cable is pulled
        for _ in range(5):
            runner.step()
    finally:
        runner.adapter.close()
    lost = [line for line in lines if "lost" in line]
    assert len(lost) == 1 and "reconnecting (the show goes on)" in lost[0], lines
    assert any("retrying" in line for line in lines), "the reopening fails too, once said"
    status = device_status(runner)
    assert status.state == "reconnecting" and status.detail.startswith(f"{len(events)} records")
