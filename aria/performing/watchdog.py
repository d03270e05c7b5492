"""Keeping an unattended kiosk alive: systemd's notify protocol spoken
directly (a Unix datagram to ``$NOTIFY_SOCKET``, no library), the kiosk's
state file (``aria kiosk status`` reads it), and :func:`supervise`, a small
supervisor of our own with the same rules as the systemd unit that
``aria kiosk install`` writes (restart on a crash, restart when the
watchdog pings stop) — for desktops without systemd, and for the tests.

The frame loop pings (:class:`Watchdog`): a loop that freezes (a driver
hang, a deadlock) stops pinging and is killed and restarted once
``WatchdogSec`` passes without one."""

from __future__ import annotations

import datetime as dt
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from aria.tomlfile import write_atomically

STATE_FILE = "kiosk-state.json"


def notify(message: str, address: str | None = None) -> bool:
    """Send ``message`` (``READY=1``, ``WATCHDOG=1``, ``STATUS=…``) to the
    service manager at ``address`` (default ``$NOTIFY_SOCKET``; a leading
    ``@`` is the abstract namespace). False when there is none to tell."""
    address = address if address is not None else os.environ.get("NOTIFY_SOCKET")
    if not address:
        return False
    target = "\0" + address[1:] if address.startswith("@") else address
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC) as s:
            s.sendto(message.encode(), target)
        return True
    except OSError:
        return False


class Watchdog:
    """Pings the service manager from the frame loop, twice per watchdog
    period (``$WATCHDOG_USEC``); does nothing when no watchdog is asked for.
    ``clock`` is wall time: the frame loop may run on a virtual one."""

    def __init__(self, environ: dict | None = None, clock: Callable[[], float] = time.monotonic):
        env = os.environ if environ is None else environ
        self.address = env.get("NOTIFY_SOCKET") or None
        usec = env.get("WATCHDOG_USEC")
        pid = env.get("WATCHDOG_PID")
        mine = pid is None or pid == str(os.getpid())
        self.interval = int(usec) / 2e6 if usec and usec.isdigit() and int(usec) > 0 and mine else None
        self.clock = clock
        self.pings = 0
        self._last = -float("inf")

    def ready(self, status: str = "") -> None:
        notify("READY=1" + (f"\nSTATUS={status}" if status else ""), self.address or "")

    def status(self, text: str) -> None:
        notify(f"STATUS={text}", self.address or "")

    def frame(self, *_: object) -> None:
        """Called once per frame: a ping when half the period has passed."""
        if self.interval is None:
            return
        now = self.clock()
        if now - self._last >= self.interval:
            self._last = now
            if notify("WATCHDOG=1", self.address):
                self.pings += 1


# -- the state file ------------------------------------------------------------------------
class StateFile:
    """``kiosk-state.json`` in the kiosk's state folder: when it started,
    visitors today, the last error, the state now. Written atomically at
    every change of state and at most every ``every`` seconds otherwise."""

    def __init__(self, folder: Path, every: float = 30.0, clock: Callable[[], float] = time.time):
        self.path = Path(folder) / STATE_FILE
        self.every = every
        self.clock = clock
        self.started = clock()
        self.day = self._today()
        self.visitors_today = 0
        self.visitors_total = 0
        self.last_error: str | None = None
        self.last_error_at: float | None = None
        self.state = "starting"
        self._written = -float("inf")
        previous = read_state(folder)
        if previous is not None:
            if previous.get("day") == self.day:
                self.visitors_today = int(previous.get("visitors_today", 0))
            self.visitors_total = int(previous.get("visitors_total", 0))
            self.last_error = previous.get("last_error")
            self.last_error_at = previous.get("last_error_at")
            self.restarts = int(previous.get("restarts", 0)) + 1
        else:
            self.restarts = 0

    def _today(self) -> str:
        return dt.date.fromtimestamp(self.clock()).isoformat()

    def on_state(self, state: str, t: float = 0.0) -> None:
        self.changed(state, t)
        self.write()

    def changed(self, state: str, t: float = 0.0) -> None:
        """As :meth:`on_state`, the file written by the next :meth:`tick`
        (the frame loop's, between frames: a write does not lengthen a frame)."""
        if state == "performing":
            if self._today() != self.day:
                self.day, self.visitors_today = self._today(), 0
            self.visitors_today += 1
            self.visitors_total += 1
        self.state = state
        self._written = -float("inf")

    def error(self, text: str) -> None:
        self.error_noted(text)
        self.write()

    def error_noted(self, text: str) -> None:
        """As :meth:`error`, written by the next :meth:`tick` (a device lost
        mid-frame; an exception that ends the loop is written at once)."""
        self.last_error, self.last_error_at = text, self.clock()
        self._written = -float("inf")

    def tick(self, *_: object) -> None:
        if self.clock() - self._written >= self.every:
            self.write()

    def write(self) -> None:
        self._written = self.clock()
        data = {"pid": os.getpid(), "started": self.started, "updated": self._written, "state": self.state,
                "day": self.day, "visitors_today": self.visitors_today, "visitors_total": self.visitors_total,
                "last_error": self.last_error, "last_error_at": self.last_error_at, "restarts": self.restarts}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            write_atomically(self.path, json.dumps(data, indent=1) + "\n")
        except OSError:
            pass            # a full disk must not stop the show


def read_state(folder: Path) -> dict | None:
    try:
        data = json.loads((Path(folder) / STATE_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def status_lines(folder: Path, now: float | None = None) -> list[str]:
    """``aria kiosk status``: uptime, visitors today, the last error."""
    data = read_state(folder)
    if data is None:
        return [f"no kiosk has run here ({Path(folder) / STATE_FILE} not found)"]
    now = time.time() if now is None else now
    alive = _alive(data.get("pid"))
    up = now - float(data.get("started", now))
    today = dt.date.fromtimestamp(now).isoformat()
    visitors = int(data.get("visitors_today", 0)) if data.get("day") == today else 0
    error = data.get("last_error")
    when = data.get("last_error_at")
    return [
        f"kiosk: {'running' if alive else 'not running'} (pid {data.get('pid')}), state {data.get('state')}",
        f"uptime: {_duration(up) if alive else '-'} (last update {_duration(now - float(data.get('updated', now)))} ago, "
        f"restarts {data.get('restarts', 0)})",
        f"visitors today: {visitors} ({data.get('visitors_total', 0)} in all)",
        "last error: " + (f"{error} ({_duration(now - float(when))} ago)" if error and when else "none"),
    ]


def _alive(pid: object) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _duration(seconds: float) -> str:
    s = int(max(0, seconds))
    d, s = divmod(s, 86400)
    h, s = divmod(s, 3600)
    m, s = divmod(s, 60)
    return (f"{d} d " if d else "") + f"{h:02d}:{m:02d}:{s:02d}"


# -- our own supervisor ---------------------------------------------------------------------
def supervise(command: Sequence[str], watchdog_sec: float = 6.0, restart_sec: float = 1.0,
              stop: Callable[[], bool] = lambda: False, on_event: Callable[[str, float], None] | None = None,
              max_restarts: int | None = None, start_sec: float = 90.0) -> int:
    """Run ``command`` and keep it running as systemd would with
    ``Restart=on-failure``, ``RestartSec=restart_sec``,
    ``WatchdogSec=watchdog_sec``: a non-zero exit or a signal restarts it
    after ``restart_sec``; no ``WATCHDOG=1`` for ``watchdog_sec`` (once it
    has pinged, or since its start) kills it (SIGABRT, then SIGKILL) and
    restarts it (``start_sec`` is allowed before the first, like
    ``TimeoutStartSec``). A clean exit (0) ends supervision. ``on_event(what, t)``
    hears ``start``, ``crash``, ``frozen``, ``exit``. Returns the last exit code."""
    event = on_event or (lambda what, t: print(f"aria kiosk: {what}", file=sys.stderr, flush=True))
    folder = Path(os.environ.get("XDG_RUNTIME_DIR") or "/tmp")
    address = str(folder / f"aria-notify-{os.getpid()}-{time.monotonic_ns()}.sock")
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
    listener.bind(address)
    listener.settimeout(0.1)
    restarts = 0
    code = 0
    try:
        while not stop():
            env = {**os.environ, "NOTIFY_SOCKET": address, "WATCHDOG_USEC": str(int(watchdog_sec * 1e6))}
            env.pop("WATCHDOG_PID", None)
            child = subprocess.Popen(list(command), env=env)
            started = last_ping = time.monotonic()
            event("start", started)
            frozen = False
            ready = False       # as with Type=notify: the watchdog counts from READY=1 (or the first ping)
            while child.poll() is None and not stop():
                try:
                    message = listener.recv(4096).decode(errors="replace").split("\n")
                    if "WATCHDOG=1" in message or "READY=1" in message:
                        ready, last_ping = True, time.monotonic()
                except TimeoutError:
                    pass
                late = time.monotonic() - last_ping > (watchdog_sec if ready else start_sec)
                if late:
                    frozen = True
                    event("frozen", time.monotonic())
                    child.send_signal(signal.SIGABRT)
                    try:
                        child.wait(2.0)
                    except subprocess.TimeoutExpired:
                        child.kill()
                    break
            if stop():
                child.terminate()
                try:
                    code = child.wait(5.0)
                except subprocess.TimeoutExpired:
                    child.kill()
                    code = child.wait()
                break
            code = child.wait()
            if code == 0 and not frozen:
                event("exit", time.monotonic())
                break
            if not frozen:
                event("crash", time.monotonic())
            restarts += 1
            if max_restarts is not None and restarts > max_restarts:
                break
            time.sleep(restart_sec)
    finally:
        listener.close()
        try:
            os.unlink(address)
        except OSError:
            pass
    return code
