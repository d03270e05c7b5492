"""The glfw window on a real X server (Xvfb, GLX on llvmpipe), driven with
real key presses through xdotool. Skipped only when Xvfb is not installed."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aria.show import Show

pytestmark = pytest.mark.skipif(shutil.which("Xvfb") is None, reason="Xvfb is not installed")




def _key(display: str, title: str, key: str) -> None:
    subprocess.run(["xdotool", "search", "--sync", "--name", title, "windowfocus", "--sync", "key", key],
                   env={**os.environ, "DISPLAY": display}, check=True, timeout=20, capture_output=True)


def _screen(window) -> np.ndarray:
    w, h = window.target.size
    return np.frombuffer(window.ctx.screen.read(components=3, alignment=1), np.uint8).reshape(h, w, 3)[::-1]


def window_checks(display: str) -> None:
    """Run in a child process: a GLX window cannot share a process with the
    EGL contexts the other stage tests create (Mesa exits when both load)."""
    import glfw

    from aria.actor import load_actor
    from aria.stage.window import StageWindow
    show = Show([load_actor("giggio"), load_actor("valquiria")], seed=5)
    title = f"Aria test {os.getpid()}"
    window = StageWindow(show, size=(320, 200), vsync=False, title=title)
    try:
        assert "llvmpipe" not in window.ctx.info["GL_RENDERER"] or window.samples == 0, \
            "no multisampling by default on a CPU rasteriser"
        assert window.run(frames=6) == 6
        assert window.run(frames=6, should_stop=lambda: True) == 0, "a stop hook ends the loop at once"
        image = _screen(window)
        assert image.shape == (200, 320, 3) and image.std() > 20, "the stage is on screen"
        assert (image[:40, :120] > 200).all(axis=2).sum() > 30, "the HUD's white text, top left"
        assert window.show.compositor.compositions >= 6, "one composition per frame"

        _key(display, title, "c")
        window.run(frames=2)
        assert window.camera == window.camera_names[1], "C switches to the next camera"
        _key(display, title, "h")
        window.run(frames=2)
        assert not window.hud.visible, "H hides the HUD"
        _key(display, title, "r")
        window.run(frames=2)
        assert window.reloads == 1 and window.show.body.playing("Giggio") == "idle", "R reloads models and clips"

        glfw.set_window_size(window.window, 400, 260)
        for _ in range(20):
            window.run(frames=1)
            if window.target.size == (400, 260):
                break
        assert window.target.size == (400, 260), "the picture follows a resize"

        _key(display, title, "Escape")
        drawn = window.run(frames=50)
        assert window.should_close and drawn < 50, "Esc ends the loop"
    finally:
        window.close()
    assert window.window is None
    window.close()      # closing twice is harmless
    print("window checks passed")


def test_window_opens_draws_takes_keys_and_closes(display):
    if shutil.which("xdotool") is None:
        pytest.skip("xdotool is not installed")
    result = subprocess.run([sys.executable, __file__, display], capture_output=True, text=True, timeout=120,
                            env={**os.environ, "DISPLAY": display})
    assert result.returncode == 0, result.stdout + result.stderr
    assert "window checks passed" in result.stdout


def test_aria_show_in_a_window(display):
    result = subprocess.run([sys.executable, "-m", "aria", "show", "giggio", "valquiria", "--frames", "4",
                             "--size", "320x200", "--no-vsync", "--samples", "0"],
                            capture_output=True, text=True, timeout=120, env={**os.environ, "DISPLAY": display})
    assert result.returncode == 0, result.stderr
    assert "4 frames" in result.stdout


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    window_checks(sys.argv[1])
