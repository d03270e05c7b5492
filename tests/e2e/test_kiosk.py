"""Kiosk mode with a real serial baton over a socket (pyserial's
``socket://``): a visitor conducts, the device drops and comes back (the
performance holds, then goes on), nobody conducts (the attract loop starts),
a new visitor conducts (a fresh performance follows them)."""

from __future__ import annotations

import re
import signal
import socket
import time

import numpy as np

from aria.intelligence.conductor.simulate import Conducting, simulate

from e2e_fixtures import Lines, aria_process

IDLE = 5.0




def _conducting(bars: int, rest: float, seed: int) -> np.ndarray:
    p = simulate(Conducting(bpm=100, meter="4/4", bars=bars, rate_hz=100, lead=0.1, rest=rest, seed=seed))
    return p.pos


class Baton:
    """A tracker that speaks CSV (x,y,z metres) over TCP, 100 samples a second."""

    def __init__(self):
        self.listener = self._listen(0)
        self.port = self.listener.getsockname()[1]
        self.conn: socket.socket | None = None

    @staticmethod
    def _listen(port: int) -> socket.socket:
        s = socket.socket()
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))
        s.listen(1)
        s.settimeout(30)
        return s

    def accept(self) -> None:
        self.conn, _ = self.listener.accept()

    def stream(self, positions: np.ndarray) -> None:
        start = time.monotonic()
        for i, (x, y, z) in enumerate(positions):
            delay = start + i / 100 - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self.conn.sendall(f"{x:.5f},{y:.5f},{z:.5f}\n".encode())

    def drop(self) -> None:
        """The device disappears: the connection and the port are gone."""
        self.conn.close()
        self.listener.close()

    def come_back(self) -> None:
        self.listener = self._listen(self.port)
        self.accept()

    def close(self) -> None:
        for s in (self.conn, self.listener):
            if s is not None:
                s.close()


def test_device_loss_idle_attract_and_a_new_visitor(display, e2e_cache):
    baton = Baton()
    proc = aria_process("perform", "--kiosk", "--baton", f"serial:socket://127.0.0.1:{baton.port}",
                        "--idle", str(IDLE), "--no-audio", env={"DISPLAY": display})
    lines = Lines(proc.stderr)
    try:
        baton.accept()
        lines.wait_for("kiosk: waiting")
        baton.stream(_conducting(bars=2, rest=0.5, seed=1))          # a visitor conducts two bars
        lines.wait_for("kiosk: performing")
        baton.drop()
        lost = lines.wait_for("device lost at beat")
        time.sleep(1.0)
        baton.come_back()                                            # back before the idle time is up
        lines.wait_for("kiosk: device back")
        baton.stream(_conducting(bars=1, rest=0.2, seed=2))          # the visitor goes on
        still = np.tile([0.0, 0.0, 0.4], (int((IDLE + 1.5) * 100), 1))
        still += np.random.default_rng(5).normal(0, 0.0005, still.shape)
        baton.stream(still)                                          # nobody conducts
        bow = lines.wait_for("kiosk: bow")                          # the visitor has gone: a bow
        lines.wait_for("kiosk: attract")
        baton.stream(_conducting(bars=1, rest=0.3, seed=3))          # a new visitor
        n = len(lines.lines)
        lines.wait_for("kiosk: performing", start=n - 5 if n > 5 else 0)
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(30) == 0, lines.text()
    finally:
        if proc.poll() is None:
            proc.kill()
        baton.close()
    text = lines.text()
    assert "Traceback" not in text, text
    states = re.findall(r"kiosk: (waiting|performing|bow|attract)", text)
    assert states == ["waiting", "performing", "bow", "attract", "performing"], text
    # the device came back before the attract loop, and the performance went on past where it held
    assert text.index("device back") < text.index("kiosk: attract")
    held = float(re.search(r"device lost at beat ([\d.]+)", lost).group(1))
    reached = float(re.search(r"reached beat ([\d.]+)", bow).group(1))
    assert reached >= held + 3, (held, reached)
    beats = int(re.search(r"(\d+) beats conducted", text).group(1))
    assert beats >= 2, "the new visitor's beats are followed"
