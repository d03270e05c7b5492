"""The stage's look, measured in real offscreen EGL frames: antialiased
outlines, the actors' shadows on the floor, the rim light."""

from __future__ import annotations

import numpy as np
import pytest

from aria.stage.antialias import edge_table, silhouette
from aria.stage.offscreen import OffscreenStage
from aria.stage.shadows import CASTER_RADII, REACH, caster_nodes, floor_rects
from aria.stage.scene import Light, Lights, Placement, StageLayout, default_cameras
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


def _luma(image: np.ndarray) -> np.ndarray:
    return image.astype(float) @ [0.3, 0.59, 0.11]


def _floor_box(stage, point, half: int = 4) -> tuple[slice, slice]:
    x, y = stage.camera("wide").project(np.asarray(point, float), stage.size)
    return slice(int(y) - half, int(y) + half + 1), slice(int(x) - half, int(x) + half + 1)


def test_the_actor_darkens_the_floor_under_it_and_casts_away_from_the_key(ctx, giggio):
    layout = StageLayout({"Giggio": Placement(0.0)}, default_cameras({"Giggio": Placement(0.0)}))
    with OffscreenStage([giggio], size=SIZE, samples=0, ctx=ctx, layout=layout) as stage:
        lit = _luma(stage.render_poses(["Giggio"], [neutral(giggio)], "wide"))
        feet = stage.renderer.world_position("Giggio", "foot_left")
        torso = stage.renderer.world_position("Giggio", "torso")
    light = np.asarray(layout.lights.spot_position) - torso
    light /= np.linalg.norm(light)
    with OffscreenStage([], size=SIZE, samples=0, ctx=ctx, layout=layout) as empty:
        bare = _luma(empty.render_poses([], [], "wide"))
    # just in front of the feet: the contact shadow
    front = _floor_box(stage, [feet[0], 0.0, feet[2] + 0.16])
    assert lit[front].mean() < 0.8 * bare[front].mean()
    # far off in the wings nothing changes
    wings = _floor_box(stage, [-2.6, 0.0, 1.5])
    assert abs(lit[wings].mean() - bare[wings].mean()) < 1.0
    # the key's shadow falls on the side away from the spot, not towards it
    # (where the torso's centre meets the floor along the ray from the spot, and the mirror point)
    shadow = torso - light * torso[1] / light[1]
    behind = _floor_box(stage, shadow)
    before = _floor_box(stage, 2 * np.array([torso[0], 0.0, torso[2]]) - shadow)
    assert lit[behind].mean() < 0.85 * bare[behind].mean()
    assert lit[before].mean() > 0.95 * bare[before].mean()


def test_the_rim_light_brightens_the_silhouette_more_than_the_middle(ctx, giggio):
    place = {"Giggio": Placement(0.0)}
    dark = Lights(rim=Light(Lights().rim.direction, (0.0, 0.0, 0.0)))
    frames = []
    for lights in (dark, Lights()):
        layout = StageLayout(place, default_cameras(place), lights)
        with OffscreenStage([giggio], size=SIZE, samples=0, ctx=ctx, layout=layout, scenery=False,
                            antialias=False) as stage:
            frames.append(stage.render_poses(["Giggio"], [neutral(giggio)]))
    without, with_rim = frames
    actor = np.abs(without.astype(int) - without[0, 0].astype(int)).max(axis=2) > 0
    inside = actor.copy()
    for _ in range(2):      # two pixels in from the silhouette
        inside &= np.roll(inside, 1, 0) & np.roll(inside, -1, 0) & np.roll(inside, 1, 1) & np.roll(inside, -1, 1)
    rim = actor & ~inside
    middle = inside.copy()
    for _ in range(5):
        middle &= np.roll(middle, 1, 0) & np.roll(middle, -1, 0) & np.roll(middle, 1, 1) & np.roll(middle, -1, 1)
    gain = _luma(with_rim) - _luma(without)
    assert gain[rim].mean() > 6.0
    assert gain[rim].mean() > 3.0 * max(gain[middle].mean(), 0.5)


def test_shadow_casters_and_the_floor_rectangles_they_need():
    nodes, radii = caster_nodes(["root", "hips", "cape", "head"])
    assert nodes.tolist() == [1, 3] and radii.tolist() == [CASTER_RADII["hips"], CASTER_RADII["head"]]
    assert caster_nodes(["Armature", "Spine"])[0].tolist() == [0], "an unknown rig casts one sphere"
    spheres = np.array([[0.0, 1.0, 0.0, 0.2], [0.0, 0.05, 0.0, 0.07]])
    light = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)        # from the front, 45 degrees up
    high, foot = floor_rects(spheres, light)
    # the foot's occlusion circle round it; the high sphere's shadow 1 m upstage, stretched
    # along the light by the ray's slant (1 / sin 45 degrees), and no occlusion (too high)
    circle = np.sqrt((REACH * 0.07) ** 2 - 0.05 ** 2)
    assert np.allclose(foot[[0, 2]], [-circle, circle]) and foot[1] <= -circle and foot[3] >= circle
    across = 1.2 * 0.2 + 0.07 * np.sqrt(2)
    assert np.allclose(high, [-across, -1.0 - across * np.sqrt(2), across, -1.0 + across * np.sqrt(2)])
