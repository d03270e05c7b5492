"""Body clips from one humanoid to another, by VRM bone name and rest pose.

Each clip is sampled on the source rig; for every humanoid bone the source
bone's change of world rotation from its rest is applied to the target bone,
after turning the target's rest bone direction onto the source's (so a clip
keyed on hanging arms poses a T-posed avatar's arms the same way). Local
rotations follow from the target's own chain; the hips' move is scaled by
the ratio of hip heights. The result is ordinary LINEAR tracks."""

from __future__ import annotations

import numpy as np

from aria.expressions.rig import Rig
from aria.expressions.transforms import align, quaternion_matrix
from aria.stage.tracks import Clip, Track, matrix_quaternion

SAMPLE_RATE = 30.0      # keys per second of a retargeted clip
# the bone whose direction (from this bone to it) aligns each bone's rest pose
CHILD = {"hips": "spine", "spine": "neck", "chest": "neck", "upperChest": "neck", "neck": "head",
         "leftUpperArm": "leftLowerArm", "leftLowerArm": "leftHand", "rightUpperArm": "rightLowerArm",
         "rightLowerArm": "rightHand", "leftUpperLeg": "leftLowerLeg", "leftLowerLeg": "leftFoot",
         "rightUpperLeg": "rightLowerLeg", "rightLowerLeg": "rightFoot"}
PARENT = {"leftHand": "leftLowerArm", "rightHand": "rightLowerArm", "leftFoot": "leftLowerLeg",
          "rightFoot": "rightLowerLeg", "head": "neck"}


class Retargeter:
    """Maps clips of ``source`` (bones: VRM bone → node) onto ``target``."""

    def __init__(self, source: Rig, source_bones: dict[str, str], target: Rig, target_bones: dict[str, str]):
        self.source, self.target = source, target
        self.bones = [b for b in source_bones if b in target_bones
                      and source_bones[b] in source.node_names and target_bones[b] in target.node_names]
        self.s_index = {b: source.node_names.index(source_bones[b]) for b in self.bones}
        self.t_index = {b: target.node_names.index(target_bones[b]) for b in self.bones}
        source_rest, target_rest = source.pose(np.zeros(len(source.channels))), target.pose(np.zeros(len(target.channels)))
        self.s_rest, self.s_rest_local = source_rest.world, source_rest.local
        self.t_rest, self.t_rest_local = target_rest.world, target_rest.local
        self.s_node = {n: i for i, n in enumerate(source.node_names)}
        self.correction = {b: self._correction(b) for b in self.bones}
        for bone, parent in PARENT.items():
            if bone in self.correction and parent in self.correction:
                self.correction[bone] = self.correction[parent]
        hips = "hips" if "hips" in self.bones else None
        self.scale = (float(self.t_rest[self.t_index[hips], 1, 3] / self.s_rest[self.s_index[hips], 1, 3])
                      if hips and abs(self.s_rest[self.s_index[hips], 1, 3]) > 1e-6 else 1.0)

    def _correction(self, bone: str) -> np.ndarray:
        child = CHILD.get(bone)
        if child not in self.s_index:
            return np.eye(3)
        ds = self.s_rest[self.s_index[child], :3, 3] - self.s_rest[self.s_index[bone], :3, 3]
        dt = self.t_rest[self.t_index[child], :3, 3] - self.t_rest[self.t_index[bone], :3, 3]
        if np.linalg.norm(ds) < 1e-9 or np.linalg.norm(dt) < 1e-9:
            return np.eye(3)
        return align(dt, ds)

    def _source_world(self, clip: Clip, times: np.ndarray) -> np.ndarray:
        """(times, nodes, 4, 4) world matrices of the source rig playing ``clip``."""
        local = np.broadcast_to(self.s_rest_local, (len(times),) + self.s_rest_local.shape).copy()
        for track in clip.tracks:
            i = self.s_node.get(track.node)
            if i is None:
                continue
            values = np.array([track.sample(float(t)) for t in times])
            if track.path == "rotation":
                scale = np.linalg.norm(self.s_rest_local[i, :3, :3], axis=0)
                local[:, i, :3, :3] = quaternion_matrix(values) * scale[None, None, :]
            elif track.path == "translation":
                local[:, i, :3, 3] = values
        world = np.empty_like(local)
        for i, parent in enumerate(self.source.parents):
            world[:, i] = local[:, i] if parent < 0 else world[:, parent] @ local[:, i]
        return world

    def clip(self, clip: Clip) -> Clip:
        count = max(2, int(np.ceil(clip.duration * SAMPLE_RATE)) + 1)
        times = np.linspace(0.0, max(clip.duration, 1e-3), count)
        by_target = {self.t_index[b]: b for b in self.bones}
        source = self._source_world(clip, times)
        world = np.empty((count,) + self.t_rest.shape)
        tracks = []
        for i, parent in enumerate(self.target.parents):
            parent_world = np.broadcast_to(np.eye(4), (count, 4, 4)) if parent < 0 else world[:, parent]
            world[:, i] = parent_world @ self.t_rest_local[i]
            bone = by_target.get(i)
            if bone is None:
                continue
            s = self.s_index[bone]
            delta = source[:, s, :3, :3] @ np.linalg.inv(self.s_rest[s, :3, :3])
            rotation = delta @ self.correction[bone] @ self._rotation(self.t_rest[i])
            parent_rotation = parent_world[:, :3, :3] / _scales(parent_world)[:, None, :]
            local = np.swapaxes(parent_rotation, 1, 2) @ rotation
            world[:, i, :3, :3] = rotation * self._scale(self.t_rest[i])[None, None, :]
            quats = np.array([matrix_quaternion(m) for m in local])
            for k in range(1, len(quats)):
                if quats[k] @ quats[k - 1] < 0:
                    quats[k] = -quats[k]
            node = self.target.node_names[i]
            tracks.append(Track(node, "rotation", "LINEAR", times, quats))
            if bone == "hips" and any(t.path == "translation" for t in clip.tracks):
                move = (source[:, s, :3, 3] - self.s_rest[s, :3, 3]) * self.scale
                moved = self.t_rest_local[i][:3, 3] + np.einsum("tij,tj->ti", np.swapaxes(parent_rotation, 1, 2),
                                                                 move / _scales(parent_world))
                tracks.append(Track(node, "translation", "LINEAR", times, moved))
        return Clip(clip.name, tuple(tracks), clip.loop, clip.fade, clip.duration)

    @staticmethod
    def _scale(m: np.ndarray) -> np.ndarray:
        scale = np.linalg.norm(m[:3, :3], axis=0)
        return np.where(scale > 0, scale, 1.0)

    def _rotation(self, m: np.ndarray) -> np.ndarray:
        return m[:3, :3] / self._scale(m)[None, :]


def _scales(m: np.ndarray) -> np.ndarray:
    scale = np.linalg.norm(m[..., :3, :3], axis=-2)
    return np.where(scale > 0, scale, 1.0)
