"""Curves of micro-actions (thesis Tabela 4.3, SPEC §2).

Each curve is one small immutable class with ``value(t, seed)``, vectorised over
``t`` (seconds since the micro-action (re)started) and, for random curves, over
per-instance ``seed``s. ``latest_rise`` finds where a curve goes from ≤ 0 to
> 0, on a grid of its own so the answer never depends on the frame rate; the
``triggered_by`` modifier and the impulse curve are built on it. Adding a
curve means writing a class with ``names``, ``defaults`` and ``value`` and
listing it in ``CURVES``."""

from __future__ import annotations

import bisect
import math
import unicodedata
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from aria.actions.noise import curvature_bounds, gradients, perlin, perlin_at, perlin_from
from aria.limits import MIN_CURVE_PERIOD

ArrayLike = float | np.ndarray

# Rising edges are looked for in at most this many grid samples before t1: a
# frame after a long stall (or a trigger scanned from far back) costs a few
# milliseconds, never a frozen frame loop. A rise older than that is missed.
MAX_RISE_SAMPLES = 1 << 14


class Curve:
    """A function of time. Subclasses set ``names`` (Portuguese and English) and
    ``defaults``; ``random`` curves draw on the instance's seed."""

    names: ClassVar[tuple[str, ...]] = ()
    defaults: ClassVar[tuple[float, ...]] = ()
    random: ClassVar[bool] = False

    def __init__(self, *params: float):
        if len(params) > len(self.defaults):
            raise ValueError(f"{self.names[0]} takes at most {len(self.defaults)} parameters, got {len(params)}")
        self.params: tuple[float, ...] = tuple(float(p) for p in params) + self.defaults[len(params):]
        self._check()

    def _check(self) -> None:
        """Validate ``self.params``; raise ValueError with a short message."""

    def value(self, t: ArrayLike, seed: ArrayLike = 0) -> np.ndarray:
        raise NotImplementedError

    def scalar(self, seed: int = 0) -> Callable[[float], float]:
        """The curve for one seed as a plain-Python function of one time, for
        the compositor's few-actors path: the same numbers as :meth:`value`
        (to rounding), without numpy's per-call cost. Subclasses override it
        with the same formula on floats."""
        def at(t: float) -> float:
            return float(self.value(np.float64(t), np.uint64(seed)))
        return at

    # -- rising edges ------------------------------------------------------
    def grid_step(self) -> float:
        """Spacing of the samples on which rising edges are looked for."""
        return 1e-3

    def edge_curve(self) -> "Curve":
        """The curve whose samples :meth:`latest_rise` looks at (itself, but for the impulse)."""
        return self

    def latest_rise(self, t0: np.ndarray, t1: np.ndarray, seed: ArrayLike = 0) -> np.ndarray:
        """The latest time in (t0, t1] at which the curve goes from ≤ 0 to > 0
        (NaN where there is none), vectorised over rows. Samples sit at
        multiples of ``grid_step``; the edge is placed by linear interpolation
        between the two samples around it."""
        return self.latest_rise_sample(t0, t1, seed)[1]

    def latest_rise_sample(self, t0: np.ndarray, t1: np.ndarray,
                           seed: ArrayLike = 0) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`latest_rise` and the index k of the grid sample (k·grid_step)
        that is the first above 0 there; both NaN where there is no rise."""
        curve = self.edge_curve()
        t0 = np.asarray(t0, dtype=float)
        seed = np.broadcast_to(np.asarray(seed, dtype=np.uint64), t0.shape)
        return scan_latest_rise(lambda times, rows: curve.value(times, seed[rows][:, None]),
                                t0, t1, curve.grid_step())

    def latest_rise_windowed(self, t0: np.ndarray, t1: np.ndarray, seed: np.ndarray,
                             windows: "RiseWindows") -> tuple[np.ndarray, np.ndarray]:
        """:meth:`latest_rise_sample`, looked up in ``windows`` (see :func:`latest_rise_windowed`)."""
        curve = self.edge_curve()
        seed = np.broadcast_to(np.asarray(seed, dtype=np.uint64), np.shape(t0))
        return latest_rise_windowed(lambda times, rows: curve.value(times, seed[rows][:, None]),
                                    t0, t1, curve.grid_step(), windows)

    def __repr__(self) -> str:
        return f"{type(self).__name__}{self.params}"

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other.params == self.params

    def __hash__(self) -> int:
        return hash((type(self), self.params))


def scan_latest_rise(value: Callable[[np.ndarray, np.ndarray], np.ndarray], t0: np.ndarray, t1: np.ndarray,
                     h: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Curve.latest_rise_sample` for rows whose curves ``value(times,
    rows)`` gives (times: one row of grid times for each of ``rows``), on grid
    steps ``h`` (one, or one per row)."""
    t0 = np.asarray(t0, dtype=float)
    t1 = np.broadcast_to(np.asarray(t1, dtype=float), t0.shape)
    h = np.asarray(h, dtype=float)
    per_row = h.ndim > 0
    k_last = np.floor(t1 / h)
    k_first = np.maximum(np.floor(t0 / h) + 1.0, k_last - MAX_RISE_SAMPLES)
    result = np.full(t0.shape, np.nan)
    sample = np.full(t0.shape, np.nan)
    todo = k_last >= k_first
    if not todo.any():
        return sample, result
    chunk = int(min(512.0, np.max(np.where(todo, k_last - k_first, 0.0)) + 1.0))
    hi = k_last.copy()
    while todo.any():
        rows = np.nonzero(todo)[0]
        top = hi[rows]
        step = h[rows][:, None] if per_row else h
        # Sample indices top, top-1, …, top-chunk: each column's predecessor is the next one.
        index = top[:, None] - np.arange(chunk + 1)[None, :]
        samples = value(index * step, rows)
        now, before, index = samples[:, :-1], samples[:, 1:], index[:, :-1]
        valid = index >= k_first[rows][:, None]
        rising = valid & (before <= 0.0) & (now > 0.0)
        found = rising.any(axis=1)
        first = np.argmax(rising, axis=1)            # newest rising sample
        pick = np.arange(len(rows))
        v0, v1 = before[pick, first], now[pick, first]
        frac = -v0 / np.where(v1 > v0, v1 - v0, 1.0)
        edge = (index[pick, first] - 1.0 + frac) * (step[:, 0] if per_row else h)
        result[rows[found]] = edge[found]
        sample[rows[found]] = index[pick, first][found]
        hi[rows] = top - chunk
        todo[rows] = ~found & (hi[rows] >= k_first[rows])
    return sample, result


# Windows of rising samples (latest_rise_windowed): each row's rises this many samples
# ahead are found in one scan shared with the other rows due, and kept; at most RISE_KEPT.
RISE_AHEAD = 2048
RISE_KEPT = 8


@dataclass(eq=False)
class RiseWindows:
    """Runtime state of many rows' rising-edge look-ups: for row i, every
    rising sample index in [lo[i], hi[i]) is in k[i] (ascending, padded with
    inf) with its edge in edge[i]. A cache only: a fresh one (every window
    empty) gives the same answers."""

    lo: np.ndarray
    hi: np.ndarray
    k: np.ndarray
    edge: np.ndarray

    def __post_init__(self) -> None:
        rows = np.arange(len(self.lo))
        # How soon before its end a row's window is refreshed: 1/16 to 1/4 of RISE_AHEAD by row, so
        # that rows that started together are refreshed in different frames.
        self.soon = (RISE_AHEAD // 64) * (1 + rows % 16)
        self.first_of_row = rows * RISE_KEPT          # each row's first place in k and edge, flattened

    @classmethod
    def empty(cls, rows: int) -> "RiseWindows":
        return cls(np.zeros(rows), np.zeros(rows), np.full((rows, RISE_KEPT), np.inf),
                   np.full((rows, RISE_KEPT), np.nan))


Rises = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def latest_rise_windowed(value: Callable[[np.ndarray, np.ndarray], np.ndarray], t0: np.ndarray, t1: np.ndarray,
                         h: ArrayLike, windows: RiseWindows, rises: Rises | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`scan_latest_rise`'s answers (the same samples, the same edges),
    looked up in ``windows``; rows whose window does not cover (t0, t1], or
    will not for long, are scanned ahead (RISE_AHEAD samples past t1) together
    and their windows replaced. Frame after frame most frames scan nothing.
    ``rises(rows, lo, hi)``, where given, is :func:`_rises_between` for these
    curves found another way (the same answers)."""
    h = np.asarray(h, dtype=float)
    k_last = np.floor(np.asarray(t1, dtype=float) / h)
    k_first = np.maximum(np.floor(np.asarray(t0, dtype=float) / h) + 1.0, k_last - MAX_RISE_SAMPLES)
    asked = k_last >= k_first
    # due: the window misses part of the look, or ends soon (RiseWindows.soon)
    stale = asked & ((k_first < windows.lo) | (windows.hi - k_last < windows.soon))
    short = None
    if stale.any():
        rows = np.flatnonzero(stale)
        lo, hi = k_first[rows], k_last[rows] + RISE_AHEAD
        if rises is None:
            k, edge, hi = _rises_between(value, rows, lo, hi, h[rows] if h.ndim else h)
        else:
            k, edge, hi = rises(rows, lo, hi)
        windows.lo[rows], windows.hi[rows], windows.k[rows], windows.edge[rows] = lo, hi, k, edge
        short = rows[hi <= k_last[rows]]           # more than RISE_KEPT rises in (t0, t1]: scanned as ever
    count = (windows.k <= k_last[:, None]).sum(axis=1)
    pick = windows.first_of_row + np.maximum(count - 1, 0)      # the latest rise not after t1
    k = windows.k.reshape(-1)[pick]
    found = (count > 0) & (k >= k_first)
    sample = np.where(found, k, np.nan)
    result = np.where(found, windows.edge.reshape(-1)[pick], np.nan)
    if short is not None and len(short):
        sample[short], result[short] = scan_latest_rise(lambda times, some: value(times, short[some]),
                                                        np.asarray(t0, dtype=float)[short],
                                                        np.broadcast_to(t1, k_last.shape)[short],
                                                        h[short] if h.ndim else h)
    return sample, result


def _rises_between(value: Callable[[np.ndarray, np.ndarray], np.ndarray], rows: np.ndarray, lo: np.ndarray,
                   hi: np.ndarray, h: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first RISE_KEPT rising sample indices in [lo, hi) of each of ``rows``
    (padded with inf), their edges, and hi lowered to the next rise where there
    are more: sampled as :func:`scan_latest_rise` samples, a block of rows at a time."""
    k = np.full((len(rows), RISE_KEPT), np.inf)
    edge = np.full((len(rows), RISE_KEPT), np.nan)
    hi = hi.copy()
    h = np.broadcast_to(h, lo.shape)
    width = int(np.max(hi - lo))
    block = max(1, (1 << 14) // (width + 1))      # a block of samples that stays in the cache
    for begin in range(0, len(rows), block):
        part = slice(begin, begin + block)
        step = h[part][:, None]
        index = (lo[part] - 1.0)[:, None] + np.arange(width + 1)
        samples = value(index * step, rows[part])
        before, now, index = samples[:, :-1], samples[:, 1:], index[:, 1:]
        r, c = np.nonzero((before <= 0.0) & (now > 0.0) & (index < hi[part][:, None]))
        _keep_rises(r + begin, index[r, c], before[r, c], now[r, c], h, k, edge, hi)
    return k, edge, hi


def _keep_rises(row: np.ndarray, index: np.ndarray, v0: np.ndarray, v1: np.ndarray, h: np.ndarray,
                k: np.ndarray, edge: np.ndarray, hi: np.ndarray) -> None:
    """Write rising samples (``row`` ascending, each row's ``index`` ascending;
    v0, v1: the samples before and at each) into k, edge and hi as
    :func:`_rises_between` returns them."""
    rank = np.arange(len(row)) - np.searchsorted(row, row)      # each rise's place in its row
    frac = -v0 / np.where(v1 > v0, v1 - v0, 1.0)
    kept = rank < RISE_KEPT
    r, place = row[kept], rank[kept]
    k[r, place] = index[kept]
    edge[r, place] = (index[kept] - 1.0 + frac[kept]) * h[r]
    over = rank == RISE_KEPT                            # the window ends at the first rise not kept
    hi[row[over]] = index[over]


class Constant(Curve):
    names = ("constante", "constant")
    defaults = (1.0,)

    def value(self, t, seed=0):
        return np.full(np.shape(t), self.params[0])

    def scalar(self, seed=0):
        level = self.params[0]
        return lambda t: level


class _Periodic(Curve):
    defaults = (1.0, 1.0, 0.0)   # period, amplitude, x offset
    _fn: ClassVar = staticmethod(np.sin)

    def _check(self):
        if not abs(self.params[0]) >= MIN_CURVE_PERIOD:
            raise ValueError(f"{self.names[0]} period must be at least {MIN_CURVE_PERIOD:g} s "
                             f"(or at most -{MIN_CURVE_PERIOD:g}), got {self.params[0]:g}")

    def value(self, t, seed=0):
        period, amplitude, offset = self.params
        return amplitude * self._fn(2.0 * math.pi * (np.asarray(t, dtype=float) + offset) / period)

    def scalar(self, seed=0):
        period, amplitude, offset = self.params
        fn = self._scalar_fn
        return lambda t: amplitude * fn(2.0 * math.pi * (t + offset) / period)

    def grid_step(self):
        return min(1e-3, abs(self.params[0]) / 256.0)


class Sine(_Periodic):
    names = ("seno", "sin", "sine")
    _fn = staticmethod(np.sin)
    _scalar_fn = staticmethod(math.sin)


class Cosine(_Periodic):
    names = ("coseno", "cosseno", "cos", "cosine")
    _fn = staticmethod(np.cos)
    _scalar_fn = staticmethod(math.cos)


class _Points(Curve):
    """x1 y1 … xn yn, x strictly increasing; held at the end values outside."""

    def __init__(self, *params: float):
        if len(params) < 2 or len(params) % 2:
            raise ValueError(f"{self.names[0]} needs pairs of x y values, got {len(params)} numbers")
        self.params = tuple(float(p) for p in params)
        self.x = np.array(self.params[0::2])
        self.y = np.array(self.params[1::2])
        if np.any(np.diff(self.x) <= 0):
            raise ValueError(f"{self.names[0]} x values must increase")


class Linear(_Points):
    names = ("linear",)

    def value(self, t, seed=0):
        return np.interp(np.asarray(t, dtype=float), self.x, self.y)

    def scalar(self, seed=0):
        xs, ys = self.params[0::2], self.params[1::2]
        last = len(xs) - 1

        def at(t: float) -> float:
            if not t > xs[0]:
                return ys[0]
            if t >= xs[last]:
                return ys[last]
            i = bisect.bisect_right(xs, t) - 1
            slope = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])
            return slope * (t - xs[i]) + ys[i]
        return at


class Spline(_Points):
    """Interpolating cubic Hermite through every point (Perlin's spline passes
    through its keys): inner tangents (y[i+1] − y[i−1]) / (x[i+1] − x[i−1]),
    end tangents the chord to the neighbour."""

    names = ("spline",)

    def __init__(self, *params: float):
        super().__init__(*params)
        x, y = self.x, self.y
        m = np.zeros_like(y)
        if len(x) > 1:
            m[1:-1] = (y[2:] - y[:-2]) / (x[2:] - x[:-2])
            m[0] = (y[1] - y[0]) / (x[1] - x[0])
            m[-1] = (y[-1] - y[-2]) / (x[-1] - x[-2])
        self.m = m

    def value(self, t, seed=0):
        t = np.asarray(t, dtype=float)
        x, y, m = self.x, self.y, self.m
        if len(x) == 1:
            return np.full(t.shape, y[0])
        i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, len(x) - 2)
        h = x[i + 1] - x[i]
        s = np.clip((t - x[i]) / h, 0.0, 1.0)
        s2, s3 = s * s, s * s * s
        return ((2 * s3 - 3 * s2 + 1) * y[i] + (s3 - 2 * s2 + s) * h * m[i]
                + (-2 * s3 + 3 * s2) * y[i + 1] + (s3 - s2) * h * m[i + 1])

    def scalar(self, seed=0):
        x, y, m = self.x.tolist(), self.y.tolist(), self.m.tolist()
        if len(x) == 1:
            return lambda t: y[0]
        top = len(x) - 2

        def at(t: float) -> float:
            i = min(max(bisect.bisect_right(x, t) - 1, 0), top)
            h = x[i + 1] - x[i]
            s = min(max((t - x[i]) / h, 0.0), 1.0)
            s2, s3 = s * s, s * s * s
            return ((2 * s3 - 3 * s2 + 1) * y[i] + (s3 - 2 * s2 + s) * h * m[i]
                    + (-2 * s3 + 3 * s2) * y[i + 1] + (s3 - s2) * h * m[i + 1])
        return at


class Noise(Curve):
    """O + A·n(t/P) with n seeded 1-D Perlin noise in [−1, 1]."""

    names = ("ruido", "noise")
    defaults = (1.0, 1.0, 0.0)   # period, amplitude, offset
    random = True

    def _check(self):
        if not self.params[0] >= MIN_CURVE_PERIOD:
            raise ValueError(f"noise period must be at least {MIN_CURVE_PERIOD:g} s, got {self.params[0]:g}")

    def value(self, t, seed=0):
        period, amplitude, offset = self.params
        return offset + amplitude * perlin(np.asarray(t, dtype=float) / period, seed)

    def scalar(self, seed=0):
        period, amplitude, offset = self.params
        noise = perlin_at(int(seed))
        return lambda t: offset + amplitude * noise(t / period)

    def grid_step(self):
        return min(1e-3, self.params[0] / 256.0)


class Impulse(Curve):
    """1 for d seconds each time noise(P, A) rises above the reference r, else 0."""

    names = ("impulso", "impulse")
    defaults = (1.0, 1.0, 0.0, 0.0)   # period, amplitude, reference, duration
    random = True

    def _check(self):
        if not self.params[0] >= MIN_CURVE_PERIOD:
            raise ValueError(f"impulse period must be at least {MIN_CURVE_PERIOD:g} s, got {self.params[0]:g}")
        if self.params[3] < 0:
            raise ValueError("impulse duration must not be negative")
        self._above = Noise(self.params[0], self.params[1], -self.params[2])

    def grid_step(self):
        return self._above.grid_step()

    def edge_curve(self):
        # The impulse rises exactly where the noise crosses the reference upwards.
        return self._above

    def value(self, t, seed=0):
        duration = self.params[3]
        t = np.asarray(t, dtype=float)
        if duration <= 0:
            return np.zeros(t.shape)
        edge = self.latest_rise(t - duration, t, seed)
        return np.where(np.isnan(edge), 0.0, 1.0)

    def scalar(self, seed=0):
        duration = self.params[3]
        if duration <= 0:
            return lambda t: 0.0
        rises = RiseTable(self, int(seed))
        return lambda t: 0.0 if math.isnan(rises.latest(t - duration, t)) else 1.0


class NoiseEdges:
    """Many rows' noise curves as one (each row its own period, amplitude,
    offset and grid step): their values, and their rising edges in one
    vectorised scan — what each row's curve's :meth:`Noise.value` and
    :meth:`Curve.latest_rise_sample` give, with the same samples, in one call
    for all the noises, triggers and impulses built on noise."""

    def __init__(self, curves: Sequence[Noise], counts: Sequence[int]):
        """``counts[i]`` rows in a row have ``curves[i]``."""
        params = np.repeat(np.array([c.params for c in curves], dtype=float).reshape(-1, 3), counts, axis=0)
        self.period, self.amplitude, self.offset = (params[:, i].copy() for i in range(3))
        self.h = np.repeat(np.array([c.grid_step() for c in curves], dtype=float), counts)

    def grid_step(self) -> np.ndarray:
        return self.h

    def value(self, t: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """Each row's noise at its time: :meth:`Noise.value`, row by row."""
        return self.offset + self.amplitude * perlin(np.asarray(t, dtype=float) / self.period, seed)

    def latest_rise_sample(self, t0: np.ndarray, t1: np.ndarray,
                           seed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return scan_latest_rise(self._sampler(np.asarray(seed, dtype=np.uint64)), t0, t1, self.h)

    def latest_rise(self, t0: np.ndarray, t1: np.ndarray, seed: np.ndarray) -> np.ndarray:
        return self.latest_rise_sample(t0, t1, seed)[1]

    def latest_rise_windowed(self, t0: np.ndarray, t1: np.ndarray, seed: np.ndarray,
                             windows: RiseWindows) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`latest_rise_sample`, looked up in ``windows`` (see :func:`latest_rise_windowed`)."""
        seed = np.asarray(seed, dtype=np.uint64)
        return latest_rise_windowed(self._sampler(seed), t0, t1, self.h, windows,
                                    lambda rows, lo, hi: self._rises_by_kind(seed, rows, lo, hi))

    def _rises_by_kind(self, seed: np.ndarray, rows: np.ndarray, lo: np.ndarray,
                       hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`_rises_between`: rows with many samples a cell by pieces, the others sampled whole."""
        pieced = self.period[rows] / self.h[rows] >= self.SAMPLED_CELL
        if pieced.all():
            return self._rises_between(seed, rows, lo, hi)
        k = np.full((len(rows), RISE_KEPT), np.inf)
        edge = np.full((len(rows), RISE_KEPT), np.nan)
        hi = hi.copy()
        for part, rises in ((pieced, lambda *a: self._rises_between(seed, *a)),
                            (~pieced, lambda *a: _rises_between(self._sampler(seed), *a, self.h[rows[~pieced]]))):
            if part.any():
                k[part], edge[part], hi[part] = rises(rows[part], lo[part], hi[part])
        return k, edge, hi

    # Pieces of a lattice cell whose ends bound the noise between them, and their curvature bounds.
    PIECES = 64
    CURVATURES = curvature_bounds(PIECES)
    # perlin at a piece's end f is 2·(g0·F + g1·G): F = f·(1 − fade), G = (f − 1)·fade
    _FADES = (lambda f: f * f * f * (f * (f * 6.0 - 15.0) + 10.0))(np.arange(PIECES + 1) / PIECES)
    _ENDS = (2.0 * np.arange(PIECES + 1) / PIECES * (1.0 - _FADES), 2.0 * (np.arange(PIECES + 1) / PIECES - 1.0) * _FADES)
    # Rows with fewer grid samples a cell than this are sampled whole (the pieces would save little).
    SAMPLED_CELL = 512

    def _doubtful_pieces(self, grads: np.ndarray, offset: np.ndarray,
                         amplitude: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, piece) of the pieces (numbered across the cells of ``grads``,
        each row's gradients at its cells' lattice points) where the noise may
        change sign, rows ascending, pieces ascending in each row; a block of
        rows at a time so that the arrays stay in the cache."""
        cells = grads.shape[1] - 1
        ends_g0, ends_g1 = self._ENDS
        bend_a, bend_b = (bound / (8.0 * self.PIECES ** 2) for bound in self.CURVATURES)
        block = max(1, 4096 // (cells * self.PIECES))
        found = []
        for begin in range(0, len(grads), block):
            part = slice(begin, begin + block)
            g0, g1 = grads[part, :-1, None], grads[part, 1:, None]
            size = np.abs(amplitude[part])[:, None, None]
            # the noise at the pieces' ends, (rows, cells, pieces + 1), near enough (the margin covers rounding)
            at_ends = offset[part, None, None] + amplitude[part, None, None] * (g0 * ends_g0 + g1 * ends_g1)
            # between its ends the noise strays from their chord by at most curvature · width² / 8
            reach = size * (np.abs(g0) * bend_a + np.abs(g1) * bend_b) + 1e-9 * (size + np.abs(offset[part, None, None]) + 1.0)
            left, right = at_ends[:, :, :-1], at_ends[:, :, 1:]
            doubt = (np.minimum(left, right) <= reach) & (np.maximum(left, right) >= -reach)
            r, piece = np.nonzero(doubt.reshape(len(g0), -1))
            found.append((r + begin, piece))
        return np.concatenate([r for r, _ in found]), np.concatenate([p for _, p in found])

    def _rises_between(self, seed: np.ndarray, rows: np.ndarray, lo: np.ndarray,
                       hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`_rises_between` for these rows, sampling only where a rise can
        be: each lattice cell is cut into PIECES pieces, the noise at their ends
        and its curvature bound (noise.curvature_bounds) show the pieces where it keeps
        one sign, and the grid samples of the others (and one either side) are
        the only ones taken, with the same formula, so the same samples."""
        # (The rise needs a sample ≤ 0 then one > 0; on a piece whose ends are both further from 0,
        # on one side, than the noise can bend away from their chord, every point keeps that sign.)
        h, period = self.h[rows], self.period[rows]
        offset, amplitude, seeds = self.offset[rows], self.amplitude[rows], seed[rows]
        k = np.full((len(rows), RISE_KEPT), np.inf)
        edge = np.full((len(rows), RISE_KEPT), np.nan)
        hi = hi.copy()
        first = np.floor((lo - 1.0) * h / period)
        cells = int(np.max(np.floor((hi - 1.0) * h / period) - first)) + 1
        grads = gradients(seeds[:, None], first[:, None] + np.arange(cells + 1))
        r, piece = self._doubtful_pieces(grads, offset, amplitude)
        if not len(r):
            return k, edge, hi
        # each doubtful piece's samples (x = k·h / period), two either side, within [lo, hi)
        scale = period[r] / h[r]
        start = np.maximum(np.floor((first[r] + piece / self.PIECES) * scale) - 2.0, lo[r])
        stop = np.minimum(np.ceil((first[r] + (piece + 1) / self.PIECES) * scale) + 2.0, hi[r] - 1.0)
        keep = stop >= start
        r, start, stop = r[keep], start[keep], stop[keep]
        if not len(r):
            return k, edge, hi
        # merged into runs (pieces come in order, so do their stops), each from the sample before
        new = np.ones(len(r), dtype=bool)
        new[1:] = (r[1:] != r[:-1]) | (start[1:] > stop[:-1] + 1.0)
        last = np.append(np.flatnonzero(new)[1:] - 1, len(r) - 1)
        r, start, stop = r[new], start[new] - 1.0, stop[last]
        lengths = (stop - start + 1.0).astype(np.intp)
        run_start = np.cumsum(lengths) - lengths
        offsets = np.arange(int(lengths.sum())) - np.repeat(run_start, lengths)
        r = np.repeat(r, lengths)
        index = np.repeat(start, lengths) + offsets
        # Noise.value's formula, with the gradients looked up in the cells' table
        x = index * h[r] / period[r]
        cell = np.floor(x)
        column = (cell - first[r]).astype(np.intp)
        values = offset[r] + amplitude[r] * perlin_from(x, cell, grads[r, column], grads[r, column + 1])
        after = np.flatnonzero(offsets[1:] > 0) + 1       # each sample but a run's first, after its neighbour
        v0, v1 = values[after - 1], values[after]
        r, index = r[after], index[after]
        rising = (v0 <= 0.0) & (v1 > 0.0)
        _keep_rises(r[rising], index[rising], v0[rising], v1[rising], h, k, edge, hi)
        return k, edge, hi

    def _sampler(self, seed: np.ndarray) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        def value(times: np.ndarray, rows: np.ndarray) -> np.ndarray:
            # Noise.value's formula, row by row with each row's parameters
            return (self.offset[rows][:, None] + self.amplitude[rows][:, None]
                    * perlin(times / self.period[rows][:, None], seed[rows][:, None]))
        return value


class RiseTable:
    """:meth:`Curve.latest_rise` for one seed, answered from the curve's grid
    sampled a block at a time (one numpy call per block of samples, kept while
    it is recent), so an answer costs a look-up: the same samples, the same
    edges. Runtime state of one running micro-action, never shared.

    Scanned frame after frame (each ``latest(t0, t1)`` from the last one's
    ``t1``), the answer is NaN while ``t1 / grid_step < clear_to``: callers
    may skip the call then."""

    BLOCK = 4096             # samples a numpy call: its set-up shared by more of them
    KEPT = 4

    def __init__(self, curve: Curve, seed: int):
        self._curve = curve.edge_curve()
        self._h = self._curve.grid_step()
        self._seed = np.uint64(seed)
        self._blocks: dict[int, tuple[list[float], list[float]]] = {}
        # What the last look-up learnt: no sample in [clear_from, clear_to) rises,
        # and the one just before (hit, its edge) does, when there is one.
        self._clear_from = self.clear_to = 0.0
        self._hit: tuple[float, float] | None = None

    def _block(self, b: int) -> tuple[list[float], list[float]]:
        """Rising sample indices (as floats) and their edges in block ``b``."""
        found = self._blocks.get(b)
        if found is None:
            h = self._h
            index = np.arange(b * self.BLOCK - 1, (b + 1) * self.BLOCK, dtype=float)
            # as one row of a 2-D array: noise then hashes only the few lattice points it spans
            samples = self._curve.value((index * h)[None, :], self._seed)[0]
            before, now, index = samples[:-1], samples[1:], index[1:]
            rising = np.nonzero((before <= 0.0) & (now > 0.0))[0]
            v0, v1 = before[rising], now[rising]
            frac = -v0 / np.where(v1 > v0, v1 - v0, 1.0)
            found = (index[rising].tolist(), ((index[rising] - 1.0 + frac) * h).tolist())
            if len(self._blocks) >= self.KEPT:
                del self._blocks[min(self._blocks)]
            self._blocks[b] = found
        return found

    def latest(self, t0: float, t1: float) -> float:
        """The latest edge in (t0, t1], NaN where there is none (see :meth:`Curve.latest_rise`)."""
        h = self._h
        k_first = math.floor(t0 / h) + 1.0
        k_last = float(math.floor(t1 / h))
        if k_last < k_first:
            return math.nan
        if k_last < self.clear_to:             # most frames: nothing new since the last look
            if k_first >= self._clear_from:
                return math.nan
            hit = self._hit
            if hit is not None and k_first <= hit[0] and k_last >= hit[0]:
                return hit[1]
        b = int(k_last) // self.BLOCK
        ks, edges = self._block(b)
        i = bisect.bisect_right(ks, k_last) - 1
        self._hit = (ks[i], edges[i]) if i >= 0 else None
        self._clear_from = ks[i] + 1.0 if i >= 0 else float(b * self.BLOCK)
        self.clear_to = ks[i + 1] if i + 1 < len(ks) else float((b + 1) * self.BLOCK)
        lowest = int(k_first) // self.BLOCK
        while b >= lowest:
            ks, edges = self._block(b)
            i = bisect.bisect_right(ks, k_last) - 1
            if i >= 0:
                return edges[i] if ks[i] >= k_first else math.nan
            b -= 1
        return math.nan


CURVE_CLASSES: tuple[type[Curve], ...] = (Constant, Sine, Cosine, Linear, Spline, Noise, Impulse)


def normalise_name(name: str) -> str:
    """Case- and accent-insensitive key: 'Ruído' → 'ruido'."""
    decomposed = unicodedata.normalize("NFKD", name.casefold())
    return "".join(ch for ch in decomposed if not unicodedata.combining(ch))


CURVES: dict[str, type[Curve]] = {normalise_name(n): cls for cls in CURVE_CLASSES for n in cls.names}


def make_curve(name: str, params: Sequence[float]) -> Curve:
    """Build a curve by any of its names; ValueError names what is wrong."""
    cls = CURVES.get(normalise_name(name))
    if cls is None:
        raise ValueError(f"unknown curve {name!r} (known: {', '.join(sorted({c.names[-1] for c in CURVE_CLASSES}))})")
    return cls(*params)
