"""The console and the editor on a real glfw window (Xvfb, GLX on llvmpipe),
driven by real key presses and mouse clicks through xdotool. The checks run
in a child process: a GLX window cannot share a process with the EGL
contexts the other tests create."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(shutil.which("Xvfb") is None or shutil.which("xdotool") is None,
                                reason="Xvfb and xdotool are needed")




def _xdotool(display: str, title: str, *command: str) -> None:
    subprocess.run(["xdotool", "search", "--sync", "--name", title, "windowfocus", "--sync", *command],
                   env={**os.environ, "DISPLAY": display}, check=True, timeout=20, capture_output=True)


def _screen(window) -> np.ndarray:
    import glfw
    w, h = glfw.get_framebuffer_size(window.window)
    return np.frombuffer(window.ctx.screen.read(components=3, alignment=1), np.uint8).reshape(h, w, 3)[::-1]


def window_checks(display: str) -> None:
    from aria.actor import load_actor
    from aria.console.attach import attach_console
    from aria.console.panels import ConsoleOverlay
    from aria.show import Show
    from aria.stage.window import StageWindow

    show = Show([load_actor("giggio")], seed=5)
    title = f"Aria console test {os.getpid()}"
    window = StageWindow(show, size=(900, 600), vsync=False, samples=0, title=title)
    try:
        overlay = attach_console(window, ConsoleOverlay(window.ctx, show))
        window.run(frames=4)
        main = overlay.console.actor_button_rects["Giggio"]
        image = _screen(window)
        assert image[int(main[1]):int(main[3]), int(main[0]):int(main[2])].std() > 10, "the console is on screen"

        _xdotool(display, title, "key", "c")
        window.run(frames=2)
        assert window.camera == window.camera_names[1], "the stage's keys still reach the window"

        from aria.console.panels import DOCK_WIDTH
        assert window.target.size == (900 - DOCK_WIDTH, 600), ("the stage is drawn beside the docked console",
                                                             window.target.size, overlay.reserved_right)
        assert main[0] >= 900 - DOCK_WIDTH, "the console's windows are in the dock column"
        _xdotool(display, title, "key", "grave")
        window.run(frames=2)
        assert not overlay.visible, "` hides the console"
        assert window.target.size == (900, 600), "and the stage has the whole window again"
        _xdotool(display, title, "key", "grave")
        window.run(frames=2)
        assert overlay.visible, "and shows it again"

        x, y = int((main[0] + main[2]) / 2), int((main[1] + main[3]) / 2)
        _xdotool(display, title, "mousemove", "--window", "%1", str(x), str(y))
        window.run(frames=3)
        _xdotool(display, title, "click", "1")
        for _ in range(10):
            window.run(frames=1)
            if overlay.console.open_panels.get("Giggio"):
                break
        assert overlay.console.open_panels.get("Giggio"), "a real click on the actor button opens its panel"
        window.run(frames=3)
        assert show.compositor.compositions == window.frames, "one composition per drawn frame"
    finally:
        window.close()
    print("console window checks passed")


def test_console_on_the_stage_window(display):
    result = subprocess.run([sys.executable, __file__, display], capture_output=True, text=True, timeout=120,
                            env={**os.environ, "DISPLAY": display})
    assert result.returncode == 0, result.stdout + result.stderr
    assert "console window checks passed" in result.stdout


def test_aria_edit_in_a_window(display, tmp_path):
    result = subprocess.run([sys.executable, "-m", "aria", "edit", "giggio", "--frames", "3", "--size", "640x400",
                             "--samples", "0"], capture_output=True, text=True, timeout=120,
                            env={**os.environ, "DISPLAY": display})
    assert result.returncode == 0, result.stderr


def test_aria_edit_png_and_errors(tmp_path):
    out = tmp_path / "edit.png"
    result = subprocess.run([sys.executable, "-m", "aria", "edit", "giggio", "--load", "raiva", "--png", str(out),
                             "--size", "640x360", "--samples", "0"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert out.stat().st_size > 10_000
    result = subprocess.run([sys.executable, "-m", "aria", "edit", "giggio", "--load", "nothing-such", "--png",
                             str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "no expression 'nothing-such'" in result.stderr
    result = subprocess.run([sys.executable, "-m", "aria", "edit", "nobody"], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 1 and "no such actor" in result.stderr


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    window_checks(sys.argv[1])
