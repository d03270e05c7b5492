"""The console and the editor drawn by our moderngl renderer offscreen
(EGL), and driven by synthetic glfw events through the glfw input mapping."""

from __future__ import annotations

import glfw
import numpy as np
import pytest
from imgui_bundle import imgui

from aria.console.editor import EditorOverlay, ExpressionEditor, PreviewShow, editor_layout
from aria.console.panels import ConsoleOverlay
from aria.clock import MusicalClock
from aria.show import Show
from aria.stage.offscreen import OffscreenStage, RenderTarget, save_png

SIZE = (1280, 720)


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        self.t += 1 / 30
        return self.t


def panel_drawn(with_ui: np.ndarray, without: np.ndarray, box: tuple[int, int, int, int]) -> float:
    """Fraction of the pixels in box (x0, y0, x1, y1) that the UI changed."""
    x0, y0, x1, y1 = box
    a, b = with_ui[y0:y1, x0:x1].astype(int), without[y0:y1, x0:x1].astype(int)
    return float((np.abs(a - b).max(axis=2) > 10).mean())


def window_box(layer, name: str) -> tuple[int, int, int, int]:
    imgui.set_current_context(layer.imgui_context)
    window = imgui.internal.find_window_by_name(name)
    assert window is not None, name
    return (int(window.pos.x), int(window.pos.y), int(window.pos.x + window.size.x),
            int(window.pos.y + window.size.y))


@pytest.fixture(scope="module")
def stage(giggio, valquiria, gl):
    with OffscreenStage([giggio, valquiria], size=SIZE, samples=0, ctx=gl) as s:
        yield s


def test_console_screenshot(stage, giggio, valquiria, tmp_path_factory):
    show = Show([giggio, valquiria], seed=2)
    clock = MusicalClock()
    clock.start(0.0, 0.5)
    overlay = ConsoleOverlay(stage.ctx, show, clock=clock, open_actors=["Giggio"])
    overlay.clock = FakeClock()
    try:
        show.compositor.execute("Giggio", "Emocoes", "feliz")
        frame = show.step(0.0)
        for i in range(1, 20):
            frame = show.step(i / 30)
            image = stage.render(frame, overlay=overlay)
        bare = stage.render(frame)
        out = tmp_path_factory.mktemp("console") / "console.png"
        save_png(out, image)
        main, panel = window_box(overlay, "Aria console"), window_box(overlay, "Giggio")
        assert main[2] - main[0] > 200 and panel[3] - panel[1] > 300
        assert panel_drawn(image, bare, main) > 0.5, "the main console window is drawn"
        assert panel_drawn(image, bare, panel) > 0.5, "Giggio's panel is drawn"
        # and the stage outside the panels is untouched
        assert panel_drawn(image, bare, (300, 400, 700, 700)) == 0.0
        # a live bar: the progress colour (ImGui's plot_histogram, yellow) is in the panel
        x0, y0, x1, y1 = panel
        region = image[y0:y1, x0:x1].astype(int)
        yellow = (region[..., 0] > 200) & (region[..., 1] > 150) & (region[..., 2] < 80)
        assert yellow.sum() > 500, "envelope bars for respirar and feliz"
        print(f"console screenshot: {out}")
    finally:
        overlay.release()


def test_editor_screenshot(gl, giggio, tmp_path_factory):
    editor = ExpressionEditor(giggio)
    editor.load("surpresa")
    show = PreviewShow(giggio, editor)
    layout, camera = editor_layout("Giggio")
    with OffscreenStage([giggio], size=SIZE, layout=layout, samples=0, ctx=gl) as stage:
        overlay = EditorOverlay(stage.ctx, editor)
        try:
            frame = show.step(0.0)
            stage.render(frame, camera, overlay=overlay)
            image = stage.render(frame, camera, overlay=overlay)
            bare = stage.render(frame, camera)
            out = tmp_path_factory.mktemp("editor") / "editor.png"
            save_png(out, image)
            box = window_box(overlay, "Expressions of Giggio")
            assert box[2] - box[0] >= 400 and box[3] - box[1] >= 500
            assert panel_drawn(image, bare, box) > 0.5, "the editor panel is drawn"
            assert panel_drawn(image, bare, (box[2] + 20, 0, SIZE[0], SIZE[1])) == 0.0, "the face is left clear"
            # the face is where the panel is not: skin-coloured pixels right of the panel
            right = bare[100:600, box[2]:]
            skin = (right[..., 0] > 200) & (right[..., 1] > 160) & (right[..., 2] > 120)
            assert skin.mean() > 0.2
            editor.neutral()
            neutral = stage.render(show.step(0.1), camera)
            assert panel_drawn(neutral, bare, (box[2], 0, SIZE[0], SIZE[1])) > 0.01, "the face follows the sliders"
            print(f"editor screenshot: {out}")
        finally:
            overlay.release()


def test_synthetic_glfw_input(gl, giggio):
    """Clicks, keys and typed characters arrive through the glfw-style handlers."""
    show = Show([giggio], seed=1)
    overlay = ConsoleOverlay(gl, show)
    overlay.clock = FakeClock()
    target = RenderTarget(gl, (800, 600))
    try:
        def frame():
            show.step(overlay.clock.t)
            target.use()
            overlay.draw(target.size)

        frame()
        frame()
        x0, y0, x1, y1 = overlay.console.actor_button_rects["Giggio"]
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        assert overlay.handle_cursor_pos(None, cx, cy) is False    # not yet seen by a frame
        frame()
        assert overlay.wants_mouse, "the mouse is over the console"
        assert overlay.handle_mouse_button(None, glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
        frame()
        overlay.handle_mouse_button(None, glfw.MOUSE_BUTTON_LEFT, glfw.RELEASE, 0)
        frame()
        assert overlay.console.open_panels.get("Giggio") is True, "the click opened Giggio's panel"
        overlay.handle_scroll(None, 0.0, -1.0)
        frame()
        # away from the panels the window keeps the mouse and the keys
        overlay.handle_cursor_pos(None, 100, 590)      # the stage, left of the docked column
        frame()
        assert not overlay.wants_mouse
        assert overlay.handle_key(None, glfw.KEY_C, 0, glfw.PRESS, 0) is False
        # the toggle key hides the console, and it then takes nothing
        assert overlay.handle_key(None, glfw.KEY_GRAVE_ACCENT, 0, glfw.PRESS, 0) is True
        assert not overlay.visible
        assert overlay.handle_mouse_button(None, 0, glfw.PRESS, 0) is False
        frame()
        overlay.handle_key(None, glfw.KEY_GRAVE_ACCENT, 0, glfw.PRESS, 0)
        assert overlay.visible
    finally:
        overlay.release()
        target.release()


def test_typing_into_the_editor(gl, giggio, tmp_path):
    from console_fixtures import actor_copy
    actor = actor_copy("giggio", tmp_path)
    editor = ExpressionEditor(actor)
    overlay = EditorOverlay(gl, editor)
    overlay.clock = FakeClock()
    target = RenderTarget(gl, (900, 700))
    try:
        def frame():
            target.use()
            overlay.draw(target.size)

        frame()
        frame()
        imgui.set_current_context(overlay.imgui_context)
        box = window_box(overlay, "Expressions of Giggio")
        # the name field is the second row of the window: click into it and type
        name_y = box[1] + 19 + 8 + 23 + 10
        overlay.handle_cursor_pos(None, box[0] + 60, name_y)
        frame()
        overlay.handle_mouse_button(None, 0, glfw.PRESS, 0)
        frame()
        overlay.handle_mouse_button(None, 0, glfw.RELEASE, 0)
        frame()
        assert overlay.wants_keyboard, "a text field has the keyboard"
        assert overlay.handle_key(None, glfw.KEY_C, 0, glfw.PRESS, 0) is True, "so the window gets no C"
        overlay.handle_key(None, glfw.KEY_C, 0, glfw.RELEASE, 0)
        for ch in "riso":
            overlay.handle_char(None, ord(ch))
        for _ in range(6):       # ImGui trickles queued input over frames
            frame()
        assert overlay.panel._name_buffer == "riso"
        # Ctrl+Z with the field active is the field's; click away, then undo an edit
        editor.set_weight("ahh", 2.0)
        overlay.handle_cursor_pos(None, box[2] + 50, 650)
        frame()
        overlay.handle_mouse_button(None, 0, glfw.PRESS, 0)
        frame()
        overlay.handle_mouse_button(None, 0, glfw.RELEASE, 0)
        frame()
        overlay.handle_key(None, glfw.KEY_LEFT_CONTROL, 0, glfw.PRESS, glfw.MOD_CONTROL)
        overlay.handle_key(None, glfw.KEY_Z, 0, glfw.PRESS, glfw.MOD_CONTROL)
        frame()
        overlay.handle_key(None, glfw.KEY_Z, 0, glfw.RELEASE, glfw.MOD_CONTROL)
        overlay.handle_key(None, glfw.KEY_LEFT_CONTROL, 0, glfw.RELEASE, 0)
        frame()
        assert editor.is_neutral, "Ctrl+Z undid the edit"
    finally:
        overlay.release()
        target.release()


def test_cached_ui_pixels_equal_a_fresh_raster(stage, giggio, valquiria):
    """Reusing the panels' pixels must give the very image a fresh raster gives,
    and the cache must be redrawn as soon as anything on the panels changes."""
    show = Show([giggio, valquiria], seed=4)
    overlay = ConsoleOverlay(stage.ctx, show, open_actors=["Valquiria"])
    overlay.clock = lambda: 1.0      # frozen: the frames/s readout keeps its text
    try:
        for i in range(6):          # windows size themselves to their content over a few frames
            frame = show.step(i / 30)
            stage.render(frame, overlay=overlay)
        stage.render(frame, overlay=overlay)     # the same picture again: it goes into the cache
        cached = stage.render(frame, overlay=overlay)
        assert not overlay.redrawn, "nothing changed on the panels: the cached pixels were copied"
        overlay.cached = False
        fresh = stage.render(frame, overlay=overlay)
        assert overlay.redrawn
        assert np.array_equal(cached, fresh)
        overlay.cached = True
        show.compositor.execute("Valquiria", "Emocoes", "feliz")
        stage.render(show.step(0.2), overlay=overlay)        # the command lands: a new bar appears
        changed = stage.render(show.step(0.25), overlay=overlay)
        assert overlay.redrawn, "a rising bar changes the panel: drawn anew"
        overlay.cached = False
        assert np.array_equal(changed, stage.render(show.step(0.25), overlay=overlay))
    finally:
        overlay.release()
