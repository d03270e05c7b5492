"""Small mesh-building toolkit (numpy only) for the actor generator and the
stage scenery: parametric grids make spheres, lathes, tubes and shells;
normals always come from the triangles, so they agree with the winding the
renderer uses to tell the front of a two-sided shell from its back."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


_DETAIL = [1.0]


@contextlib.contextmanager
def detail(factor: float):
    """Scale every tessellation count built inside the block (a far level of
    detail: the same shapes with fewer triangles)."""
    _DETAIL.append(factor)
    try:
        yield
    finally:
        _DETAIL.pop()


def count(n: int, least: int = 3) -> int:
    """A tessellation count under the current :func:`detail`."""
    return max(least, int(round(n * _DETAIL[-1])))


def srgb(color: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """A colour picked by eye (sRGB) in the linear light glTF and the shader use."""
    c = np.asarray(color, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


@dataclass
class Mesh:
    positions: np.ndarray    # (n, 3)
    colors: np.ndarray       # (n, 3) linear
    indices: np.ndarray      # (t, 3)
    normals: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=float).reshape(-1, 3)
        self.indices = np.asarray(self.indices, dtype=np.int64).reshape(-1, 3)
        c = np.asarray(self.colors, dtype=float)
        self.colors = np.broadcast_to(c, self.positions.shape).copy() if c.shape == (3,) else c.reshape(-1, 3)
        if self.normals is None:
            self.normals = smooth_normals(self.positions, self.indices)

    def transformed(self, matrix: np.ndarray) -> "Mesh":
        m = np.asarray(matrix, float)
        p = self.positions @ m[:3, :3].T + m[:3, 3]
        return Mesh(p, self.colors, self.indices)

    def translated(self, offset) -> "Mesh":
        return Mesh(self.positions + np.asarray(offset, float), self.colors, self.indices, self.normals.copy())

    def flipped(self) -> "Mesh":
        return Mesh(self.positions, self.colors, self.indices[:, ::-1])


def smooth_normals(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    p = np.asarray(positions, float)
    tri = np.asarray(indices).reshape(-1, 3)
    normals = np.zeros_like(p)
    if len(tri):
        face = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
        for k in range(3):
            np.add.at(normals, tri[:, k], face)
    # Vertices that share a position (grid seams, poles) share one normal.
    key = np.round(p * 1e5).astype(np.int64)
    _, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    summed = np.zeros((inverse.max() + 1 if len(inverse) else 0, 3))
    np.add.at(summed, inverse, normals)
    normals = summed[inverse]
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals / np.where(length > 1e-12, length, 1.0)


def combine(meshes: list[Mesh]) -> Mesh:
    offsets = np.cumsum([0] + [len(m.positions) for m in meshes])
    return Mesh(np.concatenate([m.positions for m in meshes]), np.concatenate([m.colors for m in meshes]),
                np.concatenate([m.indices + o for m, o in zip(meshes, offsets)]),
                np.concatenate([m.normals for m in meshes]))


def grid(points: np.ndarray, colors: ArrayLike, wrap: bool = False) -> Mesh:
    """A surface from a (rows, cols, 3) grid of points; ``wrap`` joins the last
    column to the first. Winding: rows down, columns right is the front."""
    rows, cols = points.shape[:2]
    idx = np.arange(rows * cols).reshape(rows, cols)
    c_next = np.roll(idx, -1, axis=1) if wrap else idx[:, 1:]
    c_this = idx if wrap else idx[:, :-1]
    a, b = c_this[:-1], c_next[:-1]
    c, d = c_this[1:], c_next[1:]
    tris = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)])
    col = np.broadcast_to(np.asarray(colors, float), points.shape)
    mesh = Mesh(points.reshape(-1, 3), col.reshape(-1, 3), tris)
    # Drop triangles collapsed at poles: they add nothing and confuse normals.
    p = mesh.positions[mesh.indices]
    area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    if np.any(area < 1e-14):
        mesh = Mesh(mesh.positions, mesh.colors, mesh.indices[area >= 1e-14])
    return mesh


def outward(mesh: Mesh, center: ArrayLike) -> Mesh:
    """Flip a closed mesh whose normals point inwards on average."""
    d = np.einsum("ij,ij->i", mesh.normals, mesh.positions - np.asarray(center, float))
    return mesh.flipped() if d.mean() < 0 else mesh


def sphere_points(rows: int, cols: int, theta: tuple[float, float] = (0.0, np.pi)) -> np.ndarray:
    """Unit directions on a (rows, cols) grid; theta from +Y (top) down."""
    t = np.linspace(theta[0], theta[1], rows)[:, None]
    f = np.linspace(0, 2 * np.pi, cols, endpoint=False)[None, :]
    return np.stack([np.sin(t) * np.sin(f), np.cos(t) * np.ones_like(f), np.sin(t) * np.cos(f)], -1)


def ellipsoid(center: ArrayLike, radii: ArrayLike, color: ArrayLike, rows: int = 12, cols: int = 16,
              rotation: np.ndarray | None = None, shape: Callable | None = None,
              color_fn: Callable | None = None) -> Mesh:
    """An ellipsoid; ``shape(dirs) -> radius factor`` deforms it, ``color_fn(dirs) -> colours``."""
    d = sphere_points(count(rows, 4), count(cols, 6))
    r = np.asarray(radii, float)
    factor = shape(d)[..., None] if shape is not None else 1.0
    p = d * r * factor
    if rotation is not None:
        p = p @ np.asarray(rotation, float).T
    colors = color_fn(d) if color_fn is not None else np.asarray(color, float)
    return outward(grid(p + np.asarray(center, float), colors, wrap=True), center)


def lathe(profile: list[tuple[float, float]], color: ArrayLike, cols: int = 24, scale_z: float = 1.0,
          center: ArrayLike = (0, 0, 0), color_fn: Callable | None = None, z_shift: Callable | None = None) -> Mesh:
    """Revolve (y, radius) pairs about the Y axis, top to bottom; ``z_shift(y, angle)``
    pushes points forward (a belly, a bust)."""
    ys = np.array([y for y, _ in profile], float)[:, None]
    rs = np.array([r for _, r in profile], float)[:, None]
    f = np.linspace(0, 2 * np.pi, count(cols, 6), endpoint=False)[None, :]
    x = rs * np.sin(f)
    z = rs * np.cos(f) * scale_z
    if z_shift is not None:
        z = z + z_shift(ys * np.ones_like(f), f * np.ones_like(ys))
    p = np.stack([x, ys * np.ones_like(f), z], -1) + np.asarray(center, float)
    colors = color_fn(p, f * np.ones_like(ys)) if color_fn is not None else color
    mesh = grid(p, colors, wrap=True)
    # outward: normals leave the axis
    radial = mesh.positions - np.asarray(center, float)
    radial[:, 1] = 0.0
    if np.mean(np.einsum("ij,ij->i", mesh.normals, radial)) < 0:
        mesh = mesh.flipped()
    return mesh


def tube(path: ArrayLike, radii: ArrayLike, color: ArrayLike, segs: int = 10, caps: bool = True,
         flat: float = 1.0) -> Mesh:
    """A tube along a polyline with a radius per point (rounded ends when ``caps``);
    ``flat`` < 1 squashes the section (brows, mustaches)."""
    path = np.asarray(path, float)
    radii = np.broadcast_to(np.asarray(radii, float), (len(path),))
    tangent = np.gradient(path, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    ref = np.array([0.0, 0.0, 1.0]) if abs(tangent[0] @ [0, 0, 1]) < 0.9 else np.array([1.0, 0, 0])
    normals, binormals = [], []
    n = np.cross(ref, tangent[0])
    n /= np.linalg.norm(n)
    for t in tangent:   # parallel transport: no twisting along bends
        n = n - t * (n @ t)
        n /= np.linalg.norm(n)
        normals.append(n)
        binormals.append(np.cross(t, n))
    normals, binormals = np.array(normals), np.array(binormals)
    segs = count(segs, 4)
    a = np.linspace(0, 2 * np.pi, segs, endpoint=False)
    ring = (np.cos(a)[None, :, None] * normals[:, None, :]
            + np.sin(a)[None, :, None] * binormals[:, None, :] * flat)
    pts = path[:, None, :] + ring * radii[:, None, None]
    if caps:
        cap_rows = 3
        start = [path[0] - tangent[0] * radii[0] * np.sin(np.pi / 2 * (1 - k / cap_rows))
                 + ring[0] * radii[0] * np.cos(np.pi / 2 * (1 - k / cap_rows)) for k in range(cap_rows)]
        end = [path[-1] + tangent[-1] * radii[-1] * np.sin(np.pi / 2 * k / cap_rows)
               + ring[-1] * radii[-1] * np.cos(np.pi / 2 * k / cap_rows) for k in range(1, cap_rows + 1)]
        pts = np.concatenate([np.array(start), pts, np.array(end)])
    mesh = grid(pts, color, wrap=True)
    # winding check: normals should leave the path
    mid = len(path) // 2
    probe = path[mid]
    near = np.argsort(np.linalg.norm(mesh.positions - probe, axis=1))[:segs]
    if np.mean(np.einsum("ij,ij->i", mesh.normals[near], mesh.positions[near] - probe)) < 0:
        mesh = mesh.flipped()
    return mesh


def box(center: ArrayLike, size: ArrayLike, color: ArrayLike) -> Mesh:
    c, s = np.asarray(center, float), np.asarray(size, float) / 2
    faces = []
    for axis in range(3):
        for sign in (-1, 1):
            u, v = [(axis + 1) % 3, (axis + 2) % 3]
            quad = np.zeros((2, 2, 3))
            for i, a in enumerate((-1, 1)):
                for j, b in enumerate((-1, 1)):
                    quad[i, j, axis] = sign
                    quad[i, j, u] = a
                    quad[i, j, v] = b
            m = grid(quad * s + c, color)
            faces.append(outward(m, c))
    return combine(faces)


def rotation(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    """Y · X · Z Euler rotation (the rig's order), 3×3."""
    cx, sx, cy, sy, cz, sz = np.cos(x), np.sin(x), np.cos(y), np.sin(y), np.cos(z), np.sin(z)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return ry @ rx @ rz


def matrix(rot: np.ndarray | None = None, offset: ArrayLike = (0, 0, 0)) -> np.ndarray:
    m = np.eye(4)
    if rot is not None:
        m[:3, :3] = rot
    m[:3, 3] = offset
    return m
