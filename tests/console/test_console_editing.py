"""The editor's state, the undo stack and the surgical TOML edit, alone."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aria.expressions.created import ExpressionTable
from aria.console.editor import ExpressionEditor, PreviewShow, editor_layout
from aria.console.tomledit import save_expression, set_expression
from aria.console.undo import UndoStack

from console_fixtures import actor_copy


# -- undo -------------------------------------------------------------------
def test_undo_redo_round_trip():
    stack: UndoStack[int] = UndoStack()
    state = 0
    for new in (1, 2, 3):
        stack.record(state)
        state = new
    assert (state := stack.undo(state)) == 2
    assert (state := stack.undo(state)) == 1
    assert (state := stack.redo(state)) == 2
    stack.record(state)              # a new edit forgets the redo branch
    state = 9
    assert not stack.can_redo and stack.redo(state) is None
    assert stack.undo(state) == 2


def test_a_drag_is_one_step_until_sealed():
    stack: UndoStack[int] = UndoStack()
    for state in range(5):
        stack.record(state, key="ahh")
    stack.seal()
    stack.record(10, key="ahh")
    assert stack.undo(11) == 10 and stack.undo(10) == 0 and not stack.can_undo


def test_limit():
    stack: UndoStack[int] = UndoStack(limit=3)
    for i in range(10):
        stack.record(i)
    assert [stack.undo(0), stack.undo(0), stack.undo(0), stack.undo(0)] == [9, 8, 7, None]


# -- the editor -----------------------------------------------------------
def test_neutral_resets_every_slider_and_is_undoable(giggio):
    editor = ExpressionEditor(giggio)
    editor.load("surpresa")
    loaded = editor.weights
    assert any(loaded)
    editor.neutral()
    assert editor.weights == (0.0,) * len(giggio.channels) and editor.is_neutral
    assert editor.undo() and editor.weights == loaded
    assert editor.redo() and editor.is_neutral


def test_slider_values_round_and_reach_beyond_five(giggio):
    editor = ExpressionEditor(giggio)
    editor.set_weight("ahh", 0.123456)
    editor.set_weight("ohh", -12.5)
    assert editor.as_dict() == {"ahh": 0.123, "ohh": -12.5}
    assert not editor.set_weight("ahh", float("nan"))
    editor.set_weight("ahh", -0.0001)
    assert "ahh" not in editor.as_dict()           # rounds to zero: not written


def test_alias_loads_its_target(giggio):
    editor = ExpressionEditor(giggio)
    editor.load("sad")
    assert editor.as_dict() == dict(giggio.expressions["triste"].weights)
    assert "triste" in editor.status


def test_save_refuses_bad_names(tmp_path):
    actor = actor_copy("giggio", tmp_path)
    editor = ExpressionEditor(actor)
    editor.set_weight("ahh", 1)
    for bad in ("", "   ", "ahh", "two\nlines"):
        with pytest.raises(ValueError):
            editor.save(bad)


def test_save_round_trip_and_overwrite(tmp_path):
    actor = actor_copy("giggio", tmp_path)
    editor = ExpressionEditor(actor)
    editor.load("feliz")
    editor.set_weight("lid_left", 0.0)
    editor.set_weight("brow_left", 0.75)
    editor.save()
    table = ExpressionTable.load(actor.expressions_path, actor.channels)
    assert dict(table["feliz"].weights) == editor.as_dict()
    assert table.aliases == actor.expressions.aliases
    text = actor.expressions_path.read_text(encoding="utf-8")
    assert "[feliz]            # happy" in text            # the header's comment stays
    assert text.count("[feliz]") == 1


def test_saving_over_an_alias_gives_the_name_its_own_weights(tmp_path):
    actor = actor_copy("giggio", tmp_path)
    editor = ExpressionEditor(actor)
    editor.set_weight("smile_left", -2)
    editor.save("sad")
    table = ExpressionTable.load(actor.expressions_path, actor.channels)
    assert "sad" not in table.aliases and dict(table["sad"].weights) == {"smile_left": -2.0}
    assert dict(table["triste"].weights) == dict(actor.expressions["triste"].weights)


def test_preview_face_follows_the_sliders(giggio):
    editor = ExpressionEditor(giggio)
    show = PreviewShow(giggio, editor)
    neutral = show.step(0.0)
    editor.set_weight("head_y", 1.0)
    turned = show.step(0.1)
    assert turned.vector("Giggio")[giggio.channels.index("head_y")] == 1.0
    node = giggio.rig.pose(editor.vector()).node_index("head_rot_y")
    assert not np.allclose(neutral.poses[0].local[node], turned.poses[0].local[node])
    assert np.allclose(turned.poses[0].local[node], giggio.rig.pose(editor.vector()).local[node])
    assert show.compositor.groups("Giggio")[0].running == ()     # no breathing over the edit


def test_editor_camera_frames_the_face():
    layout, name = editor_layout("Giggio")
    camera = layout.camera(name)
    face = layout.camera("face:Giggio")
    assert camera.eye[0] < face.eye[0]            # slid left: the face sits right of the panel


# -- surgical TOML -----------------------------------------------------------
SAMPLE = """# Expressions — a comment
sad = "triste"   # alias

[triste]   # sad
smile_left = -1.0   # the corners down
# a comment inside
smile_right = -1.0

["with space"]
ahh = 1
"""


def test_set_expression_edits_in_place():
    out = set_expression(SAMPLE, "triste", {"smile_left": -2.0, "ohh": 0.5})
    assert "smile_left = -2.0   # the corners down" in out
    assert "smile_right" not in out
    assert "# a comment inside" in out and "[triste]   # sad" in out
    data = tomllib.loads(out)
    assert data["triste"] == {"smile_left": -2.0, "ohh": 0.5}
    assert data["with space"] == {"ahh": 1}


def test_set_expression_appends_and_quotes():
    out = set_expression(SAMPLE, "new one", {"ahh": 0.1})
    assert out.startswith(SAMPLE)
    assert tomllib.loads(out)["new one"] == {"ahh": 0.1}
    out = set_expression(SAMPLE, "with space", {"ohh": 2.0})
    assert tomllib.loads(out)["with space"] == {"ohh": 2.0}


def test_save_expression_creates_a_missing_file(tmp_path):
    path = tmp_path / "expressions.toml"
    save_expression(path, "bocejo", {"ahh": 1.0, "ohh": 0.6})
    assert tomllib.loads(path.read_text())["bocejo"] == {"ahh": 1.0, "ohh": 0.6}


names = st.text(st.characters(blacklist_categories=("Cs", "Cc")), min_size=1, max_size=12)
weights = st.dictionaries(st.sampled_from(["ahh", "ohh", "smile_left", "head_x"]),
                          st.floats(-50, 50, allow_nan=False), max_size=4)


@settings(max_examples=150, deadline=None)
@given(name=names, new=weights)
def test_any_name_and_weights_read_back(name, new):
    out = set_expression(SAMPLE, name, new)
    data = tomllib.loads(out)
    assert data[name] == {c: w for c, w in new.items() if w != 0}
    for other in ("triste", "with space", "sad"):
        if other != name:
            assert data[other] == tomllib.loads(SAMPLE)[other]
