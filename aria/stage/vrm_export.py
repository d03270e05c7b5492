"""``aria export ACTOR -o FILE.vrm``: a shipped actor as a VRM 1.0 avatar.

The actor's faces are micro-expressions (node turns, moves, the mouth's morph
targets), which VRM cannot carry; so each VRM expression is *baked*: the rig
is posed with a channel vector that shows it (``aa`` is the mouth open,
``happy`` both smiles and a little squint, …), and every mesh that moved gets
a morph target holding the move in its own node's frame. The eyes are the
lookAt bones, the rig's node tree the humanoid (arms raised to the T-pose the
format asks for), and the meta says the licence (the project's MIT)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pygltflib

from aria.actor import ActorDefinition, load_actor
from aria.errors import FileError
from aria.expressions.library import ChannelSet
from aria.stage.assets import build_asset, load_model
from aria.stage.gltf import write_bytes_atomically
from aria.stage.vrm import SHIPPED_BONES

# The channel vector that shows each VRM preset on a shipped actor.
PRESET_VECTORS: dict[str, dict[str, float]] = {
    "aa": {"ahh": 1.0},
    "ih": {"ahh": 0.35, "smile_left": 0.5, "smile_right": 0.5},
    "ou": {"ohh": 1.0},
    "ee": {"ahh": 0.45, "smile_left": 0.8, "smile_right": 0.8},
    "oh": {"ahh": 0.7, "ohh": 0.7},
    "blink": {"blink_left": 1.0, "blink_right": 1.0},
    "blinkLeft": {"blink_left": 1.0},
    "blinkRight": {"blink_right": 1.0},
    "happy": {"smile_left": 1.0, "smile_right": 1.0, "lid_left": 0.3, "lid_right": 0.3},
    "angry": {"brow_left": -1.0, "brow_right": -1.0, "smile_left": -0.4, "smile_right": -0.4},
    "sad": {"smile_left": -1.0, "smile_right": -1.0, "brow_left": 0.4, "brow_right": 0.4},
    "relaxed": {"lid_left": 0.6, "lid_right": 0.6, "smile_left": 0.4, "smile_right": 0.4},
    "surprised": {"brow_left": 1.0, "brow_right": 1.0, "ahh": 0.4, "blink_left": -0.3, "blink_right": -0.3},
}
OVERRIDES = {"surprised": {"overrideBlink": "block"}, "happy": {"overrideBlink": "blend"}}
LICENCE_URL = "https://opensource.org/license/mit"


def _vector(channels: ChannelSet, values: dict[str, float]) -> np.ndarray:
    v = np.zeros(len(channels))
    for name, value in values.items():
        v[channels.index(name)] = value
    return v


def baked_deltas(actor: ActorDefinition) -> dict[str, dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]]:
    """Preset → {(node, primitive): (position deltas, normal deltas)} in each
    mesh node's frame, for the meshes the preset moves (rigid parts only: the
    shipped faces are)."""
    model = load_model(actor.model_path)
    asset = build_asset(actor.name, model, actor.rig)
    placement = np.eye(4)
    rest_pose = actor.rig.pose(np.zeros(len(actor.channels)))
    rest = asset.palette(rest_pose, placement)
    blocks = {(b.node, len(b.base_positions)): b for b in asset.morphs}
    out: dict[str, dict] = {}
    for preset, values in PRESET_VECTORS.items():
        pose = actor.rig.pose(_vector(actor.channels, values))
        palette = asset.palette(pose, placement)
        moved: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        for i, node in enumerate(model.nodes):
            if node.mesh is None:
                continue
            relative = np.linalg.inv(rest[i]) @ palette[i]
            for k, prim in enumerate(model.meshes[node.mesh].primitives):
                if prim.joints is not None:
                    continue
                block = blocks.get((node.name, len(prim.positions)))
                p, n = asset.morphed(pose, block) if block is not None else (prim.positions, prim.normals)
                dp = (p @ relative[:3, :3].T + relative[:3, 3]) - prim.positions
                dn = n @ np.linalg.inv(relative[:3, :3]) - prim.normals
                if np.abs(dp).max(initial=0.0) > 1e-6:
                    moved[(i, k)] = (dp.astype(np.float32), dn.astype(np.float32))
        out[preset] = moved
    return out


def _append(gltf: pygltflib.GLTF2, blob: bytearray, data: np.ndarray, bounds: bool = False) -> int:
    array = np.ascontiguousarray(data, dtype=np.float32)
    while len(blob) % 4:
        blob.append(0)
    gltf.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=len(blob), byteLength=array.nbytes,
                                                 target=34962))
    blob.extend(array.tobytes())
    accessor = pygltflib.Accessor(bufferView=len(gltf.bufferViews) - 1, componentType=5126, count=len(array),
                                  type="VEC3")
    if bounds:
        accessor.min = [float(v) for v in array.min(axis=0)]
        accessor.max = [float(v) for v in array.max(axis=0)]
    gltf.accessors.append(accessor)
    return len(gltf.accessors) - 1


def _add_targets(gltf: pygltflib.GLTF2, blob: bytearray, deltas: dict) -> dict[str, list[dict]]:
    """Append each preset's morph targets to the meshes it moves; its binds."""
    binds: dict[str, list[dict]] = {preset: [] for preset in deltas}
    meshes = {}
    for preset, moved in deltas.items():
        for (node, _k) in moved:
            meshes.setdefault(gltf.nodes[node].mesh, node)
    for mesh_index, node in meshes.items():
        mesh = gltf.meshes[mesh_index]
        names = list((mesh.extras or {}).get("targetNames", []))
        for preset, moved in deltas.items():
            if not any(n == node for n, _ in moved):
                continue
            for k, prim in enumerate(mesh.primitives):
                count = gltf.accessors[prim.attributes.POSITION].count
                dp, dn = moved.get((node, k), (np.zeros((count, 3)), np.zeros((count, 3))))
                prim.targets = (prim.targets or []) + [{"POSITION": _append(gltf, blob, dp, bounds=True),
                                                        "NORMAL": _append(gltf, blob, dn)}]
            binds[preset].append({"node": node, "index": len(names), "weight": 1.0})
            names.append(f"vrm_{preset}")
        mesh.extras = {**(mesh.extras or {}), "targetNames": names}
        mesh.weights = [0.0] * len(names)
    return binds


def _t_pose(gltf: pygltflib.GLTF2) -> None:
    """Raise the arms from hanging to the T-pose (VRM's rest pose)."""
    for node in gltf.nodes:
        side = {"shoulder_left": 1.0, "shoulder_right": -1.0}.get(node.name)
        if side is not None:
            half = side * math.pi / 4
            node.rotation = [0.0, 0.0, math.sin(half), math.cos(half)]


def vrm_extension(actor: ActorDefinition, gltf: pygltflib.GLTF2, binds: dict[str, list[dict]]) -> dict:
    index = {node.name: i for i, node in enumerate(gltf.nodes)}
    bones = {bone: {"node": index[node]} for node, bone in SHIPPED_BONES.items() if node in index}
    vertical = abs(next((m.rotation_x for m in actor.rig.micro if m.expression == "eyes_vertical"
                         and m.rotation_x), 0.35))
    horizontal = abs(next((m.rotation_y for m in actor.rig.micro if m.expression == "eyes_horizontal"
                           and m.rotation_y), 0.5))
    ranges = {key: {"inputMaxValue": 90.0, "outputScale": math.degrees(angle)}
              for key, angle in (("rangeMapHorizontalInner", horizontal), ("rangeMapHorizontalOuter", horizontal),
                                 ("rangeMapVerticalDown", vertical), ("rangeMapVerticalUp", vertical))}
    expressions = {preset: {"morphTargetBinds": bind_list, "isBinary": False,
                            "overrideBlink": "none", "overrideLookAt": "none", "overrideMouth": "none",
                            **OVERRIDES.get(preset, {})}
                   for preset, bind_list in binds.items()}
    return {
        "specVersion": "1.0",
        "meta": {"name": actor.name, "version": "1", "authors": ["The Aria developers"],
                 "copyrightInformation": "Copyright (c) 2026 The Aria developers",
                 "licenseUrl": "https://vrm.dev/licenses/1.0/", "otherLicenseUrl": LICENCE_URL,
                 "avatarPermission": "everyone", "allowExcessivelyViolentUsage": False,
                 "allowExcessivelySexualUsage": False, "commercialUsage": "corporation",
                 "allowPoliticalOrReligiousUsage": False, "allowAntisocialOrHateUsage": False,
                 "creditNotation": "unnecessary", "allowRedistribution": True,
                 "modification": "allowModificationRedistribution"},
        "humanoid": {"humanBones": bones},
        "firstPerson": {"meshAnnotations": []},
        "lookAt": {"type": "bone", "offsetFromHeadBone": [0.0, 0.06, 0.0], **ranges},
        "expressions": {"preset": expressions},
    }


def export_vrm(actor: str | Path, output: str | Path) -> Path:
    """Write ``actor`` (a shipped actor or any with the shipped node tree) as VRM 1.0."""
    definition = load_actor(actor)
    if definition.model_path is None or not definition.model_path.exists():
        raise FileError.single(definition.folder / "actor.toml", 0, "the actor has no model to export")
    missing = [node for node in ("hips", "head", "shoulder_left", "leg_left") if node not in definition.rig.node_names]
    if missing:
        raise FileError.single(definition.folder / "actor.toml", 0,
                               f"not the shipped node tree (no {', '.join(missing)}): cannot name humanoid bones")
    deltas = baked_deltas(definition)
    gltf = pygltflib.GLTF2.load_binary(str(definition.model_path))
    blob = bytearray(gltf.binary_blob() or b"")
    binds = _add_targets(gltf, blob, deltas)
    _t_pose(gltf)
    gltf.animations = []          # the clips assume the hanging arms; an importer retargets them by bone
    gltf.extensionsUsed = sorted(set(gltf.extensionsUsed or []) | {"VRMC_vrm"})
    gltf.extensions = {**(gltf.extensions or {}), "VRMC_vrm": vrm_extension(definition, gltf, binds)}
    gltf.asset.generator = "aria export"
    gltf.buffers[0].byteLength = len(blob)
    gltf.set_binary_blob(bytes(blob))
    data = b"".join(gltf.save_to_bytes())
    write_bytes_atomically(output, data)
    return Path(output)
