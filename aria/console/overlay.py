"""An ImGui layer drawn over the stage: its own ImGui context, the moderngl
renderer and glfw input, with one ``draw(size)`` per frame.

``draw(size)`` draws over whatever framebuffer is bound, the same call the
stage's HUD answers, so a layer goes wherever the HUD goes: over a window's
screen (:func:`aria.console.attach.attach_console`) and over an
:class:`aria.stage.offscreen.OffscreenStage` image (its ``overlay=``)."""

from __future__ import annotations

import time
from collections.abc import Callable

import glfw
import moderngl
from imgui_bundle import imgui

from aria.console import glfw_input
from aria.console.imgui_renderer import ImGuiRenderer


class ImGuiLayer:
    """Subclasses implement :meth:`build` (the ImGui calls of one frame)."""

    #: glfw key that shows and hides the layer (None: always shown)
    toggle_key: int | None = glfw.KEY_GRAVE_ACCENT

    def __init__(self, ctx: moderngl.Context, visible: bool = True, font_scale: float = 1.0,
                 clock: Callable[[], float] = time.perf_counter, opaque: bool = True):
        self.ctx = ctx
        self.visible = visible
        self.clock = clock
        self.imgui_context = imgui.create_context()
        imgui.set_current_context(self.imgui_context)
        io = imgui.get_io()
        io.set_ini_filename(None)     # no imgui.ini next to the user's files
        # Lines drawn as geometry, not from baked atlas textures: then the atlas
        # can be sampled NEAREST, a tenth cheaper per pixel on a CPU rasteriser
        io.fonts.flags |= imgui.ImFontAtlasFlags_.no_baked_lines
        imgui.style_colors_dark()
        style = imgui.get_style()
        style.font_scale_main = font_scale
        self.renderer = ImGuiRenderer(ctx)
        if opaque:
            # Opaque panels: clearer over a busy stage, and far cheaper on a
            # CPU rasteriser (the renderer clears each window's rectangle
            # instead of blending a background over it: no rounded corners)
            background = style.color_(imgui.Col_.window_bg)
            self.renderer.opaque_backgrounds = (background.x, background.y, background.z)
            for col in (imgui.Col_.window_bg, imgui.Col_.popup_bg):
                style.set_color_(col, imgui.ImVec4(0, 0, 0, 0))
            style.window_rounding = style.popup_rounding = 0.0
        else:
            style.window_rounding = 4.0
        self.display_scale = (1.0, 1.0)   # framebuffer pixels per window coordinate (HiDPI)
        self._last = None
        self.cached = True        # reuse the last frame's pixels when nothing changed (opaque panels only)
        self.redrawn = False      # whether the last draw rasterised the UI anew
        self.build_ms = 0.0
        self.render_ms = 0.0

    # -- the frame ----------------------------------------------------------
    def build(self) -> None:
        raise NotImplementedError

    def draw(self, size: tuple[int, int]) -> None:
        """One ImGui frame over the bound framebuffer of ``size`` pixels."""
        if not self.visible:
            self._last = None
            return
        imgui.set_current_context(self.imgui_context)
        io = imgui.get_io()
        sx, sy = self.display_scale
        io.display_size = imgui.ImVec2(size[0] / sx, size[1] / sy)
        io.display_framebuffer_scale = imgui.ImVec2(sx, sy)
        now = self.clock()
        io.delta_time = max(1e-4, now - self._last) if self._last is not None else 1 / 60
        self._last = now
        t0 = time.perf_counter()
        imgui.new_frame()
        try:
            self.build()
        finally:
            imgui.render()       # always close the frame, or the next new_frame asserts
        t1 = time.perf_counter()
        if self.renderer.opaque_backgrounds is not None and self.cached:
            self.redrawn = self.renderer.render_cached(imgui.get_draw_data(), size)
        else:
            self.renderer.render(imgui.get_draw_data(), size)
            self.redrawn = True
        self.build_ms, self.render_ms = (t1 - t0) * 1e3, (time.perf_counter() - t1) * 1e3

    # -- input (glfw callback signatures) ----------------------------------
    @property
    def wants_keyboard(self) -> bool:
        """A text field is being typed into. Only then are keys the layer's:
        with a panel merely focused, the stage's keys (cameras, HUD) still work."""
        imgui.set_current_context(self.imgui_context)
        return self.visible and imgui.get_io().want_text_input

    @property
    def wants_mouse(self) -> bool:
        imgui.set_current_context(self.imgui_context)
        return self.visible and imgui.get_io().want_capture_mouse

    def handle_key(self, window, key: int, scancode: int, action: int, mods: int) -> bool:
        """Feed a key; True when the layer used it (the window must not)."""
        imgui.set_current_context(self.imgui_context)
        if self.toggle_key is not None and key == self.toggle_key and action == glfw.PRESS:
            self.visible = not self.visible
            return True
        if not self.visible:
            return False
        wanted = imgui.get_io().want_text_input
        glfw_input.handle_key(window, key, scancode, action, mods)
        return bool(wanted)

    def handle_char(self, window, codepoint: int) -> bool:
        imgui.set_current_context(self.imgui_context)
        if not self.visible:
            return False
        glfw_input.handle_char(window, codepoint)
        return bool(imgui.get_io().want_text_input)

    def handle_cursor_pos(self, window, x: float, y: float) -> bool:
        imgui.set_current_context(self.imgui_context)
        glfw_input.handle_cursor_pos(window, x, y)
        return self.wants_mouse

    def handle_mouse_button(self, window, button: int, action: int, mods: int) -> bool:
        imgui.set_current_context(self.imgui_context)
        if not self.visible:
            return False
        wanted = imgui.get_io().want_capture_mouse
        glfw_input.handle_mouse_button(window, button, action, mods)
        return bool(wanted)

    def handle_scroll(self, window, dx: float, dy: float) -> bool:
        imgui.set_current_context(self.imgui_context)
        if not self.visible:
            return False
        wanted = imgui.get_io().want_capture_mouse
        glfw_input.handle_scroll(window, dx, dy)
        return bool(wanted)

    def handle_cursor_enter(self, window, entered: int) -> None:
        imgui.set_current_context(self.imgui_context)
        glfw_input.handle_cursor_enter(window, entered)

    def release(self) -> None:
        if self.imgui_context is None:
            return
        imgui.set_current_context(self.imgui_context)
        self.renderer.release()
        imgui.destroy_context(self.imgui_context)
        self.imgui_context = None
