"""Mixing the voices with the accompaniment, to a loudness target.

Loudness is measured with a real ITU-R BS.1770-4 meter (pyloudnorm: K-
weighting, 400 ms blocks, absolute and relative gates), not by peaks. The
voices sit :data:`VOICE_OVER_ACCOMPANIMENT` dB over the accompaniment, the
sum is brought to the target (−16 LUFS integrated, the streaming level) and
a look-ahead peak limiter keeps every sample at or under −2 dBFS, so that
the AAC of the video, which overshoots the PCM's peaks a little, stays
under −1 dBFS; the gain is measured again after limiting and trimmed, so the
result is on target. Stems get the same gains as the mix (the limiter's
too), so they add up to it, sample for sample."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import minimum_filter1d, uniform_filter1d

from aria.voice.measure import loudness

TARGET_LUFS = -16.0
CEILING_DBFS = -1.0
CODEC_HEADROOM = 1.0                 # dB under the ceiling for the PCM: AAC overshoots by up to ~0.6 dB (measured)
VOICE_OVER_ACCOMPANIMENT = 4.0       # dB: the singers in front of the piano
LOOKAHEAD = 0.005                    # s: the limiter's look-ahead (its attack and release)


@dataclass
class Mix:
    samples: np.ndarray              # the mix, float32
    stems: dict[str, np.ndarray]     # name → its part of the mix (same gains), float32
    lufs: float
    peak_dbfs: float
    gain_db: float                   # applied to the sum before limiting


def _lufs(x: np.ndarray, rate: int) -> float:
    value = loudness(x, rate) if len(x) >= int(0.4 * rate) else -math.inf
    return value if math.isfinite(value) else -math.inf


def limiter_gain(x: np.ndarray, rate: int, ceiling: float) -> np.ndarray:
    """A look-ahead peak limiter's gain for ``x``: it falls ahead of any
    peak over ``ceiling`` (linear) so that the peak meets it exactly, and
    recovers smoothly."""
    a = np.abs(x).astype(np.float64)
    need = np.minimum(1.0, ceiling / np.maximum(a, 1e-12))
    if need.min() >= 1.0:
        return need
    ahead = max(1, int(LOOKAHEAD * rate))
    # the lowest gain needed within the look-ahead either side of each sample,
    # then a box of half that width: a ramp down before a peak, the plateau
    # at it (so the peak meets the ceiling), a ramp back up after it
    g = minimum_filter1d(need, size=2 * ahead + 1, mode="nearest")
    g = uniform_filter1d(g, size=ahead, mode="nearest")
    return np.minimum(g, need)


def mix(accompaniment: np.ndarray | None, voices: dict[str, np.ndarray], rate: int,
        target: float = TARGET_LUFS, ceiling_db: float = CEILING_DBFS - CODEC_HEADROOM,
        voice_over: float = VOICE_OVER_ACCOMPANIMENT) -> Mix:
    """The voices and the accompaniment (any may be silent), balanced and
    brought to ``target`` LUFS with peaks at most ``ceiling_db`` dBFS."""
    length = max([len(accompaniment) if accompaniment is not None else 0] + [len(v) for v in voices.values()])
    stems: dict[str, np.ndarray] = {}
    if accompaniment is not None:
        stems["accompaniment"] = _padded(accompaniment, length)
    for name, v in voices.items():
        stems[name] = _padded(v, length)
    acc_lufs = _lufs(stems["accompaniment"], rate) if "accompaniment" in stems else -math.inf
    voice_sum = sum((stems[n] for n in voices), np.zeros(length))
    voice_lufs = _lufs(voice_sum, rate) if voices else -math.inf
    if math.isfinite(acc_lufs) and math.isfinite(voice_lufs):
        # voices at voice_over dB over the accompaniment
        k = 10 ** ((acc_lufs + voice_over - voice_lufs) / 20)
        for n in voices:
            stems[n] = stems[n] * k
    total = sum(stems.values(), np.zeros(length))
    level = _lufs(total, rate)
    if not math.isfinite(level):
        return Mix(total.astype(np.float32), {n: s.astype(np.float32) for n, s in stems.items()},
                   level, _peak_db(total), 0.0)
    ceiling = 10 ** (ceiling_db / 20)
    gain_db = target - level
    for _ in range(4):
        g = limiter_gain(total * 10 ** (gain_db / 20), rate, ceiling) * 10 ** (gain_db / 20)
        out = total * g
        miss = target - _lufs(out, rate)
        if abs(miss) < 0.05:
            break
        gain_db += miss
    # the stems through the same gains: they add up to the mix
    return Mix(out.astype(np.float32), {n: (s * g).astype(np.float32) for n, s in stems.items()},
               _lufs(out, rate), _peak_db(out), gain_db)


def _padded(x: np.ndarray, length: int) -> np.ndarray:
    out = np.zeros(length)
    out[:len(x)] = x[:length]
    return out


def _peak_db(x: np.ndarray) -> float:
    peak = float(np.max(np.abs(x))) if len(x) else 0.0
    return 20 * math.log10(peak) if peak > 0 else -math.inf


def write_stems(folder: str | Path, result: Mix, rate: int) -> list[Path]:
    """Each stem as ``NAME.wav`` in ``folder`` (16-bit mono, from the
    video's first frame), the mix as ``mix.wav``."""
    from aria.music.synth import write_wav

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, samples in list(result.stems.items()) + [("mix", result.samples)]:
        path = folder / f"{_file_name(name)}.wav"
        write_wav(path, samples, rate)
        written.append(path)
    return written


def _file_name(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name.lower()) or "voice"
