"""Body animations' data: a clip's tracks of translation, rotation or scale
keys on rig nodes, interpolated as glTF does (rotations slerp). Immutable;
the loaders and the player are in :mod:`aria.stage.clips`, retargeting onto
another skeleton in :mod:`aria.stage.retarget`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

PATHS = ("translation", "rotation", "scale")
DEFAULT_FADE = 0.3


@dataclass(frozen=True)
class Track:
    node: str
    path: str                  # translation | rotation | scale
    interpolation: str         # LINEAR | STEP | CUBICSPLINE
    times: np.ndarray          # (k,)
    values: np.ndarray         # (k, w); CUBICSPLINE: (k, 3, w) in-tangent, value, out-tangent

    def __post_init__(self) -> None:
        # clips are shared data: freeze the keys so no player can edit them
        for name in ("times", "values"):
            array = np.array(getattr(self, name), dtype=float)
            array.flags.writeable = False
            object.__setattr__(self, name, array)

    def sample(self, t: float) -> np.ndarray:
        times, values = self.times, self.values
        cubic = self.interpolation == "CUBICSPLINE"
        if not t > times[0]:          # NaN too: the first key, never an index past the last
            return _normalised(self.path, values[0, 1] if cubic else values[0])
        if t >= times[-1]:
            return _normalised(self.path, values[-1, 1] if cubic else values[-1])
        i = int(np.searchsorted(times, t, side="right")) - 1
        t0, t1 = times[i], times[i + 1]
        dt = t1 - t0
        s = (t - t0) / dt
        if self.interpolation == "STEP":
            return _normalised(self.path, values[i])
        if cubic:
            p0, m0 = values[i, 1], values[i, 2] * dt
            p1, m1 = values[i + 1, 1], values[i + 1, 0] * dt
            s2, s3 = s * s, s * s * s
            out = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1
            return _normalised(self.path, out)
        a, b = values[i], values[i + 1]
        if self.path == "rotation":
            return slerp(a, b, s)
        return a + (b - a) * s


def _normalised(path: str, value: np.ndarray) -> np.ndarray:
    if path == "rotation":
        n = np.linalg.norm(value)
        return value / n if n > 0 else np.array([0.0, 0.0, 0.0, 1.0])
    return np.asarray(value, float)


def slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation of unit quaternions along the shorter arc."""
    d = float(a @ b)
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        q = a + (b - a) * s
        return q / np.linalg.norm(q)
    theta = math.acos(min(1.0, d))
    sin = math.sin(theta)
    return (math.sin((1 - s) * theta) * a + math.sin(s * theta) * b) / sin


@dataclass(frozen=True)
class Clip:
    """A named body animation. ``loop`` clips repeat; the others play once and
    hand back to the actor's default clip. ``fade`` is the crossfade into it."""

    name: str
    tracks: tuple[Track, ...]
    loop: bool = False
    fade: float = DEFAULT_FADE
    duration: float = field(default=0.0)

    def __post_init__(self) -> None:
        if not self.duration:
            object.__setattr__(self, "duration", max((float(t.times[-1]) for t in self.tracks), default=0.0))

    @property
    def nodes(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(t.node for t in self.tracks))


def matrix_quaternion(m: np.ndarray) -> np.ndarray:
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.array(q)
    return q / np.linalg.norm(q)
