"""The console's camera preview: the tracked point and its trail over a
small grey picture of what the camera sees, so the operator sees at a
glance whether the camera finds the hand (or the baton tip).

The picture is drawn as a coarse grid of grey cells with ImGui's draw list
(no texture to upload, so it costs a few hundred quads only while a camera
is on); :func:`preview_cells` is the pure part, tested alone."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from imgui_bundle import imgui

POINT = imgui.IM_COL32(255, 60, 200, 255)      # magenta: never a colour a grey picture has
TRAIL = imgui.IM_COL32(255, 60, 200, 120)


def preview_cells(image: np.ndarray, columns: int = 40) -> np.ndarray:
    """A grey image as ``rows × columns`` block means (uint8), rows keeping
    the image's aspect."""
    grey = np.asarray(image, dtype=float)
    if grey.ndim == 3:
        grey = grey.mean(axis=2)
    h, w = grey.shape
    columns = max(1, min(columns, w))
    rows = max(1, min(h, round(columns * h / w)))
    ys = np.linspace(0, h, rows + 1).astype(int)
    xs = np.linspace(0, w, columns + 1).astype(int)
    out = np.empty((rows, columns), np.uint8)
    for i in range(rows):
        band = grey[ys[i]:max(ys[i + 1], ys[i] + 1)]
        sums = np.add.reduceat(band.sum(axis=0), xs[:-1])
        counts = np.diff(xs).clip(min=1) * band.shape[0]
        out[i] = np.clip(sums / counts, 0, 255).astype(np.uint8)
    return out


def camera_previews(devices: Iterable[Any] | None) -> list[tuple[str, Any]]:
    """``(name, preview)`` of every device that keeps a camera preview with a picture."""
    if devices is None:
        return []
    runners = getattr(devices, "runners", None)
    out = []
    for d in (runners if runners is not None else devices):
        adapter = getattr(d, "adapter", d)
        preview = getattr(adapter, "preview", None)
        if preview is not None and getattr(preview, "image", None) is not None:
            out.append((getattr(adapter, "name", "camera"), preview))
    return out


def draw_preview(preview: Any, width: float = 160.0, columns: int = 40) -> None:
    """The preview at the cursor, ``width`` pixels wide, then the cursor below it."""
    cells = preview_cells(preview.image, columns)
    rows, cols = cells.shape
    cell = width / cols
    height = rows * cell
    origin = imgui.get_cursor_screen_pos()
    draw = imgui.get_window_draw_list()
    for i in range(rows):
        y = origin.y + i * cell
        for j in range(cols):
            g = int(cells[i, j])
            x = origin.x + j * cell
            draw.add_rect_filled(imgui.ImVec2(x, y), imgui.ImVec2(x + cell, y + cell), imgui.IM_COL32(g, g, g, 255))
    trail = [imgui.ImVec2(origin.x + px * width, origin.y + py * height) for px, py in preview.history]
    if len(trail) >= 2:
        draw.add_polyline(trail, TRAIL, 1.5, 0)
    if preview.point is not None:
        px, py = preview.point
        draw.add_circle_filled(imgui.ImVec2(origin.x + px * width, origin.y + py * height), 4.0, POINT)
    imgui.dummy(imgui.ImVec2(width, height))
