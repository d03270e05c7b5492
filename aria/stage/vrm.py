"""VRM avatars (VRM 1.0 ``VRMC_vrm`` and VRM 0.x ``VRM``): read what the
stage can use, export the shipped actors, import an avatar as an actor folder.

A VRM file is a glTF binary with a humanoid (bone name → node), expressions
(morph-target binds, binary and override rules), lookAt (bone or expression)
and meta. Reading turns both versions into one :class:`VrmAvatar`: VRM 0.x
presets get their 1.0 names (``a`` → ``aa``, ``joy`` → ``happy``), bind
weights go from 0–100 to 0–1, binds on meshes become binds on the nodes that
show them, and ``faces_minus_z`` says the model must turn round (0.x models
face −Z; ours and VRM 1.0 face +Z)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any


from aria.errors import FileError, Problem
from aria.expressions.vrm import BLINKS, LOOKS, MOUTHS, Expression
from aria.stage.gltf import GltfError, gltf_json

HUMAN_BONES: tuple[str, ...] = (
    "hips", "spine", "chest", "upperChest", "neck", "head", "leftEye", "rightEye", "jaw",
    "leftUpperLeg", "leftLowerLeg", "leftFoot", "leftToes", "rightUpperLeg", "rightLowerLeg", "rightFoot",
    "rightToes", "leftShoulder", "leftUpperArm", "leftLowerArm", "leftHand", "rightShoulder", "rightUpperArm",
    "rightLowerArm", "rightHand")
REQUIRED_BONES: tuple[str, ...] = (
    "hips", "spine", "head", "leftUpperLeg", "leftLowerLeg", "leftFoot", "rightUpperLeg", "rightLowerLeg",
    "rightFoot", "leftUpperArm", "leftLowerArm", "leftHand", "rightUpperArm", "rightLowerArm", "rightHand")
EMOTIONS = ("happy", "angry", "sad", "relaxed", "surprised")
PRESETS: tuple[str, ...] = MOUTHS + BLINKS + EMOTIONS + LOOKS + ("neutral",)
# VRM 0.x presetName → VRM 1.0 preset (0.x has no "surprised")
PRESETS_0X = {"a": "aa", "i": "ih", "u": "ou", "e": "ee", "o": "oh", "blink": "blink", "blink_l": "blinkLeft",
              "blink_r": "blinkRight", "joy": "happy", "angry": "angry", "sorrow": "sad", "fun": "relaxed",
              "lookup": "lookUp", "lookdown": "lookDown", "lookleft": "lookLeft", "lookright": "lookRight",
              "neutral": "neutral"}
# the shipped actors' node → VRM humanoid bone (tools/write_rig.py's tree; the root is the actor's name)
SHIPPED_BONES = {"hips": "hips", "torso": "spine", "neck": "neck", "head": "head",
                 "eye_left": "leftEye", "eye_right": "rightEye",
                 "shoulder_left": "leftUpperArm", "elbow_left": "leftLowerArm", "hand_left": "leftHand",
                 "shoulder_right": "rightUpperArm", "elbow_right": "rightLowerArm", "hand_right": "rightHand",
                 "leg_left": "leftUpperLeg", "knee_left": "leftLowerLeg", "foot_left": "leftFoot",
                 "leg_right": "rightUpperLeg", "knee_right": "rightLowerLeg", "foot_right": "rightFoot"}


@dataclass(frozen=True)
class LookAt:
    kind: str                                   # bone | expression
    offset: tuple[float, float, float]          # from the head bone, metres
    degrees: dict[str, float]                   # range map outputs: horizontal_inner/outer, vertical_down/up


@dataclass(frozen=True)
class SpringChain:
    """Joints from root to tip (node names) and how they move (VRM springBone)."""

    name: str
    joints: tuple[str, ...]
    stiffness: float
    gravity: float
    drag: float


@dataclass(frozen=True)
class VrmAvatar:
    path: Path
    version: str                                # "1.0" or "0.x"
    meta: dict[str, Any]
    bones: dict[str, str]                       # humanoid bone → node name
    expressions: dict[str, Expression]          # preset (1.0 names) or custom name → expression
    look_at: LookAt
    springs: tuple[SpringChain, ...]
    faces_minus_z: bool
    ignored: tuple[str, ...]                    # what the file has that we cannot use, as messages


def _fail(path: Path, message: str) -> GltfError:
    return GltfError(path, message)


def read_vrm(path: str | Path) -> VrmAvatar:
    """Read a VRM 1.0 or 0.x file; :class:`GltfError` names the file when it is not one."""
    from aria.stage.assets import load_model
    path = Path(path)
    model = load_model(path)
    try:
        doc = gltf_json(path)
    except (ValueError, OSError) as exc:
        raise _fail(path, f"not a glTF binary with a JSON chunk ({exc})") from None
    extensions = doc.get("extensions") or {}
    names = [n.name for n in model.nodes]
    targets = {i: model.meshes[n.mesh].target_names for i, n in enumerate(model.nodes) if n.mesh is not None}
    try:
        if isinstance(extensions.get("VRMC_vrm"), dict):
            return _read_1(path, extensions, names, targets)
        if isinstance(extensions.get("VRM"), dict):
            mesh_nodes: dict[int, list[int]] = {}
            for i, node in enumerate(model.nodes):
                if node.mesh is not None:
                    mesh_nodes.setdefault(node.mesh, []).append(i)
            return _read_0(path, extensions["VRM"], names, targets, mesh_nodes)
    except (TypeError, AttributeError, ValueError, KeyError) as exc:
        # a field of the wrong kind (a list for a table, a string for a number): the file is malformed
        raise _fail(path, f"malformed VRM extension ({type(exc).__name__}: {exc})".splitlines()[0]) from None
    raise _fail(path, "not a VRM file (no VRMC_vrm or VRM extension)")


def _node(path: Path, names: list[str], index: Any, where: str) -> str:
    if not isinstance(index, int) or not 0 <= index < len(names):
        raise _fail(path, f"{where}: node {index!r} does not exist")
    return names[index]


def _target(path: Path, targets: dict[int, tuple[str, ...]], node: int, index: Any, where: str) -> str:
    names = targets.get(node, ())
    if not isinstance(index, int) or not 0 <= index < len(names):
        raise _fail(path, f"{where}: morph target {index!r} does not exist on node {node}")
    return names[index]


def _read_1(path: Path, extensions: dict, names: list[str], targets: dict) -> VrmAvatar:
    vrm = extensions["VRMC_vrm"]
    bones = {bone: _node(path, names, entry.get("node"), f"humanoid bone {bone}")
             for bone, entry in ((vrm.get("humanoid") or {}).get("humanBones") or {}).items()}
    expressions, ignored = {}, []
    table = vrm.get("expressions") or {}
    for group in ("preset", "custom"):
        for name, entry in (table.get(group) or {}).items():
            binds = []
            for bind in entry.get("morphTargetBinds") or []:
                node = bind.get("node")
                where = f"expression {name}"
                binds.append((_node(path, names, node, where), _target(path, targets, node, bind.get("index"), where),
                              min(1.0, max(0.0, float(bind.get("weight", 1.0))))))
            if entry.get("materialColorBinds") or entry.get("textureTransformBinds"):
                ignored.append(f"expression {name}: material colour and texture transform binds are not drawn")
            expressions[name] = Expression(name, tuple(binds), bool(entry.get("isBinary", False)),
                                           _override(entry.get("overrideBlink")),
                                           _override(entry.get("overrideLookAt")),
                                           _override(entry.get("overrideMouth")))
    look = vrm.get("lookAt") or {}
    degrees = {key: float((look.get(field) or {}).get("outputScale", 10.0))
               for key, field in (("horizontal_inner", "rangeMapHorizontalInner"),
                                  ("horizontal_outer", "rangeMapHorizontalOuter"),
                                  ("vertical_down", "rangeMapVerticalDown"), ("vertical_up", "rangeMapVerticalUp"))}
    look_at = LookAt(str(look.get("type", "bone")), tuple(look.get("offsetFromHeadBone") or (0.0, 0.06, 0.0)),
                     degrees)
    springs = _springs_1(path, extensions.get("VRMC_springBone") or {}, names)
    return VrmAvatar(path, "1.0", dict(vrm.get("meta") or {}), bones, expressions, look_at, springs, False,
                     tuple(ignored))


def _override(value: Any) -> str:
    return value if value in ("block", "blend") else "none"


def _springs_1(path: Path, table: dict, names: list[str]) -> tuple[SpringChain, ...]:
    out = []
    for k, spring in enumerate(table.get("springs") or []):
        joints = spring.get("joints") or []
        if len(joints) < 2:
            continue
        first = joints[0]
        out.append(SpringChain(str(spring.get("name", f"spring_{k}")),
                               tuple(_node(path, names, j.get("node"), f"spring {k}") for j in joints),
                               float(first.get("stiffness", 1.0)), float(first.get("gravityPower", 0.0)),
                               float(first.get("dragForce", 0.5))))
    return tuple(out)


def _read_0(path: Path, vrm: dict, names: list[str], targets: dict, mesh_nodes: dict) -> VrmAvatar:
    bones = {}
    for entry in (vrm.get("humanoid") or {}).get("humanBones") or []:
        bone = entry.get("bone")
        if isinstance(bone, str):
            bones[bone] = _node(path, names, entry.get("node"), f"humanoid bone {bone}")
    expressions, ignored = {}, []
    for group in (vrm.get("blendShapeMaster") or {}).get("blendShapeGroups") or []:
        preset = str(group.get("presetName", "unknown")).lower()
        name = PRESETS_0X.get(preset) or str(group.get("name", preset))
        binds = []
        for bind in group.get("binds") or []:
            for node in mesh_nodes.get(bind.get("mesh"), []):
                binds.append((names[node], _target(path, targets, node, bind.get("index"), f"blend shape {name}"),
                              min(1.0, max(0.0, float(bind.get("weight", 100.0)) / 100.0))))
        if group.get("materialValues"):
            ignored.append(f"blend shape {name}: material values are not drawn")
        expressions[name] = Expression(name, tuple(binds), bool(group.get("isBinary", False)))
    first = vrm.get("firstPerson") or {}
    kind = "expression" if str(first.get("lookAtTypeName", "Bone")).lower() == "blendshape" else "bone"
    degrees = {key: float((first.get(field) or {}).get("yRange", 10.0))
               for key, field in (("horizontal_inner", "lookAtHorizontalInner"),
                                  ("horizontal_outer", "lookAtHorizontalOuter"),
                                  ("vertical_down", "lookAtVerticalDown"), ("vertical_up", "lookAtVerticalUp"))}
    offset = first.get("firstPersonBoneOffset") or {}
    look_at = LookAt(kind, (-float(offset.get("x", 0.0)), float(offset.get("y", 0.06)), -float(offset.get("z", 0.0))),
                     degrees)
    springs = []
    for k, group in enumerate((vrm.get("secondaryAnimation") or {}).get("boneGroups") or []):
        for root in group.get("bones") or []:
            springs.append(SpringChain(f"{group.get('comment') or 'spring'}_{k}_{root}",
                                       (_node(path, names, root, f"bone group {k}"),),
                                       float(group.get("stiffiness", 1.0)), float(group.get("gravityPower", 0.0)),
                                       float(group.get("dragForce", 0.5))))
    return VrmAvatar(path, "0.x", dict(vrm.get("meta") or {}), bones, expressions, look_at, tuple(springs), True,
                     tuple(ignored))


def vrm_problems(path: str | Path) -> list[Problem]:
    """What the stage cannot use in a VRM file, one ``path:0: message`` each
    (``aria check FILE.vrm``): an unreadable file, a rig that is not a
    humanoid, expressions the 17 channels look for and do not find."""
    path = Path(path)
    try:
        avatar = read_vrm(path)
    except FileError as exc:
        return list(exc.problems)
    problems = [Problem(path, 0, f"not a humanoid: required bone {bone!r} is missing")
                for bone in REQUIRED_BONES if bone not in avatar.bones]
    expected = MOUTHS + EMOTIONS + (LOOKS if avatar.look_at.kind == "expression" else ())
    for name in expected:
        if name not in avatar.expressions:
            problems.append(Problem(path, 0, f"expression {name!r} is missing: its channels stay still"))
    if "blink" not in avatar.expressions and not {"blinkLeft", "blinkRight"} <= set(avatar.expressions):
        problems.append(Problem(path, 0, "no blink expression: the actor cannot blink"))
    for name, expression in avatar.expressions.items():
        if not expression.binds and name != "neutral":
            problems.append(Problem(path, 0, f"expression {name!r} binds no morph target: it shows nothing"))
    if avatar.look_at.kind == "bone" and not {"leftEye", "rightEye"} & set(avatar.bones):
        problems.append(Problem(path, 0, "lookAt is of bone type but there are no eye bones: the eyes stay still"))
    problems += [Problem(path, 0, message) for message in avatar.ignored]
    return problems
