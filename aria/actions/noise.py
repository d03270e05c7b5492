"""Seeded 1-D Perlin gradient noise, vectorised over times and seeds.

Gradients come from a stateless integer hash of (seed, lattice point), so any
time can be evaluated in any order and a seed reproduces the curve exactly.
The quintic fade 6f⁵ − 15f⁴ + 10f³ makes the noise C²-continuous."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64 finaliser: a good avalanche on uint64 arrays."""
    x = x ^ (x >> np.uint64(30))
    x = x * _M1
    x = x ^ (x >> np.uint64(27))
    x = x * _M2
    return x ^ (x >> np.uint64(31))


def gradients(seed: np.ndarray, lattice: np.ndarray) -> np.ndarray:
    """Gradient in [−1, 1) at integer lattice points for each seed."""
    with np.errstate(over="ignore"):
        key = np.asarray(seed, dtype=np.uint64) ^ (lattice.astype(np.int64).view(np.uint64) * _GOLDEN)
        bits = _mix(key) >> np.uint64(11)
    return bits.astype(np.float64) * (2.0 / 2.0**53) - 1.0


def curvature_bounds(pieces: int) -> tuple[np.ndarray, np.ndarray]:
    """(A, B), one of each for each of ``pieces`` equal pieces of a cell: where
    f is in piece j, |d² perlin / dx²| ≤ |g0|·A[j] + |g1|·B[j] (g0, g1 the
    cell's gradients). Perlin is 2·(g0·F + g1·G) with F = f·(1 − fade) and
    G = (f − 1)·fade; the bounds are |F''| and |G''| at their largest on a fine
    grid, plus what they can do between its points (their own slopes stay under 400)."""
    fine = 256
    f = np.linspace(0.0, 1.0, pieces * fine + 1)
    fade1 = 30.0 * f * f * (f - 1.0) * (f - 1.0)                   # fade'
    fade2 = 60.0 * f * (f - 1.0) * (2.0 * f - 1.0)                 # fade''
    spacing_error = 400.0 / (pieces * fine)
    bounds = []
    for second in (-2.0 * fade1 - f * fade2, 2.0 * fade1 + (f - 1.0) * fade2):     # F'', G''
        size = np.abs(second)
        edges = np.maximum(size[:-1], size[1:]).reshape(pieces, fine).max(axis=1)
        bounds.append(2.0 * (edges + spacing_error) + 1e-6)
    return bounds[0], bounds[1]


def perlin_from(x: np.ndarray, cell: np.ndarray, g0: np.ndarray, g1: np.ndarray) -> np.ndarray:
    """:func:`perlin` at ``x`` in lattice cell ``cell`` (its floor) with the cell's
    gradients g0, g1 already looked up: the same operations, so the same numbers."""
    f = x - cell
    fade = f * f * f * (f * (f * 6.0 - 15.0) + 10.0)
    a = g0 * f
    b = g1 * (f - 1.0)
    # The raw lerp stays within ±0.5 for gradients in ±1; scale to ±1.
    return 2.0 * (a + fade * (b - a))


def perlin(x: np.ndarray, seed: np.ndarray | int = 0) -> np.ndarray:
    """1-D Perlin noise in [−1, 1]; zero at integer x."""
    x = np.asarray(x, dtype=float)
    cell = np.floor(x)
    seed = np.asarray(seed, dtype=np.uint64)
    g0 = g1 = None
    if x.ndim == 2 and x.shape[1] > 4 and (seed.ndim == 0 or (seed.ndim == 2 and seed.shape[1] == 1)):
        # Rows of close times with one seed each (rising-edge scans) touch few
        # lattice points: hash those once per row and look the rest up.
        base = cell.min(axis=1, keepdims=True)
        offset = (cell - base).astype(np.intp)
        width = int(offset.max()) + 2
        if width <= 64:
            table = gradients(seed, base + np.arange(width))
            row = np.arange(len(table))[:, None]
            g0 = table[row, offset]
            g1 = table[row, offset + 1]
    if g0 is None:
        g0 = gradients(seed, cell)
        g1 = gradients(seed, cell + 1.0)
    return perlin_from(x, cell, g0, g1)


_MASK = (1 << 64) - 1


def gradient_at(seed: int, lattice: int) -> float:
    """:func:`gradients` for one seed and lattice point, on Python integers."""
    x = (seed ^ ((lattice & _MASK) * int(_GOLDEN))) & _MASK
    x ^= x >> 30
    x = (x * int(_M1)) & _MASK
    x ^= x >> 27
    x = (x * int(_M2)) & _MASK
    x ^= x >> 31
    return (x >> 11) * (2.0 / 2.0**53) - 1.0


def perlin_at(seed: int = 0) -> Callable[[float], float]:
    """:func:`perlin` for one seed as a function of one float; it remembers the
    last cell's gradients (consecutive times mostly fall in the same cell)."""
    memo = [math.nan, 0.0, 0.0]      # cell, its gradient, the next one's

    def at(x: float) -> float:
        cell = math.floor(x)
        if cell != memo[0]:
            memo[0], memo[1], memo[2] = cell, gradient_at(seed, cell), gradient_at(seed, cell + 1)
        f = x - cell
        fade = f * f * f * (f * (f * 6.0 - 15.0) + 10.0)
        a = memo[1] * f
        b = memo[2] * (f - 1.0)
        return 2.0 * (a + fade * (b - a))
    return at
