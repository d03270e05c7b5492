"""The console docks beside the stage: its windows stack in a column on the
right, the stage is drawn in the rest with its camera widened, so no panel
covers an actor (and the stage has fewer pixels to fill)."""

from __future__ import annotations

import numpy as np
import pytest
from imgui_bundle import imgui

from aria.console.panels import DOCK_WIDTH, ConsoleOverlay
from aria.show import Show
from aria.stage.dock import MIN_STAGE, fit_camera, reserved_right, stage_viewport, widened_fov
from aria.stage.offscreen import RenderTarget
from aria.stage.scene import default_layout

SIZE = (1280, 720)


def test_the_viewport_and_the_widened_camera():
    assert stage_viewport((1280, 720), 0) == (1280, 720)
    assert stage_viewport((1280, 720), 440) == (840, 720)
    assert stage_viewport((500, 720), 500 - MIN_STAGE + 1) == (500, 720), "too narrow: no shrink"
    assert widened_fov(32.0, 16 / 9, 16 / 9) == 32.0 and widened_fov(32.0, 16 / 9, 2.0) == 32.0
    assert reserved_right([object(), type("O", (), {"reserved_right": 440})()]) == 440
    # a point at the full view's left and right edges is at the narrow view's edges
    camera = default_layout(["Giggio", "Valquiria"]).camera("stage")
    narrow = fit_camera(camera, SIZE, (840, 720))
    assert narrow.fov_y > camera.fov_y
    depth = np.linalg.norm(np.array(camera.target) - np.array(camera.eye))
    half = depth * np.tan(np.radians(camera.fov_y) / 2) * 16 / 9
    edges = np.array([camera.target]) + np.array([[-half, 0, 0], [half, 0, 0]])
    assert camera.project(edges, SIZE)[:, 0] == pytest.approx([0, 1280], abs=0.5)
    assert narrow.project(edges, (840, 720))[:, 0] == pytest.approx([0, 840], abs=0.5)


def test_every_console_window_is_in_the_dock_column_and_no_actor_under_it(giggio, valquiria, ctx):
    show = Show([giggio, valquiria], seed=1)
    overlay = ConsoleOverlay(ctx, show, open_actors=["Giggio", "Valquiria"])
    target = RenderTarget(ctx, SIZE, 0)
    try:
        for _ in range(3):
            target.use()
            ctx.viewport = (0, 0) + SIZE
            overlay.draw(SIZE)
        imgui.set_current_context(overlay.imgui_context)
        boxes = {}
        for name in ("Aria console", "Giggio", "Valquiria"):
            w = imgui.internal.find_window_by_name(name)
            boxes[name] = (w.pos.x, w.pos.y, w.pos.x + w.size.x, w.pos.y + w.size.y)
        assert overlay.reserved_right == DOCK_WIDTH
        overlay.visible = False
        assert overlay.reserved_right == 0
    finally:
        overlay.release()
        target.release()
    for name, (x0, y0, x1, y1) in boxes.items():
        assert SIZE[0] - DOCK_WIDTH <= x0 and x1 <= SIZE[0] and 0 <= y0 and y1 <= SIZE[1] + 1, (name, boxes)
    ordered = sorted(boxes.values(), key=lambda b: b[1])
    assert all(a[3] <= b[1] for a, b in zip(ordered, ordered[1:])), f"stacked, not overlapping: {boxes}"
    # the actors, drawn in the stage left of the column, are all in it
    stage = stage_viewport(SIZE, DOCK_WIDTH)
    layout = default_layout(["Giggio", "Valquiria"])
    camera = fit_camera(layout.camera("stage"), SIZE, stage)
    for actor in ("Giggio", "Valquiria"):
        place = layout.placements[actor]
        frame = show.step(0.0)
        pose = frame.pose(actor)
        for node in ("head", "hips"):
            world = place.matrix() @ pose.world[pose.node_index(node)][:, 3]
            x, y = camera.project(world[:3], stage)
            assert 0 < x < stage[0] and 0 < y < stage[1], (actor, node, x, y)
