"""Helpers of the voice tests: reading WAV files, f0 by WORLD (pyworld,
BSD), and checking a voice stem's pitch against written notes."""

from __future__ import annotations

import subprocess
import sys
import wave
from collections.abc import Sequence
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def read_wav(path: str | Path) -> tuple[np.ndarray, int]:
    with wave.open(str(path), "rb") as w:
        assert w.getsampwidth() == 2 and w.getnchannels() == 1
        rate = w.getframerate()
        pcm = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
    return pcm.astype(np.float64) / 32767.0, rate


def aria(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """The CLI as a user runs it."""
    return subprocess.run([sys.executable, "-m", "aria", *args], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO)


def f0_track(x: np.ndarray, rate: int, period_ms: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """(f0 Hz, 0 where unvoiced; times s) by WORLD's DIO refined by StoneMask."""
    import pyworld
    x = np.ascontiguousarray(x, dtype=np.float64)
    f0, t = pyworld.dio(x, rate, f0_floor=70.0, f0_ceil=1300.0, frame_period=period_ms)
    return pyworld.stonemask(x, f0, t, rate), t


def pitch_errors(f0: np.ndarray, times: np.ndarray, notes: Sequence[tuple[float, float, float]],
                 shortest: float = 0.150) -> tuple[list[float], list[bool]]:
    """For each (start s, end s, MIDI pitch) held ``shortest`` or longer:
    the error in cents of the median f0 over its middle half, and whether
    that half is voiced (most frames have an f0)."""
    errors, voiced = [], []
    for start, end, pitch in notes:
        if end - start < shortest:
            continue
        quarter = (end - start) / 4
        sel = (times >= start + quarter) & (times <= end - quarter)
        f = f0[sel]
        hz = f[f > 0]
        voiced.append(len(hz) >= 0.5 * max(1, len(f)))
        want = 440.0 * 2 ** ((pitch - 69) / 12)
        errors.append(abs(1200 * np.log2(np.median(hz) / want)) if len(hz) else float("inf"))
    return errors, voiced
