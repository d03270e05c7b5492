"""Conducting *takes*: tracked hand positions with the beats a person marked,
and how a beat follower is scored on them.

A :class:`Take` is what a camera tracker gives: sample times, 2D positions in
image units (x to the right, y *down*, any scale: pixels, frame fractions,
a growing bounding box), and the reference beats. Real takes come from CSV
files in the format of the Conducting Tutor recorder (``frame, time_sig,
x_norm, y_norm, …, beat``: one row per frame in which the pose tracker saw
the wrist, ``beat`` = 1 where the conductor pressed the space bar; see
``devices/logs/real/SOURCE.md``); simulated ones from
:func:`aria.intelligence.conductor.simulate.camera_take`.

Scoring follows the beat-tracking custom for human references: a key press
lags or leads the ictus by a constant reaction time, so each take's constant
offset (the median of the estimate-to-reference differences) is removed
before the F-measure at ±70 ms (:func:`offset_free_f`). The baseline is
:func:`naive_lowest_points`: every lowest point of the hand."""

from __future__ import annotations

import csv
import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aria.errors import FileError
from aria.intelligence.conductor.fmeasure import match_beats
from aria.intelligence.conductor.pattern import meter_beats


@dataclass(frozen=True)
class Take:
    """One take: ``xy`` is (n, 2) in image units with y pointing down."""

    name: str
    t: np.ndarray
    xy: np.ndarray
    beats: tuple[float, ...]
    meter: str = "4/4"
    source: str = ""
    notes: dict = field(default_factory=dict)

    @property
    def height(self) -> np.ndarray:
        """Up is positive: the image's y flipped."""
        return -self.xy[:, 1]

    @property
    def beats_per_bar(self) -> int:
        return meter_beats(self.meter)


def read_tutor_csv(path: str | Path, fps: float = 30.0) -> Take:
    """A Conducting Tutor take: frames at ``fps`` (the recorder keeps no
    times; its webcam ran at 30 frames per second), only the frames in which
    the wrist was found, so gaps in ``frame`` are dropouts."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FileError.single(path, 0, f"cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    rows = csv.DictReader(text.splitlines())
    missing = {"frame", "x_norm", "y_norm", "beat"} - set(rows.fieldnames or ())
    if missing:
        raise FileError.single(path, 1, f"a conducting take needs the columns {', '.join(sorted(missing))}")
    t, xy, beats, meter = [], [], [], None
    last = -math.inf
    for line, row in enumerate(rows, start=2):
        try:
            frame = int(row["frame"])
            x, y = float(row["x_norm"]), float(row["y_norm"])
            beat = int(row["beat"])
        except (TypeError, ValueError):
            raise FileError.single(path, line, "frame, x_norm, y_norm and beat must be numbers") from None
        if frame <= last or not (math.isfinite(x) and math.isfinite(y)):
            raise FileError.single(path, line, "frames must increase and positions be finite")
        last = frame
        meter = meter or row.get("time_sig") or "4/4"
        t.append(frame / fps)
        xy.append((x, y))
        if beat:
            beats.append(frame / fps)
    if len(t) < 2:
        raise FileError.single(path, 1, "a conducting take needs at least two frames")
    return Take(name=path.stem, t=np.array(t), xy=np.array(xy), beats=tuple(beats), meter=meter,
                source=str(path), notes={"fps": fps})


def naive_lowest_points(t: Sequence[float], height: Sequence[float], half_window: float = 0.15) -> list[float]:
    """The baseline detector: every sample that is the lowest within
    ``half_window`` seconds on either side (a plateau counts once, at its
    start). No thresholds, no tempo: what "the ictus is the lowest point"
    gives on its own."""
    t = np.asarray(t, dtype=float)
    h = np.asarray(height, dtype=float)
    out: list[float] = []
    lo = hi = 0
    for i in range(t.size):
        while t[lo] < t[i] - half_window:
            lo += 1
        while hi + 1 < t.size and t[hi + 1] <= t[i] + half_window:
            hi += 1
        window = h[lo:hi + 1]
        if h[i] <= window.min() and (i == 0 or h[i - 1] > h[i] or t[i] - t[i - 1] > half_window):
            out.append(float(t[i]))
    return out


def constant_offset(reference: Sequence[float], estimated: Sequence[float], reach: float = 0.25) -> float:
    """The take's constant offset: the median, over the estimates that have a
    reference beat within ``reach`` seconds, of (nearest reference − estimate)."""
    ref = np.sort(np.asarray(reference, dtype=float))
    if ref.size == 0 or len(estimated) == 0:
        return 0.0
    diffs = []
    for e in estimated:
        i = int(np.searchsorted(ref, e))
        near = min((ref[j] for j in (i - 1, i) if 0 <= j < ref.size), key=lambda r: abs(r - e))
        if abs(near - e) <= reach:
            diffs.append(near - e)
    return statistics.median(diffs) if diffs else 0.0


def offset_free_f(reference: Sequence[float], estimated: Sequence[float], window: float = 0.07) -> tuple[float, float, tuple[int, int, int]]:
    """F-measure after removing the constant offset: ``(F, offset, (matched,
    reference, estimated))``."""
    shift = constant_offset(reference, estimated)
    moved = [e + shift for e in estimated]
    matched = len(match_beats(reference, moved, window))
    counts = (matched, len(reference), len(estimated))
    if matched == 0:
        return 0.0, shift, counts
    p, r = matched / len(estimated), matched / len(reference)
    return 2 * p * r / (p + r), shift, counts


def read_takes(folder: str | Path, fps: float = 30.0) -> list[Take]:
    """Every ``*.csv`` take in ``folder`` (none when it does not exist), in name order."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return [read_tutor_csv(p, fps) for p in sorted(folder.glob("*.csv"))]
