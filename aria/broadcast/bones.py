"""An actor's humanoid bones as a normalised T-pose avatar would move them
(what VMC receivers apply), from the rig poses the show makes.

For every bone: N = R · R_rest⁻¹ · F, its world rotation's change from the
rest, after F, the turn from the T-pose to the actor's rest (F turns the
bone's T-pose direction onto its rest direction: a hanging arm is the T-pose
arm turned down). VMC wants each bone relative to its humanoid parent,
N_parent⁻¹ · N, in Unity's mirrored space, named as Unity's HumanBodyBones."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from aria.expressions.transforms import align

# the bone each bone points at in the T-pose, and that direction (actor space: x left, y up, z front)
_AIM = {"hips": ("spine", (0, 1, 0)), "spine": ("neck", (0, 1, 0)), "chest": ("neck", (0, 1, 0)),
        "upperChest": ("neck", (0, 1, 0)), "neck": ("head", (0, 1, 0))}
for _side, _x in (("left", 1), ("right", -1)):
    _AIM.update({f"{_side}UpperArm": (f"{_side}LowerArm", (_x, 0, 0)), f"{_side}LowerArm": (f"{_side}Hand", (_x, 0, 0)),
                 f"{_side}UpperLeg": (f"{_side}LowerLeg", (0, -1, 0)),
                 f"{_side}LowerLeg": (f"{_side}Foot", (0, -1, 0))})


def unity_name(bone: str) -> str:
    """VRM 1.0 bone name → Unity HumanBodyBones (``leftUpperArm`` → ``LeftUpperArm``)."""
    return bone[:1].upper() + bone[1:]


def humanoid_of(actor) -> dict[str, str]:
    """An actor's humanoid bone → node: its ``[humanoid]`` table, or the shipped tree's."""
    from aria.stage.vrm import SHIPPED_BONES
    table = actor.data.get("humanoid")
    bones = dict(table) if isinstance(table, dict) else {bone: node for node, bone in SHIPPED_BONES.items()}
    return {bone: node for bone, node in bones.items() if node in actor.rig.node_names}


def vmc_quaternion(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix in our space to a VMC (Unity) quaternion x, y, z, w."""
    m = rotation
    w = np.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
    x = np.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0
    y = np.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0
    z = np.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0
    x = np.copysign(x, m[2, 1] - m[1, 2])
    y = np.copysign(y, m[0, 2] - m[2, 0])
    z = np.copysign(z, m[1, 0] - m[0, 1])
    return float(x), float(-y), float(-z), float(w)


class Skeleton:
    """Compiled once from the rig's rest pose (aria.expressions.rig.Rig)."""

    def __init__(self, rig, bones: Mapping[str, str]):
        rest = rig.pose(np.zeros(len(rig.channels)))
        names = list(rig.node_names)
        self.index = {bone: names.index(node) for bone, node in bones.items() if node in names}
        by_node = {i: bone for bone, i in self.index.items()}
        parents = [int(p) for p in rig.parents]
        self.parent: dict[str, str | None] = {}
        for bone, i in self.index.items():
            j = parents[i]
            while j >= 0 and j not in by_node:
                j = parents[j]
            self.parent[bone] = by_node.get(j)
        self.order = sorted(self.index, key=lambda b: _depth(self.parent, b))
        self.rest_inverse = {b: np.linalg.inv(_rotation(rest.world[i])) for b, i in self.index.items()}
        self.fix = {}
        for bone in self.order:
            aim = _AIM.get(bone)
            if aim is not None and aim[0] in self.index:
                direction = rest.world[self.index[aim[0]]][:3, 3] - rest.world[self.index[bone]][:3, 3]
                if np.linalg.norm(direction) > 1e-9:
                    self.fix[bone] = align(np.asarray(aim[1], float), direction)
                    continue
            parent = self.parent[bone]
            self.fix[bone] = self.fix[parent] if parent is not None else np.eye(3)
        self.root_node = next((i for i in range(len(names)) if parents[i] < 0), 0)

    def normalised(self, pose) -> dict[str, np.ndarray]:
        return {b: _rotation(pose.world[i]) @ self.rest_inverse[b] @ self.fix[b] for b, i in self.index.items()}

    def bones(self, pose) -> list[tuple[str, tuple[float, float, float], tuple[float, float, float, float]]]:
        """(Unity name, local position, local rotation) per bone, parents first, mirrored for Unity."""
        rotations = self.normalised(pose)
        out = []
        for bone in self.order:
            parent = self.parent[bone]
            here = pose.world[self.index[bone]][:3, 3]
            if parent is None:
                local, offset = rotations[bone], here - pose.world[self.root_node][:3, 3]
            else:
                inverse = rotations[parent].T
                local, offset = inverse @ rotations[bone], inverse @ (here - pose.world[self.index[parent]][:3, 3])
            out.append((unity_name(bone), (-float(offset[0]), float(offset[1]), float(offset[2])),
                        vmc_quaternion(local)))
        return out

    def root(self, pose) -> tuple[str, tuple[float, float, float], tuple[float, float, float, float]]:
        world = pose.world[self.root_node]
        return ("root", (-float(world[0, 3]), float(world[1, 3]), float(world[2, 3])),
                vmc_quaternion(_rotation(world)))


def _rotation(m: np.ndarray) -> np.ndarray:
    r = m[:3, :3]
    scale = np.linalg.norm(r, axis=0)
    return r / np.where(scale > 0, scale, 1.0)[None, :]


def _depth(parent: dict[str, str | None], bone: str) -> int:
    depth = 0
    while parent[bone] is not None:
        bone, depth = parent[bone], depth + 1
    return depth
