"""Room for docked panels: the stage drawn beside them, not under them.

When an overlay reserves a column on the right of the window (the operator
console with its actors' panels), the stage is drawn in the rest of the
window with the camera's field of view widened so that the stage's width
still shows what the whole window showed: every actor stays in view and no
panel covers one. Pure functions; the window applies them."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import replace

from aria.stage.scene import Camera

MIN_STAGE = 160          # pixels: narrower than this, the panels cover the stage instead


def reserved_right(overlays: Iterable[object]) -> int:
    """The widest column the overlays reserve on the right (their
    ``reserved_right`` attribute, framebuffer pixels; 0 when none does)."""
    return max((int(getattr(o, "reserved_right", 0) or 0) for o in overlays), default=0)


def stage_viewport(size: tuple[int, int], reserved: int) -> tuple[int, int]:
    """The stage's size beside a column of ``reserved`` pixels (the whole
    window when that would leave less than :data:`MIN_STAGE`)."""
    w, h = size
    if reserved <= 0 or w - reserved < MIN_STAGE:
        return w, h
    return w - reserved, h


def widened_fov(fov_y: float, full_aspect: float, aspect: float) -> float:
    """The vertical field of view (degrees) that shows at ``aspect`` the
    width ``fov_y`` showed at ``full_aspect``; never narrower than ``fov_y``."""
    if aspect >= full_aspect:
        return fov_y
    half = math.tan(math.radians(fov_y) / 2) * full_aspect / aspect
    return math.degrees(2 * math.atan(half))


def fit_camera(camera: Camera, full: tuple[int, int], stage: tuple[int, int]) -> Camera:
    """``camera`` for a stage of size ``stage`` inside a window of size ``full``."""
    if stage == full:
        return camera
    return replace(camera, fov_y=widened_fov(camera.fov_y, full[0] / full[1], stage[0] / stage[1]))
