import numpy as np
import pytest

from aria.expressions import ChannelSet
from aria.expressions.rig import MicroExpression, Node, Rig
from aria.expressions.transforms import rotation_x, rotation_y, rotation_z

CH = ChannelSet()


def rig(*micro, nodes=None):
    nodes = nodes or (Node("root"), Node("head", "root", (0, 1, 0)), Node("lid", "head", (0, 0, 0.1)),
                      Node("mouth", "head"))
    return Rig(CH, nodes, micro)


def vec(**values):
    v = np.zeros(len(CH))
    for name, value in values.items():
        v[CH.index(name)] = value
    return v


def test_angles_translation_scale_are_linear_in_intensity():
    r = rig(MicroExpression("blink_left", "lid", rotation_x=0.7854),
            MicroExpression("ahh", "mouth", translation=(0, -0.02, 0), scale=(1.0, 1.5, 1.0)))
    for w in (0.5, 1.0, 1.5, -1.0):       # the thesis' 22.5°, 45°, 67.5°, −45° (4.3.3)
        pose = r.pose(vec(blink_left=w, ahh=w))
        lid = pose.local[r.node_names.index("lid")]
        np.testing.assert_allclose(lid[:3, :3], rotation_x(0.7854 * w), atol=1e-12)
        np.testing.assert_allclose(lid[:3, 3], [0, 0, 0.1])
        mouth = pose.local[r.node_names.index("mouth")]
        np.testing.assert_allclose(mouth[:3, 3], [0, -0.02 * w, 0])
        np.testing.assert_allclose(np.linalg.norm(mouth[:3, :3], axis=0), [1, 1 + w * 0.5, 1])


def test_contributions_on_one_node_add():
    r = rig(MicroExpression("smile_left", "mouth", rotation_z=0.2, translation=(0.01, 0, 0)),
            MicroExpression("doubt_left", "mouth", rotation_z=-0.05, translation=(0, 0.01, 0)))
    pose = r.pose(vec(smile_left=1.0, doubt_left=2.0))
    mouth = pose.local[r.node_names.index("mouth")]
    np.testing.assert_allclose(mouth[:3, :3], rotation_z(0.1), atol=1e-12)
    np.testing.assert_allclose(mouth[:3, 3], [0.01, 0.02, 0])


def test_head_rotations_compose_y_outermost_then_x_then_z():
    r = rig(MicroExpression("head_x", "head", rotation_x=0.5),
            MicroExpression("head_y", "head", rotation_y=0.8),
            MicroExpression("head_z", "head", rotation_z=0.3))
    pose = r.pose(vec(head_x=1, head_y=1, head_z=1))
    expected = rotation_y(0.8) @ rotation_x(0.5) @ rotation_z(0.3)
    np.testing.assert_allclose(pose.local[r.node_names.index("head")][:3, :3], expected, atol=1e-12)
    # The Y turn happens about the vertical whatever the tilt: the head's up vector keeps its height.
    tilted = r.pose(vec(head_x=1))
    turned = r.pose(vec(head_x=1, head_y=1))
    up = lambda p: p.local[r.node_names.index("head")][:3, :3] @ np.array([0, 1.0, 0])  # noqa: E731
    assert up(tilted)[1] == pytest.approx(up(turned)[1])


def test_world_follows_the_hierarchy_and_batches():
    r = rig(MicroExpression("head_y", "head", rotation_y=np.pi / 2))
    poses = r.pose(np.stack([vec(), vec(head_y=1)]))
    assert poses.world.shape == (2, 4, 4, 4)
    lid = r.node_names.index("lid")
    np.testing.assert_allclose(poses.world[0, lid][:3, 3], [0, 1, 0.1], atol=1e-12)
    np.testing.assert_allclose(poses.world[1, lid][:3, 3], [0.1, 1, 0], atol=1e-12)


def test_axis_rotation_morph_targets_and_displacements():
    r = rig(MicroExpression("brow_left", "head", axis_rotation=(0, 0, 2, 0.4)),
            MicroExpression("ahh", "mouth", morph_target="open", target_weight=1.0),
            MicroExpression("ohh", "mouth", morph_target="open", target_weight=-0.5),
            MicroExpression("ohh", "mouth", morph_target="round"),
            MicroExpression("smile_left", "mouth", morph=((0, 0.01, 0), (0.02, 0, 0)), index=(3, 5)))
    pose = r.pose(vec(brow_left=0.5, ahh=1.0, ohh=0.4, smile_left=2.0), vertex_counts={"mouth": 8})
    np.testing.assert_allclose(pose.local[r.node_names.index("head")][:3, :3], rotation_z(0.2), atol=1e-12)
    assert pose.target_weight("mouth", "open") == pytest.approx(0.8)
    assert pose.target_weight("mouth", "round") == pytest.approx(0.4)
    disp = pose.displacements["mouth"]
    assert disp.shape == (8, 3)
    np.testing.assert_allclose(disp[3], [0, 0.02, 0]) and np.testing.assert_allclose(disp[5], [0.04, 0, 0])
    assert np.count_nonzero(disp) == 2


def test_bad_rigs_are_refused():
    with pytest.raises(ValueError, match="unknown node"):
        rig(MicroExpression("ahh", "jaw", rotation_x=0.1))
    with pytest.raises(ValueError, match="own ancestor"):
        Rig(CH, (Node("a", "b"), Node("b", "a")), ())
    with pytest.raises(ValueError, match="unknown parent"):
        Rig(CH, (Node("a", "z"),), ())


def test_limits_clamp_the_summed_angle_and_morph_weight():
    from aria.expressions.rig import Limit
    micro = (MicroExpression("eyes_horizontal", "lid", rotation_y=0.5),
             MicroExpression("blink_left", "lid", rotation_y=0.2),
             MicroExpression("ahh", "mouth", morph_target="open"),
             MicroExpression("ohh", "mouth", morph_target="open", target_weight=0.5))
    limits = (Limit("lid", "rotation_y", -0.55, 0.55), Limit("mouth", "weight", 0.0, 1.3, target="open"))
    r = Rig(CH, rig().nodes, micro, limits)
    lid = r.node_names.index("lid")
    for h, b, expected in ((1.0, 0.0, 0.5), (1.0, 1.0, 0.55), (-1.5, 0.0, -0.55), (-1.5, 2.0, -0.35)):
        pose = r.pose(vec(eyes_horizontal=h, blink_left=b))      # the sum is clamped, not each part
        np.testing.assert_allclose(pose.local[lid][:3, :3], rotation_y(expected), atol=1e-12)
    weights = r.pose(np.stack([vec(ahh=-1.5), vec(ahh=1.0, ohh=0.4), vec(ahh=1.0, ohh=1.0)])).target_weight("mouth",
                                                                                                           "open")
    np.testing.assert_allclose(weights, [0.0, 1.2, 1.3])
    unlimited = Rig(CH, rig().nodes, micro)
    assert unlimited.pose(vec(ahh=-1.5)).target_weight("mouth", "open") == -1.5


def test_a_limit_on_what_the_rig_lacks_is_refused():
    from aria.expressions.rig import Limit
    with pytest.raises(ValueError, match="unknown node"):
        Rig(CH, rig().nodes, (), (Limit("chin", "rotation_x", 0, 1),))
    with pytest.raises(ValueError, match="no micro-expression drives morph target"):
        Rig(CH, rig().nodes, (), (Limit("mouth", "weight", 0, 1, target="open"),))
    with pytest.raises(ValueError, match="low 1 above high 0"):
        Rig(CH, rig().nodes, (), (Limit("lid", "rotation_x", 1, 0),))
