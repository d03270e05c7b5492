"""The optional parts of a body animator are declared protocols: a show
poses the skeleton with an animator that has advance and pose, leaves the
rig's poses alone with one that only records commands, and the stage's clip
player is both a posing body and a clip catalogue."""

from __future__ import annotations

import numpy as np

from aria.actor import load_actor
from aria.show import ClipCatalogue, NoBodyAnimations, PosingBody, Show, clip_player_for


class Recorder:
    """Only the required half: names and play."""

    def __init__(self) -> None:
        self.played: list[str] = []

    def animation_names(self, actor: str) -> tuple[str, ...]:
        return ("wave",)

    def play(self, actor: str, name: str, time_scale: float = 1.0, at: float | None = None) -> None:
        self.played.append(name)


class Lifting(Recorder):
    """A posing body that moves every node up 1 m, and counts its advances."""

    def __init__(self) -> None:
        super().__init__()
        self.advanced: list[float] = []

    def advance(self, t: float) -> None:
        self.advanced.append(t)

    def pose(self, actor, t, pose):
        from dataclasses import replace
        world = pose.world.copy()
        world[:, 1, 3] += 1.0
        return replace(pose, world=world)


def test_a_show_poses_only_with_a_posing_body():
    giggio = load_actor("giggio")
    plain = Show([giggio], seed=1, body=Recorder()).step(0.5)
    lifting = Lifting()
    lifted = Show([giggio], seed=1, body=lifting).step(0.5)
    assert not isinstance(Recorder(), PosingBody) and isinstance(lifting, PosingBody)
    assert lifting.advanced == [0.5]
    np.testing.assert_allclose(lifted.poses[0].world[:, 1, 3] - plain.poses[0].world[:, 1, 3], 1.0)


def test_the_clip_player_is_a_posing_body_and_a_clip_catalogue():
    player = clip_player_for([load_actor("giggio")])
    assert isinstance(player, PosingBody) and isinstance(player, ClipCatalogue)
    assert isinstance(NoBodyAnimations(), PosingBody) and not isinstance(NoBodyAnimations(), ClipCatalogue)
