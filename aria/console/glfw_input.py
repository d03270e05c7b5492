"""glfw input → Dear ImGui io events.

Functions take glfw's callback arguments, so they can be chained onto a
window's callbacks and also fed synthetic events in tests (no window needed:
the ``window`` argument is ignored). Each feeds the io of the ImGui context
that is current, so callers make theirs current first."""

from __future__ import annotations

import glfw
from imgui_bundle import imgui

K = imgui.Key


def _key_map() -> dict[int, imgui.Key]:
    m: dict[int, imgui.Key] = {
        glfw.KEY_TAB: K.tab, glfw.KEY_LEFT: K.left_arrow, glfw.KEY_RIGHT: K.right_arrow,
        glfw.KEY_UP: K.up_arrow, glfw.KEY_DOWN: K.down_arrow, glfw.KEY_PAGE_UP: K.page_up,
        glfw.KEY_PAGE_DOWN: K.page_down, glfw.KEY_HOME: K.home, glfw.KEY_END: K.end,
        glfw.KEY_INSERT: K.insert, glfw.KEY_DELETE: K.delete, glfw.KEY_BACKSPACE: K.backspace,
        glfw.KEY_SPACE: K.space, glfw.KEY_ENTER: K.enter, glfw.KEY_ESCAPE: K.escape,
        glfw.KEY_KP_ENTER: K.keypad_enter, glfw.KEY_KP_DECIMAL: K.keypad_decimal,
        glfw.KEY_KP_SUBTRACT: K.keypad_subtract, glfw.KEY_KP_ADD: K.keypad_add,
        glfw.KEY_MINUS: K.minus, glfw.KEY_PERIOD: K.period, glfw.KEY_COMMA: K.comma,
        glfw.KEY_SLASH: K.slash, glfw.KEY_EQUAL: K.equal, glfw.KEY_GRAVE_ACCENT: K.grave_accent,
        glfw.KEY_LEFT_CONTROL: K.left_ctrl, glfw.KEY_RIGHT_CONTROL: K.right_ctrl,
        glfw.KEY_LEFT_SHIFT: K.left_shift, glfw.KEY_RIGHT_SHIFT: K.right_shift,
        glfw.KEY_LEFT_ALT: K.left_alt, glfw.KEY_RIGHT_ALT: K.right_alt,
        glfw.KEY_LEFT_SUPER: K.left_super, glfw.KEY_RIGHT_SUPER: K.right_super,
    }
    for i in range(10):
        m[glfw.KEY_0 + i] = getattr(K, f"_{i}")
        m[glfw.KEY_KP_0 + i] = getattr(K, f"keypad{i}")
    for i in range(26):
        m[glfw.KEY_A + i] = getattr(K, chr(ord("a") + i))
    for i in range(12):
        m[glfw.KEY_F1 + i] = getattr(K, f"f{i + 1}")
    return m


KEY_MAP = _key_map()
_MODS = ((glfw.MOD_CONTROL, K.mod_ctrl), (glfw.MOD_SHIFT, K.mod_shift), (glfw.MOD_ALT, K.mod_alt),
         (glfw.MOD_SUPER, K.mod_super))


def handle_key(window, key: int, scancode: int, action: int, mods: int) -> None:
    io = imgui.get_io()
    # modifiers first, from glfw's own mods: ImGui reads shortcuts (Ctrl+Z) off them
    for flag, mod in _MODS:
        io.add_key_event(mod, bool(mods & flag))
    mapped = KEY_MAP.get(key)
    if mapped is not None and action in (glfw.PRESS, glfw.RELEASE):
        io.add_key_event(mapped, action == glfw.PRESS)


def handle_char(window, codepoint: int) -> None:
    if 0 < codepoint < 0x110000:
        imgui.get_io().add_input_character(codepoint)


def handle_cursor_pos(window, x: float, y: float) -> None:
    imgui.get_io().add_mouse_pos_event(float(x), float(y))


def handle_mouse_button(window, button: int, action: int, mods: int) -> None:
    if 0 <= button < 5:
        imgui.get_io().add_mouse_button_event(button, action == glfw.PRESS)


def handle_scroll(window, dx: float, dy: float) -> None:
    imgui.get_io().add_mouse_wheel_event(float(dx), float(dy))


def handle_cursor_enter(window, entered: int) -> None:
    if not entered:    # the mouse left the window: ImGui must not think it hovers a panel
        imgui.get_io().add_mouse_pos_event(-imgui.FLT_MAX, -imgui.FLT_MAX)


def handle_focus(window, focused: int) -> None:
    imgui.get_io().add_focus_event(bool(focused))
