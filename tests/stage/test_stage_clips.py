"""Body clips: interpolation, time scale, once/loop, crossfades, the default
clip, the clips file, and how clips combine with the face rig in one step."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from aria.errors import FileError
from aria.show import NoBodyAnimations, Show
from aria.stage.clips import Clip, ClipPlayer, Track, euler_quaternion, load_actor_clips, load_clips_file, slerp
from stage_helpers import vector


def _angle_x(q: np.ndarray) -> float:
    """Rotation angle about X of an (x, 0, 0, w) quaternion."""
    return 2 * math.atan2(q[0], q[3])


def test_track_interpolation():
    times = np.array([0.0, 1.0, 2.0])
    lin = Track("n", "translation", "LINEAR", times, np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0]], float))
    assert np.allclose(lin.sample(0.5), [0.5, 0, 0]) and np.allclose(lin.sample(1.5), [1, 1, 0])
    assert np.allclose(lin.sample(-1), [0, 0, 0]) and np.allclose(lin.sample(9), [1, 2, 0]), "held outside"
    step = Track("n", "scale", "STEP", times, np.array([[1, 1, 1], [2, 2, 2], [3, 3, 3]], float))
    assert np.allclose(step.sample(0.99), [1, 1, 1]) and np.allclose(step.sample(1.01), [2, 2, 2])
    # cubic with flat tangents eases: a quarter of the way in time is less than a quarter of the way
    cubic = Track("n", "translation", "CUBICSPLINE", times[:2],
                  np.array([[[0, 0, 0], [0, 0, 0], [0, 0, 0]], [[0, 0, 0], [1, 0, 0], [0, 0, 0]]], float))
    assert 0 < cubic.sample(0.25)[0] < 0.25 and cubic.sample(0.5)[0] == pytest.approx(0.5)
    # rotations slerp: halfway between 0 and 90° about X is 45°, at unit length
    rot = Track("n", "rotation", "LINEAR", times[:2], np.array([euler_quaternion(0, 0, 0),
                                                                  euler_quaternion(math.pi / 2, 0, 0)]))
    q = rot.sample(0.5)
    assert np.linalg.norm(q) == pytest.approx(1) and _angle_x(q) == pytest.approx(math.pi / 4)
    # the shorter arc, even when keys sit in opposite hemispheres
    a, b = euler_quaternion(0.1, 0, 0), -euler_quaternion(0.3, 0, 0)
    assert abs(_angle_x(slerp(a, b, 0.5))) == pytest.approx(0.2, abs=1e-6) or \
        abs(abs(_angle_x(slerp(a, b, 0.5))) - (2 * math.pi - 0.2)) < 1e-6


@pytest.fixture
def player(giggio):
    clips = load_actor_clips(giggio)
    p = ClipPlayer()
    p.add_actor("Giggio", giggio.rig, clips, default="idle")
    return p


def _pose(player, actor, t):
    player.advance(t)
    return player.pose("Giggio", t, actor.rig.pose(vector(actor)))


def _node(pose, name):
    return pose.world[pose.node_index(name)]


def test_every_shipped_actor_has_the_clips(giggio, valquiria):
    for actor in (giggio, valquiria):
        names = set(Show([actor], seed=1).body.animation_names(actor.name))
        assert {"idle", "bow", "open_arms", "dance", "tap", "jump", "kneel", "wave"} <= names


def test_unknown_clip_and_bad_time_scale(player):
    with pytest.raises(KeyError):
        player.play("Giggio", "moonwalk")
    with pytest.raises(KeyError):
        player.play("Nobody", "idle")
    with pytest.raises(ValueError):
        player.play("Giggio", "bow", time_scale=0)
    assert NoBodyAnimations().animation_names("Giggio") == ()


def test_default_clip_plays_and_once_clips_hand_back(player, giggio):
    _pose(player, giggio, 0.0)
    assert player.playing("Giggio") == "idle"
    player.play("Giggio", "bow")
    _pose(player, giggio, 1.0)
    assert player.playing("Giggio") == "bow"
    bow = player.clip("Giggio", "bow")
    _pose(player, giggio, 1.0 + bow.duration + 0.05)
    assert player.playing("Giggio") == "idle", "after a clip that plays once, the default clip returns"


def test_a_clip_timed_before_the_first_frame_plays_from_its_own_frame_over_the_default(player, giggio):
    """A chase (``--from BAR``) starts a clip at the time it would have had:
    on the first frame it is already that far in, and the default clip,
    which starts with the show, does not cover it."""
    bow = player.clip("Giggio", "bow")
    assert bow.fade < 0.8 < bow.duration
    player.play("Giggio", "bow", at=-0.5)
    chased = _pose(player, giggio, 0.3)
    assert player.playing("Giggio") == "bow"
    reference = ClipPlayer()
    reference.add_actor("Giggio", giggio.rig, load_actor_clips(giggio))
    reference.play("Giggio", "bow", at=0.0)
    _pose(reference, giggio, 0.0)
    assert np.allclose(chased.local, _pose(reference, giggio, 0.8).local, atol=1e-9)


def test_time_scale_two_plays_twice_as_slowly(giggio):
    def torso_angle(scale, t):
        p = ClipPlayer()
        p.add_actor("Giggio", giggio.rig, load_actor_clips(giggio))
        p.play("Giggio", "bow", time_scale=scale, at=0.0)
        pose = _pose(p, giggio, 0.0)
        pose = _pose(p, giggio, t)
        return pose.local[pose.node_index("torso")]
    assert np.allclose(torso_angle(2.0, 1.0), torso_angle(1.0, 0.5), atol=1e-9)
    assert not np.allclose(torso_angle(2.0, 1.0), torso_angle(1.0, 1.0), atol=1e-3)


def test_crossfade_has_no_jump(player, giggio):
    ts = np.arange(0.0, 3.0, 1 / 60)
    _pose(player, giggio, 0.0)
    hands = []
    for i, t in enumerate(ts):
        if i == 60:
            player.play("Giggio", "open_arms")
        hands.append(_node(_pose(player, giggio, t), "hand_left")[:3, 3])
    hands = np.array(hands)
    steps = np.linalg.norm(np.diff(hands, axis=0), axis=1)
    assert hands[-1][1] - hands[0][1] > 0.25, "the arm went up"
    assert steps.max() < 0.03, "no frame jumps more than 3 cm"


def test_looping_clip_repeats(giggio):
    p = ClipPlayer()
    p.add_actor("Giggio", giggio.rig, load_actor_clips(giggio))
    p.play("Giggio", "dance", at=0.0)
    dance = p.clip("Giggio", "dance")
    a = _pose(p, giggio, 0.7).local
    b = _pose(p, giggio, 0.7 + dance.duration).local
    c = _pose(p, giggio, 0.7 + 2 * dance.duration).local
    assert dance.loop and np.allclose(a, b, atol=1e-6) and np.allclose(a, c, atol=1e-6)


def test_clip_and_face_rig_compose_on_the_head(giggio):
    """A bow bends the torso (clip); head_y still turns the head about its own
    vertical axis on top of it (rig); untouched face nodes keep the rig's transform."""
    p = ClipPlayer()
    p.add_actor("Giggio", giggio.rig, load_actor_clips(giggio))
    p.play("Giggio", "bow", at=0.0)
    p.advance(0.0)
    t = 1.0
    p.advance(t)
    rig_only = giggio.rig.pose(vector(giggio, head_y=1.0))
    bowed = p.pose("Giggio", t, rig_only)
    bowed_neutral_face = p.pose("Giggio", t, giggio.rig.pose(vector(giggio)))
    i = bowed.node_index("head_rot_y")
    assert np.allclose(bowed.local[i], rig_only.local[i]), "a node no clip drives keeps the rig's local transform"
    torso = bowed.node_index("torso")
    assert not np.allclose(bowed.world[torso], rig_only.world[torso]), "the clip bends the torso"
    # the head's turn relative to its parent is the rig's 45°, whatever the bow does
    rel = np.linalg.inv(bowed_neutral_face.world[i]) @ bowed.world[i]
    assert math.degrees(math.atan2(rel[0, 2], rel[0, 0])) == pytest.approx(45, abs=0.1)


def test_clip_on_a_node_the_rig_also_moves(giggio):
    """Clip on hips (translation) plus a rig translation of the same node: both show."""
    clip = Clip("lift", (Track("hips", "translation", "LINEAR", np.array([0.0, 1.0]),
                               np.array([[0, 0.78, 0], [0, 1.0, 0]])),), loop=True, fade=0)
    p = ClipPlayer()
    p.add_actor("Giggio", giggio.rig, {"lift": clip}, default="lift")
    p.advance(0.0)
    pose = p.pose("Giggio", 0.5, giggio.rig.pose(vector(giggio)))
    assert pose.local[pose.node_index("hips")][1, 3] == pytest.approx(0.89)


def test_show_step_poses_clips_at_the_frame_time(giggio, valquiria):
    show = Show([giggio, valquiria], seed=3, start_defaults=False)
    show.step(0.0)
    show.body.play("Valquiria", "jump", at=0.5)
    before = show.step(0.45)
    assert np.allclose(before.pose("Valquiria").world, valquiria.rig.pose(before.vector("Valquiria")).world), \
        "nothing plays before its time"
    frame = show.step(0.5 + 0.55)      # the top of the leap
    hips = frame.pose("Valquiria").world[frame.pose("Valquiria").node_index("hips")]
    assert hips[1, 3] > 0.9, "off the ground in the same frame time as the face"
    assert set(show.timings) == {"compositing", "rig"}


def test_clips_file(tmp_path, giggio):
    path = tmp_path / "clips.toml"
    path.write_text(textwrap.dedent("""
        [[clip]]
        name = "salute"
        loop = false
        fade = 0.2
        interpolation = "cubic"
        [[clip.track]]
        node = "shoulder_right"
        rotation = [[0, 0, 0, 0], [0.5, 0, 0, -150], [1.0, 0, 0, -150]]
        [[clip.track]]
        node = "hips"
        translation = [[0, 0, 0, 0], [1.0, 0, 0.1, 0]]
    """))
    clips = load_clips_file(path, giggio.rig)
    salute = clips["salute"]
    assert salute.duration == 1.0 and not salute.loop and salute.fade == 0.2
    rot = next(t for t in salute.tracks if t.node == "shoulder_right")
    q = rot.sample(1.0)
    assert math.degrees(2 * math.atan2(-q[2], q[3])) == pytest.approx(150, abs=1e-6)
    move = next(t for t in salute.tracks if t.node == "hips")
    assert move.sample(1.0)[1] == pytest.approx(0.78 + 0.1), "translations are offsets from the neutral pose"

    bad = tmp_path / "bad.toml"
    bad.write_text('[[clip]]\nname = "x"\n[[clip.track]]\nnode = "tail"\nrotation = [[0, 0, 0, 0]]\n')
    with pytest.raises(FileError) as info:
        load_clips_file(bad, giggio.rig)
    assert str(info.value) == f"{bad}:2: track for unknown node 'tail'"


def test_show_accepts_a_body_animator_that_only_records(giggio):
    """advance/pose are optional: a recording double leaves the rig's poses alone."""
    class Recorder:
        def __init__(self):
            self.played = []

        def animation_names(self, actor):
            return ("x",)

        def play(self, actor, name, time_scale=1.0, at=None):
            self.played.append((actor, name))

    show = Show([giggio], seed=1, start_defaults=False, body=Recorder())
    frame = show.step(0.0)
    assert np.allclose(frame.pose("Giggio").world, giggio.rig.pose(frame.vector("Giggio")).world)


def test_a_missing_clips_file_warns_and_the_model_clips_remain(tmp_path, giggio):
    import shutil

    from aria.actor import load_actor
    folder = tmp_path / "giggio"
    shutil.copytree(giggio.folder, folder, ignore=shutil.ignore_patterns("clips.toml"))
    actor = load_actor(folder)
    with pytest.warns(UserWarning, match="clips.toml"):
        clips = load_actor_clips(actor)
    assert "idle" in clips and "wave" not in clips


def test_clips_can_be_replaced_while_playing(giggio):
    p = ClipPlayer()
    p.add_actor("Giggio", giggio.rig, load_actor_clips(giggio), default="idle")
    _pose(p, giggio, 0.0)
    only = {"idle": Clip("idle", (Track("torso", "rotation", "LINEAR", np.array([0.0, 1.0]),
                                        np.array([euler_quaternion(0.3, 0, 0)] * 2)),), loop=True, fade=0)}
    p.set_clips("Giggio", only)
    pose = _pose(p, giggio, 0.1)
    assert p.animation_names("Giggio") == ("idle",) and p.playing("Giggio") == "idle"
    assert _angle_x(euler_quaternion(0.3, 0, 0)) == pytest.approx(0.3)
    torso = pose.local[pose.node_index("torso")]
    assert math.atan2(torso[2, 1], torso[1, 1]) == pytest.approx(0.3)
