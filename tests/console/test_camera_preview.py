"""The console shows what a camera baton sees: a small grey picture with the
tracked point over it, drawn offscreen (EGL) from a real CameraBaton fed by
a real video through OpenCV."""

from __future__ import annotations

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from aria.clock import MusicalClock  # noqa: E402
from aria.intelligence.conductor.simulate import Conducting, render_dot_video, simulate  # noqa: E402
from aria.console.camera_preview import camera_previews, preview_cells  # noqa: E402
from aria.console.panels import ConsoleOverlay  # noqa: E402
from aria.intelligence.devices.base import DeviceRunner  # noqa: E402
from aria.intelligence.devices.camera import CameraBaton, TrackerSettings  # noqa: E402
from aria.show import Show  # noqa: E402
from aria.stage.offscreen import OffscreenStage, save_png  # noqa: E402


def test_preview_cells_keep_the_picture_coarsely():
    img = np.zeros((120, 160), np.uint8)
    img[:60, :80] = 200
    cells = preview_cells(img, 40)
    assert cells.shape == (30, 40)
    assert cells[:15, :20].min() == 200 and cells[15:, :].max() == 0 and cells[:, 20:].max() == 0
    assert preview_cells(np.dstack([img] * 3), 8).shape == (6, 8)


def test_the_console_draws_the_camera_preview_and_the_point(gl, giggio, tmp_path):
    perf = simulate(Conducting(bpm=100, bars=2, rate_hz=240, seed=5))
    video = tmp_path / "baton.avi"
    render_dot_video(str(video), perf, fps=30.0, size=(320, 240))
    camera = CameraBaton(0, TrackerSettings(tracker="bright"), opener=lambda index: cv2.VideoCapture(str(video)))
    runner = DeviceRunner(camera, lambda e: None, sleep=lambda s: None)
    for _ in range(40):
        runner.step()
    assert camera_previews([runner]) and camera.preview.point is not None
    show = Show([giggio], seed=1)
    clock = MusicalClock()
    overlay = None
    with OffscreenStage([giggio], size=(960, 540), samples=0, ctx=gl) as stage:
        try:
            overlay = ConsoleOverlay(stage.ctx, show, clock=clock, devices=[runner])
            for i in range(3):
                image = stage.render(show.step(i / 30), overlay=overlay)
            save_png(tmp_path / "console-camera.png", image)
            column = overlay.reserved_right        # the console docks in a column on the right
        finally:
            if overlay is not None:
                overlay.release()
            runner.adapter.close()
    # the tracked point is drawn magenta over the grey picture, inside the console
    magenta = (image[..., 0] > 200) & (image[..., 1] < 120) & (image[..., 2] > 150)
    assert magenta.sum() >= 20
    ys, xs = np.nonzero(magenta)
    assert 0 < column < 960 and xs.min() >= 960 - column   # in the console's column, at the right
    # around it, the camera's picture: grey cells (the video's dark noise), 160 pixels wide
    cy = int(np.median(ys))
    band = image[max(0, cy - 20): cy + 40, :].astype(int)
    grey = (np.ptp(band, axis=2) <= 3) & (band.max(axis=2) < 60) & (band.max(axis=2) > 5)
    assert grey.sum(axis=1).max() >= 140      # a full row of the picture
