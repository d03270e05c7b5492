"""The stage's look, measured in real offscreen EGL frames: antialiased
outlines, the actors' shadows on the floor, the rim light."""

from __future__ import annotations

import numpy as np
import pytest

from aria.stage.antialias import edge_table, silhouette
from aria.stage.offscreen import OffscreenStage
from stage_helpers import changed, vector

SIZE = (320, 240)


def neutral(actor):
    return actor.rig.pose(vector(actor))


@pytest.fixture(scope="module")
def bare(ctx, giggio):
    """Giggio on a plain background (no set), plain framebuffer, lit per vertex."""
    stage = OffscreenStage([giggio], size=SIZE, samples=0, ctx=ctx, scenery=False)
    yield stage
    stage.release()


def test_edge_table_and_silhouette_of_a_tetrahedron():
    # outward-wound tetrahedron: 6 edges, each between two faces
    tris = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    table = edge_table(tris)
    assert len(table.vertices) == 6 and np.all(table.faces >= 0)
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    # from high above, inside the x > 0, y > 0 quarter, only the slanted face (1, 2, 3)
    # faces the eye (the base and the faces in the planes x = 0 and y = 0 face away)
    eye = np.array([0.25, 0.25, 10.0])
    outline = {tuple(sorted(e)) for e in silhouette(points, tris, table, eye).tolist()}
    assert outline == {(1, 2), (1, 3), (2, 3)}
    # from below the base only the base faces the eye: the outline is its rim
    outline = {tuple(sorted(e)) for e in silhouette(points, tris, table, np.array([0.2, 0.2, -10.0])).tolist()}
    assert outline == {(0, 1), (1, 2), (0, 2)}
    # an open border (a lone triangle) is no outline
    lone = edge_table(np.array([[0, 1, 2]]))
    assert np.all(lone.faces[:, 1] == -1) and len(silhouette(points, [[0, 1, 2]], lone, eye)) == 0


def test_outlines_blend_the_silhouette_into_the_background(bare, giggio):
    pose = [neutral(giggio)]
    bare.renderer.antialias = False
    sharp = bare.render_poses(["Giggio"], pose)
    bare.renderer.antialias = True
    smooth = bare.render_poses(["Giggio"], pose)
    background = sharp[0, 0].astype(int)
    actor = np.abs(sharp.astype(int) - background).max(axis=2) > 0
    # without antialiasing the actor's border pixels are plain actor colour; with it the
    # pixels just outside take a blend: partly the background, partly the actor
    grown = np.abs(smooth.astype(int) - background).max(axis=2) > 0
    halo = grown & ~actor
    assert halo.sum() > 150, "the outline covers pixels outside the hard silhouette"
    outside = np.abs(smooth[halo].astype(int) - background).max(axis=1)
    inside_max = np.abs(sharp[actor].astype(int) - background).max(axis=1)
    assert np.median(outside) < np.median(inside_max) * 0.7, "partial coverage, not a solid line"
    # nothing changes away from edges: every change lies within two pixels of a
    # colour step of the sharp frame (the outer silhouette, an arm before the body)
    diff = changed(smooth, sharp, threshold=4)
    edges = np.zeros_like(diff)
    for axis in (0, 1):
        step = np.abs(np.diff(sharp.astype(int), axis=axis)).max(axis=2) > 6
        pad = [(0, 0), (0, 0)]
        pad[axis] = (0, 1)
        edges |= np.pad(step, pad)
        pad[axis] = (1, 0)
        edges |= np.pad(step, pad)
    near = edges.copy()
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            near |= np.roll(edges, (dy, dx), (0, 1))
    assert diff.sum() > 150 and (diff & ~near).sum() < 0.05 * diff.sum()


def test_a_multisampled_frame_draws_no_outlines(ctx, giggio):
    pose = [neutral(giggio)]
    with OffscreenStage([giggio], size=SIZE, samples=4, ctx=ctx, scenery=False) as stage:
        with_outlines = stage.render_poses(["Giggio"], pose)
        stage.renderer.antialias = False
        without = stage.render_poses(["Giggio"], pose)
    assert np.array_equal(with_outlines, without)
