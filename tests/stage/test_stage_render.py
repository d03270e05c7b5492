"""Offscreen rendering through EGL on llvmpipe, measured by image regions."""

from __future__ import annotations

import numpy as np
import pytest

from aria.stage.offscreen import OffscreenStage, save_png
from aria.stage.scene import Placement, StageLayout, default_cameras, default_layout
from stage_helpers import changed, vector

FACE = (200, 200)


@pytest.fixture(scope="module")
def duo(ctx, giggio, valquiria):
    stage = OffscreenStage([giggio, valquiria], size=(240, 180), samples=0, ctx=ctx)
    yield stage
    stage.release()


@pytest.fixture(scope="module")
def face(ctx, giggio):
    """Giggio alone, for face close-ups (no scenery: a plain background)."""
    stage = OffscreenStage([giggio], size=FACE, samples=0, ctx=ctx, scenery=False)
    stage.renderer.far_below_px = 0       # the full-detail model, even this small
    yield stage
    stage.release()


def neutral(actor):
    return actor.rig.pose(vector(actor))


def _box_around(stage, actor: str, node: str, camera: str, radius_m: float) -> tuple[slice, slice]:
    """The image box covering a sphere of ``radius_m`` around a node."""
    cam = stage.camera(camera)
    center = stage.renderer.world_position(actor, node)
    right = np.cross(np.asarray(cam.target) - np.asarray(cam.eye), [0, 1, 0])
    right /= np.linalg.norm(right)
    c = cam.project(center, stage.size)
    edge = cam.project(center + right * radius_m, stage.size)
    r = abs(edge[0] - c[0])
    h, w = stage.size[1], stage.size[0]
    return (slice(max(0, int(c[1] - r)), min(h, int(c[1] + r) + 1)),
            slice(max(0, int(c[0] - r)), min(w, int(c[0] + r) + 1)))


def test_image_is_an_rgb_array_top_row_first(duo, giggio, valquiria, tmp_path):
    image = duo.render_poses(["Giggio", "Valquiria"], [neutral(giggio), neutral(valquiria)])
    assert image.shape == (180, 240, 3) and image.dtype == np.uint8
    # the floor is at the bottom of the picture, the night sky at the top: warm below, blue above
    top, bottom = image[:20].reshape(-1, 3).mean(0), image[-15:].reshape(-1, 3).mean(0)
    assert top[2] > top[0] and bottom[0] > bottom[2]
    path = tmp_path / "frame.png"
    save_png(path, image)
    import imageio.v3 as iio
    assert np.array_equal(iio.imread(path), image)


def test_each_actor_appears_where_it_is_placed(ctx, giggio):
    size = (240, 160)
    empty_layout = StageLayout({}, default_cameras({"a": Placement(-1.0), "b": Placement(1.0)}))
    with OffscreenStage([], size=size, samples=0, ctx=ctx, layout=empty_layout) as empty:
        background = empty.render_poses([], [], "stage")
    columns = {}
    for x in (-1.0, 1.0):
        layout = StageLayout({"Giggio": Placement(x)}, empty_layout.cameras)
        with OffscreenStage([giggio], size=size, samples=0, ctx=ctx, layout=layout) as stage:
            image = stage.render_poses(["Giggio"], [neutral(giggio)], "stage")
            expected = stage.camera("stage").project(np.array([x, 1.0, 0.0]), size)[0]
        mask = changed(image, background)
        assert mask.sum() > 300, "the actor is drawn"
        cols = np.nonzero(mask.any(axis=0))[0]
        columns[x] = cols
        assert abs(np.median(np.nonzero(mask)[1]) - expected) < 12
    assert columns[-1.0].max() < size[0] / 2 < columns[1.0].min(), "left mark on the left, right on the right"


def test_two_actors_in_one_frame(ctx, duo, giggio, valquiria):
    # only the bodies count here: the key spot's shadows fall into the gap (test_stage_look)
    strength, duo.renderer.shadows.strength = duo.renderer.shadows.strength, (0.0, 0.0)
    image = duo.render_poses(["Giggio", "Valquiria"], [neutral(giggio), neutral(valquiria)])
    duo.renderer.shadows.strength = strength
    with OffscreenStage([], size=duo.size, samples=0, ctx=ctx, layout=duo.layout) as empty:
        background = empty.render_poses([], [], "stage")
    mask = changed(image, background)
    w = image.shape[1]
    gap = slice(w // 2 - 3, w // 2 + 3)
    assert mask[:, : w // 2].sum() > 800 and mask[:, w // 2:].sum() > 800, "both actors are drawn"
    assert mask[:, gap].sum() < 10, "side by side, apart"
    r, g, b = (image[..., i].astype(int) for i in range(3))
    gold = (r > 170) & (g > 120) & (b < 90) & (r - b > 110)     # Valquiria's breastplate and hem
    black = (r < 45) & (g < 45) & (b < 55) & mask               # Giggio's tail coat
    assert gold[:, w // 2:].sum() > 40 and gold[:, : w // 2].sum() < 5
    assert black[:, : w // 2].sum() > 200 and black[:, w // 2:].sum() < 40


def test_blink_left_changes_only_the_left_eye(face, giggio):
    cam = "face:Giggio"
    open_ = face.render_poses(["Giggio"], [neutral(giggio)], cam)
    shut = face.render_poses(["Giggio"], [giggio.rig.pose(vector(giggio, blink_left=1.0))], cam)
    diff = changed(open_, shut)
    assert diff.sum() > 150, "the lid covers the eye"
    left = _box_around(face, "Giggio", "eye_left", cam, 0.062)     # lid radius 0.051 m
    right = _box_around(face, "Giggio", "eye_right", cam, 0.062)
    inside = np.zeros_like(diff)
    inside[left] = True
    assert diff[~inside].sum() == 0, "nothing changes outside the left eye's region"
    assert diff[right].sum() == 0
    # the actor's left is +X: facing the camera it is on the right of the picture
    assert left[1].start + left[1].stop > right[1].start + right[1].stop


def test_ahh_opens_the_mouth(face, giggio):
    cam = "face:Giggio"
    closed = face.render_poses(["Giggio"], [neutral(giggio)], cam)
    opened = face.render_poses(["Giggio"], [giggio.rig.pose(vector(giggio, ahh=1.0))], cam)
    box = _box_around(face, "Giggio", "mouth", cam, 0.11)

    def dark(img):     # the throat: dark and red (not the brown moustache, not the sky)
        px = img[box].astype(float)
        lum = px @ [0.3, 0.59, 0.11]
        return int(((lum < 90) & (px[..., 0] > 1.8 * px[..., 1] + 5)).sum())
    assert dark(opened) > 3 * max(dark(closed), 10)


def test_head_y_turns_the_silhouette(face, giggio):
    cam = "face:Giggio"
    front = face.render_poses(["Giggio"], [neutral(giggio)], cam)
    nose_front = face.renderer.world_position("Giggio", "nose")
    turned = face.render_poses(["Giggio"], [giggio.rig.pose(vector(giggio, head_y=1.0))], cam)
    nose_turned = face.renderer.world_position("Giggio", "nose")
    background = front[0, 0]
    sil_front = np.abs(front.astype(int) - background).max(axis=2) > 8
    sil_turned = np.abs(turned.astype(int) - background).max(axis=2) > 8
    head_rows = slice(0, FACE[1] // 2)
    xor = (sil_front ^ sil_turned)[head_rows].sum()
    assert xor > 200, "the outline of the head changes"
    # turning about Y by +45° swings the nose towards the actor's left (+X),
    # the right of the picture; the face's features follow it
    assert nose_turned[0] - nose_front[0] > 0.08
    diff = changed(front, turned)[head_rows]
    cols = np.nonzero(diff)[1]
    center = FACE[0] / 2
    assert np.mean(cols) > center - 5


def test_a_body_clip_moves_an_arm(duo, giggio, valquiria):
    from aria.show import Show
    show = Show([giggio, valquiria], seed=1, start_defaults=False)
    # the shadows off: Giggio's arm would move its shadow on the floor behind Valquiria
    strength, duo.renderer.shadows.strength = duo.renderer.shadows.strength, (0.0, 0.0)
    rest = show.step(0.0)
    before = duo.render(rest)
    hand_before = duo.renderer.world_position("Giggio", "hand_left")
    show.body.play("Giggio", "open_arms")
    show.step(0.05)
    frame = show.step(1.5)
    after = duo.render(frame)
    duo.renderer.shadows.strength = strength
    hand_after = duo.renderer.world_position("Giggio", "hand_left")
    assert hand_after[1] - hand_before[1] > 0.35, "the left hand rises"
    assert hand_after[0] - hand_before[0] > 0.2, "and goes out to the side"
    diff = changed(before, after)
    box = _box_around(duo, "Giggio", "hand_left", "stage", 0.08)
    assert diff[box].sum() > 10, "pixels where the hand now is"
    cam = duo.camera("stage")
    valquiria_left_edge = cam.project(duo.renderer.world_position("Valquiria", "hips") - [0.3, 0, 0], duo.size)[0]
    assert diff[:, int(valquiria_left_edge):].sum() == 0, "Valquiria, not playing a clip, is unchanged"


def test_multisampling_smooths_edges(ctx, giggio):
    layout = default_layout(["Giggio"])
    # (the plain frame without its antialiased outlines: test_stage_look measures those)
    sharp = OffscreenStage([giggio], size=(160, 120), samples=0, ctx=ctx, layout=layout, antialias=False)
    smooth = OffscreenStage([giggio], size=(160, 120), samples=4, ctx=ctx, layout=layout)
    try:
        a = sharp.render_poses(["Giggio"], [neutral(giggio)])
        b = smooth.render_poses(["Giggio"], [neutral(giggio)])
    finally:
        sharp.release()
        smooth.release()
    assert smooth.target.samples == min(4, ctx.max_samples)
    # antialiased edges have more distinct in-between colours
    assert len(np.unique(b.reshape(-1, 3), axis=0)) > len(np.unique(a.reshape(-1, 3), axis=0))


def test_replacing_an_actors_geometry_keeps_its_mark(ctx, giggio, valquiria):
    from aria.stage.assets import build_asset, load_model
    with OffscreenStage([giggio], size=(160, 120), samples=0, ctx=ctx,
                        layout=StageLayout({"Giggio": Placement(-0.8)}, default_layout(["a"]).cameras)) as stage:
        def gold(img):
            r, g, b = (img[..., i].astype(int) for i in range(3))
            return (r > 170) & (g > 120) & (b < 90) & (r - b > 110)
        before = stage.render_poses(["Giggio"], [neutral(giggio)])
        # Valquiria's model on Giggio's rig (the node names match): the costume changes, the place does not
        stage.renderer.replace_actor(build_asset("Giggio", load_model(valquiria.model_path), giggio.rig))
        after = stage.render_poses(["Giggio"], [neutral(giggio)])
        # (a pixel or two of Giggio's skin, warm where the key wraps past the terminator, may pass for gold)
        assert gold(before).sum() <= 2 and gold(after)[:, :80].sum() > 20 and gold(after)[:, 80:].sum() == 0


def test_far_level_of_detail_when_faces_are_small(ctx, giggio):
    """Small on screen, the actor is drawn from <name>.far.glb (fewer
    triangles, the same nodes) and looks the same; in a close-up, full detail."""
    from aria.stage.gltf import load_gltf
    from aria.stage.offscreen import far_model_path
    near_model, far_model = load_gltf(giggio.model_path), load_gltf(far_model_path(giggio.model_path))
    assert far_model.node_names == near_model.node_names
    count = lambda m: sum(len(p.indices) for me in m.meshes for p in me.primitives) // 3   # noqa: E731
    assert count(far_model) < 0.6 * count(near_model)
    with OffscreenStage([giggio], size=(240, 180), samples=0, ctx=ctx) as stage:
        far = stage.render_poses(["Giggio"], [neutral(giggio)], "stage")
        assert stage.renderer._actors["Giggio"].lod == 1
        stage.renderer.far_below_px = 0
        full = stage.render_poses(["Giggio"], [neutral(giggio)], "stage")
        assert stage.renderer._actors["Giggio"].lod == 0
    moved = changed(far, full, threshold=40)
    assert moved.mean() < 0.01, "the far level looks like the full one"
    with OffscreenStage([giggio], size=(480, 360), samples=0, ctx=ctx, scenery=False) as stage:
        stage.render_poses(["Giggio"], [neutral(giggio)], "face:Giggio")
        assert stage.renderer._actors["Giggio"].lod == 0, "a close-up uses full detail"
