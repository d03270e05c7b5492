"""VRM avatars: export the shipped actors as VRM 1.0, import them back (and a
VRM 0.x file made from the same model by the 0.x spec's structure), check
what a file lacks, and play the shipped clips on the imported humanoid."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aria.actor import load_actor
from aria.errors import FileError
from aria.expressions.library import ChannelSet
from aria.expressions.vrm import Drive, Expression, ExpressionLayer
from aria.stage.assets import build_asset, load_model
from aria.stage.clips import ClipPlayer, load_actor_clips
from aria.stage.gltf import gltf_json
from aria.stage.vrm import PRESETS_0X, REQUIRED_BONES, read_vrm, vrm_problems
from aria.stage.vrm_import import import_vrm
from vrm_helpers import rewrite_glb

ROOT = Path(__file__).resolve().parents[2]


def aria(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aria", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


@pytest.fixture(scope="module")
def exported(exported_giggio) -> Path:
    return exported_giggio


@pytest.fixture(scope="module")
def imported(exported: Path) -> Path:
    result = aria("import", str(exported), "--name", "gvrm", "--actors", str(exported.parent / "actors"),
                  "--voice", "baritone", cwd=exported.parent)
    assert result.returncode == 0, result.stderr
    return exported.parent / "actors" / "gvrm"


def vrm0_from(path: Path, out: Path, drop: tuple[str, ...] = ()) -> Path:
    """The exported VRM 1.0 rewritten with the VRM 0.x extension: model turned
    to face −Z, binds on meshes with weights 0–100, presetName groups."""
    presets = {v: k for k, v in PRESETS_0X.items()}

    def edit(doc: dict) -> None:
        vrm = doc["extensions"].pop("VRMC_vrm")
        doc["nodes"][doc["scenes"][0]["nodes"][0]]["rotation"] = [0.0, 1.0, 0.0, 0.0]
        groups = [{"name": name.capitalize(), "presetName": presets[name], "isBinary": False, "materialValues": [],
                   "binds": [{"mesh": doc["nodes"][b["node"]]["mesh"], "index": b["index"], "weight": 100.0}
                             for b in entry["morphTargetBinds"]]}
                  for name, entry in vrm["expressions"]["preset"].items() if name in presets and name not in drop]
        doc["extensions"]["VRM"] = {
            "specVersion": "0.0", "meta": {"title": "giggio", "licenseName": "Other"},
            "humanoid": {"humanBones": [{"bone": b, "node": v["node"], "useDefaultValues": True}
                                        for b, v in vrm["humanoid"]["humanBones"].items() if b not in drop]},
            "blendShapeMaster": {"blendShapeGroups": groups},
            "firstPerson": {"lookAtTypeName": "Bone", "lookAtVerticalUp": {"xRange": 90, "yRange": 20},
                            "lookAtHorizontalOuter": {"xRange": 90, "yRange": 28}}}
        doc["extensionsUsed"] = ["VRM"]

    return rewrite_glb(path, out, edit)


def face_points(actor, vector: np.ndarray, node: str) -> np.ndarray:
    """The stage-space vertices of one node's meshes, sorted (order-free)."""
    model = load_model(actor.model_path)
    asset = build_asset(actor.name, model, actor.rig)
    pose = actor.rig.pose(vector)
    points = asset.vertices(pose, asset.palette(pose, np.eye(4)))[:, :3]
    mine = points[(asset.joints[:, 0] == model.node_index(node)) & (asset.weights[:, 0] == 1.0)]
    return mine[np.lexsort(mine.T)]


def test_export_is_a_vrm_1_0_humanoid_with_expressions_lookat_and_licence(exported):
    doc = gltf_json(exported)
    assert "VRMC_vrm" in doc["extensionsUsed"] and not doc.get("animations")
    vrm = doc["extensions"]["VRMC_vrm"]
    assert vrm["specVersion"] == "1.0"
    bones = vrm["humanoid"]["humanBones"]
    assert set(REQUIRED_BONES) <= set(bones)
    names = [n["name"] for n in doc["nodes"]]
    assert names[bones["leftHand"]["node"]] == "hand_left" and names[bones["head"]["node"]] == "head"
    # T-pose: the left upper arm is turned 90° about Z (its hanging arm now points to +X)
    assert np.allclose(doc["nodes"][bones["leftUpperArm"]["node"]]["rotation"], [0, 0, 2 ** -0.5, 2 ** -0.5])
    presets = vrm["expressions"]["preset"]
    for name in ("aa", "ih", "ou", "ee", "oh", "blink", "blinkLeft", "blinkRight", "happy", "angry", "sad",
                 "relaxed", "surprised"):
        assert presets[name]["morphTargetBinds"], name
        for bind in presets[name]["morphTargetBinds"]:
            mesh = doc["meshes"][doc["nodes"][bind["node"]]["mesh"]]
            assert mesh["extras"]["targetNames"][bind["index"]] == f"vrm_{name}"
            assert all(len(p["targets"]) == len(mesh["extras"]["targetNames"]) for p in mesh["primitives"])
    assert vrm["lookAt"]["type"] == "bone" and {"leftEye", "rightEye"} <= set(bones)
    assert vrm["lookAt"]["rangeMapVerticalUp"]["outputScale"] == pytest.approx(np.degrees(0.35))
    meta = vrm["meta"]
    assert meta["licenseUrl"].startswith("https://vrm.dev/licenses/") and meta["authors"]
    assert meta["avatarPermission"] == "everyone" and meta["modification"] == "allowModificationRedistribution"
    assert vrm_problems(exported) == []


def test_round_trip_shows_the_same_face(imported):
    original, again = load_actor("giggio"), load_actor(imported)
    channels = ChannelSet()
    for channel, node in (("ahh", "mouth"), ("ohh", "mouth"), ("blink_left", "lid_upper_left"),
                          ("blink_right", "lid_upper_right")):
        vector = np.zeros(len(channels))
        vector[channels.index(channel)] = 1.0
        before = face_points(original, vector, node)
        after = face_points(again, vector, node)
        rest = face_points(again, np.zeros(len(channels)), node)
        assert np.abs(after - rest).max() > 0.003, channel        # the channel moves the avatar …
        assert np.abs(after - before).max() < 1e-4, channel       # … exactly as it moves the original


def test_import_writes_a_living_actor(imported):
    actor = load_actor(imported)
    toml = (imported / "actor.toml").read_text()
    assert 'clips_from = "giggio"' in toml and "[humanoid]" in toml and actor.voice == "baritone"
    drives = {(d["channel"], d["expression"], d["side"]) for d in actor.data["vrm"]["drive"]}
    assert {("ahh", "aa", "positive"), ("smile_left", "sad", "negative"), ("blink_left", "blinkLeft", "positive"),
            ("brow_right", "angry", "negative"), ("lid_left", "relaxed", "positive")} <= drives
    # head and eyes turn the humanoid bones
    moved = {(m.expression, m.object) for m in actor.rig.micro}
    assert {("head_x", "head"), ("head_y", "head"), ("eyes_vertical", "eye_left"),
            ("eyes_horizontal", "eye_right")} <= moved
    # the thesis' default actions: breathing (with blinking and looking around) is the default
    assert actor.actions.groups[0].default == "respirar"
    assert aria("check", str(imported / "actor.toml"), str(imported / "actions.txt"), cwd=imported).returncode == 0


def test_every_shipped_clip_plays_on_the_imported_humanoid(imported):
    original, again = load_actor("giggio"), load_actor(imported)
    player = ClipPlayer()
    player.add_actor("g", original.rig, load_actor_clips(original), "idle")
    player.add_actor("v", again.rig, load_actor_clips(again), "idle")
    zero = np.zeros(len(original.channels))
    hands = ("hand_left", "hand_right", "foot_left", "foot_right", "head")

    def positions(name, actor, t):
        pose = player.pose(name, t, actor.rig.pose(zero))
        return np.array([pose.world[actor.rig.node_names.index(n)][:3, 3] for n in hands])

    rest_gap = np.abs(again.rig.pose(zero).world[again.rig.node_names.index("hand_left")][:3, 3]
                      - original.rig.pose(zero).world[original.rig.node_names.index("hand_left")][:3, 3]).max()
    assert rest_gap > 0.2          # the avatar rests in a T-pose, the original with hanging arms
    clock = 0.0
    for clip in sorted(load_actor_clips(original)):
        clock += 20.0
        player.play("g", clip, at=clock)
        player.play("v", clip, at=clock)
        for dt in (0.0, 0.4, 1.0, 1.7):
            player.advance(clock + dt)
            gap = np.abs(positions("g", original, clock + dt) - positions("v", again, clock + dt)).max()
            assert gap < 0.002, (clip, dt, gap)


def test_vrm_0x_turns_round_and_reads_presets(exported, tmp_path):
    old = vrm0_from(exported, tmp_path / "old.vrm")
    avatar = read_vrm(old)
    assert avatar.version == "0.x" and avatar.faces_minus_z
    assert avatar.expressions["happy"].binds[0][2] == 1.0          # weight 100 → 1
    assert avatar.look_at.degrees["vertical_up"] == 20.0
    actor = load_actor(import_vrm(old, "old", tmp_path / "actors"))
    world = actor.rig.pose(np.zeros(len(actor.channels))).world
    nose, head = (world[actor.rig.node_names.index(n)][:3, 3] for n in ("nose", "head"))
    assert nose[2] > head[2] + 0.05          # faces the audience (+Z) again
    vector = np.zeros(len(actor.channels))
    vector[actor.channels.index("head_y")] = 1.0
    turned = actor.rig.pose(vector).world
    nose_turned = turned[actor.rig.node_names.index("nose")][:3, 3]
    assert nose_turned[0] > nose[0] + 0.03    # head_y turns to the actor's left (+X), as on the shipped rig


def test_check_reports_what_it_cannot_use(exported, tmp_path):
    broken = vrm0_from(exported, tmp_path / "broken.vrm", drop=("leftFoot", "sad", "happy"))
    result = aria("check", str(broken), cwd=tmp_path)
    assert result.returncode == 1
    lines = result.stderr.splitlines()
    assert f"{broken}:0: not a humanoid: required bone 'leftFoot' is missing" in lines
    assert f"{broken}:0: expression 'sad' is missing: its channels stay still" in lines
    assert f"{broken}:0: expression 'happy' is missing: its channels stay still" in lines
    assert any("'surprised' is missing" in line for line in lines)     # VRM 0.x has no such preset
    not_vrm = aria("check", str(tmp_path / "x.vrm"), cwd=tmp_path)
    assert not_vrm.returncode == 1 and "no such file" in not_vrm.stderr


def test_expression_layer_binary_and_overrides():
    channels = ChannelSet()
    layer = ExpressionLayer(channels, (
        Expression("blink", (("face", "eyes_shut", 1.0),)),
        Expression("surprised", (("face", "wide", 1.0),), binary=True, override_blink="block"),
        Expression("happy", (("face", "smile", 1.0),), override_blink="blend"),
    ), (Drive("blink_left", "blink", 1.0), Drive("brow_left", "surprised", 1.0),
        Drive("smile_left", "happy", 1.0), Drive("smile_right", "happy", 1.0, "negative")))
    def weights(**values):
        v = np.zeros(len(channels))
        for name, value in values.items():
            v[channels.index(name)] = value
        return dict(zip(layer.names, layer.expression_weights(v)))
    assert weights(blink_left=0.8)["blink"] == pytest.approx(0.8)
    assert weights(blink_left=0.8, brow_left=0.3) == pytest.approx({"blink": 0.8, "surprised": 0.0, "happy": 0.0})
    assert weights(blink_left=0.8, brow_left=0.7) == pytest.approx({"blink": 0.0, "surprised": 1.0, "happy": 0.0})
    assert weights(blink_left=0.8, smile_left=0.5)["blink"] == pytest.approx(0.4)
    assert weights(smile_right=-0.6)["happy"] == pytest.approx(0.6)     # the negative side drives it
    assert weights(smile_right=0.6)["happy"] == 0.0
    batch = layer.morph_weights(np.zeros((4, 3, len(channels))))
    assert batch.shape == (4, 3, 3)


def test_an_imported_actor_sings_a_shipped_score(imported, tmp_path):
    from aria.performing.production import Production
    score = tmp_path / "mattinata"
    shutil.copytree(ROOT / "scores" / "mattinata", score)
    performance = score / "performance.toml"
    performance.write_text(performance.read_text().replace('actor = "giggio"', f'actor = "{imported}"')
                           .replace("face:Giggio", "face:gvrm"))
    production = Production(performance, conducted=False, start_bar=7)
    production.start_autonomous(0.0)          # the score plays at its own tempo, no conductor
    show = production.show
    singer = [a.name for a in show.actors].index("gvrm")
    column = show.actors[singer].rig.morph_targets.index(("mouth", "vrm_aa"))
    opened = [show.step(i / 10).poses[singer].morph_weights[column] for i in range(40)]
    # the mouth opens on the words and falls back between them at least to the
    # happy face's own opening (the score cues feliz at 0.9 from bar 6: an open smile)
    actor = show.actors[singer]
    smile_opening = actor.expressions["feliz"].vector(actor.channels)[actor.channels.index("ahh")] * 0.9
    assert max(opened) > 0.3 and min(opened) <= smile_opening + 0.01 and max(opened) - min(opened) > 0.3, opened


def test_render_casts_an_imported_actor_in_a_shipped_role(imported, tmp_path):
    from aria.performing.production import Production
    production = Production("mattinata", recast={"giggio": str(imported)})
    assert [a.name for a in production.actors] == ["gvrm", "Valquiria"]
    # the score's close-ups of Giggio are now the imported actor's
    cameras = {c.name for c in production.performance.cues if c.kind == "camera"}
    assert "face:gvrm" in cameras and "face:Giggio" not in cameras
    video = tmp_path / "sings.mp4"
    result = aria("render", "mattinata", "--cast", f"giggio={imported}", "-o", str(video), "--from", "10",
                  "--seconds", "1", "--size", "160x96", "--camera", "face:gvrm", "--no-audio", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "30 frames" in result.stderr
    import imageio_ffmpeg
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert frames == 30
    for cast, message in ((f"tenor={imported}", "has no cast member 'tenor' (cast: giggio, valquiria)"),
                          ("giggio=nobody", "--cast giggio=nobody: no such actor"),
                          ("giggio", "--cast takes ROLE=ACTOR")):
        bad = aria("render", "mattinata", "--cast", cast, "-o", str(tmp_path / "bad.mp4"), "--no-audio", cwd=tmp_path)
        lines = bad.stderr.strip().splitlines()
        assert bad.returncode == 2 and message in lines[-1], bad.stderr
        assert cast == "giggio" or len(lines) == 1, bad.stderr
    assert not (tmp_path / "bad.mp4").exists()


@pytest.mark.parametrize("change, message", [
    (lambda vrm: vrm["humanoid"].update(humanBones=[1, 2]), "malformed VRM extension"),
    (lambda vrm: vrm["expressions"]["preset"]["aa"]["morphTargetBinds"][0].update(index=500),
     "expression aa: morph target 500 does not exist"),
])
def test_a_malformed_vrm_is_one_line_and_imports_nothing(exported, tmp_path, change, message):
    bad = rewrite_glb(exported, tmp_path / "bad.vrm", lambda doc: change(doc["extensions"]["VRMC_vrm"]))
    problems = vrm_problems(bad)
    assert len(problems) == 1 and message in problems[0].message and problems[0].line == 0
    with pytest.raises(FileError) as caught:
        import_vrm(bad, "bad", tmp_path / "actors")
    assert str(caught.value.problems[0]).startswith(f"{bad}:0: ")
    assert not (tmp_path / "actors" / "bad").exists()


def test_import_refuses_to_overwrite_an_actor(exported, imported):
    result = aria("import", str(exported), "--name", "gvrm", "--actors", str(imported.parent), cwd=imported.parent)
    assert result.returncode == 1 and "an actor of that name exists" in result.stderr
    assert load_actor(imported).name == "gvrm"


def test_look_at_of_expression_type_drives_the_look_expressions(imported):
    from dataclasses import replace as changed

    from aria.stage.vrm import LookAt
    from aria.stage.vrm_import import drives
    avatar = read_vrm(imported / "gvrm.glb")
    looks = {name: Expression(name, ()) for name in ("lookUp", "lookDown", "lookLeft", "lookRight")}
    by_expression = changed(avatar, look_at=LookAt("expression", (0.0, 0.06, 0.0), avatar.look_at.degrees),
                            expressions={**avatar.expressions, **looks})
    table = {(d["channel"], d["side"]): d["expression"] for d in drives(by_expression)}
    assert table[("eyes_vertical", "positive")] == "lookUp" and table[("eyes_vertical", "negative")] == "lookDown"
    assert table[("eyes_horizontal", "positive")] == "lookLeft"
    assert table[("eyes_horizontal", "negative")] == "lookRight"
    assert not any(d["channel"].startswith("eyes_") for d in drives(avatar))     # bone type: the eye bones turn


def test_vmc_sends_the_imported_humanoid_from_its_t_pose(imported):
    from aria.broadcast.vmc import VmcSender
    actor = load_actor(imported)
    sender = VmcSender.for_actor(actor, "127.0.0.1", 9)
    bones, root = sender.frame_bones(actor.rig.pose(np.zeros(len(actor.channels))))
    rotations = {name: rotation for name, _, rotation in bones}
    assert len(rotations) == 18 and root[0] == "root"
    # the avatar rests in the T-pose: every bone sent as the identity
    assert all(r == pytest.approx((0.0, 0.0, 0.0, 1.0), abs=1e-6) for r in rotations.values())
    sender.close()
