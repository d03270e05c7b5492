"""Writes actors/<name>/<name>.glb: the two shipped cartoon singers.

Giggio, the tenor: a round-bellied fellow in tails with a red bow tie and
cummerbund, white cartoon gloves, slick black hair and a curly moustache.
Valquiria, the soprano: a Wagnerian heroine in a purple gown with a gold
breastplate, a red cape, golden braids and a horned silver helmet.

Everything is built procedurally from the rig in actors/<name>/actor.toml
(run tools/write_rig.py first when proportions change): each part is a mesh
on the rig node that moves it, in that node's frame. The mouth carries the
morph targets the rig names (ahh, ohh, smile and doubt left/right); the
body clips (idle, bow, open_arms, dance, tap, jump, kneel) are written as
glTF animations. Run: .venv/bin/python tools/make_actors.py [--png DIR]"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from aria.actor import load_actor  # noqa: E402
from aria.stage.geometry import (Mesh, combine, count, detail, ellipsoid, grid, lathe, rotation,  # noqa: E402
                                 smooth_normals, srgb, tube)
from aria.stage.gltf import GlbWriter, MeshData  # noqa: E402

# ---------------------------------------------------------------------------
# looks


LOOKS = {
    "giggio": dict(
        skin=(0.96, 0.74, 0.58), blush=(0.95, 0.45, 0.45), lips=(0.74, 0.33, 0.33), iris=(0.45, 0.27, 0.12),
        hair=(0.13, 0.09, 0.07), brow=(0.13, 0.09, 0.07), eyewhite=(0.97, 0.97, 0.95), lid=(0.90, 0.66, 0.52),
        jacket=(0.09, 0.09, 0.13), shirt=(0.97, 0.97, 0.95), accent=(0.80, 0.07, 0.10), glove=(0.98, 0.98, 0.96),
        trousers=(0.10, 0.10, 0.14), shoes=(0.05, 0.05, 0.06), head_shape="jowly"),
    "valquiria": dict(
        skin=(0.99, 0.82, 0.70), blush=(0.98, 0.52, 0.55), lips=(0.85, 0.12, 0.25), iris=(0.18, 0.45, 0.85),
        hair=(0.98, 0.78, 0.30), brow=(0.62, 0.42, 0.16), eyewhite=(0.98, 0.98, 0.98), lid=(0.86, 0.62, 0.72),
        gown=(0.40, 0.16, 0.58), gold=(0.95, 0.72, 0.22), silver=(0.55, 0.58, 0.66), cape=(0.72, 0.06, 0.12),
        horn=(0.96, 0.92, 0.78), boots=(0.42, 0.24, 0.12), head_shape="oval"),
}


class Builder:
    """Collects meshes per rig node (given in actor space, stored node-local)."""

    def __init__(self, key: str):
        self.key = key
        self.actor = load_actor(ROOT / "actors" / key)
        self.rig = self.actor.rig
        pose = self.rig.pose(np.zeros(len(self.actor.channels)))
        self.world = {n: pose.world[i][:3, 3].copy() for i, n in enumerate(pose.nodes)}
        for i, n in enumerate(pose.nodes):
            if not np.allclose(pose.world[i][:3, :3], np.eye(3)):
                raise SystemExit(f"node {n} is rotated in the neutral pose; the generator assumes it is not")
        self.parts: dict[str, list[tuple[Mesh, float]]] = {}
        # node -> [(mesh, morph offsets, two-sided)]: the mouth, and what moves with it
        self.morph: dict[str, list[tuple[Mesh, dict[str, tuple[np.ndarray, np.ndarray]], bool]]] = {}
        self.upper_lip: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.h = self.world["head"][1] - self.world["head_rot_y"][1]

    def add(self, node: str, mesh: Mesh, roughness: float = 0.75, two_sided: bool = False) -> None:
        """Closed meshes are drawn with back faces culled; open shells that can
        be seen from inside (lids, the cape, collars) are ``two_sided``."""
        self.parts.setdefault(node, []).append((mesh.translated(-self.world[node]), (roughness, two_sided)))

    def head_local(self, node: str) -> np.ndarray:
        return self.world[node] - self.world["head"]


def head_factor(shape: str):
    def f(d: np.ndarray) -> np.ndarray:
        if shape == "jowly":   # a tenor's round cheeks and chin
            return 1.0 + 0.07 * np.clip(-d[..., 1], 0, 1) * (1 - 0.6 * np.abs(d[..., 2] - 0.3)) \
                - 0.03 * np.clip(d[..., 1], 0, 1) ** 2
        return 1.0 + 0.03 * np.clip(d[..., 1], 0, 1) - 0.06 * np.clip(-d[..., 1], 0, 1) ** 2 * np.abs(d[..., 0])
    return f


class HeadSurface:
    """The head's outer surface in head-local space, for placing features on it."""

    def __init__(self, radii: np.ndarray, factor):
        self.radii = radii
        self.factor = factor

    def radius_at(self, d: np.ndarray) -> np.ndarray:
        return self.factor(d)

    def z(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Front surface depth at (x, y), by bisection along +Z."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        lo, hi = np.zeros_like(x), np.full_like(x, self.radii[2] * 1.5)
        for _ in range(40):
            mid = (lo + hi) / 2
            q = np.stack([x, y, mid], -1) / self.radii
            n = np.linalg.norm(q, axis=-1)
            inside = n < self.factor(q / n[..., None])
            lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
        return (lo + hi) / 2


# ---------------------------------------------------------------------------
# face


def make_head(b: Builder, look: dict) -> HeadSurface:
    h = b.h
    radii = np.array([1.0, 1.03, 0.97]) * h
    factor = head_factor(look["head_shape"])
    skin, blush = srgb(look["skin"]), srgb(look["blush"])
    ex = abs(b.head_local("eye_left")[0])

    def colors(d):
        out = np.broadcast_to(skin, d.shape).copy()
        for side in (1, -1):
            cheek = np.array([side * 0.62, -0.32, 0.72])
            cheek /= np.linalg.norm(cheek)
            w = np.exp(-np.sum((d - cheek) ** 2, -1) / 0.035)[..., None]
            out = out * (1 - 0.55 * w) + blush * 0.55 * w
        return out

    center = b.world["head"]
    b.add("head", ellipsoid(center, radii, skin, rows=20, cols=30, shape=factor, color_fn=colors), 0.7)
    surface = HeadSurface(radii, factor)
    # ears
    for side in (1, -1):
        ear = ellipsoid(center + np.array([side * 0.97 * h, -0.02 * h, -0.05 * h]), np.array([0.13, 0.27, 0.19]) * h,
                        srgb(look["skin"]) * np.array([1.0, 0.93, 0.9]), rows=10, cols=14,
                        rotation=rotation(y=side * 0.35))
        b.add("head", ear, 0.7)
    # nose: a round cartoon button (Giggio's is bigger and redder)
    big = look["head_shape"] == "jowly"
    nose_r = (0.2 if big else 0.12) * h
    nose_c = b.world["nose"] + np.array([0, -0.03 * h, nose_r * (0.35 if big else 0.2)])
    nose_col = skin * 0.55 + blush * 0.45 if big else skin * 0.85 + blush * 0.15
    b.add("nose", ellipsoid(nose_c, np.array([1.0, 0.9, 0.95]) * nose_r, nose_col, rows=12, cols=16), 0.5)
    # chin on the jaw: it drops when the mouth opens (ahh rotates the jaw)
    chin_y = -0.8 * h
    chin_z = surface.z(0.0, chin_y) - 0.13 * h
    b.add("jaw", ellipsoid(center + np.array([0, chin_y, chin_z]), np.array([0.3, 0.17, 0.2]) * h, skin,
                           rows=10, cols=16), 0.7)
    make_eyes(b, look, surface, ex)
    make_brows(b, look, surface)
    make_mouth(b, look, surface)
    return surface


def cap(radius: float, max_angle: float, color, rows: int = 6, cols: int = 24, color_fn=None) -> Mesh:
    """A spherical cap around +Z."""
    t = np.linspace(0.0, max_angle, count(rows))[:, None]
    f = np.linspace(0, 2 * np.pi, count(cols, 6), endpoint=False)[None, :]
    d = np.stack([np.sin(t) * np.cos(f), np.sin(t) * np.sin(f), np.cos(t) * np.ones_like(f)], -1)
    colors = color_fn(t * np.ones_like(f)) if color_fn is not None else color
    m = grid(d * radius, colors, wrap=True)
    return m if np.mean(np.einsum("ij,ij->i", m.normals, m.positions)) > 0 else m.flipped()


def lid_shell(radius: float, phi0: float, phi1: float, color, edge_color, rows: int = 9, cols: int = 14) -> Mesh:
    """A lid: the part of a sphere between two half-planes through the X axis
    (angles φ from +Z towards +Y); its edge at φ0 is the lid margin. Rotating
    about X (the rig's blink) sweeps the margin over the eye."""
    a = np.linspace(0.03 * np.pi, 0.97 * np.pi, count(cols))[None, :]
    phi = np.linspace(phi0, phi1, count(rows))[:, None]
    p = np.stack([radius * np.cos(a) * np.ones_like(phi), radius * np.sin(a) * np.sin(phi),
                  radius * np.sin(a) * np.cos(phi)], -1)
    margin = np.exp(-((phi - phi0) / 0.12) ** 2)[..., None] * np.ones(a.shape)[..., None]
    colors = np.asarray(color) * (1 - margin) + np.asarray(edge_color) * margin
    m = grid(p, colors)
    return m if np.mean(np.einsum("ij,ij->i", m.normals, m.positions)) > 0 else m.flipped()


def make_eyes(b: Builder, look: dict, surface: HeadSurface, ex: float) -> None:
    h = b.h
    r = 0.245 * h
    iris = srgb(look["iris"])
    lash = srgb((0.08, 0.05, 0.05))
    for side in ("left", "right"):
        c = b.world[f"eye_{side}"]
        b.add(f"eye_{side}", ellipsoid(c, (r, r, r), srgb(look["eyewhite"]), rows=12, cols=18), 0.15)
        # iris, pupil and a highlight, as thin caps on the eyeball (on the pupil node)
        iris_fn = (lambda t, ir=iris: ir[None, None, :] * (1.0 - 0.45 * (t[..., None] / 0.5) ** 3))
        pupil_parts = [cap(r * 1.004, 0.52, iris, rows=5, cols=20, color_fn=iris_fn),
                       cap(r * 1.008, 0.25, srgb((0.02, 0.02, 0.03)), rows=3, cols=16)]
        spark = cap(r * 1.012, 0.085, srgb((1.0, 1.0, 1.0)), rows=3, cols=10)
        spark = spark.transformed(_rot4(rotation(x=-0.26, y=-0.22)))
        pupil_parts.append(spark)
        pupil = combine(pupil_parts)
        # the pupil node sits in front of the eye centre; build there
        b.add(f"pupil_{side}", pupil.translated(c), 0.05)
        lid = srgb(look["lid"])
        skin = srgb(look["skin"])
        # The rig's blink turns the upper lid 1.25 rad (71.6°) about X: its margin
        # at 46° comes down to −25.6°, past the lower lid's margin at −23°, so a
        # blink closes the eye with no gap. The lids' backs stay inside the head.
        upper = lid_shell(r * 1.09, math.radians(46), math.radians(170), lid, lash)
        lower = lid_shell(r * 1.075, math.radians(-23), math.radians(-150), skin * 0.97, skin * 0.85)
        b.add(f"lid_upper_{side}", upper.translated(c), 0.6, two_sided=True)
        b.add(f"lid_lower_{side}", lower.translated(c), 0.6, two_sided=True)
        if look["head_shape"] == "oval":   # Valquiria's lashes, at the outer corner of the upper lid
            sx = 1.0 if side == "left" else -1.0
            lashes = []
            for k, a in enumerate((0.18, 0.28, 0.38)):
                ang = math.pi * (0.5 - sx * (0.5 - a))
                phi = math.radians(48)
                root = r * 1.09 * np.array([math.cos(ang), math.sin(ang) * math.sin(phi), math.sin(ang) * math.cos(phi)])
                out = root + np.array([sx * 0.05, 0.07, 0.03]) * h * (1.0 + 0.2 * k)
                lashes.append(tube([root, (root + out) / 2 + [0, 0.01 * h, 0], out], [0.012 * h, 0.009 * h, 0.004 * h],
                                   lash, segs=6))
            b.add(f"lid_upper_{side}", combine(lashes).translated(c), 0.6)


def _rot4(r3: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = r3
    return m


def make_brows(b: Builder, look: dict, surface: HeadSurface) -> None:
    h = b.h
    thick = 0.055 if look["head_shape"] == "jowly" else 0.035
    for side, sx in (("left", 1), ("right", -1)):
        c = b.head_local(f"brow_{side}")
        xs = np.linspace(-0.22, 0.22, 9) * h
        ys = c[1] + 0.06 * h * (1 - (xs / (0.22 * h)) ** 2) - sx * xs * 0.04
        zs = surface.z(c[0] + xs, ys) + 0.035 * h
        path = np.stack([c[0] + xs, ys, zs], -1) + b.world["head"]
        radii = thick * h * (0.55 + 0.45 * np.sin(np.linspace(0.15, np.pi - 0.15, 9)))
        b.add(f"brow_{side}", tube(path, radii, srgb(look["brow"]), segs=10, flat=0.55), 0.6)


MOUTH_RINGS, MOUTH_COLS, U_IN = 12, 40, 0.55


def mouth_points(h: float, surface: HeadSurface, center_y: float, p: dict) -> tuple[np.ndarray, np.ndarray]:
    """Vertex positions (head-local) and ring parameters of the mouth for one shape."""
    v = np.linspace(0, 2 * np.pi, MOUTH_COLS, endpoint=False)
    cv, sv = np.cos(v), np.sin(v)
    a_o = p["a"] * h
    a_i = p.get("ai", 0.86) * a_o

    def line(x):
        t = x / a_o
        y = p["k"] * h * t ** 2 + p.get("dy", 0.0) * h
        y = y + np.where(t > 0, p.get("left_dy", 0.0) * h * t ** 2, p.get("right_dy", 0.0) * h * t ** 2)
        return y

    def dx(x):
        t = x / a_o
        return np.where(t > 0, p.get("left_dx", 0.0) * h * t ** 2, -p.get("right_dx", 0.0) * h * t ** 2)

    up = sv > 0
    xo = a_o * cv
    yo = line(xo) + np.where(up, p["bo_u"], p["bo_l"]) * h * sv
    xi = a_i * cv
    yi = line(xi) + np.where(up, p["bi_u"], p["bi_l"]) * h * sv
    xo, xi = xo + dx(xo), xi + dx(xi)
    us = np.concatenate([np.linspace(0.0, U_IN, 5)[1:], np.linspace(U_IN, 1.0, MOUTH_RINGS - 3)[1:]])
    rows = []
    cx, cy = 0.0, line(0.0) + (p["bi_u"] - p["bi_l"]) * h * 0.3
    for u in us:
        if u <= U_IN:
            s = u / U_IN
            x, y = cx + (xi - cx) * s, cy + (yi - cy) * s
            # well off the skin: blends of points on the curved head lie
            # behind it, and the skin showed through the open mouth
            lift = 0.025 * h
        else:
            s = (u - U_IN) / (1 - U_IN)
            x, y = xi + (xo - xi) * s, yi + (yo - yi) * s
            lift = (0.004 + 0.05 * p.get("pout", 1.0) * math.sin(math.pi * min(1.0, s * 1.15))) * h
        z = surface.z(x, y + center_y) + lift + p.get("forward", 0.0) * h * (1 - s * 0.5 if u > U_IN else 1)
        rows.append(np.stack([x, y + center_y, z], -1))
    center = np.array([[cx, cy + center_y, surface.z(cx, cy + center_y) + 0.025 * h + p.get("forward", 0.0) * h]])
    return np.concatenate([center, np.concatenate(rows)]), us


def make_mouth(b: Builder, look: dict, surface: HeadSurface) -> None:
    h = b.h
    center_y = b.head_local("mouth")[1]
    wide = look["head_shape"] == "jowly"
    # The lips are closed at rest (the inner ring nearly shut) and keep their
    # thickness in every shape. Only ahh and ohh change the opening, and only
    # outwards, so no blend of shapes (the rig keeps those two weights >= 0)
    # crosses the inner edges: crossed edges fold triangles away from the
    # camera, and the skin behind showed through as a gap in the lips.
    neutral = dict(a=0.34 if wide else 0.29, k=0.10, bo_u=0.085, bo_l=0.105, bi_u=0.006, bi_l=0.006,
                   pout=0.9 if wide else 1.1)
    shapes = {
        "ahh": dict(neutral, a=neutral["a"] * 0.88, k=0.02, dy=-0.04, bo_u=0.14, bo_l=0.34, bi_u=0.07, bi_l=0.24),
        "ohh": dict(neutral, a=neutral["a"] * 0.55, ai=0.62, k=0.0, dy=-0.03, bo_u=0.19, bo_l=0.235, bi_u=0.09,
                    bi_l=0.13, pout=1.8, forward=0.03),
        "smile_left": dict(neutral, left_dy=0.16, left_dx=0.06),
        "smile_right": dict(neutral, right_dy=0.16, right_dx=0.06),
        "doubt_left": dict(neutral, left_dy=-0.13, left_dx=-0.05, dy=-0.01),
        "doubt_right": dict(neutral, right_dy=-0.13, right_dx=-0.05, dy=-0.01),
    }
    base, us = mouth_points(h, surface, center_y, neutral)
    ring_u = np.concatenate([[0.0], np.repeat(us, MOUTH_COLS)])
    v = np.concatenate([[0.0], np.tile(np.linspace(0, 2 * np.pi, MOUTH_COLS, endpoint=False), len(us))])
    # colours: dark throat, a tongue below, teeth along the upper inner edge, lips
    throat, tongue, teeth, lips = srgb((0.22, 0.03, 0.05)), srgb((0.78, 0.30, 0.34)), srgb((0.97, 0.96, 0.92)), \
        srgb(look["lips"])
    colors = np.empty((len(base), 3))
    inner = ring_u <= U_IN + 1e-9
    colors[:] = lips
    colors[inner] = throat
    t_mask = inner & (np.sin(v) < -0.5) & (ring_u > 0.22) & (ring_u < 0.45)
    colors[t_mask] = tongue
    teeth_mask = inner & (np.sin(v) > 0.25) & (ring_u > 0.43 * U_IN / 0.55 * 1.0) & (ring_u > 0.40)
    colors[teeth_mask] = teeth
    # triangles: a fan to the centre, then quads between rings
    tris = [[0, 1 + (i + 1) % MOUTH_COLS, 1 + i] for i in range(MOUTH_COLS)]
    for r in range(len(us) - 1):
        for i in range(MOUTH_COLS):
            a = 1 + r * MOUTH_COLS + i
            bb = 1 + r * MOUTH_COLS + (i + 1) % MOUTH_COLS
            c, d = a + MOUTH_COLS, bb + MOUTH_COLS
            tris += [[a, bb, c], [bb, d, c]]
    tris = np.array(tris)
    mesh = Mesh(base + b.world["head"], colors, tris)
    if np.mean(mesh.normals[:, 2]) < 0:
        mesh = mesh.flipped()
        tris = mesh.indices
    offsets, upper_lip = {}, {}
    upper = slice(len(base) - MOUTH_COLS, len(base))      # the outer ring
    for name, params in shapes.items():
        pts, _ = mouth_points(h, surface, center_y, params)
        normals = smooth_normals(pts, tris)
        offsets[name] = (pts - base, normals - mesh.normals)
        upper_lip[name] = (base[upper], pts[upper] - base[upper])
    b.morph.setdefault("mouth", []).append((mesh.translated(-b.world["mouth"]), offsets, True))
    b.upper_lip = upper_lip


def follow_upper_lip(b: Builder, mesh: Mesh) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Morph offsets that move a mesh over the mouth (a moustache) with the
    upper lip: each vertex takes the displacement of the upper lip's outer
    edge at its own x (the corner's beyond the corners), so a smile lifts the
    moustache's end instead of pushing the lip corner through it."""
    offsets = {}
    local = mesh.positions - b.world["head"]
    for name, (ring, moved) in b.upper_lip.items():
        top = ring[:, 1] >= np.median(ring[:, 1])          # the upper half of the outer ring
        order = np.argsort(ring[top, 0])
        xs, disp = ring[top, 0][order], moved[top][order]
        d = np.stack([np.interp(local[:, 0], xs, disp[:, k]) for k in range(3)], -1)
        # up and down with the lip, a little less than it (the ends would reach
        # the eyes in a full smile); never narrower when the lips round or open
        d[:, 0] = np.where(np.sign(d[:, 0]) == np.sign(local[:, 0]), d[:, 0], 0.0)
        d[:, 1] *= 0.75
        pts = mesh.positions + d
        offsets[name] = (d, smooth_normals(pts, mesh.indices) - mesh.normals)
    return offsets


# ---------------------------------------------------------------------------
# hair and headgear


def hair_cap(center, radius: float, hairline, color, bumps: float, rows: int = 13, cols: int = 34) -> Mesh:
    """Hair as a shell over the head down to a hairline: ``hairline(azimuth)`` is
    the polar angle (from the top) where the hair ends, so the edge is smooth."""
    rows, cols = count(rows, 5), count(cols, 8)
    f = np.linspace(0, 2 * np.pi, cols, endpoint=False) + np.pi    # the seam at the back
    tmax = hairline(f)
    s = np.linspace(0, 1, rows)[:, None]          # crown to hairline
    # round rings about the crown for the first half, then out to the hairline:
    # rings squeezed towards the face would shade as a pinwheel at the top
    t0 = 0.8 * float(tmax.min())
    t = np.where(s <= 0.5, t0 * s / 0.5, t0 + (tmax[None, :] - t0) * (s - 0.5) / 0.5)
    d = np.stack([np.sin(t) * np.sin(f), np.cos(t), np.sin(t) * np.cos(f)], -1)
    # waves in the hair, fading out at the crown (no pinwheel) and at the hairline
    r = radius * (1 + bumps * np.sin(7 * f)[None, :] * np.sin(np.pi * s) ** 2 + 0.04 * np.cos(t))
    p = d * r[..., None] + center
    shade = (0.85 + 0.15 * np.cos(t * 3.0))[..., None]
    m = grid(p, np.asarray(color) * shade, wrap=True)
    return m if np.mean(np.einsum("ij,ij->i", m.normals, m.positions - center)) > 0 else m.flipped()


def make_giggio_hair(b: Builder, look: dict) -> None:
    h = b.h
    c = b.world["head"]
    color = srgb(look["hair"])

    def hairline(f):   # high at the forehead, down to the nape at the back
        return np.radians(52 + 58 * (1 - np.cos(f)) / 2 + 6 * np.abs(np.sin(f)))
    b.add("hair", hair_cap(c, h * 1.045, hairline, color, 0.025), 0.35)
    # a glossy quiff over the forehead and sideburns
    quiff = [c + np.array([x, y, z]) * h for x, y, z in
             ((-0.45, 0.86, 0.42), (-0.15, 1.02, 0.55), (0.2, 1.0, 0.5), (0.42, 0.88, 0.35))]
    b.add("hair", tube(quiff, [0.12 * h, 0.17 * h, 0.15 * h, 0.08 * h], color, segs=12), 0.3)
    for sx in (1, -1):
        burn = ellipsoid(c + np.array([sx * 0.9, 0.12, 0.25]) * h, np.array([0.12, 0.28, 0.14]) * h, color,
                         rows=8, cols=12)
        b.add("hair", burn, 0.4)
    # the moustache, curled up at the ends, on the nose
    n = b.world["nose"]
    xs = np.linspace(-0.5, 0.5, 11)
    path = np.stack([xs * h, (-0.27 + 0.12 * np.abs(xs / 0.5) ** 3) * h, (0.1 - 0.3 * (xs / 0.5) ** 2) * h], -1)
    path = path + n
    radii = h * (0.03 + 0.06 * np.sin(np.linspace(0.05, np.pi - 0.05, 11)) ** 1.5)
    # on the mouth, morphing with the upper lip (it follows the smile)
    moustache = tube(path, radii, color, segs=8, flat=0.7)
    b.morph["mouth"].append((moustache.translated(-b.world["mouth"]), follow_upper_lip(b, moustache), False))


def make_valquiria_hair(b: Builder, look: dict) -> None:
    h = b.h
    c = b.world["head"]
    color = srgb(look["hair"])

    def hairline(f):
        return np.radians(47 + 70 * (1 - np.cos(f)) / 2 + 14 * np.abs(np.sin(f)))
    b.add("hair", hair_cap(c, h * 1.05, hairline, color, 0.02), 0.4)
    # long hair down the back
    back = ellipsoid(c + np.array([0, -0.55, -0.42]) * h, np.array([0.95, 1.25, 0.55]) * h, color, rows=14, cols=20)
    b.add("hair", back, 0.45)
    # two braids over the shoulders, tied with red ribbons
    for sx in (1, -1):
        path = [c + np.array([sx * 0.82, -0.25, 0.05]) * h, c + np.array([sx * 1.05, -0.8, 0.25]) * h,
                c + np.array([sx * 1.1, -1.4, 0.42]) * h, c + np.array([sx * 1.08, -2.0, 0.5]) * h]
        pts = _spline(np.array(path), 18)
        radii = h * (0.16 - 0.05 * np.linspace(0, 1, 18)) * (0.75 + 0.25 * np.abs(np.sin(np.linspace(0, 6 * np.pi, 18))))
        b.add("hair", tube(pts, radii, color, segs=8), 0.45)
        b.add("hair", ellipsoid(pts[-1] + np.array([0, -0.02, 0]), np.array([0.16, 0.07, 0.16]) * h,
                                srgb(look["cape"]), rows=8, cols=12), 0.5)
    # the helmet: a silver dome with a gold band and two horns
    silver, gold = srgb(look["silver"]), srgb(look["gold"])
    tilt = rotation(x=-0.18)
    dome = hair_cap(np.zeros(3), h * 1.1, lambda f: np.full_like(f, np.radians(60)), silver, 0.0, rows=9, cols=32)
    dome = dome.transformed(_rot4(tilt)).translated(c + np.array([0, 0.06 * h, -0.02 * h]))
    b.add("hair", dome, 0.15)
    a = np.linspace(np.pi, 3 * np.pi, 33)    # the seam at the back
    ring = np.stack([np.sin(a) * np.sin(np.radians(60)), np.full_like(a, np.cos(np.radians(60))),
                     np.cos(a) * np.sin(np.radians(60))], -1) * h * 1.13
    ring = ring @ tilt.T + c + np.array([0, 0.06 * h, -0.02 * h])
    b.add("hair", tube(ring, 0.06 * h, gold, segs=8, caps=False), 0.2)
    for sx in (1, -1):
        horn = _spline(np.array([[sx * 0.85, 0.62, -0.05], [sx * 1.35, 0.8, -0.05], [sx * 1.6, 1.25, -0.1],
                                 [sx * 1.5, 1.7, -0.15]]) * h + c, 20)
        radii = h * np.linspace(0.2, 0.02, 20) ** 1.0
        b.add("hair", tube(horn, radii, srgb(look["horn"]), segs=9), 0.35)


def _dense(profile: list[tuple[float, float]], n: int = 48) -> list[tuple[float, float]]:
    """Resample a (y, r) profile (y falling) finely, so colour bands have crisp edges."""
    ys = np.array([y for y, _ in profile])
    rs = np.array([r for _, r in profile])
    fine = np.linspace(ys[0], ys[-1], count(n, len(profile)))
    return list(zip(fine, np.interp(-fine, -ys, rs)))


def _spline(points: np.ndarray, n: int) -> np.ndarray:
    """A Catmull-Rom curve through the points."""
    p = np.concatenate([points[:1] * 2 - points[1:2], points, points[-1:] * 2 - points[-2:-1]])
    out = []
    for s in np.linspace(0, len(points) - 1, n):
        i = min(int(s), len(points) - 2)
        t = s - i
        p0, p1, p2, p3 = p[i], p[i + 1], p[i + 2], p[i + 3]
        out.append(0.5 * (2 * p1 + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t * t
                          + (-p0 + 3 * p1 - 3 * p2 + p3) * t ** 3))
    return np.array(out)


# ---------------------------------------------------------------------------
# bodies


def make_limbs(b: Builder, upper, lower, hand, thigh, shin, shoe, cuff=None, hand_color=None, r_arm=0.06,
               r_leg=0.085) -> None:
    for side, sx in (("left", 1), ("right", -1)):
        s, e, w = b.world[f"shoulder_{side}"], b.world[f"elbow_{side}"], b.world[f"hand_{side}"]
        b.add(f"shoulder_{side}", ellipsoid(s + [-sx * 0.01, -0.01, 0], (r_arm * 1.08,) * 3, upper, rows=10, cols=14), 0.7)
        b.add(f"shoulder_{side}", tube([s, (s + e) / 2, e], [r_arm * 1.1, r_arm, r_arm * 0.9], upper), 0.7)
        b.add(f"elbow_{side}", tube([e, (e + w) / 2, w + [0, 0.02, 0]], [r_arm * 0.9, r_arm * 0.82, r_arm * 0.72],
                                    lower), 0.7)
        if cuff is not None:
            b.add(f"elbow_{side}", tube([w + [0, 0.045, 0], w + [0, 0.005, 0]], r_arm * 0.85, cuff, caps=False), 0.6,
                  two_sided=True)
        hc = hand_color if hand_color is not None else hand
        palm = ellipsoid(w + [0, -0.06, 0.005], (0.034, 0.062, 0.05), hc, rows=8, cols=12)
        fingers = [tube([w + [0, -0.09, z], w + [sx * -0.004, -0.125, z * 1.1], w + [sx * -0.012, -0.145, z * 1.1]],
                        0.0135, hc, segs=5) for z in (-0.03, -0.01, 0.01, 0.03)]
        thumb = tube([w + [sx * -0.012, -0.045, 0.035], w + [sx * -0.025, -0.07, 0.06], w + [sx * -0.03, -0.09, 0.065]],
                     0.014, hc, segs=5)
        b.add(f"hand_{side}", combine([palm, thumb] + fingers), 0.6)
        hip, knee, foot = b.world[f"leg_{side}"], b.world[f"knee_{side}"], b.world[f"foot_{side}"]
        if thigh is not None:
            b.add(f"leg_{side}", tube([hip + [0, 0.03, 0], (hip + knee) / 2, knee],
                                      [r_leg, r_leg * 0.92, r_leg * 0.8], thigh), 0.7)
        b.add(f"knee_{side}", tube([knee, (knee + foot) / 2, foot + [0, 0.02, 0]],
                                   [r_leg * 0.8, r_leg * 0.72, r_leg * 0.62], shin), 0.7)
        ground = -foot[1]

        def flat(d, g=ground):   # the sole sits on the floor
            return np.ones(d.shape[:-1])
        shoe_mesh = ellipsoid(foot + [0, -0.005, 0.045], (0.072, 0.06, 0.13), shoe, rows=12, cols=16)
        pts = shoe_mesh.positions.copy()
        pts[:, 1] = np.maximum(pts[:, 1], 0.002)
        b.add(f"foot_{side}", Mesh(pts, shoe_mesh.colors, shoe_mesh.indices), 0.3)


def make_giggio_body(b: Builder, look: dict) -> None:
    jacket, shirt, accent = srgb(look["jacket"]), srgb(look["shirt"]), srgb(look["accent"])
    t = b.world["torso"]
    profile = [(0.49, 0.03), (0.47, 0.09), (0.44, 0.15), (0.40, 0.2), (0.33, 0.235), (0.24, 0.255), (0.13, 0.275),
               (0.03, 0.28), (-0.05, 0.265), (-0.12, 0.22), (-0.16, 0.16)]

    dense = _dense(profile, 26)

    def radius(y):
        return np.interp(-np.asarray(y, float), [-p for p, _ in profile], [r for _, r in profile])

    def belly(y, f):
        return 0.07 * np.exp(-((y - 0.04) / 0.14) ** 2) * np.clip(np.cos(f), 0, 1) ** 2

    def surface(y, f, lift):
        """A point on the torso's surface (torso-local height y, angle f), lifted off it."""
        r = radius(y) + lift
        return np.stack([r * np.sin(f), y, r * np.cos(f) * 0.82 + belly(y, f) + lift * 0.2], -1) + t

    b.add("torso", lathe(dense, jacket, cols=40, scale_z=0.82, center=t, z_shift=belly), 0.75)
    # the shirt front, a V that widens to the collar, and the cummerbund, as
    # separate skins on the coat so their edges stay crisp at any distance
    ys = np.linspace(0.085, 0.47, 14)[:, None]
    half = np.arcsin(np.clip(0.2 + 0.33 * (ys - 0.085) / 0.385, 0, 0.95))
    f = np.linspace(-1, 1, 9)[None, :] * half
    b.add("torso", grid(surface(ys * np.ones_like(f), f, 0.004)[::-1], shirt), 0.55)
    band_y = np.linspace(0.095, -0.025, 5)[:, None]
    fa = np.linspace(0, 2 * np.pi, 41)[None, :]
    band = surface(band_y * np.ones_like(fa), fa * np.ones_like(band_y), 0.006)
    b.add("torso", grid(band, accent), 0.45, two_sided=True)
    for y in (0.18, 0.26, 0.34):
        b.add("torso", ellipsoid(surface(np.array(y), np.array(0.0), 0.008), (0.012,) * 3, srgb((0.1, 0.1, 0.1)),
                                 rows=6, cols=8), 0.3)
    # collar and bow tie
    n = b.world["neck"]
    b.add("neck", lathe([(0.1, 0.058), (-0.02, 0.06), (-0.06, 0.05)], srgb(look["skin"]) * 0.95, cols=20,
                        center=n), 0.7)
    b.add("neck", lathe([(0.01, 0.078), (-0.03, 0.085), (-0.05, 0.07)], shirt, cols=24, center=n), 0.6, two_sided=True)
    for sx in (1, -1):
        wing = ellipsoid(n + [sx * 0.045, -0.02, 0.085], (0.045, 0.03, 0.018), accent, rows=8, cols=12,
                         rotation=rotation(z=sx * 0.15))
        b.add("neck", wing, 0.5)
    b.add("neck", ellipsoid(n + [0, -0.02, 0.092], (0.018, 0.02, 0.015), accent * 0.8, rows=6, cols=10), 0.5)
    # pelvis and the coat tails
    h = b.world["hips"]
    b.add("hips", ellipsoid(h + [0, 0.0, 0], (0.2, 0.14, 0.17), srgb(look["trousers"]), rows=10, cols=16), 0.8)
    for sx in (1, -1):
        tail = tube([h + [sx * 0.07, 0.05, -0.16], h + [sx * 0.09, -0.15, -0.18], h + [sx * 0.1, -0.3, -0.16]],
                    [0.06, 0.05, 0.03], jacket, segs=10, flat=0.35)
        b.add("hips", tail, 0.7)
    glove = srgb(look["glove"])
    make_limbs(b, jacket, jacket, glove, srgb(look["trousers"]), srgb(look["trousers"]), srgb(look["shoes"]),
               cuff=shirt, hand_color=glove, r_arm=0.062, r_leg=0.085)


def make_valquiria_body(b: Builder, look: dict) -> None:
    gown, gold, silver, cape = srgb(look["gown"]), srgb(look["gold"]), srgb(look["silver"]), srgb(look["cape"])
    skin = srgb(look["skin"])
    t = b.world["torso"]
    profile = [(0.47, 0.03), (0.45, 0.08), (0.42, 0.14), (0.37, 0.19), (0.29, 0.2), (0.2, 0.185), (0.1, 0.16),
               (0.02, 0.15), (-0.06, 0.16), (-0.12, 0.17)]

    def colors(p, f):
        y = p[..., 1] - t[1]
        out = np.broadcast_to(gown, p.shape).copy()
        out[(y > 0.0) & (y < 0.05)] = gold
        out[y > 0.36] = skin
        return out

    b.add("torso", lathe(_dense(profile, 20), gown, cols=32, scale_z=0.8, center=t, color_fn=colors), 0.8)
    for sx in (1, -1):    # the breastplate
        cup = ellipsoid(t + [sx * 0.075, 0.25, 0.115], (0.075, 0.07, 0.06), gold, rows=10, cols=14,
                        shape=lambda d: 1 + 0.25 * np.clip(d[..., 2], 0, 1) ** 4)
        b.add("torso", cup, 0.15)
    # a red cape from the shoulders to the floor, behind
    rows, cols = 14, 16
    ys = np.linspace(0.4, -t[1] + 0.05, rows)[:, None]
    u = np.linspace(-1, 1, cols)[None, :]
    width = 0.2 + 0.22 * (0.4 - ys) / (0.4 - ys.min())
    z = -0.15 - 0.12 * (0.4 - ys) / (0.4 - ys.min()) - 0.05 * np.cos(u * np.pi / 2) \
        + 0.025 * np.sin(u * 7) * (0.4 - ys) / (0.4 - ys.min())
    p = np.stack([u * width, ys * np.ones_like(u), z * np.ones_like(u)], -1) + t
    b.add("torso", grid(p, cape), 0.5, two_sided=True)
    # neck
    n = b.world["neck"]
    b.add("neck", lathe([(0.11, 0.05), (-0.02, 0.052), (-0.07, 0.06)], skin, cols=20, center=n), 0.7)
    b.add("neck", tube([n + [0.0, -0.045, 0.0] + 0.06 * np.array([np.sin(a), 0, np.cos(a)]) for a in
                        np.linspace(0, 2 * np.pi, 25)], 0.012, gold, segs=6, caps=False), 0.2)
    # the skirt, a bell with folds and a gold hem
    h = b.world["hips"]
    bottom = -h[1] + 0.035
    ys = np.linspace(0.12, bottom, count(16))
    prof = [(y, 0.16 + 0.26 * ((0.12 - y) / (0.12 - bottom)) ** 1.4) for y in ys]

    def skirt_colors(p, f):
        y = p[..., 1] - h[1]
        out = np.broadcast_to(gown * 0.85, p.shape).copy()
        out[y < bottom + 0.07] = gold
        out[(y > 0.06)] = gold
        return out

    skirt = lathe(prof, gown, cols=36, scale_z=0.9, center=h, color_fn=skirt_colors)
    pts = skirt.positions.copy()
    rel = pts - h
    ang = np.arctan2(rel[:, 0], rel[:, 2])
    depth = np.clip((0.12 - rel[:, 1]) / (0.12 - bottom), 0, 1)
    pts[:, [0, 2]] = h[[0, 2]] + rel[:, [0, 2]] * (1 + 0.06 * depth * np.sin(ang * 11))[:, None]
    b.add("hips", Mesh(pts, skirt.colors, skirt.indices), 0.85)
    # legs in dark tights: hidden by the gown, seen when she kneels or jumps
    make_limbs(b, silver, skin, skin, gown * 0.6, gown * 0.6, srgb(look["boots"]), cuff=gold, r_arm=0.05, r_leg=0.07)


# ---------------------------------------------------------------------------
# body clips


def quat(rx: float = 0.0, ry: float = 0.0, rz: float = 0.0) -> np.ndarray:
    """Rotation Y·X·Z (the rig's order) as a glTF quaternion (x, y, z, w)."""
    m = rotation(rx, ry, rz)
    w = math.sqrt(max(0.0, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    if w > 1e-6:
        return np.array([(m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w), w])
    x = math.sqrt(max(0.0, 1 + m[0, 0] - m[1, 1] - m[2, 2])) / 2
    return np.array([x, (m[0, 1] + m[1, 0]) / (4 * x), (m[0, 2] + m[2, 0]) / (4 * x), (m[2, 1] - m[1, 2]) / (4 * x)])


class ClipBuilder:
    """Keyframes as functions of time, sampled into glTF channels."""

    def __init__(self, b: Builder):
        self.neutral = {n.name: np.array(n.translation) for n in b.rig.nodes}

    def sampled(self, duration: float, rate: float, rotations: dict, translations: dict | None = None):
        """rotations: node -> f(t) giving (rx, ry, rz); translations: node -> f(t) giving an offset.
        Sampled densely with LINEAR interpolation (slerp between keys)."""
        times = np.linspace(0, duration, int(round(duration * rate)) + 1)
        channels = []
        for node, fn in rotations.items():
            channels.append((node, "rotation", "LINEAR", times, np.array([quat(*fn(t)) for t in times])))
        for node, fn in (translations or {}).items():
            channels.append((node, "translation", "LINEAR", times,
                             np.array([self.neutral[node] + np.asarray(fn(t)) for t in times])))
        return channels

    def keyed(self, keys: dict, translations: dict | None = None):
        """Sparse keys eased with CUBICSPLINE and flat tangents (ease in, ease out):
        keys: node -> [(t, (rx, ry, rz)), ...]; translations: node -> [(t, offset), ...]."""
        channels = []
        for node, ks in keys.items():
            times = np.array([k[0] for k in ks], float)
            vals = [quat(*k[1]) for k in ks]
            for i in range(1, len(vals)):    # keep consecutive quaternions in one hemisphere
                if vals[i] @ vals[i - 1] < 0:
                    vals[i] = -vals[i]
            v = np.array(vals)
            out = np.stack([np.zeros_like(v), v, np.zeros_like(v)], 1).reshape(-1, 4)
            channels.append((node, "rotation", "CUBICSPLINE", times, out))
        for node, ks in (translations or {}).items():
            times = np.array([k[0] for k in ks], float)
            v = np.array([self.neutral[node] + np.asarray(k[1], float) for k in ks])
            out = np.stack([np.zeros_like(v), v, np.zeros_like(v)], 1).reshape(-1, 3)
            channels.append((node, "translation", "CUBICSPLINE", times, out))
        return channels


def clips(b: Builder) -> list[tuple[str, list, dict]]:
    cb = ClipBuilder(b)
    s = math.sin
    tau = 2 * math.pi
    out = []
    # idle: weight shifting from foot to foot, breathing shoulders, arms relaxed
    out.append(("idle", cb.sampled(4.0, 6, {
        "hips": lambda t: (0, 0.04 * s(tau * t / 4), 0.025 * s(tau * t / 4)),
        "torso": lambda t: (0.02 * s(tau * t / 2), -0.03 * s(tau * t / 4), -0.03 * s(tau * t / 4)),
        "shoulder_left": lambda t: (-0.08, 0, 0.13 + 0.03 * s(tau * t / 2)),
        "shoulder_right": lambda t: (-0.08, 0, -0.13 - 0.03 * s(tau * t / 2)),
        "elbow_left": lambda t: (-0.25 - 0.04 * s(tau * t / 4), 0, 0),
        "elbow_right": lambda t: (-0.25 + 0.04 * s(tau * t / 4), 0, 0),
        "leg_left": lambda t: (0, 0, -0.025 * s(tau * t / 4)),
        "leg_right": lambda t: (0, 0, -0.025 * s(tau * t / 4)),
    }), {"loop": True, "fade": 0.5}))
    # bow: right hand to the belly, left arm out, a deep bow from the waist
    k = [0, 0.7, 1.5, 2.4]
    out.append(("bow", cb.keyed({
        "torso": [(k[0], (0, 0, 0)), (k[1], (0.75, 0, 0)), (k[2], (0.75, 0, 0)), (k[3], (0, 0, 0))],
        "hips": [(k[0], (0, 0, 0)), (k[1], (0.2, 0, 0)), (k[2], (0.2, 0, 0)), (k[3], (0, 0, 0))],
        "shoulder_right": [(k[0], (-0.08, 0, -0.13)), (k[1], (-0.7, 0, 0.25)), (k[2], (-0.7, 0, 0.25)),
                           (k[3], (-0.08, 0, -0.13))],
        "elbow_right": [(k[0], (-0.25, 0, 0)), (k[1], (-1.7, 0, 0)), (k[2], (-1.7, 0, 0)), (k[3], (-0.25, 0, 0))],
        "shoulder_left": [(k[0], (-0.08, 0, 0.13)), (k[1], (0.1, 0, 0.9)), (k[2], (0.1, 0, 0.9)),
                          (k[3], (-0.08, 0, 0.13))],
        "elbow_left": [(k[0], (-0.25, 0, 0)), (k[1], (-0.2, 0, 0)), (k[2], (-0.2, 0, 0)), (k[3], (-0.25, 0, 0))],
    }), {"loop": False, "fade": 0.3}))
    # open arms: the singer's pose, arms wide and a little forward, breathing
    out.append(("open_arms", cb.sampled(4.0, 6, {
        "shoulder_left": lambda t: (-0.45, 0, 1.05 + 0.05 * s(tau * t / 4)),
        "shoulder_right": lambda t: (-0.45, 0, -1.05 - 0.05 * s(tau * t / 4)),
        "elbow_left": lambda t: (-0.35, 0, 0.25),
        "elbow_right": lambda t: (-0.35, 0, -0.25),
        "torso": lambda t: (-0.06 + 0.02 * s(tau * t / 4), 0, 0),
    }), {"loop": True, "fade": 0.6}))
    # dance: a bouncy two-step at 120 beats a minute
    out.append(("dance", cb.sampled(2.0, 12, {
        "hips": lambda t: (0, 0.25 * s(tau * t / 2), 0.06 * s(tau * t / 2)),
        "torso": lambda t: (0.05, -0.35 * s(tau * t / 2), -0.1 * s(tau * t / 2)),
        "shoulder_left": lambda t: (-0.9 - 0.5 * s(tau * t / 2), 0, 0.5),
        "shoulder_right": lambda t: (-0.9 + 0.5 * s(tau * t / 2), 0, -0.5),
        "elbow_left": lambda t: (-1.3, 0, 0),
        "elbow_right": lambda t: (-1.3, 0, 0),
        "leg_left": lambda t: (-0.35 * max(0.0, s(tau * t / 2)), 0, 0),
        "knee_left": lambda t: (0.6 * max(0.0, s(tau * t / 2)), 0, 0),
        "leg_right": lambda t: (-0.35 * max(0.0, -s(tau * t / 2)), 0, 0),
        "knee_right": lambda t: (0.6 * max(0.0, -s(tau * t / 2)), 0, 0),
    }, {"hips": lambda t: (0.05 * s(tau * t / 2), -0.03 * abs(s(tau * t)), 0)}), {"loop": True, "fade": 0.3}))
    # tap: the right toe tapping the beat, hands on the hips
    out.append(("tap", cb.sampled(1.0, 20, {
        "foot_right": lambda t: (-0.45 * max(0.0, s(tau * t)) ** 0.7, 0, 0),
        "knee_right": lambda t: (0.12 * max(0.0, s(tau * t)), 0, 0),
        "shoulder_left": lambda t: (0.15, 0, 0.6), "shoulder_right": lambda t: (0.15, 0, -0.6),
        "elbow_left": lambda t: (-0.5, 0, -1.3), "elbow_right": lambda t: (-0.5, 0, 1.3),
        "torso": lambda t: (0, 0, 0.03 * s(tau * t)),
    }), {"loop": True, "fade": 0.25}))
    # jump: crouch, leap with the arms up, land, recover
    out.append(("jump", cb.keyed({
        "leg_left": [(0, (0, 0, 0)), (0.3, (-0.7, 0, 0)), (0.55, (0, 0, 0.1)), (0.9, (-0.6, 0, 0)), (1.3, (0, 0, 0))],
        "leg_right": [(0, (0, 0, 0)), (0.3, (-0.7, 0, 0)), (0.55, (0, 0, -0.1)), (0.9, (-0.6, 0, 0)),
                      (1.3, (0, 0, 0))],
        "knee_left": [(0, (0, 0, 0)), (0.3, (1.2, 0, 0)), (0.55, (0.2, 0, 0)), (0.9, (1.0, 0, 0)), (1.3, (0, 0, 0))],
        "knee_right": [(0, (0, 0, 0)), (0.3, (1.2, 0, 0)), (0.55, (0.2, 0, 0)), (0.9, (1.0, 0, 0)), (1.3, (0, 0, 0))],
        "foot_left": [(0, (0, 0, 0)), (0.3, (-0.5, 0, 0)), (0.55, (0.3, 0, 0)), (0.9, (-0.4, 0, 0)), (1.3, (0, 0, 0))],
        "foot_right": [(0, (0, 0, 0)), (0.3, (-0.5, 0, 0)), (0.55, (0.3, 0, 0)), (0.9, (-0.4, 0, 0)),
                       (1.3, (0, 0, 0))],
        "torso": [(0, (0, 0, 0)), (0.3, (0.45, 0, 0)), (0.55, (-0.1, 0, 0)), (0.9, (0.35, 0, 0)), (1.3, (0, 0, 0))],
        "shoulder_left": [(0, (-0.08, 0, 0.13)), (0.3, (0.5, 0, 0.2)), (0.55, (-0.2, 0, 2.6)), (0.9, (-0.6, 0, 0.6)),
                          (1.3, (-0.08, 0, 0.13))],
        "shoulder_right": [(0, (-0.08, 0, -0.13)), (0.3, (0.5, 0, -0.2)), (0.55, (-0.2, 0, -2.6)),
                           (0.9, (-0.6, 0, -0.6)), (1.3, (-0.08, 0, -0.13))],
    }, {"hips": [(0, (0, 0, 0)), (0.3, (0, -0.14, 0.02)), (0.55, (0, 0.3, 0)), (0.9, (0, -0.12, 0.02)),
                 (1.3, (0, 0, 0))]}), {"loop": False, "fade": 0.15}))
    # kneel: down on the right knee, a hand on the heart, the other arm out; hold; rise
    leg = b.world["hips"][1] - b.world["knee_left"][1]
    drop = -(leg * 0.85)
    k = [0, 0.9, 2.6, 3.6]

    def held(a, bb):
        return [(k[0], a), (k[1], bb), (k[2], bb), (k[3], a)]
    out.append(("kneel", cb.keyed({
        "leg_left": held((0, 0, 0), (-1.45, 0, 0.05)), "knee_left": held((0, 0, 0), (1.5, 0, 0)),
        "leg_right": held((0, 0, 0), (0.1, 0, -0.05)), "knee_right": held((0, 0, 0), (1.45, 0, 0)),
        "foot_right": held((0, 0, 0), (-0.3, 0, 0)),
        "torso": held((0, 0, 0), (0.15, 0, 0)),
        "shoulder_right": held((-0.08, 0, -0.13), (-0.9, 0, 0.3)), "elbow_right": held((-0.25, 0, 0), (-1.9, 0, 0)),
        "shoulder_left": held((-0.08, 0, 0.13), (-0.8, 0, 0.95)), "elbow_left": held((-0.25, 0, 0), (-0.2, 0, 0)),
    }, {"hips": held((0, 0, 0), (0, drop, -0.05))}), {"loop": False, "fade": 0.3}))
    return out


# ---------------------------------------------------------------------------


# The far level of detail (<name>.far.glb): the same singer with about half
# the triangles, drawn when the faces are small on screen. On llvmpipe the
# triangle count, not the pixel count, is most of a frame.
FAR_DETAIL = 0.55


def build(key: str, level: float = 1.0) -> GlbWriter:
    b = Builder(key)
    look = LOOKS[key]
    with detail(level):
        make_head(b, look)
        if key == "giggio":
            make_giggio_hair(b, look)
            make_giggio_body(b, look)
        else:
            make_valquiria_hair(b, look)
            make_valquiria_body(b, look)
    w = GlbWriter()
    for node in b.rig.nodes:
        w.add_node(node.name, node.parent, node.translation, node.rotation, node.scale)
    targets = tuple(t for n, t in b.rig.morph_targets if n == "mouth")
    for node in b.rig.node_names:
        prims = []
        for mesh, offsets, two_sided in b.morph.get(node, []):
            prims.append(MeshData(mesh.positions, mesh.normals, mesh.indices, mesh.colors,
                                  {k: offsets[k] for k in targets}, roughness=0.45, double_sided=two_sided))
        by_material: dict[tuple[float, bool], list[Mesh]] = {}
        for mesh, material in b.parts.get(node, []):
            by_material.setdefault(material, []).append(mesh)
        for (rough, two_sided), meshes in by_material.items():
            m = combine(meshes)
            prims.append(MeshData(m.positions, m.normals, m.indices, m.colors, roughness=rough,
                                  double_sided=two_sided))
        if prims:
            w.set_mesh(node, f"{node}_mesh", prims, targets if node in b.morph else ())
    for name, channels, extras in clips(b):
        w.add_animation(name, channels, extras)
    return w


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("actors", nargs="*", default=list(LOOKS))
    args = parser.parse_args(argv)
    for key in args.actors:
        for name, level in ((f"{key}.glb", 1.0), (f"{key}.far.glb", FAR_DETAIL)):
            path = ROOT / "actors" / key / name
            build(key, level).save(path)
            print(f"wrote {path.relative_to(ROOT)} ({path.stat().st_size // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
