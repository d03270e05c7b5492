"""The set: a wooden stage floor, a painted night-sky backdrop with a moon
and stars, red velvet curtains and a valance with a gold trim. Built once
per layout (the curtains open as wide as the cast needs) and drawn as one
more static mesh with the actors' shader."""

from __future__ import annotations

import numpy as np

from aria.stage.assets import ActorAsset
from aria.stage.geometry import Mesh, combine, grid, srgb


def _plane(x0, x1, y0, y1, z, color, nx=2, ny=2) -> Mesh:
    xs, ys = np.linspace(x0, x1, nx), np.linspace(y1, y0, ny)
    p = np.stack(np.meshgrid(xs, ys), -1)
    p = np.concatenate([p, np.full(p.shape[:2] + (1,), z)], -1)
    return grid(p, color)


def _pool(x: np.ndarray, z: np.ndarray, width: float, centre_z: float = 0.3, depth: float = 2.4) -> np.ndarray:
    """How much of the stage wash reaches a floor point: full round the cast,
    falling off into the wings and upstage (a theatre lights its actors, not its floor)."""
    return 0.35 + 0.65 * np.exp(-(x / width) ** 2 - ((z - centre_z) / depth) ** 2)


def _floor(half_width: float, back: float, front: float, rng: np.random.Generator, cast: float) -> Mesh:
    parts = []
    width = 0.22
    x = -half_width
    while x < half_width:
        shade = srgb(np.array([0.50, 0.31, 0.17]) * rng.uniform(0.82, 1.12))
        # boards run up and down stage; a grid along z keeps the spot's gradient smooth
        zs = np.linspace(front, back, 24)
        p = np.array([[[x + 0.006, 0.0, z], [x + width - 0.006, 0.0, z]] for z in zs])
        grain = 1.0 + 0.05 * np.sin(zs * rng.uniform(3, 7) + rng.uniform(0, 6))[:, None, None]
        wash = _pool(p[..., 0], p[..., 2], cast)[..., None]
        parts.append(grid(p, np.broadcast_to(shade, p.shape) * grain * wash))
        x += width
    # the dark gaps between boards
    parts.append(_floor_base(half_width, back, front))
    # the stage lip facing the audience
    lip = np.array([[[-half_width, 0.0, front], [half_width, 0.0, front]],
                    [[-half_width, -0.8, front], [half_width, -0.8, front]]])
    parts.append(grid(lip, srgb((0.10, 0.05, 0.04))))
    return combine(parts)


def _floor_base(half_width, back, front) -> Mesh:
    p = np.array([[[-half_width, -0.002, front], [half_width, -0.002, front]],
                  [[-half_width, -0.002, back], [half_width, -0.002, back]]])
    return grid(p, srgb((0.08, 0.04, 0.02)))


def _backdrop(half_width: float, z: float, height: float, rng: np.random.Generator) -> tuple[Mesh, Mesh]:
    ys = np.linspace(height, 0.0, 16)
    xs = np.linspace(-half_width, half_width, 12)
    p = np.stack(np.meshgrid(xs, ys), -1)
    p = np.concatenate([p, np.full(p.shape[:2] + (1,), z)], -1)
    s = (ys / height)[:, None, None]
    top, low = srgb((0.03, 0.05, 0.16)), srgb((0.30, 0.14, 0.36))
    # a cyclorama: the horizon glows behind the singers and the sky darkens towards the wings
    across = np.exp(-(xs / (0.45 * half_width)) ** 2)[None, :, None]
    glow = srgb((0.55, 0.26, 0.40)) * np.exp(-((ys / height) / 0.22) ** 2)[:, None, None] * across
    sky = grid(p, (low * (1 - s) ** 1.6 + top * (1 - (1 - s) ** 1.6)) * (0.55 + 0.45 * across) + glow)
    glow = []
    # the moon: a disc with a soft halo, upper stage right
    cx, cy = 1.7, 0.52 * height
    a = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    for radius, color, dz in ((0.55, srgb((0.32, 0.26, 0.42)), 0.001), (0.34, srgb((0.98, 0.95, 0.80)), 0.002)):
        ring = np.stack([cx + radius * np.cos(a), cy + radius * np.sin(a), np.full_like(a, z + dz)], -1)
        center = np.array([[cx, cy, z + dz]])
        pts = np.concatenate([center, ring])
        tris = np.array([[0, 1 + i, 1 + (i + 1) % 40] for i in range(40)])
        glow.append(Mesh(pts, color, tris))
    for _ in range(70):
        sx, sy = rng.uniform(-half_width, half_width), rng.uniform(0.35, 0.97) * height
        if (sx - cx) ** 2 + (sy - cy) ** 2 < 0.5:
            continue
        r = rng.uniform(0.012, 0.03)
        star = np.array([[sx, sy + r, z + 0.003], [sx - r * 0.6, sy, z + 0.003], [sx, sy - r, z + 0.003],
                         [sx + r * 0.6, sy, z + 0.003]])
        glow.append(Mesh(star, srgb((1.0, 0.95, 0.75)) * rng.uniform(0.5, 1.0), np.array([[0, 1, 2], [0, 2, 3]])))
    return sky, combine(glow)


def _curtain(x_inner: float, x_outer: float, z: float, height: float, folds: float) -> Mesh:
    u = np.linspace(0.0, 1.0, 64)
    xs = x_inner + (x_outer - x_inner) * u
    ys = np.linspace(height, 0.0, 10)
    depth = 0.07 * np.sin(u * folds * 2 * np.pi)
    # the drape gathers at the bottom towards its outer side, like a tied-back curtain
    gather = (1 - ys[:, None] / height) ** 2 * 0.25 * (x_outer - x_inner) * (1 - u[None, :])
    x = xs[None, :] + gather
    p = np.stack([x, np.broadcast_to(ys[:, None], x.shape), z + np.broadcast_to(depth, x.shape)], -1)
    shade = 0.75 + 0.25 * np.cos(u * folds * 2 * np.pi)
    # the stage wash spills onto the inner edge; the outer folds and the top fall into shadow
    spill = (0.45 + 0.55 * np.exp(-(u / 0.35) ** 2))[None, :] * (0.6 + 0.4 * (1 - ys / height))[:, None]
    color = srgb((0.62, 0.04, 0.08))[None, None, :] * (np.broadcast_to(shade, x.shape) * spill)[..., None]
    return grid(p, color)


def _valance(half_width: float, z: float, y0: float, y1: float) -> tuple[Mesh, Mesh]:
    u = np.linspace(-half_width, half_width, 120)
    ys = np.linspace(y1, y0, 5)
    scallop = 0.12 * np.abs(np.sin(u * 2.2))
    y = np.broadcast_to(ys[:, None], (len(ys), len(u))).copy()
    y[-1] = y0 - scallop                    # the scalloped hem hangs below y0
    p = np.stack([np.broadcast_to(u, y.shape), y, np.broadcast_to(z + 0.05 * np.sin(u * 4.4), y.shape)], -1)
    cloth = grid(p, srgb((0.55, 0.03, 0.07)))
    trim = np.stack([np.broadcast_to(u, (2, len(u))),
                     np.stack([y0 - scallop + 0.05, y0 - scallop - 0.005]),
                     np.broadcast_to(z + 0.05 * np.sin(u * 4.4) + 0.01, (2, len(u)))], -1)
    return cloth, grid(trim, srgb((0.85, 0.62, 0.18)))


BACKDROP_Z = -2.6     # the painted sky hangs here; the floor runs from it to the lip
LIP_Z = 3.2


def curtain_gap(cast_half_width: float) -> float:
    """Half the width between the curtains, for a cast spread over ±``cast_half_width`` metres."""
    return max(2.0, cast_half_width + 1.0)


def open_floor(cast_half_width: float) -> tuple[float, float, float, float]:
    """The floor nothing of the set stands on or hides (x0, z0, x1, z1): between
    the curtains, from the backdrop to the lip."""
    inner = curtain_gap(cast_half_width)
    return -inner, BACKDROP_Z, inner, LIP_Z


def build_scenery(cast_half_width: float = 1.0) -> ActorAsset:
    """The set for a cast spread over ±``cast_half_width`` metres."""
    rng = np.random.default_rng(7)       # the same set every time
    inner = curtain_gap(cast_half_width)
    half = inner + 5.0
    floor = _floor(half, BACKDROP_Z, LIP_Z, rng, inner + 0.5)
    sky, glow = _backdrop(half, BACKDROP_Z, 6.0, rng)
    curtains = combine([_curtain(-inner, -half, -1.2, 5.5, 7.5), _curtain(inner, half, -1.2, 5.5, 7.5)])
    valance, trim = _valance(half, -1.1, 3.1 + 0.3 * cast_half_width, 6.0)
    parts = [(floor, 0.35, 0.0), (sky, 0.0, 0.85), (glow, 0.0, 1.0), (curtains, 0.3, 0.0),
             (valance, 0.3, 0.0), (trim, 0.7, 0.0)]
    meshes = [m for m, _, _ in parts]
    mesh = combine(meshes)
    material = np.concatenate([np.tile([[g, e, 1.0]], (len(m.positions), 1)) for m, g, e in parts]).astype(np.float32)
    n = len(mesh.positions)
    joints = np.zeros((n, 4), np.int32)
    weights = np.zeros((n, 4), np.float32)
    weights[:, 0] = 1.0
    return ActorAsset("scenery", None, mesh.positions.astype(np.float32), mesh.normals.astype(np.float32),
                      mesh.colors.astype(np.float32), material, joints, weights,
                      mesh.indices.reshape(-1).astype(np.uint32), 0, (), 0, np.zeros(0, int), np.zeros((0, 4, 4)),
                      np.zeros(0, int), (), 1)
