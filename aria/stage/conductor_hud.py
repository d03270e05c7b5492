"""The conductor's HUD, bottom left of the window: a light that flashes on
every beat, the baton's height over the last seconds with each ictus
marked, and a panel with the state (waiting / following / lost), the baton
being followed, the tempo, bar:beat and, while nobody is followed, what to
do ("drag the mouse or tap the space bar").

An :class:`~aria.stage.offscreen.Overlay` (``draw(size)``), so the window
and offscreen screenshots draw it alike. What it shows comes from
``status(now)`` (:func:`aria.intelligence.conductor.status.conducting_status`)
and a :class:`~aria.intelligence.conductor.status.BatonTrace`; this module
only draws."""

from __future__ import annotations

from collections.abc import Callable

import moderngl
import numpy as np

from aria.intelligence.conductor.status import BatonTrace, ConductingStatus
from aria.stage.hud import Hud

TRACE_SIZE = (260, 84)       # pixels
LIGHT = 28                   # the beat light's side, pixels
MARGIN = 8
STATE_COLOURS = {"following": (0.35, 0.85, 0.45), "waiting": (0.95, 0.75, 0.25), "lost": (0.95, 0.35, 0.3)}

_VERTEX = """
#version 330
uniform vec2 size;          // the framebuffer, pixels
in vec2 in_pos;             // pixels, y down
in vec4 in_colour;
out vec4 v_colour;
void main() {
    v_colour = in_colour;
    gl_Position = vec4(in_pos.x / size.x * 2.0 - 1.0, 1.0 - in_pos.y / size.y * 2.0, 0.0, 1.0);
}
"""
_FRAGMENT = """
#version 330
in vec4 v_colour;
out vec4 frag;
void main() { frag = v_colour; }
"""


def rectangle(x0: float, y0: float, x1: float, y1: float, colour: tuple[float, ...]) -> list[tuple]:
    """Two triangles, each vertex (x, y, r, g, b, a)."""
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y0), (x1, y1), (x0, y1)]
    return [(x, y, *colour) for x, y in corners]


def trace_geometry(points: list[tuple[float, float]], ictuses: tuple[float, ...], now: float, seconds: float,
                   box: tuple[float, float, float, float]) -> tuple[np.ndarray, list[tuple]]:
    """The baton's line in ``box`` (x0, y0, x1, y1 pixels: time left to
    right, height bottom to top, scaled to the window's range) and a mark
    at each ictus: (line vertices (n, 2), mark triangles)."""
    x0, y0, x1, y1 = box
    marks: list[tuple] = []
    if not points:
        line = np.zeros((0, 2), np.float32)
        heights = None
    else:
        times = np.array([p[0] for p in points])
        heights = np.array([p[1] for p in points])
        lo, hi = float(heights.min()), float(heights.max())
        mid, span = (lo + hi) / 2, max(hi - lo, 0.05) * 1.15
        xs = x1 - (now - times) / seconds * (x1 - x0)
        ys = (y0 + y1) / 2 - (heights - mid) / span * (y1 - y0)
        line = np.stack([xs, ys], axis=1).astype(np.float32)
    for ictus in ictuses:
        x = x1 - (now - ictus) / seconds * (x1 - x0)
        if not x0 <= x <= x1:
            continue
        if heights is not None and times[0] <= ictus <= times[-1]:
            y = float(np.interp(x, line[:, 0], line[:, 1]))
            marks += rectangle(x - 4, y - 4, x + 4, y + 4, (1.0, 0.55, 0.15, 1.0))
        else:                   # a tap: no path to mark, a tick across the strip
            marks += rectangle(x - 1.5, y0 + 4, x + 1.5, y1 - 4, (1.0, 0.55, 0.15, 1.0))
    return line, marks


class ConductorHud:
    """Draws ``status(now)`` and ``trace`` at the clock's ``now()``; hidden
    while ``visible()`` says so (the window's H key hides both HUDs)."""

    def __init__(self, ctx: moderngl.Context, status: Callable[[float], ConductingStatus], trace: BatonTrace,
                 now: Callable[[], float], visible: Callable[[], bool] = lambda: True):
        self.ctx = ctx
        self.status = status
        self.trace = trace
        self.now = now
        self.visible = visible
        self.panel = Hud(ctx, corner="bottom-left")
        self.last: ConductingStatus | None = None
        self._program = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        self._vbo = ctx.buffer(reserve=64 * 1024, dynamic=True)
        self._vao = ctx.vertex_array(self._program, [(self._vbo, "2f 4f", "in_pos", "in_colour")])

    def _draw(self, vertices: np.ndarray, mode: int) -> None:
        if len(vertices) == 0:
            return
        data = np.ascontiguousarray(vertices, dtype="f4")
        if data.nbytes > self._vbo.size:
            self._vbo.orphan(data.nbytes)
        self._vbo.write(data.tobytes())
        self._vao.render(mode, vertices=len(vertices))

    def draw(self, size: tuple[int, int]) -> None:
        if not self.visible():
            return
        now = self.now()
        status = self.status(now)
        self.last = status
        self.panel.set_text(status.lines())
        w, h = size
        _, panel_h = self.panel.panel_size
        # the strip above the text panel, the light at its right
        bottom = h - MARGIN - panel_h - MARGIN
        box = (MARGIN, bottom - TRACE_SIZE[1], MARGIN + TRACE_SIZE[0], bottom)
        colour = STATE_COLOURS.get(status.state, (1.0, 1.0, 1.0))
        shapes = rectangle(*box, (0.0, 0.0, 0.0, 0.55))
        lx = box[2] + MARGIN
        shapes += rectangle(lx, bottom - LIGHT, lx + LIGHT, bottom, (0.0, 0.0, 0.0, 0.55))
        shapes += rectangle(lx + 3, bottom - LIGHT + 3, lx + LIGHT - 3, bottom - 3,
                            (*colour, 0.25 + 0.75 * status.flash))
        line, marks = trace_geometry(self.trace.window(now), status.ictuses, now, self.trace.seconds, box)
        ctx = self.ctx
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self._program["size"].value = (float(w), float(h))
        self._draw(np.array(shapes, np.float32), moderngl.TRIANGLES)
        if len(line) > 1:
            white = np.tile(np.array([0.9, 0.9, 0.95, 1.0], np.float32), (len(line), 1))
            self._draw(np.hstack([line, white]), moderngl.LINE_STRIP)
        self._draw(np.array(marks, np.float32).reshape(-1, 6), moderngl.TRIANGLES)
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)
        self.panel.draw(size)

    def release(self) -> None:
        self.panel.release()
        for obj in (self._vao, self._vbo, self._program):
            obj.release()
