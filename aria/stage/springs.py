"""Spring bones (VRM ``VRMC_springBone`` / 0.x ``secondaryAnimation``): hair and
skirts that follow the body, as a simple verlet pass after the body clips.

Each chain's joint has a tail, the next joint of the chain. Every fixed step
(1/60 s, so the motion does not depend on the frame rate) a tail keeps its
velocity less the drag, is pulled towards where the animation puts it
(stiffness) and down (gravity), and is put back at its bone's length; the
joint turns its animated direction onto the tail's. Runtime state per actor;
a jump back in time or a long gap starts again from the animated pose, so a
render and a replay give the same frames."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from aria.expressions.rig import Rig, RigPose
from aria.expressions.transforms import align

STEP = 1.0 / 60.0
MAX_STEPS = 30          # a longer gap than half a second restarts from the animated pose


@dataclass(frozen=True)
class Chain:
    joints: tuple[str, ...]     # root first; the last one is the tip (it only carries the tail)
    stiffness: float = 1.0
    gravity: float = 0.0
    drag: float = 0.5


def chains_from(table: object) -> tuple[Chain, ...]:
    """The ``[[vrm.spring]]`` entries of an actor.toml (already checked by the actor loader)."""
    springs = table.get("spring", []) if isinstance(table, dict) else []
    return tuple(Chain(tuple(s["joints"]), float(s.get("stiffness", 1.0)), float(s.get("gravity", 0.0)),
                       float(s.get("drag", 0.5))) for s in springs)


class SpringPass:
    def __init__(self, rig: Rig, chains: tuple[Chain, ...]):
        self.rig = rig
        index = {n: i for i, n in enumerate(rig.node_names)}
        self.chains = [(c, [index[j] for j in c.joints if j in index]) for c in chains]
        self.chains = [(c, joints) for c, joints in self.chains if len(joints) >= 2]
        self._time: float | None = None
        self._tails: list[np.ndarray] = []      # per chain: (joints − 1, 3) current tails
        self._previous: list[np.ndarray] = []

    def _animated_tails(self, world: np.ndarray, joints: list[int]) -> np.ndarray:
        return np.array([world[j][:3, 3] for j in joints[1:]])

    def apply(self, pose: RigPose, t: float) -> RigPose:
        if not self.chains:
            return pose
        steps = 0 if self._time is None else int(round((t - self._time) / STEP))
        if self._time is None or not 0 <= steps <= MAX_STEPS:
            self._tails = [self._animated_tails(pose.world, joints) for _, joints in self.chains]
            self._previous = [tails.copy() for tails in self._tails]
            self._time, steps = t, 0
        self._time += steps * STEP
        local = pose.local.copy()
        for number, (chain, joints) in enumerate(self.chains):
            for _ in range(steps):
                self._step(chain, joints, pose, number)
            world = pose.world
            turned = world[joints[0]].copy()
            for k, joint in enumerate(joints[:-1]):
                parent = self.rig.parents[joint]
                parent_world = turned if k else (world[parent] if parent >= 0 else np.eye(4))
                here = parent_world @ local[joint] if k else world[joint]
                animated = (here @ local[joints[k + 1]])[:3, 3] - here[:3, 3]
                wanted = self._tails[number][k] - here[:3, 3]
                turn = align(animated, wanted) if np.linalg.norm(wanted) > 1e-9 else np.eye(3)
                turned = here.copy()
                turned[:3, :3] = turn @ here[:3, :3]
                local[joint] = np.linalg.inv(parent_world) @ turned
        world = np.empty_like(local)
        for i, parent in enumerate(self.rig.parents):
            world[i] = local[i] if parent < 0 else world[parent] @ local[i]
        return replace(pose, local=local, world=world)

    def _step(self, chain: Chain, joints: list[int], pose: RigPose, number: int) -> None:
        """One verlet step of a chain's tails against the animated pose."""
        tails, previous = self._tails[number], self._previous[number]
        animated = self._animated_tails(pose.world, joints)
        head = pose.world[joints[0]][:3, 3]
        for k in range(len(tails)):
            rest_head = pose.world[joints[k]][:3, 3]
            length = np.linalg.norm(animated[k] - rest_head)
            aim = (animated[k] - rest_head) / max(length, 1e-9)
            current = tails[k].copy()
            moved = (current + (current - previous[k]) * (1.0 - chain.drag)
                     + (aim * chain.stiffness + np.array([0.0, -chain.gravity, 0.0])) * STEP)
            direction = moved - head
            norm = np.linalg.norm(direction)
            tails[k] = head + (direction / norm * length if norm > 1e-9 else aim * length)
            previous[k] = current
            head = tails[k]
