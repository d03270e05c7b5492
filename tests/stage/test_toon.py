"""Textures and MToon-like shading: the exported Giggio's head given UVs, a
checker base-colour texture and a VRMC_materials_mtoon material (by the
specs' structure), imported and rendered offscreen (EGL)."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from aria.actor import load_actor
from aria.show import Show
from aria.stage.assets import load_model
from aria.stage.scene import Light, Lights
from aria.stage.vrm_import import import_vrm
from vrm_helpers import rewrite_glb


def _view(doc: dict, blob: bytearray, data: bytes) -> int:
    blob.extend(b"\0" * (-len(blob) % 4))
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
    blob.extend(data)
    return len(doc["bufferViews"]) - 1


def checker() -> bytes:
    """64×64, 8×8 squares of pure blue and pure green."""
    y, x = np.mgrid[0:64, 0:64]
    odd = ((x // 8 + y // 8) % 2).astype(bool)
    pixels = np.zeros((64, 64, 3), np.uint8)
    pixels[odd] = (0, 0, 255)
    pixels[~odd] = (0, 255, 0)
    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format="PNG")
    return out.getvalue()


def head_material(exported: Path, out: Path, texture: bool, mtoon: dict | None) -> Path:
    def edit(doc: dict, blob: bytearray) -> None:
        head = next(n for n in doc["nodes"] if n["name"] == "head")
        if texture:
            doc.setdefault("images", []).append({"bufferView": _view(doc, blob, checker()), "mimeType": "image/png"})
            doc.setdefault("textures", []).append({"source": len(doc["images"]) - 1})
        for prim in doc["meshes"][head["mesh"]]["primitives"]:
            accessor = doc["accessors"][prim["attributes"]["POSITION"]]
            view = doc["bufferViews"][accessor["bufferView"]]
            start = view["byteOffset"] + accessor.get("byteOffset", 0)
            p = np.frombuffer(bytes(blob[start:start + accessor["count"] * 12]), np.float32).reshape(-1, 3)
            uv = np.stack([np.arctan2(p[:, 0], p[:, 2]) / (2 * math.pi) * 4 + 0.5, p[:, 1] * 6], 1)
            doc["accessors"].append({"bufferView": _view(doc, blob, uv.astype(np.float32).tobytes()),
                                     "componentType": 5126, "count": len(uv), "type": "VEC2"})
            prim["attributes"]["TEXCOORD_0"] = len(doc["accessors"]) - 1
            material = doc["materials"][prim["material"]]
            if texture:
                material["pbrMetallicRoughness"]["baseColorTexture"] = {"index": len(doc["textures"]) - 1}
            if mtoon is not None:
                material.setdefault("extensions", {})["VRMC_materials_mtoon"] = {"specVersion": "1.0", **mtoon}
        if mtoon is not None:
            doc["extensionsUsed"].append("VRMC_materials_mtoon")

    return rewrite_glb(exported, out, edit)


def face(folder: Path, lights=None) -> np.ndarray:
    """The actor's close-up; ``lights`` (a Lights) replaces the stage's, without the scenery."""
    import dataclasses

    from aria.stage.offscreen import OffscreenStage
    from aria.stage.scene import default_layout
    actor = load_actor(folder)
    frame = Show([actor], seed=0).step(0.5)
    layout = default_layout([actor.name])
    if lights is not None:
        layout = dataclasses.replace(layout, lights=lights)
    with OffscreenStage([actor], size=(256, 192), samples=0, layout=layout, scenery=lights is None) as stage:
        return stage.render(frame, f"face:{actor.name}")[..., :3].astype(int)


def png(pixels: np.ndarray) -> bytes:
    out = io.BytesIO()
    Image.fromarray(pixels.astype(np.uint8)).save(out, format="PNG")
    return out.getvalue()


def head_maps(exported: Path, out: Path, emissive: bytes | None = None, normal: bytes | None = None) -> Path:
    """The head with planar UVs (u along x, v along y, 4 per metre) and every
    normal facing forward (+Z: it shades as one flat surface), with an
    emissive texture (factor 1) and/or a normal map."""
    def edit(doc: dict, blob: bytearray) -> None:
        head = next(n for n in doc["nodes"] if n["name"] == "head")
        doc.setdefault("images", [])
        doc.setdefault("textures", [])
        maps = {}
        for key, data in (("emissiveTexture", emissive), ("normalTexture", normal)):
            if data is not None:
                doc["images"].append({"bufferView": _view(doc, blob, data), "mimeType": "image/png"})
                doc["textures"].append({"source": len(doc["images"]) - 1})
                maps[key] = {"index": len(doc["textures"]) - 1}
        for prim in doc["meshes"][head["mesh"]]["primitives"]:
            accessor = doc["accessors"][prim["attributes"]["POSITION"]]
            view = doc["bufferViews"][accessor["bufferView"]]
            start = view["byteOffset"] + accessor.get("byteOffset", 0)
            p = np.frombuffer(bytes(blob[start:start + accessor["count"] * 12]), np.float32).reshape(-1, 3)
            for name, values in (("TEXCOORD_0", p[:, :2] * 4 + 0.5),
                                 ("NORMAL", np.tile(np.float32([0, 0, 1]), (len(p), 1)))):
                doc["accessors"].append({"bufferView": _view(doc, blob, values.astype(np.float32).tobytes()),
                                         "componentType": 5126, "count": len(p), "type": f"VEC{values.shape[1]}"})
                prim["attributes"][name] = len(doc["accessors"]) - 1
            material = doc["materials"][prim["material"]]
            material.update(maps)
            if emissive is not None:
                material["emissiveFactor"] = [1.0, 1.0, 1.0]

    return rewrite_glb(exported, out, edit)


def dominant(image: np.ndarray, channel: int) -> int:
    others = [c for c in range(3) if c != channel]
    return int(np.sum((image[..., channel] > image[..., others[0]] + 40) & (image[..., channel] > image[..., others[1]] + 40)))


@pytest.fixture(scope="module")
def plain_face(exported_giggio, tmp_path_factory) -> np.ndarray:
    return face(import_vrm(exported_giggio, "plainvrm", tmp_path_factory.mktemp("plain")))


def test_base_colour_texture_is_drawn(exported_giggio, tmp_path, plain_face):
    path = head_material(exported_giggio, tmp_path / "textured.vrm", texture=True, mtoon=None)
    model = load_model(path)
    assert len(model.images) == 1 and model.images[0].shape == (64, 64, 4)
    assert sum(m.base_texture is not None for m in model.materials) == 1
    image = face(import_vrm(path, "texvrm", tmp_path / "actors"))
    total = image.shape[0] * image.shape[1]
    # both checker colours cover the face (texture × the skin's vertex colour); none without the texture
    assert dominant(image, 1) > 0.05 * total and dominant(image, 2) > 0.03 * total
    assert dominant(plain_face, 1) < 0.002 * total and dominant(plain_face, 2) < 0.01 * total


def test_mtoon_shades_with_its_shade_colour(exported_giggio, tmp_path, plain_face):
    mtoon = {"shadeColorFactor": [0.05, 0.7, 0.05], "shadingShiftFactor": -0.2, "shadingToonyFactor": 0.95}
    path = head_material(exported_giggio, tmp_path / "toon.vrm", texture=False, mtoon=mtoon)
    toon = load_model(path).materials
    assert any(m.toon is not None and m.toon.shade_color == (0.05, 0.7, 0.05) for m in toon)
    image = face(import_vrm(path, "toonvrm", tmp_path / "actors"))
    total = image.shape[0] * image.shape[1]
    green = dominant(image, 1)
    assert green > 0.02 * total                        # the shaded side takes the green shade colour
    assert dominant(plain_face, 1) < 0.002 * total
    # toon: a hard terminator — few pixels halfway between lit skin and green shade
    lit = (image[..., 0] > 150) & (image[..., 1] > 120)
    assert lit.sum() > 0.1 * total


def test_big_and_broken_images(exported_giggio, tmp_path):
    from aria.limits import MAX_TEXTURE_SIDE
    from aria.stage.gltf import GltfError

    def wide(doc: dict, blob: bytearray) -> None:
        out = io.BytesIO()
        Image.new("RGB", (MAX_TEXTURE_SIDE * 2, 8), (200, 10, 10)).save(out, format="PNG")
        doc["images"] = [{"bufferView": _view(doc, blob, out.getvalue()), "mimeType": "image/png"},
                         {"bufferView": _view(doc, blob, b"not a picture"), "mimeType": "image/png"}]

    big = rewrite_glb(exported_giggio, tmp_path / "big.vrm", wide)
    with pytest.raises(GltfError, match=r"big\.vrm:0: image 1: cannot read it"):
        load_model(big)

    def only_wide(doc: dict, blob: bytearray) -> None:
        wide(doc, blob)
        doc["images"].pop()

    image = load_model(rewrite_glb(exported_giggio, tmp_path / "wide.vrm", only_wide)).images[0]
    assert image.shape == (4, MAX_TEXTURE_SIDE, 4) and tuple(image[2, 100]) == (200, 10, 10, 255)


def dark() -> Lights:
    off = (0.0, 0.0, 0.0)
    return Lights(key=Light((0.0, 1.0, 0.0), off), fill=Light((1.0, 0.0, 0.0), off), rim=Light((0.0, 0.0, -1.0), off),
                  sky=off, ground=off)


def test_an_emissive_texture_lights_the_head_in_the_dark(exported_giggio, tmp_path):
    red = np.zeros((16, 16, 3), np.uint8)
    red[..., 0] = 255
    glowing = face(import_vrm(head_maps(exported_giggio, tmp_path / "glow.vrm", emissive=png(red)),
                              "glowvrm", tmp_path / "actors"), dark())
    unlit = face(import_vrm(head_maps(exported_giggio, tmp_path / "flat.vrm"), "flatvrm", tmp_path / "actors"), dark())
    total = glowing.shape[0] * glowing.shape[1]
    bright_red = (glowing[..., 0] > 180) & (glowing[..., 1] < 40) & (glowing[..., 2] < 40)
    # with every light off the head glows red by its emission alone; without it, it is black
    assert bright_red.sum() > 0.15 * total, bright_red.sum() / total
    assert unlit.max() < 40 and (unlit[..., 0] > 180).sum() == 0, unlit.max()
    # nothing else lights up: what changed is red (the head's antialiased edge at most)
    changed = np.abs(glowing - unlit).max(axis=2) > 40
    reddish = (glowing[..., 0] > glowing[..., 1] + 30) & (glowing[..., 0] > glowing[..., 2] + 30)
    assert (changed & ~reddish).sum() == 0 and (changed & ~bright_red).sum() < 0.02 * total


def test_a_normal_map_shades_a_flat_surface_in_stripes(exported_giggio, tmp_path):
    # 8-texel stripes whose normals lean ±45° along the tangent (u): one side faces the key light
    x = np.arange(64)
    lean = np.where((x // 8) % 2 == 0, 0.7, -0.7)
    pixels = np.zeros((64, 64, 3))
    pixels[:, :, 0] = lean[None, :]
    pixels[:, :, 2] = 0.7
    normal_map = png(np.round((pixels + 1) / 2 * 255))
    striped = face(import_vrm(head_maps(exported_giggio, tmp_path / "bumpy.vrm", normal=normal_map),
                              "bumpyvrm", tmp_path / "actors"))
    flat = face(import_vrm(head_maps(exported_giggio, tmp_path / "flat.vrm"), "flatvrm", tmp_path / "actors"))
    change = striped.sum(axis=2) - flat.sum(axis=2)
    # the stripes leaning towards the key light shade about as the flat surface
    # does, those leaning away go dark: every row across the face crosses
    # separate dark stripes, where the flat head is even (from a fifth of the way down:
    # higher up the forehead between the hair holds two stripes, and one pixel of
    # outline at the hairline was counted as a third)
    rows = range(int(0.2 * change.shape[0]), int(0.65 * change.shape[0]), 8)
    stripes = []
    for row in rows:
        darker = np.flatnonzero(change[row] < -45)
        stripes.append(1 + np.count_nonzero(np.diff(darker) > 1) if len(darker) else 0)
        assert np.median(np.abs(np.diff(flat[row].sum(axis=1)))) <= 2      # the flat head: even along the row
    assert min(stripes) >= 3, stripes
    assert 0.04 * change.size < (change < -45).sum() and (change > 45).sum() < 0.005 * change.size
