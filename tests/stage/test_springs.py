"""Spring bones: a VRM's VRMC_springBone chain imported with the avatar
follows the body clips with a lag, settles back, keeps its bone lengths and
gives the same frames on every run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aria.actor import load_actor
from aria.stage.clips import ClipPlayer, load_actor_clips
from aria.stage.springs import chains_from
from aria.stage.vrm_import import import_vrm
from vrm_helpers import rewrite_glb

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def springy(exported_giggio, tmp_path_factory) -> Path:
    """The exported Giggio with his left forearm as a spring chain (elbow → hand)."""
    folder = tmp_path_factory.mktemp("springs")

    def edit(doc: dict) -> None:
        index = {n["name"]: i for i, n in enumerate(doc["nodes"])}
        doc["extensions"]["VRMC_springBone"] = {"specVersion": "1.0", "springs": [{"name": "forearm", "joints": [
            {"node": index["elbow_left"], "stiffness": 1.0, "gravityPower": 0.0, "dragForce": 0.4},
            {"node": index["hand_left"]}]}]}
        doc["extensionsUsed"].append("VRMC_springBone")

    out = rewrite_glb(exported_giggio, folder / "springy.vrm", edit)
    return import_vrm(out, "springy", folder / "actors")


@pytest.fixture(scope="module")
def springy_actor(springy):
    actor = load_actor(springy)
    return actor, load_actor_clips(actor)


def run(actor, clips, clip: str, seconds: float, fps: float = 30.0):
    """Hand positions with springs and as animated, frame by frame."""
    player = ClipPlayer()
    player.add_actor(actor.name, actor.rig, clips, None, chains_from(actor.data["vrm"]))
    player.play(actor.name, clip, at=0.0)
    zero = np.zeros(len(actor.channels))
    hand, elbow = actor.rig.node_names.index("hand_left"), actor.rig.node_names.index("elbow_left")
    sprung, animated, lengths = [], [], []
    for i in range(int(seconds * fps)):
        t = i / fps
        player.advance(t)
        pose = player.pose(actor.name, t, actor.rig.pose(zero))
        plain = player._clip_pose(actor.name, t, actor.rig.pose(zero))
        sprung.append(pose.world[hand][:3, 3])
        animated.append(plain.world[hand][:3, 3])
        lengths.append(np.linalg.norm(pose.world[hand][:3, 3] - pose.world[elbow][:3, 3]))
    return np.array(sprung), np.array(animated), np.array(lengths)


def test_the_chain_lags_behind_a_jump_and_settles(springy_actor):
    actor, clips = springy_actor
    assert actor.data["vrm"]["spring"][0]["joints"] == ["elbow_left", "hand_left"]
    sprung, animated, lengths = run(actor, clips, "jump", 3.0)
    gap = np.linalg.norm(sprung - animated, axis=1)
    assert gap[:int(1.3 * 30)].max() > 0.01              # the forearm lags during the jump (over 1 cm)
    assert gap[-15:].max() < 0.002                       # and hangs where the clip puts it once still
    assert np.isfinite(sprung).all()
    assert np.ptp(lengths) < 1e-6                        # the bone keeps its length


def test_springs_are_deterministic(springy_actor):
    actor, clips = springy_actor
    first, _, _ = run(actor, clips, "dance", 1.5)
    second, _, _ = run(actor, clips, "dance", 1.5)
    assert np.array_equal(first, second)


def test_a_bad_spring_is_refused_at_its_line(springy, tmp_path):
    original = (springy / "actor.toml").read_text()
    head, spring = original.split("[[vrm.spring]]")
    text = head + "[[vrm.spring]]" + spring.replace('"elbow_left"', '"elbow_lft"', 1)
    assert "elbow_lft" in text
    folder = tmp_path / "bad"
    folder.mkdir()
    for name in ("expressions.toml", "actions.txt", "springy.glb"):
        (folder / name).write_bytes((springy / name).read_bytes())
    (folder / "actor.toml").write_text(text)
    result = subprocess.run([sys.executable, "-m", "aria", "check", str(folder / "actor.toml")], cwd=ROOT,
                            capture_output=True, text=True, timeout=120)
    rows = text.splitlines()
    table = rows.index("[[vrm.spring]]")
    line = next(i for i, row in enumerate(rows, 1) if i > table and row.startswith("joints"))
    assert result.returncode == 1
    assert f"{folder / 'actor.toml'}:{line}: vrm spring: unknown node 'elbow_lft'" in result.stderr
