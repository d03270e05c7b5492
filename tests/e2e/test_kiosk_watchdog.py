"""Keeping the kiosk alive without anyone there: the watchdog's pings over a
real Unix datagram socket, the project's own supervisor restarting a real
kiosk child process that freezes and then crashes, the state file that
``aria kiosk status`` reads, and what ``aria kiosk install`` writes."""

from __future__ import annotations

import json
import os
import socket
import sys
import textwrap
import time

from aria.performing.watchdog import StateFile, Watchdog, notify, status_lines, supervise

from e2e_fixtures import ROOT, aria

# A kiosk (the real one, headless, on a virtual clock) whose frame loop pings
# the watchdog; each incarnation does what the test tells it: freeze, crash, end.
CHILD = textwrap.dedent("""
    import os, sys, time
    from pathlib import Path
    log = Path(sys.argv[1])
    run = sum("-now" not in line for line in log.read_text().splitlines()) if log.exists() else 0
    plan = ["freeze", "crash", "end"][min(run, 2)]
    with log.open("a") as f:
        f.write(f"{plan} {time.time()}\\n")
    if plan == "end":                               # the third kiosk: it started, that was the point
        sys.exit(0)
    if plan == "freeze":                            # the real kiosk's frame loop pings
        from aria.performing.soak import HeadlessKiosk
        kiosk = HeadlessKiosk(idle=5.0)
        step, dog = (lambda: kiosk.step(1 / 30)), kiosk.live.watchdog
    else:                                           # the same watchdog, without loading a kiosk again
        from aria.performing.watchdog import Watchdog
        dog = Watchdog()
        dog.ready()
        step = dog.frame
    began = time.monotonic()
    while time.monotonic() - began < 1.5:          # the frame loop, at about 30 frames a second
        step()
        time.sleep(1 / 30)
    with log.open("a") as f:
        f.write(f"{plan}-now {time.time()} pings {dog.pings}\\n")
    if plan == "freeze":
        time.sleep(3600)                            # a hung frame loop: no more pings
    if plan == "crash":
        os._exit(3)
""")


def test_notify_speaks_the_systemd_protocol_over_a_datagram_socket(tmp_path):
    path = str(tmp_path / "notify.sock")
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    listener.bind(path)
    listener.settimeout(2)
    try:
        now = [0.0]
        dog = Watchdog({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "6000000"}, clock=lambda: now[0])
        assert dog.interval == 3.0
        dog.ready("kiosk: waiting")
        assert listener.recv(100) == b"READY=1\nSTATUS=kiosk: waiting"
        for step in range(61):                # 6 s of frames at 10 fps: pings at 0, 3, 6 s
            now[0] = step / 10
            dog.frame()
        assert [listener.recv(100) for _ in range(3)] == [b"WATCHDOG=1"] * 3 and dog.pings == 3
        assert not notify("WATCHDOG=1", "")             # no service manager: nothing sent, no error
        assert Watchdog({"NOTIFY_SOCKET": path}).interval is None      # no watchdog asked for
    finally:
        listener.close()


def test_supervisor_restarts_a_frozen_kiosk_within_10_s_and_a_crashed_one_within_5_s(tmp_path):
    log = tmp_path / "runs.txt"
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    events: list[tuple[str, float]] = []
    env = {"XDG_STATE_HOME": str(tmp_path / "state"), "PYTHONPATH": str(ROOT)}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        code = supervise([sys.executable, str(script), str(log)], watchdog_sec=6.0, restart_sec=1.0,
                         on_event=lambda what, t: events.append((what, time.time())), max_restarts=4)
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    lines = [line.split() for line in log.read_text().splitlines()]
    at = {words[0]: float(words[1]) for words in lines}
    assert [what for what, _ in events] == ["start", "frozen", "start", "crash", "start", "exit"], events
    assert code == 0
    pings = [int(words[3]) for words in lines if words[0].endswith("-now")]
    assert all(p >= 1 for p in pings), lines            # the frame loop pinged (every 3 s)
    starts = [t for what, t in events if what == "start"]
    # frozen at "freeze-now": killed and a new kiosk started within 10 s
    assert starts[1] - at["freeze-now"] <= 10.0, (starts, at)
    # crashed at "crash-now": a new kiosk started within 5 s
    assert starts[2] - at["crash-now"] <= 5.0, (starts, at)


def test_state_file_and_status(tmp_path):
    now = [1_700_000_000.0]
    state = StateFile(tmp_path, every=30.0, clock=lambda: now[0])
    state.on_state("waiting")
    for _ in range(3):
        state.on_state("performing")
        state.on_state("attract")
    now[0] += 3725
    state.error("device lost (baton: unplugged)")
    data = json.loads((tmp_path / "kiosk-state.json").read_text())
    assert data["visitors_today"] == 3 and data["pid"] == os.getpid()
    lines = status_lines(tmp_path, now=now[0] + 60)
    assert lines[0].startswith("kiosk: running")
    assert "uptime: 01:03:05" in lines[1], lines
    assert lines[2] == "visitors today: 3 (3 in all)"
    assert lines[3] == "last error: device lost (baton: unplugged) (00:01:00 ago)"
    again = StateFile(tmp_path, clock=lambda: now[0] + 120)        # restarted the same day: the count goes on
    again.on_state("performing")
    assert again.visitors_today == 4 and again.restarts == 1


def test_kiosk_install_writes_the_unit_autostart_and_rotation(tmp_path):
    config, state = tmp_path / "config", tmp_path / "state"
    done = aria("kiosk", "install", "--config-dir", str(config), "--state-dir", str(state),
                "--", "--baton", "serial:/dev/ttyUSB0", "--idle", "45")
    unit = (config / "systemd/user/aria-kiosk.service").read_text()
    assert "Restart=on-failure" in unit and "WatchdogSec=6" in unit and "Type=notify" in unit
    assert "WantedBy=default.target" in unit
    assert "perform --kiosk --baton serial:/dev/ttyUSB0 --idle 45 --kiosk-profile" in unit
    desktop = (config / "autostart/aria-kiosk.desktop").read_text()
    assert "systemctl --user start aria-kiosk.service" in desktop and "kiosk supervise" in desktop
    timer = (config / "systemd/user/aria-kiosk-logrotate.timer").read_text()
    assert "OnCalendar=daily" in timer
    rotate = (config / "aria/logrotate.conf").read_text()
    assert f"{state / 'kiosk.log'} {{" in rotate and "daily" in rotate and "rotate 14" in rotate
    assert (config / "aria/kiosk.toml").exists() and state.is_dir()
    assert "systemctl --user daemon-reload" in done.stdout
    status = aria("kiosk", "status", "--state-dir", str(state))
    assert "no kiosk has run here" in status.stdout
