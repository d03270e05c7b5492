"""glTF materials and images for the textured program (aria.stage.toon):
base colour, normal and emissive textures, and MToon parameters from VRM 1.0
(``VRMC_materials_mtoon``) or VRM 0.x (``materialProperties``)."""

from __future__ import annotations

import base64
import io
from dataclasses import dataclass
from typing import Any

import numpy as np
import pygltflib

from aria.limits import MAX_TEXTURE_SIDE


@dataclass(frozen=True)
class Toon:
    """MToon-like shading (VRMC_materials_mtoon, or a VRM 0.x MToon material)."""

    shade_color: tuple[float, float, float] = (0.6, 0.6, 0.7)
    shading_shift: float = 0.0         # −1 … 1: where the lit side turns to shade
    shading_toony: float = 0.9         # 0 smooth … 1 a hard edge
    rim_color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rim_power: float = 5.0


@dataclass(frozen=True)
class Material:
    """What the textured program draws (aria.stage.toon); texture numbers index GltfModel.images."""

    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_texture: int | None = None
    normal_texture: int | None = None
    normal_scale: float = 1.0
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)
    emissive_texture: int | None = None
    toon: Toon | None = None

    @property
    def textured(self) -> bool:
        return self.toon is not None or any(t is not None for t in (self.base_texture, self.normal_texture,
                                                                    self.emissive_texture))


def _texture_image(gltf: pygltflib.GLTF2, info: Any) -> int | None:
    if info is None or getattr(info, "index", None) is None:
        return None
    try:
        return gltf.textures[info.index].source
    except (IndexError, TypeError):
        return None


def _vector(values: Any, size: int, default: tuple[float, ...]) -> tuple[float, ...]:
    if isinstance(values, (list, tuple)) and len(values) >= size and all(isinstance(v, (int, float)) for v in values):
        return tuple(float(v) for v in values[:size])
    return default


def _toon_1(extension: dict) -> Toon:
    return Toon(_vector(extension.get("shadeColorFactor"), 3, (0.6, 0.6, 0.7)),
                float(extension.get("shadingShiftFactor", 0.0)), float(extension.get("shadingToonyFactor", 0.9)),
                _vector(extension.get("parametricRimColorFactor"), 3, (0.0, 0.0, 0.0)),
                float(extension.get("parametricRimFresnelPowerFactor", 5.0)))


def _toon_0(properties: dict) -> Toon | None:
    if "mtoon" not in str(properties.get("shader", "")).lower():
        return None
    floats = properties.get("floatProperties") or {}
    vectors = properties.get("vectorProperties") or {}
    return Toon(_vector(vectors.get("_ShadeColor"), 3, (0.6, 0.6, 0.7)), float(floats.get("_ShadeShift", 0.0)),
                float(floats.get("_ShadeToony", 0.9)), _vector(vectors.get("_RimColor"), 3, (0.0, 0.0, 0.0)),
                float(floats.get("_RimFresnelPower", 5.0)))


def materials(gltf: pygltflib.GLTF2) -> tuple[Material, ...]:
    old = ((gltf.extensions or {}).get("VRM") or {}).get("materialProperties") or []
    out = []
    for i, material in enumerate(gltf.materials or []):
        pbr = material.pbrMetallicRoughness
        extensions = material.extensions or {}
        toon = (_toon_1(extensions["VRMC_materials_mtoon"]) if isinstance(extensions.get("VRMC_materials_mtoon"), dict)
                else _toon_0(old[i]) if i < len(old) and isinstance(old[i], dict) else None)
        normal = material.normalTexture
        out.append(Material(
            base_color=_vector(pbr.baseColorFactor if pbr else None, 4, (1.0, 1.0, 1.0, 1.0)),
            base_texture=_texture_image(gltf, pbr.baseColorTexture if pbr else None),
            normal_texture=_texture_image(gltf, normal),
            normal_scale=float(getattr(normal, "scale", 1.0) or 1.0) if normal is not None else 1.0,
            emissive=_vector(material.emissiveFactor, 3, (0.0, 0.0, 0.0)),
            emissive_texture=_texture_image(gltf, material.emissiveTexture), toon=toon))
    return tuple(out)


def images(reader) -> tuple[np.ndarray, ...]:
    """Every image of the file as RGBA uint8 (aria.stage.gltf._Reader gives the bytes)."""
    from PIL import Image
    out = []
    for i, image in enumerate(reader.gltf.images or []):
        try:
            if image.bufferView is not None:
                view = reader.gltf.bufferViews[image.bufferView]
                start = view.byteOffset or 0
                data = reader.buffer(view.buffer)[start:start + view.byteLength]
            elif image.uri and image.uri.startswith("data:"):
                data = base64.b64decode(image.uri.split(",", 1)[1])
            else:
                data = (reader.path.parent / (image.uri or "")).read_bytes()
            picture = Image.open(io.BytesIO(data))
            picture.draft("RGB", (MAX_TEXTURE_SIDE, MAX_TEXTURE_SIDE))     # JPEG: decode at a smaller scale
            if max(picture.size) > MAX_TEXTURE_SIDE:      # memory, and a CPU rasteriser's texture cache
                picture.thumbnail((MAX_TEXTURE_SIDE, MAX_TEXTURE_SIDE))
            picture = picture.convert("RGBA")
        except Exception as exc:   # Pillow raises what its decoders raise (a decompression bomb too)
            raise reader.fail(f"image {i}: cannot read it ({type(exc).__name__})") from None
        out.append(np.asarray(picture, dtype=np.uint8))
    return tuple(out)
