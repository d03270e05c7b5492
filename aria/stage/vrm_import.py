"""``aria import FILE.vrm --name NAME``: a VRM avatar (1.0 or 0.x) as an actor folder.

The folder gets the model, an ``actor.toml`` whose node tree is the file's
(a VRM 0.x model turned round to face +Z), whose ``[vrm]`` table drives the
avatar's expressions from the 17 channels, whose head, neck and eye
micro-expressions turn the humanoid bones (lookAt of bone type; of
expression type the look expressions), whose ``[humanoid]`` table names the
bones so the shipped body clips are retargeted to it (``clips_from``), and
the shipped singers' created expressions and action file — breathing,
blinking, looking around — so the avatar is alive at once."""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np

from aria.errors import FileError
from aria.expressions.transforms import quaternion_matrix
from aria.paths import PROJECT_ROOT
from aria.stage.tracks import matrix_quaternion
from aria.stage.assets import load_model
from aria.stage.gltf import GltfModel
from aria.stage.vrm import VrmAvatar, read_vrm
from aria.tomlfile import dumps, write_atomically

TEMPLATE = "giggio"       # the shipped actor whose expressions, actions and clips an import takes
# the shipped rig's head turns (actors/*/actor.toml): radians at intensity 1, about the actor's X, Y, Z
HEAD_TURNS = {"head_x": ((1.0, 0.0, 0.0), -0.5236), "head_y": ((0.0, 1.0, 0.0), 0.7853),
              "head_z": ((0.0, 0.0, 1.0), 0.35)}
TURN_ROUND = np.array([0.0, 1.0, 0.0, 0.0])     # 180° about Y: VRM 0.x faces −Z


def _quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    (ax, ay, az, aw), (bx, by, bz, bw) = a, b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def rig_nodes(model: GltfModel, turn_round: bool) -> list[dict]:
    """The model's nodes as ``[[node]]`` tables (TRS from each local matrix)."""
    out = []
    for node in model.nodes:
        m = node.matrix
        scale = np.linalg.norm(m[:3, :3], axis=0)
        rotation = matrix_quaternion(m[:3, :3] / np.where(scale > 0, scale, 1.0))
        translation = m[:3, 3].copy()
        if turn_round and node.parent < 0:
            rotation = _quaternion_product(TURN_ROUND, rotation)
            translation = translation * np.array([-1.0, 1.0, -1.0])
        entry = {"name": node.name, "translation": [round(float(v), 7) for v in translation],
                 "rotation": [round(float(v), 7) for v in rotation], "scale": [round(float(v), 7) for v in scale]}
        if node.parent >= 0:
            entry["parent"] = model.nodes[node.parent].name
        out.append(entry)
    return out


def _rest_world(nodes: list[dict]) -> dict[str, np.ndarray]:
    """Each node's rest rotation in actor space (3×3), parents first in the list."""
    world: dict[str, np.ndarray] = {}
    for entry in nodes:
        local = quaternion_matrix(np.asarray(entry["rotation"], float))
        parent = entry.get("parent")
        world[entry["name"]] = local if parent is None else world[parent] @ local
    return world


def _turn(node: str, expression: str, axis: tuple[float, float, float], angle: float,
          world: dict[str, np.ndarray]) -> dict:
    # micro rotations are in the node's frame, after its rest rotation: the actor's axis seen from the node
    local = world[node].T @ np.asarray(axis, float)
    return {"expression": expression, "object": node,
            "rotation": [round(float(v), 7) for v in local] + [round(angle, 7)]}


def micro_expressions(avatar: VrmAvatar, world: dict[str, np.ndarray]) -> list[dict]:
    micro = []
    head = avatar.bones.get("head")
    for channel, (axis, angle) in HEAD_TURNS.items():
        micro.append(_turn(head, channel, axis, angle, world))
    if avatar.look_at.kind == "bone":
        up = math.radians(avatar.look_at.degrees["vertical_up"])
        side = math.radians(avatar.look_at.degrees["horizontal_outer"])
        for bone in ("leftEye", "rightEye"):
            if bone in avatar.bones:
                micro.append(_turn(avatar.bones[bone], "eyes_vertical", (1.0, 0.0, 0.0), -up, world))
                micro.append(_turn(avatar.bones[bone], "eyes_horizontal", (0.0, 1.0, 0.0), side, world))
    return micro


def drives(avatar: VrmAvatar) -> list[dict]:
    """Which expression each channel shows, by side; only expressions the file has."""
    have = avatar.expressions
    table = [("ahh", "aa", 1.0, "positive"), ("ohh", "ou", 1.0, "positive")]
    for side in ("left", "right"):
        table += [(f"smile_{side}", "happy", 0.5, "positive"), (f"smile_{side}", "sad", 0.5, "negative"),
                  (f"brow_{side}", "surprised", 0.5, "positive"), (f"brow_{side}", "angry", 0.5, "negative"),
                  (f"lid_{side}", "relaxed", 0.5, "positive")]
        own = "blinkLeft" if side == "left" else "blinkRight"
        table.append((f"blink_{side}", own, 1.0, "positive") if own in have
                     else (f"blink_{side}", "blink", 0.5, "positive"))
    if avatar.look_at.kind == "expression":
        table += [("eyes_vertical", "lookUp", 1.0, "positive"), ("eyes_vertical", "lookDown", 1.0, "negative"),
                  ("eyes_horizontal", "lookLeft", 1.0, "positive"), ("eyes_horizontal", "lookRight", 1.0, "negative")]
    return [{"channel": c, "expression": e, "weight": w, "side": s} for c, e, w, s in table if e in have]


def spring_tables(avatar: VrmAvatar, model: GltfModel) -> list[dict]:
    """``[[vrm.spring]]`` chains; a VRM 0.x bone group names only each chain's
    root: the chain runs down its first children to a leaf."""
    children: dict[str, list[str]] = {}
    for node in model.nodes:
        if node.parent >= 0:
            children.setdefault(model.nodes[node.parent].name, []).append(node.name)
    out = []
    for chain in avatar.springs:
        joints = list(chain.joints)
        while len(joints) == 1 or (avatar.version == "0.x" and children.get(joints[-1])):
            below = children.get(joints[-1])
            if not below:
                break
            joints.append(below[0])
        if len(joints) >= 2:
            out.append({"joints": joints, "stiffness": min(100.0, max(0.0, chain.stiffness)),
                        "gravity": min(100.0, max(0.0, chain.gravity)), "drag": min(1.0, max(0.0, chain.drag))})
    return out


def actor_table(avatar: VrmAvatar, model: GltfModel, name: str, model_file: str, voice: str = "tenor") -> dict:
    nodes = rig_nodes(model, avatar.faces_minus_z)
    world = _rest_world(nodes)
    used = {d["expression"] for d in drives(avatar)}
    expressions = [{"name": e.name, "binds": [[node, target, weight] for node, target, weight in e.binds],
                    "binary": e.binary, "override_blink": e.override_blink, "override_look_at": e.override_look_at,
                    "override_mouth": e.override_mouth}
                   for e in avatar.expressions.values() if e.name in used]
    vrm = {"version": avatar.version, "look_at": avatar.look_at.kind, "expression": expressions,
           "drive": drives(avatar)}
    springs = spring_tables(avatar, model)
    if springs:
        vrm["spring"] = springs
    return {"name": name, "voice": voice, "expressions": "expressions.toml", "actions": "actions.txt",
            "model": model_file, "animation_default": "idle", "clips_from": TEMPLATE, "extra_channels": [],
            "humanoid": dict(avatar.bones),
            "vrm": vrm,
            "node": nodes, "micro": micro_expressions(avatar, world)}


def import_vrm(path: str | Path, name: str, actors: str | Path = "actors", voice: str = "tenor") -> Path:
    """Make ``actors/NAME/`` from a VRM file; returns the folder. Nothing is
    written when the file cannot be used."""
    path = Path(path)
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}", name):
        raise ValueError(f"{name!r}: an actor name is letters, digits, - and _ (up to 64)")
    folder = Path(actors) / name
    if (folder / "actor.toml").exists():
        raise FileError.single(folder / "actor.toml", 0, "an actor of that name exists: choose another --name")
    avatar = read_vrm(path)
    if "head" not in avatar.bones:
        raise FileError.single(path, 0, "not a humanoid: no head bone (the face and the clips need one)")
    model = load_model(path)
    model_file = f"{name}.glb"
    text = f"# {name}: imported from {path.name} (VRM {avatar.version}) by aria import\n" + dumps(
        actor_table(avatar, model, name, model_file, voice))
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(path, folder / model_file)
    template = PROJECT_ROOT / "actors" / TEMPLATE
    for file in ("expressions.toml", "actions.txt"):
        shutil.copyfile(template / file, folder / file)
    write_atomically(folder / "actor.toml", text)
    return folder
