"""Input on a stage window bound to callbacks, for the live show: the mouse
and the space bar as a baton, and a typed word (a kiosk's unlock). Each
binding keeps the window's own callback and passes on what it does not use."""

from __future__ import annotations

from collections.abc import Callable

import glfw


def bind_pointer(window, now: Callable[[], float], press: Callable[[float, float, float], None],
                 release: Callable[[float, float, float], None], motion: Callable[[float, float, float], None],
                 key: Callable[[float, str], None]) -> None:
    """Left-button ``press``/``release`` and ``motion`` (time, x, y) and the
    space bar (``key(time, "space")``) on the glfw ``window``, at ``now()``."""
    previous_key = glfw.set_key_callback(window, None)

    def on_key(win, code, scancode, action, mods):
        if action == glfw.PRESS and code == glfw.KEY_SPACE:
            key(now(), "space")
            return
        if previous_key is not None:
            previous_key(win, code, scancode, action, mods)

    def on_button(win, button, action, mods):
        if button != glfw.MOUSE_BUTTON_LEFT:
            return
        x, y = glfw.get_cursor_pos(win)
        (press if action == glfw.PRESS else release)(now(), x, y)

    def on_cursor(win, x, y):
        motion(now(), x, y)

    glfw.set_key_callback(window, on_key)
    glfw.set_mouse_button_callback(window, on_button)
    glfw.set_cursor_pos_callback(window, on_cursor)


def bind_word(window, word: str, typed: Callable[[], None], pass_on: Callable[[], bool]) -> None:
    """``typed()`` each time ``word`` is typed (any case) on the glfw
    ``window``; other characters go to the window's own callback while
    ``pass_on()`` says so (a console that is shown takes text)."""
    word = word.lower()
    recent: list[str] = []
    previous = glfw.set_char_callback(window, None)

    def on_char(win, codepoint):
        recent.append(chr(codepoint).lower())
        del recent[:-len(word)]
        if "".join(recent) == word:
            recent.clear()
            typed()
        elif previous is not None and pass_on():
            previous(win, codepoint)

    glfw.set_char_callback(window, on_char)
