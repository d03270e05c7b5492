"""Putting an ImGui layer (console, editor) on the stage's window: it joins the
window's overlays (drawn after the HUD, right before the buffers swap) and
chains onto its glfw callbacks. Input goes to the layer first; what it does not use (the mouse outside its
panels, keys while no text field is active) still reaches the window's own
handlers (cameras, HUD, quit)."""

from __future__ import annotations

from typing import Any

import glfw

from aria.console.overlay import ImGuiLayer


class _WindowScaled:
    """The layer as one of the window's overlays, told the framebuffer-to-window
    scale each frame (HiDPI screens) so mouse positions map onto its pixels."""

    def __init__(self, layer: ImGuiLayer, window: Any):
        self._layer = layer
        self._window = window

    def draw(self, size: tuple[int, int]) -> None:
        win = getattr(self._window, "window", None)
        if win is not None:
            w, h = glfw.get_window_size(win)
            if w > 0 and h > 0:
                self._layer.display_scale = (size[0] / w, size[1] / h)
        self._layer.draw(size)

    @property
    def reserved_right(self) -> int:
        """The layer's docked column (the window draws the stage beside it)."""
        return int(getattr(self._layer, "reserved_right", 0) or 0)

    def release(self) -> None:
        self._layer.release()


def attach_console(window: Any, layer: ImGuiLayer) -> ImGuiLayer:
    """Show ``layer`` on a :class:`aria.stage.window.StageWindow`; returns it.

    The window's key callback (cameras, HUD, quit) keeps working: a key goes
    to the window unless the layer used it (a text field has focus, or the
    layer's toggle key)."""
    win = window.window
    window.overlays.append(_WindowScaled(layer, window))
    previous: dict[str, Any] = {}

    def chain(name: str, setter, handler) -> None:
        def callback(*args):
            used = handler(*args)
            before = previous.get(name)
            if not used and before is not None:
                before(*args)
        previous[name] = setter(win, callback)

    chain("key", glfw.set_key_callback, layer.handle_key)
    chain("char", glfw.set_char_callback, layer.handle_char)
    chain("cursor", glfw.set_cursor_pos_callback, layer.handle_cursor_pos)
    chain("button", glfw.set_mouse_button_callback, layer.handle_mouse_button)
    chain("scroll", glfw.set_scroll_callback, layer.handle_scroll)
    chain("enter", glfw.set_cursor_enter_callback, layer.handle_cursor_enter)
    return layer
