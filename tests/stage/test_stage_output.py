"""Video frames, the HUD, skinned meshes and the `aria show --png` path."""

from __future__ import annotations

import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from aria.expressions.library import ChannelSet
from aria.expressions.rig import Node, Rig
from aria.show import Show
from aria.performing.encode import MuxedVideoWriter
from aria.stage.assets import build_asset
from aria.stage.gltf import GlbWriter, MeshData, load_gltf
from aria.stage.hud import Hud, RateMeter, text_image
from aria.stage.offscreen import OffscreenStage, RenderTarget
from aria.stage.renderer import Renderer
from aria.stage.scene import Camera, Placement, StageLayout


def test_frames_stream_to_mp4(ctx, giggio, tmp_path):
    show = Show([giggio], seed=2)
    path = tmp_path / "idle.mp4"
    with OffscreenStage([giggio], size=(160, 120), samples=0, ctx=ctx) as stage, \
            MuxedVideoWriter(path, stage.size, fps=30) as video:
        for i in range(12):
            video.write(stage.render(show.step(i / 30)))
    assert video.frames == 12
    import imageio_ffmpeg
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    decoded = [np.frombuffer(f, np.uint8).reshape(120, 160, 3) for f in reader]
    assert meta["size"] == (160, 120) and len(decoded) == 12
    assert decoded[5].mean() > 10, "real pictures, not black frames"
    with pytest.raises(ValueError):
        MuxedVideoWriter(tmp_path / "odd.mp4", (161, 120), fps=30)


def test_rate_meter_counts_per_second():
    meter = RateMeter(window=1.0)
    for i in range(121):
        meter.add(i / 60)          # 60 per second for two seconds
    assert meter.rate() == pytest.approx(60, rel=0.02)
    fast = RateMeter()
    for i in range(0, 61):
        fast.add(i / 30, count=2)  # 2 compositions per event, 30 events a second
    assert fast.rate() == pytest.approx(60, rel=0.02)


def test_hud_shows_fps_and_compositions(ctx):
    hud = Hud(ctx)
    for i in range(31):
        hud.tick(i / 30, compositions=2 * i, camera="stage")
    text = hud.text
    assert text[0].startswith("fps") and float(text[0].split()[1]) == pytest.approx(30, rel=0.05)
    assert text[1].startswith("compositions/s") and float(text[1].split()[1]) == pytest.approx(60, rel=0.05)
    target = RenderTarget(ctx, (200, 100))
    target.use()
    ctx.clear(0, 0, 0, 1)
    hud.draw(target.size)
    img = target.read()
    white = (img > 200).all(axis=2)
    assert white[:70, :190].sum() > 200, "text in the top-left corner"
    assert white[70:].sum() == 0, "three lines of 7-pixel glyphs at scale 2, nothing below"
    hud.visible = False
    ctx.clear(0, 0, 0, 1)
    hud.draw(target.size)
    assert target.read().max() == 0
    hud.release()
    target.release()
    assert text_image(["ab"]).shape[1] > text_image(["a"]).shape[1]


def test_skinned_mesh_bends_with_its_joints(ctx, tmp_path):
    """A two-bone skinned bar: rotating the upper joint bends the bar's far
    half only (glTF skins: joint world × inverse bind)."""
    w = GlbWriter()
    w.add_node("root")
    w.add_node("bone_a", "root", translation=(0, 0, 0))
    w.add_node("bone_b", "bone_a", translation=(0, 0.5, 0))
    w.add_node("bar", "root")
    ys = np.linspace(0, 1, 11)
    ring = np.array([[0.05, 0, 0.05], [-0.05, 0, 0.05], [-0.05, 0, -0.05], [0.05, 0, -0.05]])
    pos = np.concatenate([ring + [0, y, 0] for y in ys])
    idx = []
    for r in range(10):
        for k in range(4):
            a, b = r * 4 + k, r * 4 + (k + 1) % 4
            idx += [[a, b, a + 4], [b, b + 4, a + 4]]
    weight_b = np.clip((np.repeat(ys, 4) - 0.4) / 0.2, 0, 1)
    joints = np.zeros((len(pos), 4), int)
    joints[:, 1] = 1
    weights = np.zeros((len(pos), 4))
    weights[:, 0], weights[:, 1] = 1 - weight_b, weight_b
    from aria.stage.geometry import smooth_normals
    w.set_mesh("bar", "bar", [MeshData(pos, smooth_normals(pos, np.array(idx)), np.array(idx),
                                       np.tile([0.9, 0.2, 0.2], (len(pos), 1)), joints=joints, weights=weights,
                                       double_sided=True)])
    ibm = np.array([np.eye(4), np.eye(4)])
    ibm[1][1, 3] = -0.5
    w.add_skin("bar", ["bone_a", "bone_b"], ibm)
    path = tmp_path / "bar.glb"
    w.save(path)
    model = load_gltf(path)
    assert model.skins and model.skins[0].joints == (1, 2)
    channels = ChannelSet([])
    rig = Rig(channels, tuple(Node(n.name, model.nodes[n.parent].name if n.parent >= 0 else None, n.translation)
                              for n in model.nodes), ())
    asset = build_asset("bar", model, rig)
    layout = StageLayout({"bar": Placement()}, (Camera("front", (0, 0.5, 3), (0, 0.5, 0), 30),))
    renderer = Renderer(ctx, layout, scenery=False)
    renderer.add_actor(asset)
    target = RenderTarget(ctx, (120, 120))

    def draw(angle: float) -> np.ndarray:
        pose = rig.pose(np.zeros(len(channels)))
        local = pose.local.copy()
        b = pose.node_index("bone_b")
        c, s = np.cos(angle), np.sin(angle)
        local[b][:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        world = local.copy()
        for i, p in enumerate(rig.parents):
            world[i] = local[i] if p < 0 else world[p] @ local[i]
        from dataclasses import replace
        renderer.prepare(("bar",), (replace(pose, local=local, world=world),))
        renderer.draw(layout.cameras[0], target.fbo)
        return target.read()

    straight, bent = draw(0.0), draw(np.pi / 2)
    red = lambda img: (img[..., 0] > 100) & (img[..., 0].astype(int) - img[..., 1] > 50)   # noqa: E731
    s, b = red(straight), red(bent)
    assert s.sum() > 150 and b.sum() > 150
    lower = slice(70, 120)    # the near half of the bar (y < 0.4) stays put
    assert (s[lower] ^ b[lower]).sum() < 0.1 * s[lower].sum()
    # the far half swings to the side (+90° about Z points it to −X, the left of the picture)
    assert b[:, :50].sum() > 40 and s[:, :50].sum() == 0
    renderer.release()
    target.release()


def test_aria_show_png(tmp_path):
    out = tmp_path / "check.png"
    result = subprocess.run([sys.executable, "-m", "aria", "show", "giggio", "--png", str(out), "--size", "160x120",
                             "--seconds", "0.5", "--seed", "1", "--clip", "wave"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    image = iio.imread(out)
    assert image.shape == (120, 160, 3) and image.std() > 10
    bad = subprocess.run([sys.executable, "-m", "aria", "show", "nobody", "--png", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "nobody" in lines[0] and "no such actor" in lines[0]


def test_pipelined_frames_are_the_frames_drawn_one_by_one(ctx, giggio):
    # aria render's pipeline: submit frame i (flushed to the rasteriser), step frame i + 1, collect frame i
    # (its drawing waited for without the GIL, then read back through a pixel-buffer object).
    show_a, show_b = Show([giggio], seed=4), Show([giggio], seed=4)
    with OffscreenStage([giggio], size=(160, 120), samples=0, ctx=ctx) as stage:
        assert stage.target._flush is not None and stage.target._finish is not None   # glFlush, glFinish found
        one_by_one = [stage.render(show_a.step(i / 30)) for i in range(6)]
        pipelined = []
        stage.submit(show_b.step(0.0))
        for i in range(6):
            upcoming = show_b.step((i + 1) / 30)
            pipelined.append(stage.collect())
            stage.submit(upcoming)
        stage.collect()
    for top_first, bottom_first in zip(one_by_one, pipelined):
        np.testing.assert_array_equal(top_first, bottom_first[::-1])
    assert not np.array_equal(one_by_one[0], one_by_one[5])      # the face moved
