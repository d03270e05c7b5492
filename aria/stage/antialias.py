"""Antialiasing a CPU rasteriser can afford: smooth lines over the actors'
silhouettes.

On llvmpipe every full-screen pass is expensive: one texel read per pixel
of a 1280×720 frame costs about 10 ms of CPU (so FXAA, which reads five to
nine, costs more than the whole stage), and 4× multisampling quadruples the
clear, the depth test and the resolve. Aliasing shows where a surface ends
against what lies behind it, so only there: each frame the edges between a
triangle that faces the camera and one that faces away are found with numpy from the vertices already posed on the
CPU, and drawn as lines in the surface's colour, blended over the frame with
the depth test on: plain lines three pixels wide whose fragment shader knows
both ends, so each pixel's alpha is its coverage by a one-pixel line along the
edge (GL's smooth lines cost llvmpipe more: 3.6 against 3.0 ms CPU for the
outline pass of the bench frame). The line's outer half covers the
stair-stepped border pixels in proportion to their coverage. The set, drawn
once per camera into a cached image, is multisampled there (:class:`aria.stage.renderer.Renderer`).
A multisampled framebuffer (a GPU's, or ``--samples 4``) needs neither."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EdgeTable:
    """Every edge of a triangle list once, with the triangles on either side."""

    vertices: np.ndarray      # (e, 2) vertex indices, uint32 (a line index buffer)
    faces: np.ndarray         # (e, 2) triangle indices; −1 where an edge borders one triangle only
    corners: np.ndarray       # (3, t) the triangles' vertex indices, corner by corner
    shared: np.ndarray        # indices of the edges between two triangles
    shared_faces: np.ndarray  # (2, s) the two triangles of each shared edge (contiguous rows: gathered per frame)
    shared_vertices: np.ndarray   # (s, 2) the shared edges' vertex indices


def edge_table(triangles: np.ndarray) -> EdgeTable:
    """The edges of ``triangles`` ((t, 3) vertex indices), shared ones once.
    Edges are keyed by vertex index, so seams of split vertices count as
    borders; where more than two triangles meet, the first two are kept."""
    tris = np.asarray(triangles, np.int64).reshape(-1, 3)
    pairs = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    face = np.tile(np.arange(len(tris)), 3)
    pairs.sort(axis=1)
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    pairs, face = pairs[order], face[order]
    first = np.ones(len(pairs), bool)
    first[1:] = np.any(pairs[1:] != pairs[:-1], axis=1)
    starts = np.nonzero(first)[0]
    second = np.full(len(starts), -1, np.int64)
    shared = np.append(starts[1:], len(pairs)) - starts > 1
    second[shared] = face[starts[shared] + 1]
    faces = np.stack([face[starts], second], 1)
    vertices = pairs[starts].astype(np.uint32)
    shared_edges = np.nonzero(second >= 0)[0]
    return EdgeTable(vertices, faces, np.ascontiguousarray(tris.T.astype(np.intp)), shared_edges,
                     np.ascontiguousarray(faces[shared_edges].T), vertices[shared_edges])


def silhouette(positions: np.ndarray, triangles: np.ndarray, table: EdgeTable, eye: np.ndarray) -> np.ndarray:
    """(k, 2) vertex indices of the edges on the outline seen from ``eye``:
    between a front- and a back-facing triangle. Borders (edges of one
    triangle) are left out: most are seams inside a surface, and a shell's
    rim seen from behind would be drawn in its front's colour."""
    x, y, z = (np.ascontiguousarray(positions[:, k]) for k in range(3))
    i0, i1, i2 = table.corners
    ax, ay, az = x[i0], y[i0], z[i0]
    ux, uy, uz = x[i1] - ax, y[i1] - ay, z[i1] - az
    vx, vy, vz = x[i2] - ax, y[i2] - ay, z[i2] - az
    # (u × v) · (eye − a) > 0: the triangle faces the eye
    ex, ey, ez = eye[0] - ax, eye[1] - ay, eye[2] - az
    front = (uy * vz - uz * vy) * ex + (uz * vx - ux * vz) * ey + (ux * vy - uy * vx) * ez > 0
    first, second = table.shared_faces
    return table.shared_vertices[front[first] != front[second]]


LINE_FLOATS = 16     # position, normal, colour, material, the other end, which end


def outline_lines(lines: np.ndarray, vertices: np.ndarray, attributes: np.ndarray) -> np.ndarray:
    """The vertex data of the silhouette edges ``lines`` ((k, 2) vertex
    indices) drawn as lines, (2k, 16) float32: each end has its posed
    ``vertices`` (position, normal), its static ``attributes`` (colour,
    material), the other end's position and +1 (first end) or -1. With both
    ends, the ``outline`` shader (aria.stage.shading) gives every fragment of
    a plain wide line its coverage by a one-pixel line along the edge: one
    primitive per edge, where llvmpipe draws a smooth line as two triangles
    through its slow path."""
    ends = lines.reshape(-1)
    others = lines[:, ::-1].reshape(-1)
    out = np.empty((len(ends), LINE_FLOATS), np.float32)
    out[:, 0:6] = vertices[ends]
    out[:, 6:12] = attributes[ends]
    out[:, 12:15] = vertices[others, :3]
    out[0::2, 15] = 1.0
    out[1::2, 15] = -1.0
    return out
