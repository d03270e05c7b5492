"""Helpers for the end-to-end tests (a module name no other folder uses):
running the ``aria`` command in a child process, and reading the mouth off
rendered frames."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def aria(*args: str, env: dict | None = None, timeout: float = 120, check: bool = True,
         cwd: str | Path | None = None) -> subprocess.CompletedProcess:
    """``python -m aria ARGS`` in a child process (the GL contexts of each
    command stay out of the test process)."""
    done = subprocess.run([sys.executable, "-m", "aria", *args], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})}, cwd=cwd or ROOT)
    if check and done.returncode != 0:
        raise AssertionError(f"aria {' '.join(args)} exited {done.returncode}:\n{done.stderr[-3000:]}")
    return done


def mouth_centres(production, frames: int, fps: float, camera: str, actor: str, size: tuple[int, int]):
    """Step ``production`` (no drawing) and project the actor's mouth node
    through ``camera``: its pixel position in every frame."""
    layout = production.layout()
    cam = layout.camera(camera)
    place = layout.placements[actor]
    out = []
    for i in range(frames):
        frame = production.show.step(i / fps)
        pose = frame.pose(actor)
        world = place.matrix() @ pose.world[pose.node_index("mouth")][:, 3]
        out.append(cam.project(world[:3], size))
    return np.array(out)


def openness(image: np.ndarray, centre, half_w: int = 30, up: int = 20, down: int = 25) -> int:
    """How much of the mouth's dark red inside shows around ``centre``:
    pixels much redder than green and blue (the lips and the open mouth),
    not the skin, the mustache or the background."""
    cx, cy = int(round(centre[0])), int(round(centre[1]))
    h, w = image.shape[:2]
    box = image[max(0, cy - up):min(h, cy + down), max(0, cx - half_w):min(w, cx + half_w)].astype(float)
    r, g, b = box[..., 0], box[..., 1], box[..., 2]
    return int(((r > g * 1.6) & (r > b * 1.3) & (g < 110)).sum())


def audio_samples(path: str | Path) -> np.ndarray:
    """The audio stream of a video, decoded to mono float samples at 44.1 kHz."""
    import imageio_ffmpeg
    out = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-i", str(path),
                          "-vn", "-ac", "1", "-ar", "44100", "-f", "s16le", "-"], capture_output=True, check=True)
    return np.frombuffer(out.stdout, "<i2").astype(np.float32) / 32768.0


def aria_process(*args: str, env: dict | None = None) -> subprocess.Popen:
    """``python -m aria ARGS`` running, its stderr readable line by line."""
    return subprocess.Popen([sys.executable, "-m", "aria", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, **(env or {})}, cwd=ROOT, bufsize=1)


class Lines:
    """A child's stderr read in a thread: every line kept, waited for by text."""

    def __init__(self, stream):
        import threading
        self.lines: list[str] = []
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()

    def wait_for(self, text: str, timeout: float = 30.0, start: int = 0) -> str:
        import time
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                for line in self.lines[start:]:
                    if text in line:
                        return line
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError(f"no line with {text!r} in {timeout:g} s:\n" + "\n".join(self.lines))
                self._cond.wait(left)

    def text(self) -> str:
        with self._cond:
            return "\n".join(self.lines)


class VmcReceiver:
    """UDP sockets on PORT and PORT + 1 (two actors), drained in a thread;
    each datagram parsed with python-osc."""

    def __init__(self):
        import socket
        import threading
        while True:
            a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            a.bind(("127.0.0.1", 0))
            port = a.getsockname()[1]
            b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                b.bind(("127.0.0.1", port + 1))
            except OSError:
                a.close()
                b.close()
                continue
            break
        self.port = port
        self.messages: list[list[tuple[str, tuple]]] = [[], []]
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._drain, args=(s, i), daemon=True) for i, s in enumerate((a, b))]
        self._sockets = (a, b)
        for s in self._sockets:
            s.settimeout(0.2)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        for t in self._threads:
            t.start()

    def _drain(self, sock, index: int) -> None:
        from pythonosc.osc_packet import OscPacket
        while not self._stop.is_set():
            try:
                data = sock.recv(65536)
            except OSError:
                continue
            for timed in OscPacket(data).messages:
                self.messages[index].append((timed.message.address, tuple(timed.message.params)))

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(2)
        for s in self._sockets:
            s.close()
