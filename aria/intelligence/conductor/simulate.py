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

from aria.intelligence.conductor.pattern import meter_beats, stroke_shape

# Horizontal position (fraction of the width) of each beat's ictus in a bar.
PATTERNS: dict[str, tuple[float, ...]] = {
    "2/4": (0.0, 0.35),
    "3/4": (0.0, 0.45, 0.2),
    "4/4": (0.0, -0.4, 0.45, 0.1),
    "6/8": (0.0, -0.15, -0.3, 0.35, 0.25, 0.1),
}
# … by beats a bar, for a meter beaten in fewer beats than it counts (6/8 in 2)
IN_BEATS: dict[int, tuple[float, ...]] = {1: (0.0,), 2: PATTERNS["2/4"], 3: PATTERNS["3/4"], 4: PATTERNS["4/4"],
                                          6: PATTERNS["6/8"]}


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
    beats: int | None = None       # beats a bar (6/8 in 2: 2, each ``bpm`` a dotted quarter); None: the meter's

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["stroke"] = list(self.stroke)
        d["steps"] = [list(s) for s in self.steps]
        if self.beats is None:
            del d["beats"]
        return d

    @property
    def pattern(self) -> tuple[float, ...]:
        return PATTERNS[self.meter] if self.beats is None else IN_BEATS[self.beats]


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
    pattern = c.pattern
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


# -- camera-like human conducting ---------------------------------------------


@dataclass
class HumanConducting:
    """A person conducting in front of a webcam (see :func:`camera_take`)."""

    bpm: float = 100.0
    meter: str = "4/4"
    bars: int = 12
    fps: float = 30.0
    stroke: float = 0.3            # metres: the bar's largest stroke, on average
    amplitude: float = 2.5         # the stroke size wanders over this factor in a take
    rebound: float = 0.25          # a secondary dip after the rebound, up to this fraction of the stroke
    jitter: float = 0.02           # ictus timing spread, seconds
    rubato: float = 0.06
    drift: float = 0.12            # slow wander of the hand across the frame, frame fractions
    noise: float = 0.003           # tracker jitter, frame fractions
    dropout: float = 0.03          # frames lost one by one
    burst: float = 0.4             # longest run of lost frames (the tracker lost the hand), seconds
    shape: tuple[float, ...] | None = None   # the falls of a bar's beats (None: STROKE_SHAPES)
    normalise: str = "frame"       # frame (0..1, y down) | bbox (a box that grows, as a recorder does) | pixels
    seed: int = 0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _smooth_walk(rng: np.random.Generator, n: int, span: float) -> np.ndarray:
    """A slow random curve over ``n`` beats in [-1, 1] (two sinusoids, random phases)."""
    k = np.arange(n, dtype=float)
    p1, p2 = rng.uniform(0, 2 * math.pi, 2)
    periods = rng.uniform(0.7, 1.3, 2) * np.array([span, span / 2.3])
    return 0.65 * np.sin(2 * math.pi * k / periods[0] + p1) + 0.35 * np.sin(2 * math.pi * k / periods[1] + p2)


def camera_take(h: HumanConducting):
    """A simulated webcam take (:class:`~aria.intelligence.conductor.takes.Take`):
    the hand moves in metres in front of a pinhole camera 2.5 m away
    (perspective: it looks smaller when it leans back), the tracker reports
    the image position of the wrist at ``fps`` with jitter and lost frames,
    in frame fractions, pixels or a growing bounding box.

    What makes it human: stroke sizes that wander over ``amplitude`` (2–3×
    within a take) and follow the bar's shape (:data:`~aria.intelligence.conductor.pattern.STROKE_SHAPES`), a
    sharp rebound off each ictus that sometimes dips again before the next
    stroke (``rebound``), ictus timing jitter and rubato, a hand that drifts
    across the frame, and frames lost singly or in bursts. SIMULATED: never
    a substitute for the real takes."""
    from aria.intelligence.conductor.takes import Take
    rng = np.random.default_rng(h.seed)
    per_bar = meter_beats(h.meter)
    n = h.bars * per_bar
    periods = 60.0 / h.bpm * (1.0 + h.rubato * _smooth_walk(rng, n, 16.0))
    ictus = 1.2 + np.concatenate(([0.0], np.cumsum(periods[:-1]))) + rng.normal(0.0, h.jitter, n)
    ictus = np.maximum.accumulate(ictus + np.arange(n) * 1e-6)
    strokes = _strokes(h, rng, n)
    end = ictus[-1] + 0.6
    count = int(math.ceil(end * h.fps))
    t = np.arange(0.0, end, 1.0 / h.fps) + rng.normal(0.0, 0.002, count)[:count]
    t = np.sort(t[t >= 0.0])
    x, y = _hand_path(h, t, ictus, periods, strokes)
    t, xy = _camera_view(h, rng, t, x, y, ictus[0], end)
    return Take(name=f"sim {h.meter} {h.bpm:g} BPM {h.normalise}", t=t, xy=xy, beats=tuple(float(b) for b in ictus),
                meter=h.meter, source="SIMULATED by aria.intelligence.conductor.simulate.camera_take",
                notes=h.as_dict())


def _strokes(h: HumanConducting, rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    """Each beat's stroke: how far it falls (the take's wandering size
    times the bar's shape, :data:`~aria.intelligence.conductor.pattern.STROKE_SHAPES`), where its bottom is,
    where in the beat the rebound turns into the fall, how deep the rebound
    dips again."""
    per_bar = meter_beats(h.meter)
    shape = h.shape or stroke_shape(per_bar)
    size = h.stroke * np.exp(0.5 * math.log(max(h.amplitude, 1.0)) * _smooth_walk(rng, n, 12.0))
    fall = np.array([size[k] * shape[k % per_bar] * rng.uniform(0.85, 1.15) for k in range(n)])
    bottom = rng.normal(0.0, 0.02, n) * size      # the bottoms wander a little too
    apex_at = rng.uniform(0.35, 0.5, n)
    dips = rng.uniform(0.0, h.rebound, n) * (rng.uniform(0, 1, n) < 0.5)
    return {"fall": fall, "bottom": bottom, "apex": bottom + fall, "apex_at": apex_at, "dips": dips}


def _hand_path(h: HumanConducting, t: np.ndarray, ictus: np.ndarray, periods: np.ndarray,
               strokes: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The hand in metres (x right, y up) at the times ``t``: at rest, a
    preparation falling into the first ictus, then one stroke per beat, a
    quick rebound (sometimes dipping again) and a fall into the next ictus
    (the stroke into beat k starts at ``apex[k]``)."""
    fall, bottom, apex, apex_at, dips = (strokes[k] for k in ("fall", "bottom", "apex", "apex_at", "dips"))
    n = ictus.size
    pattern = PATTERNS.get(h.meter, PATTERNS["4/4"])
    xs = np.array([pattern[k % len(pattern)] for k in range(n)]) * 0.35
    y = np.full_like(t, float(apex[0]))
    x = np.zeros_like(t)
    # before the first ictus: at rest at the top, then the preparation falls into it
    start = ictus[0] - periods[0]
    prep = (t >= start) & (t < ictus[0])
    y[prep] = apex[0] - (apex[0] - bottom[0]) * ((t[prep] - start) / periods[0]) ** 1.6
    for k in range(1, n):
        sel = (t >= ictus[k - 1]) & (t < ictus[k])
        phase = (t[sel] - ictus[k - 1]) / (ictus[k] - ictus[k - 1])
        up = phase < apex_at[k]
        ru = phase[up] / apex_at[k]
        rise = bottom[k - 1] + (apex[k] - bottom[k - 1]) * np.sin(0.5 * math.pi * ru) ** 0.8
        rise -= dips[k] * fall[k] * np.sin(math.pi * ru) ** 2 * (ru > 0.3)   # the dip after the rebound
        descent = apex[k] - (apex[k] - bottom[k]) * ((phase[~up] - apex_at[k]) / (1.0 - apex_at[k])) ** 1.6
        y[sel] = np.concatenate((rise, descent))
        x[sel] = xs[k - 1] + (xs[k] - xs[k - 1]) * 0.5 * (1 - np.cos(math.pi * phase))
    last = t >= ictus[-1]
    y[last] = bottom[-1] + 0.3 * fall[-1] * np.minimum(1.0, (t[last] - ictus[-1]) / 0.3)
    x[last] = xs[-1]
    return x, y


def _camera_view(h: HumanConducting, rng: np.random.Generator, t: np.ndarray, x: np.ndarray, y: np.ndarray,
                 first: float, end: float) -> tuple[np.ndarray, np.ndarray]:
    """What the tracker reports of the hand (x, y in metres): the body
    drifting and leaning, a pinhole camera, jitter, frames lost singly and
    in bursts (from the ``first`` ictus to the ``end``), in the take's
    units. Returns the times kept and (n, 2) image positions, y down."""
    seconds = t / 8.0
    p = rng.uniform(0, 2 * math.pi, 3)
    cx = h.drift * np.sin(2 * math.pi * seconds / 1.7 + p[0])
    cy = 0.5 * h.drift * np.sin(2 * math.pi * seconds / 2.3 + p[1])
    depth = 2.5 + 0.15 * np.sin(2 * math.pi * seconds / 1.3 + p[2])
    focal = 1.2                                # frame widths per metre at 1 m (a 45° webcam)
    u_img = 0.5 + cx + focal * x / depth + rng.normal(0.0, h.noise, t.size)
    v_img = (0.45 + cy - focal * (y - 0.5 * h.stroke) / depth * (4.0 / 3.0)   # 4:3 frame, y down
             + rng.normal(0.0, h.noise, t.size))
    keep = rng.uniform(0, 1, t.size) >= h.dropout
    if h.burst > 0:
        for s in rng.uniform(first, end, max(1, int(end // 10))):
            keep &= ~((t >= s) & (t < s + rng.uniform(0.3, 1.0) * h.burst))
    xy = np.stack([u_img[keep], v_img[keep]], axis=1)
    if h.normalise == "pixels":
        xy = xy * np.array([640.0, 640.0 * 3.0 / 4.0])
    elif h.normalise == "bbox":
        xy = growing_box(xy)
    elif h.normalise != "frame":
        raise ValueError(f"normalise must be frame, bbox or pixels, got {h.normalise!r}")
    return t[keep], xy


def growing_box(xy: np.ndarray) -> np.ndarray:
    """Positions normalised to the bounding box of everything seen so far
    (0.5 while the box is empty), as the Conducting Tutor recorder does: the
    scale changes under the follower's feet early in a take."""
    lo = np.minimum.accumulate(xy, axis=0)
    hi = np.maximum.accumulate(xy, axis=0)
    span = hi - lo
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(span > 0, (xy - lo) / np.where(span > 0, span, 1.0), 0.5)
    return out


def render_dot_video(path: str, perf: Performance, fps: float = 30.0, size: tuple[int, int] = (320, 240),
                     pixels_per_metre: float | None = None, seed: int = 0) -> int:
    """Write a SIMULATED camera recording of ``perf``: a bright anti-aliased
    dot (a baton's LED tip) moving over a dark, noisy background, frame
    ``k`` showing the baton at ``k / fps`` (MJPG in AVI, which OpenCV reads
    everywhere); half a metre is the frame's height unless
    ``pixels_per_metre`` says otherwise. Returns the number of frames. For
    testing camera batons against known ictus times."""
    import cv2
    rng = np.random.default_rng(seed)
    w, h = size
    pixels_per_metre = pixels_per_metre or h / 0.5
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h))
    if not writer.isOpened():
        raise OSError(f"{path}: OpenCV cannot write MJPG video here")
    times = np.arange(0.0, float(perf.t[-1]), 1.0 / fps)
    x = np.interp(times, perf.t, perf.pos[:, 0])
    y = np.interp(times, perf.t, perf.pos[:, 1])
    shift = 4                                     # sub-pixel centres: 1/16 pixel
    noise = rng.integers(0, 40, (7, h, w, 3), dtype=np.uint8)   # sensor noise, a few frames of it in turn
    for k in range(times.size):
        frame = noise[k % len(noise)].copy()
        cx = w / 2 + x[k] * pixels_per_metre
        cy = h * 0.85 - y[k] * pixels_per_metre
        cv2.circle(frame, (int(round(cx * 16)), int(round(cy * 16))), 4 * 16, (255, 255, 255), -1,
                   lineType=cv2.LINE_AA, shift=shift)
        writer.write(frame)
    writer.release()
    return int(times.size)
