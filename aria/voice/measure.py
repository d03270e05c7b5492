"""Measuring a voice: formants by Burg LPC, vowel onsets, loudness.

Our own estimators in numpy (Praat's are GPL and stay out of the package),
used by the tests, ``bench/voice.py`` and the figures of docs/voice.md."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.signal import resample_poly


def burg(x: np.ndarray, order: int) -> np.ndarray:
    """LPC coefficients [1, a1, … a_order] of ``x`` by Burg's method."""
    f = np.asarray(x, dtype=np.float64).copy()
    b = f.copy()
    a = np.array([1.0])
    for _ in range(order):
        ef, eb = f[1:], b[:-1]
        den = np.dot(ef, ef) + np.dot(eb, eb)
        k = -2.0 * np.dot(ef, eb) / den if den > 0 else 0.0
        f, b = ef + k * eb, eb + k * ef
        a = np.concatenate([a, [0.0]])
        a = a + k * a[::-1]
    return a


def formants(x: np.ndarray, rate: int, count: int = 3, ceiling: float = 5000.0, order: int = 10,
             frame: float = 0.04, hop: float = 0.01) -> np.ndarray:
    """Median (over frames) of the first ``count`` formant frequencies of a
    sustained sound, Praat-style: resampled to twice ``ceiling``,
    pre-emphasised from 50 Hz, Gaussian-windowed frames, Burg LPC of
    ``order``, roots above 90 Hz with bandwidths under 600 Hz."""
    target = int(2 * ceiling)
    g = np.gcd(int(rate), target)
    y = resample_poly(np.asarray(x, dtype=np.float64), target // g, int(rate) // g)
    alpha = np.exp(-2 * np.pi * 50.0 / target)
    y = np.append(y[0], y[1:] - alpha * y[:-1])
    n = int(frame * target)
    step = int(hop * target)
    window = np.exp(-0.5 * ((np.arange(n) - (n - 1) / 2) / (n / 6)) ** 2)
    found = []
    for s in range(0, len(y) - n, step):
        seg = y[s:s + n] * window
        if np.sqrt(np.mean(seg ** 2)) < 1e-5:
            continue
        roots = np.roots(burg(seg, order))
        roots = roots[np.imag(roots) > 0]
        freq = np.angle(roots) * target / (2 * np.pi)
        bw = -np.log(np.abs(roots)) * target / np.pi
        ok = (freq > 90) & (bw < 600) & (freq < ceiling - 50)
        fs = np.sort(freq[ok])
        if len(fs) >= count:
            found.append(fs[:count])
    if not found:
        return np.full(count, np.nan)
    return np.median(np.array(found), axis=0)


def nearest_vowel(measured: Sequence[float], centroids: Mapping[str, Sequence[float]]) -> str:
    """The vowel whose (F1, F2) centroid is nearest on a log-frequency scale."""
    m = np.log(np.asarray(measured[:2], dtype=np.float64))
    return min(centroids, key=lambda v: float(np.sum((m - np.log(np.asarray(centroids[v][:2]))) ** 2)))


def loudness(samples: np.ndarray, rate: int) -> float:
    """Integrated loudness (LUFS, ITU-R BS.1770-4) of mono samples."""
    import pyloudnorm
    return float(pyloudnorm.Meter(rate).integrated_loudness(np.asarray(samples, dtype=np.float64)))


def peak_dbfs(samples: np.ndarray) -> float:
    peak = float(np.max(np.abs(samples))) if len(samples) else 0.0
    return 20 * np.log10(peak) if peak > 0 else -np.inf


def band_envelope(x: np.ndarray, rate: int, lo: float = 200.0, hi: float = 1500.0,
                  hop: float = 0.002, window: float = 0.008) -> tuple[np.ndarray, np.ndarray]:
    """(RMS of the vowel band, times): the first formant's region, where
    vowels are loud and the noise of most consonants is not."""
    from scipy.signal import butter, sosfiltfilt
    sos = butter(4, [lo / (rate / 2), hi / (rate / 2)], btype="band", output="sos")
    y = sosfiltfilt(sos, np.asarray(x, dtype=np.float64))
    n, step = int(window * rate), int(hop * rate)
    power = np.convolve(y * y, np.ones(n) / n, mode="same")
    idx = np.arange(0, len(y), step)
    return np.sqrt(power[idx]), idx / rate


def vowel_onset(envelope: np.ndarray, times: np.ndarray, near: float, search: float = 0.1,
                settle: float = 0.04) -> float | None:
    """Where a vowel expected near ``near`` begins in the audio: the last
    crossing of half its steady level (the band envelope's median from
    ``settle`` after ``near`` for 60 ms) going backwards from there, within
    ``search`` of ``near``. None when the vowel is not louder than what
    comes before it (a sonorant lead, a legato line)."""
    steady = (times >= near + settle) & (times <= near + settle + 0.06)
    if not steady.any():
        return None
    level = float(np.median(envelope[steady]))
    start = int(np.searchsorted(times, near + settle))
    stop = int(np.searchsorted(times, near - search))
    for i in range(start, stop - 1, -1):
        if envelope[i] < 0.5 * level:
            return float(times[i + 1])
    return None
