"""A gesture simulator that models real conductors, for tests, benchmarks and
the bundled logs (which say in their header that they are simulated).

A performance is a list of *sound* beats (where the music is) with tempo
from a base BPM, optional rubato (a smooth random tempo curve) and tempo
steps. The conductor's ictus leads each sound beat by ``lead`` seconds with
Gaussian ``jitter``. Between two ictuses the baton rebounds quickly and
falls into the next one (the vertical profile is a warped half-sine, apex at
40 % of the beat); stroke height varies per beat (downbeats larger, a random
variation, a slow dynamics curve), the horizontal motion follows the meter's
pattern (down, left, right, up for 4/4 …). Before the first beat the baton
rests, then makes a preparatory gesture one beat long. The tracker samples
at ``rate_hz`` with Gaussian position noise, drops single samples with
probability ``dropout`` and loses bursts of up to ``burst`` seconds now and
then. Everything random comes from one seeded generator."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# Horizontal position (fraction of the width) of each beat's ictus in a bar.
PATTERNS: dict[str, tuple[float, ...]] = {
    "2/4": (0.0, 0.35),
    "3/4": (0.0, 0.45, 0.2),
    "4/4": (0.0, -0.4, 0.45, 0.1),
    "6/8": (0.0, -0.15, -0.3, 0.35, 0.25, 0.1),
}


@dataclass
class Conducting:
    """What the simulator was asked to do (kept in log headers)."""

    bpm: float = 100.0
    meter: str = "4/4"
    bars: int = 16
    rate_hz: float = 100.0
    lead: float = 0.1
    jitter: float = 0.012
    rubato: float = 0.0            # relative tempo swing, e.g. 0.1 for ±10 %
    noise: float = 0.0015          # metres, per axis
    dropout: float = 0.0           # probability of losing one sample
    burst: float = 0.0             # longest burst of lost samples, seconds (one per ~8 s)
    stroke: tuple[float, float] = (0.10, 0.30)   # stroke height range, metres
    steps: tuple[tuple[int, float], ...] = ()   # (beat index, tempo factor from then on)
    rest: float = 1.0              # still before the preparation, seconds
    seed: int = 0

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["stroke"] = list(self.stroke)
        d["steps"] = [list(s) for s in self.steps]
        return d


@dataclass
class Performance:
    t: np.ndarray               # sample times (seconds)
    pos: np.ndarray             # (n, 3) x, y (up), z in metres
    sound_beats: np.ndarray     # reference: where the music is
    ictus: np.ndarray           # where the baton bottoms out
    sizes: np.ndarray           # stroke height into each ictus
    downbeats: np.ndarray       # indices of the beats that start bars
    settings: Conducting = field(default_factory=Conducting)


def beat_periods(c: Conducting, n: int, rng: np.random.Generator) -> np.ndarray:
    base = 60.0 / c.bpm
    k = np.arange(n, dtype=float)
    factor = np.ones(n)
    if c.rubato > 0:
        # two slow sinusoids with random phases: phrases breathe, never a cliff
        p1, p2 = rng.uniform(0, 2 * math.pi, 2)
        swing = 0.7 * np.sin(2 * math.pi * k / 16.0 + p1) + 0.3 * np.sin(2 * math.pi * k / 7.0 + p2)
        factor = 1.0 + c.rubato * swing
    for at, f in c.steps:
        factor[int(at):] /= f   # a tempo factor f > 1 is faster, so shorter periods
    return base * factor


def simulate(c: Conducting) -> Performance:
    rng = np.random.default_rng(c.seed)
    pattern = PATTERNS[c.meter]
    per_bar = len(pattern)
    n = c.bars * per_bar
    periods = beat_periods(c, n, rng)
    first_period = periods[0]
    first = c.rest + first_period + c.lead      # first sound beat
    sound = first + np.concatenate(([0.0], np.cumsum(periods[:-1])))
    ictus = sound - c.lead + rng.normal(0.0, c.jitter, n)
    ictus = np.maximum.accumulate(ictus + np.arange(n) * 1e-6)   # keep them in order
    lo, hi = c.stroke
    dyn = 0.5 + 0.5 * np.sin(2 * math.pi * np.arange(n) / (8.0 * per_bar) + rng.uniform(0, 6.28))
    sizes = lo + (hi - lo) * (0.6 * dyn + 0.4 * rng.uniform(0, 1, n))
    sizes[::per_bar] = np.minimum(hi, sizes[::per_bar] * 1.25)   # downbeats are bigger
    # the stroke into ictus k has sizes[k]; the prep stroke is 0.25 m
    prep_size = max(0.25, hi)
    end = ictus[-1] + periods[-1] + 0.8
    t = np.arange(0.0, end, 1.0 / c.rate_hz)
    y = np.zeros_like(t)
    x = np.zeros_like(t)
    prep_bottom = ictus[0] - first_period
    warp = math.log(0.5) / math.log(0.4)     # apex at 40 % of the beat
    # strokes: between ictus k-1 and k the baton rises and falls with height sizes[k]
    starts = np.concatenate(([prep_bottom], ictus))
    heights = np.concatenate(([prep_size], sizes[1:], [0.06]))
    xs = np.array([pattern[k % per_bar] for k in range(n)]) * 0.3
    for k in range(len(starts)):
        a = starts[k]
        b = starts[k + 1] if k + 1 < len(starts) else a + periods[-1]
        sel = (t >= a) & (t < b)
        phase = (t[sel] - a) / (b - a)
        if k == 0:
            y[sel] = heights[0] * np.sin(math.pi * phase)   # the prep is a plain arc
        elif k + 1 < len(starts):
            y[sel] = heights[k] * np.sin(math.pi * phase ** warp)
        else:
            # release: rise and stay
            y[sel] = heights[-1] * np.sin(0.5 * math.pi * np.minimum(1.0, 2 * phase))
        x0 = xs[k - 1] if k >= 1 else 0.0
        x1 = xs[k] if k < n else 0.0
        x[sel] = x0 + (x1 - x0) * 0.5 * (1 - np.cos(math.pi * phase))
    after = t >= starts[-1] + periods[-1]
    y[after] = heights[-1]
    pos = np.stack([x, y, np.full_like(t, 0.4)], axis=1)
    pos += rng.normal(0.0, c.noise, pos.shape)
    keep = rng.uniform(0, 1, t.size) >= c.dropout
    if c.burst > 0:
        for start in np.arange(c.rest, end, 8.0) + rng.uniform(0, 8.0, int(end // 8.0) + 1)[: len(np.arange(c.rest, end, 8.0))]:
            keep &= ~((t >= start) & (t < start + rng.uniform(0.3, 1.0) * c.burst))
    return Performance(t=t[keep], pos=pos[keep], sound_beats=sound, ictus=ictus, sizes=sizes,
                       downbeats=np.arange(0, n, per_bar), settings=c)
