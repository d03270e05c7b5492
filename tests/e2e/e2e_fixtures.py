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
