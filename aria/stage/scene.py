"""Where things stand on stage: actor placements, cameras and lights.

Stage space is the actors' convention: metres, Y up, the audience looks from
+Z towards −Z, stage left is +X. Everything here is plain immutable data; the
renderer reads it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Placement:
    """An actor's mark: position on the floor and a turn about Y (radians)."""

    x: float = 0.0
    z: float = 0.0
    yaw: float = 0.0

    def matrix(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, 0, s, self.x], [0, 1, 0, 0], [-s, 0, c, self.z], [0, 0, 0, 1]], dtype=float)


@dataclass(frozen=True)
class Camera:
    name: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov_y: float = 32.0            # degrees
    near: float = 0.05
    far: float = 40.0

    def view(self) -> np.ndarray:
        eye, target = np.asarray(self.eye, float), np.asarray(self.target, float)
        f = target - eye
        f /= np.linalg.norm(f)
        up = np.array([0.0, 1.0, 0.0])
        s = np.cross(f, up)
        if np.linalg.norm(s) < 1e-9:       # looking straight down or up
            s = np.array([1.0, 0.0, 0.0])
        s /= np.linalg.norm(s)
        u = np.cross(s, f)
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = s, u, -f
        m[:3, 3] = -m[:3, :3] @ eye
        return m

    def projection(self, aspect: float) -> np.ndarray:
        f = 1.0 / math.tan(math.radians(self.fov_y) / 2)
        n, fa = self.near, self.far
        return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0],
                         [0, 0, (fa + n) / (n - fa), 2 * fa * n / (n - fa)], [0, 0, -1, 0]], dtype=float)

    def view_projection(self, aspect: float) -> np.ndarray:
        return self.projection(aspect) @ self.view()

    def project(self, point: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """Stage-space points (..., 3) to pixel coordinates (..., 2), origin top-left."""
        w, h = size
        p = np.asarray(point, float)
        clip = np.concatenate([p, np.ones(p.shape[:-1] + (1,))], -1) @ self.view_projection(w / h).T
        ndc = clip[..., :3] / clip[..., 3:4]
        return np.stack([(ndc[..., 0] + 1) * 0.5 * w, (1 - ndc[..., 1]) * 0.5 * h], -1)


@dataclass(frozen=True)
class Light:
    direction: tuple[float, float, float]    # towards the light
    color: tuple[float, float, float]         # linear RGB × intensity


@dataclass(frozen=True)
class Lights:
    """Three-point theatre lighting: a warm key spot from the front-left
    above, a cool fill from the right, a rim from behind that separates the
    singers from the dark backdrop; plus a sky/floor ambient."""

    key: Light = Light((-0.45, 0.75, 0.85), (2.1, 1.85, 1.55))
    fill: Light = Light((0.8, 0.25, 0.6), (0.45, 0.55, 0.8))
    rim: Light = Light((0.2, 0.6, -1.0), (1.4, 1.25, 1.6))
    sky: tuple[float, float, float] = (0.16, 0.16, 0.22)
    ground: tuple[float, float, float] = (0.09, 0.06, 0.05)
    spot_position: tuple[float, float, float] = (-2.2, 6.0, 6.5)
    spot_target: tuple[float, float, float] = (0.0, 0.6, 0.0)
    spot_angle: float = 19.0          # degrees, half angle of the bright core


@dataclass(frozen=True)
class StageLayout:
    """A performance's stage: where each actor stands, its cameras, its lights."""

    placements: dict[str, Placement]
    cameras: tuple[Camera, ...]
    lights: Lights = field(default_factory=Lights)

    def camera(self, name: str) -> Camera:
        for cam in self.cameras:
            if cam.name == name:
                return cam
        raise KeyError(name)


# Head height (the middle of the face) of the shipped singers, for close-ups.
FACE_HEIGHT = 1.52


def spread_placements(names: list[str] | tuple[str, ...], spacing: float = 1.3) -> dict[str, Placement]:
    """Actors side by side across the stage, centred, facing the audience."""
    n = len(names)
    return {name: Placement(x=(i - (n - 1) / 2) * spacing) for i, name in enumerate(names)}


def default_cameras(placements: dict[str, Placement], face_height: float = FACE_HEIGHT) -> tuple[Camera, ...]:
    """``stage`` frames every actor head to toe; ``wide`` shows the whole set;
    ``close`` frames the faces; ``face:<actor>`` is one actor's close-up."""
    xs = [p.x for p in placements.values()] or [0.0]
    span = max(xs) - min(xs)
    cx = (max(xs) + min(xs)) / 2
    zs = [p.z for p in placements.values()] or [0.0]
    front = max(zs)
    dist = max(3.6, 1.6 + span * 1.45)
    cams = [Camera("stage", (cx, 1.05, front + dist), (cx, 0.9, 0.0), 34.0),
            Camera("wide", (cx, 2.2, front + dist + 3.5), (cx, 1.1, 0.0), 40.0),
            Camera("close", (cx, face_height + 0.05, front + 1.3 + span * 1.15), (cx, face_height - 0.1, 0.0), 34.0)]
    for name, p in placements.items():
        head = np.array([p.x, face_height, p.z])
        facing = np.array([math.sin(p.yaw), 0.0, math.cos(p.yaw)])
        eye = head + facing * 0.9 + np.array([0.0, 0.03, 0.0])
        cams.append(Camera(f"face:{name}", tuple(eye), tuple(head + np.array([0, -0.02, 0])), 30.0))
    return tuple(cams)


def default_layout(names: list[str] | tuple[str, ...]) -> StageLayout:
    placements = spread_placements(names)
    return StageLayout(placements, default_cameras(placements))
