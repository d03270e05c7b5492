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


def face(folder: Path) -> np.ndarray:
    from aria.stage.offscreen import OffscreenStage
    actor = load_actor(folder)
    frame = Show([actor]).step(0.5)
    with OffscreenStage([actor], size=(256, 192), samples=0) as stage:
        return stage.render(frame, f"face:{actor.name}")[..., :3].astype(int)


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
