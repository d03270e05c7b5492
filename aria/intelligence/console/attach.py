"""Putting an ImGui layer (console, editor) on the stage's window without
changing the window: chain onto its glfw callbacks and draw in its HUD's slot.

The window draws its HUD last, over the screen, right before swapping
buffers (``StageWindow.draw_frame``); its ``on_frame`` runs after the swap,
too late to draw. So the layer takes the HUD's place behind a small proxy
that draws the HUD and then the layer — same moment, same framebuffer.
Input goes to the layer first; what it does not use (the mouse outside its
panels, keys while no text field is active) still reaches the window's own
handlers (cameras, HUD, quit)."""

from __future__ import annotations

from typing import Any

import glfw

from aria.intelligence.console.overlay import ImGuiLayer


class _HudAndLayer:
    """Stands in for the window's HUD: everything the window asks of the HUD
    goes to it, and ``draw`` draws the layer after it."""

    def __init__(self, hud: Any, layer: ImGuiLayer, window: Any):
        self._hud = hud
        self._layer = layer
        self._window = window

    def draw(self, size: tuple[int, int]) -> None:
        self._hud.draw(size)
        win = getattr(self._window, "window", None)
        if win is not None:
            w, h = glfw.get_window_size(win)
            if w > 0 and h > 0:
                self._layer.display_scale = (size[0] / w, size[1] / h)
        self._layer.draw(size)

    def release(self) -> None:
        self._hud.release()
        self._layer.release()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._hud, name)

    def __setattr__(self, name: str, value: Any) -> None:
        if name.startswith("_"):
            object.__setattr__(self, name, value)
        else:
            setattr(self._hud, name, value)


def attach_console(window: Any, layer: ImGuiLayer) -> ImGuiLayer:
    """Show ``layer`` on a :class:`aria.stage.window.StageWindow`; returns it.

    The window's key callback (cameras, HUD, quit) keeps working: a key goes
    to the window unless the layer used it (a text field has focus, or the
    layer's toggle key)."""
    win = window.window
    window.hud = _HudAndLayer(window.hud, layer, window)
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
