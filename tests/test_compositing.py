import numpy as np
import pytest

from aria.actions.compositing import composite_groups
from aria.actions.compositor import Compositor

from core_fixtures import actions

TWO_GROUPS = """
ActionGroup Low 0 a
  Action a 0 0 0
    ahh 0 0 0 0 constante 1
ActionGroup High 0 b
  Action b 0 0 0
    ahh 0 0 0 0 constante 0.5
"""


def test_pure_over_gives_the_thesis_numbers():
    g = np.array([[[1.0]], [[0.5]]])[:, 0][None]        # (1 actor, 2 groups, 1 channel)
    k = np.ones_like(g)
    add = np.zeros((1, 2), bool)
    for transparency, expected in ((0.0, 0.5), (0.5, 0.75), (1.0, 1.0)):
        v = composite_groups(g, k, np.array([[0.0, transparency]]), add)
        assert v[0, 0] == pytest.approx(expected)


def test_pure_add_and_partial_coverage():
    g = np.array([[[1.0, 0.2], [0.5, 0.0]]])
    k = np.array([[[1.0, 1.0], [0.5, 0.0]]])
    over = composite_groups(g, k, np.zeros((1, 2)), np.zeros((1, 2), bool))
    np.testing.assert_allclose(over, [[0.5 + 0.5 * 1.0, 0.2]])    # half-covered: half the lower value shows
    add = composite_groups(g, k, np.array([[0.0, 0.5]]), np.array([[False, True]]))
    np.testing.assert_allclose(add, [[1.25, 0.2]])


@pytest.mark.parametrize("transparency, expected", [(0.0, 0.5), (0.5, 0.75), (1.0, 1.0)])
def test_thesis_numbers_through_the_compositor(expressions, transparency, expected):
    comp = Compositor(seed=1)
    comp.add_actor("A", actions(TWO_GROUPS), expressions)
    comp.set_transparency("A", "High", transparency)
    v = comp.actor_vector(comp.evaluate(0.0), "A")
    assert v[0] == pytest.approx(expected)
    assert np.all(v[1:] == 0)          # channels no action uses pass through untouched


def test_channels_an_action_does_not_use_pass_through(expressions):
    text = TWO_GROUPS.replace("ahh 0 0 0 0 constante 0.5", "ohh 0 0 0 0 constante 0.5")
    comp = Compositor(seed=1)
    comp.add_actor("A", actions(text), expressions)
    v = comp.actor_vector(comp.evaluate(0.0), "A")
    assert v[0] == pytest.approx(1.0) and v[1] == pytest.approx(0.5)


def test_add_mode_and_run_time_order(expressions):
    comp = Compositor(seed=1)
    comp.add_actor("A", actions(TWO_GROUPS), expressions)
    comp.set_mode("A", "High", "add")
    assert comp.actor_vector(comp.evaluate(0.0), "A")[0] == pytest.approx(1.5)
    comp.set_mode("A", "High", "over")
    comp.set_order("A", ["High", "Low", "All"])          # Low now wins
    assert comp.actor_vector(comp.evaluate(0.1), "A")[0] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="each group once"):
        comp.set_order("A", ["High", "Low"])
    with pytest.raises(ValueError, match="blend mode"):
        comp.set_mode("A", "High", "multiply")
