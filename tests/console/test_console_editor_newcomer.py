"""The editor as a newcomer meets it: the status line never moves the
sliders, names are checked against the action-file grammar as they are
typed, and Shift+drag (or the typed field's − / + steps) gives fine control."""

from __future__ import annotations

import pytest
from imgui_bundle import imgui

from aria.actions.actionfile import expression_name_problem, parse_action_file
from aria.console.editor import (FINE, SLIDER_RANGE, EditorPanel, ExpressionEditor, fine_value,
                                             slider_travel)

from console_fixtures import actor_copy, drive


@pytest.mark.parametrize("name, ok", [
    ("espanto", True), ("quase_triste", True), ("olhar-2", True), ("bad name!", False), ("", False),
    ("#fixo", False), ("Action", False), ("actiongroup", False), ("triggered_by", False), ("3.5", False),
    ("tab\tname", False),
])
def test_names_are_what_an_action_file_accepts(name, ok):
    assert (expression_name_problem(name) is None) == ok
    if ok:      # and an action file really reads it as the expression
        parsed = parse_action_file(f"ActionGroup G 0\n  Action a 0 1 0\n    {name} 0 0 0 0 constante 1\n")
        assert parsed.groups[0].actions[0].micro[0].expression == name


def test_fine_value_is_a_tenth_of_the_travel():
    assert fine_value(1.0, 100.0, 100.0, 200.0) == 1.0
    # the whole width is the whole range (10) normally: a tenth of it with Shift
    assert fine_value(1.0, 100.0, 300.0, 200.0) == pytest.approx(1.0 + 2 * SLIDER_RANGE * FINE)
    assert fine_value(0.0, 0.0, -20.0, 200.0) == pytest.approx(-0.1)


def test_the_status_and_a_bad_name_never_move_the_sliders_and_bad_names_are_not_saved(tmp_path):
    actor = actor_copy("giggio", tmp_path)
    before = actor.expressions_path.read_text(encoding="utf-8")
    editor = ExpressionEditor(actor)
    panel = EditorPanel(editor)
    window = f"//Expressions of {actor.name}"
    seen = {}

    def test(ctx):
        ctx.yield_(2)
        seen["quiet"] = dict(panel.row_y)
        editor.status = "saved a rather long expression name in expressions.toml (replaced the old one)"
        ctx.yield_(2)
        seen["status"] = dict(panel.row_y)
        ctx.item_click(f"{window}/##name")
        ctx.key_chars_replace("bad name!")
        ctx.yield_(2)
        seen["bad"] = dict(panel.row_y)
        ctx.item_click(f"{window}/Save as name")        # disabled: nothing happens
        ctx.yield_()
        seen["status after save"] = editor.status

    drive(panel.build, test)
    assert seen["quiet"] and seen["status"] == seen["quiet"] and seen["bad"] == seen["quiet"]
    assert not seen["status after save"].startswith("saved bad")
    assert actor.expressions_path.read_text(encoding="utf-8") == before, "nothing written"
    with pytest.raises(ValueError, match="one word"):
        editor.save("bad name!")


def test_shift_drag_moves_a_tenth_as_far(tmp_path):
    actor = actor_copy("giggio", tmp_path)
    editor = ExpressionEditor(actor)
    panel = EditorPanel(editor)
    slider = f"//Expressions of {actor.name}/**/ahh/##slider"
    seen = {}

    def test(ctx):
        ctx.yield_()
        rect = ctx.item_info(slider).rect_full
        seen["travel"] = slider_travel(rect.max.x - rect.min.x)
        centre = imgui.ImVec2((rect.min.x + rect.max.x) / 2, (rect.min.y + rect.max.y) / 2)
        ctx.mouse_move_to_pos(centre)
        ctx.key_down(imgui.Key.left_shift)
        ctx.mouse_down(0)
        ctx.mouse_move_to_pos(imgui.ImVec2(centre.x + 50, centre.y))
        ctx.mouse_up(0)
        ctx.key_up(imgui.Key.left_shift)
        ctx.yield_()
        seen["fine"] = editor.weight("ahh")
        ctx.mouse_move_to_pos(centre)
        ctx.mouse_down(0)
        ctx.mouse_move_to_pos(imgui.ImVec2(centre.x + 50, centre.y))
        ctx.mouse_up(0)
        ctx.yield_()
        seen["coarse"] = editor.weight("ahh")

    drive(panel.build, test)
    # a plain drag covers the whole range over the grab's travel; Shift a tenth of that
    full = 50 / seen["travel"] * 2 * SLIDER_RANGE
    assert seen["fine"] == pytest.approx(FINE * full, abs=0.002)
    assert seen["coarse"] - seen["fine"] == pytest.approx(full, abs=0.002)
