"""The on-screen display: frames per second and compositions per second
(thesis 5.3.2 measured both), plus the camera name.

Text is drawn with a built-in 5×7 pixel font into a small texture that is
refreshed only when the text changes (a few times a second), so the HUD
costs one textured quad per frame and needs no font files."""

from __future__ import annotations

from collections import deque

import moderngl
import numpy as np

# 5×7 glyphs, one int per row, bit 4 = leftmost pixel.
_GLYPHS: dict[str, tuple[int, ...]] = {
    "0": (14, 17, 19, 21, 25, 17, 14), "1": (4, 12, 4, 4, 4, 4, 14), "2": (14, 17, 1, 2, 4, 8, 31),
    "3": (31, 2, 4, 2, 1, 17, 14), "4": (2, 6, 10, 18, 31, 2, 2), "5": (31, 16, 30, 1, 1, 17, 14),
    "6": (6, 8, 16, 30, 17, 17, 14), "7": (31, 1, 2, 4, 8, 8, 8), "8": (14, 17, 17, 14, 17, 17, 14),
    "9": (14, 17, 17, 15, 1, 2, 12), "A": (14, 17, 17, 31, 17, 17, 17), "B": (30, 17, 17, 30, 17, 17, 30),
    "C": (14, 17, 16, 16, 16, 17, 14), "D": (28, 18, 17, 17, 17, 18, 28), "E": (31, 16, 16, 30, 16, 16, 31),
    "F": (31, 16, 16, 30, 16, 16, 16), "G": (14, 17, 16, 23, 17, 17, 15), "H": (17, 17, 17, 31, 17, 17, 17),
    "I": (14, 4, 4, 4, 4, 4, 14), "J": (7, 2, 2, 2, 2, 18, 12), "K": (17, 18, 20, 24, 20, 18, 17),
    "L": (16, 16, 16, 16, 16, 16, 31), "M": (17, 27, 21, 21, 17, 17, 17), "N": (17, 17, 25, 21, 19, 17, 17),
    "O": (14, 17, 17, 17, 17, 17, 14), "P": (30, 17, 17, 30, 16, 16, 16), "Q": (14, 17, 17, 17, 21, 18, 13),
    "R": (30, 17, 17, 30, 20, 18, 17), "S": (15, 16, 16, 14, 1, 1, 30), "T": (31, 4, 4, 4, 4, 4, 4),
    "U": (17, 17, 17, 17, 17, 17, 14), "V": (17, 17, 17, 17, 17, 10, 4), "W": (17, 17, 17, 21, 21, 21, 10),
    "X": (17, 17, 10, 4, 10, 17, 17), "Y": (17, 17, 17, 10, 4, 4, 4), "Z": (31, 1, 2, 4, 8, 16, 31),
    " ": (0,) * 7, ".": (0, 0, 0, 0, 0, 12, 12), ":": (0, 12, 12, 0, 12, 12, 0), "/": (0, 1, 2, 4, 8, 16, 0),
    "-": (0, 0, 0, 31, 0, 0, 0), "(": (2, 4, 8, 8, 8, 4, 2), ")": (8, 4, 2, 2, 2, 4, 8), "_": (0, 0, 0, 0, 0, 0, 31),
    "%": (24, 25, 2, 4, 8, 19, 3), "=": (0, 0, 31, 0, 31, 0, 0), "?": (14, 17, 1, 2, 4, 0, 4),
    # note values, for the conductor's tempo (a following "." dots them): whole, half, quarter, eighth, sixteenth
    "\U0001D15D": (0, 0, 0, 0, 14, 17, 14), "\U0001D15E": (4, 4, 4, 4, 12, 20, 24),
    "\u2669": (4, 4, 4, 4, 12, 28, 24), "\u266A": (6, 5, 5, 4, 12, 28, 24), "\U0001D161": (6, 5, 6, 5, 12, 28, 24),
}


def text_image(lines: list[str], scale: int = 2, pad: int = 4) -> np.ndarray:
    """White text on a translucent dark panel, (h, w, 4) uint8, top row first."""
    cols = max((len(line) for line in lines), default=0)
    w = (cols * 6 - 1) * scale + 2 * pad if cols else 2 * pad
    h = (len(lines) * 9 - 2) * scale + 2 * pad
    img = np.zeros((h, w, 4), np.uint8)
    img[..., 3] = 150                       # the panel
    for row, line in enumerate(lines):
        for col, ch in enumerate(line.upper()):
            glyph = _GLYPHS.get(ch, _GLYPHS["?"])
            bits = np.array([[(g >> (4 - x)) & 1 for x in range(5)] for g in glyph], bool)
            block = np.kron(bits, np.ones((scale, scale), bool))
            y0, x0 = pad + row * 9 * scale, pad + col * 6 * scale
            region = img[y0:y0 + 7 * scale, x0:x0 + 5 * scale]
            region[block] = (255, 255, 255, 255)
    return img


class RateMeter:
    """Events per second over the last ``window`` seconds."""

    def __init__(self, window: float = 1.0):
        self.window = window
        self._events: deque[tuple[float, int]] = deque()

    def add(self, t: float, count: int = 1) -> None:
        self._events.append((t, count))
        while self._events and self._events[0][0] < t - self.window:
            self._events.popleft()

    def rate(self) -> float:
        if len(self._events) < 2:
            return 0.0
        span = self._events[-1][0] - self._events[0][0]
        # counts after the first event happened within the span
        return sum(c for _, c in list(self._events)[1:]) / span if span > 0 else 0.0


_VERTEX = """
#version 330
uniform vec4 rect;     // x0, y0, x1, y1 in clip space
in vec2 in_uv;
out vec2 v_uv;
void main() {
    v_uv = in_uv;
    gl_Position = vec4(mix(rect.xy, rect.zw, in_uv), 0.0, 1.0);
}
"""
_FRAGMENT = """
#version 330
uniform sampler2D text;
in vec2 v_uv;
out vec4 frag;
void main() { frag = texture(text, vec2(v_uv.x, 1.0 - v_uv.y)); }
"""


class Hud:
    """Frames per second, compositions per second and the camera, top left."""

    def __init__(self, ctx: moderngl.Context, scale: int = 2, corner: str = "top-left"):
        """``corner``: where the panel sits, 8 pixels in (top-left, bottom-left)."""
        self.ctx = ctx
        self.scale = scale
        self.corner = corner
        self.visible = True
        self.fps = RateMeter()
        self.cps = RateMeter()
        self._last_compositions: int | None = None
        self._text: list[str] = []
        self._texture: moderngl.Texture | None = None
        self._program = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        uv = np.array([0, 0, 1, 0, 1, 1, 0, 0, 1, 1, 0, 1], dtype="f4")
        self._vbo = ctx.buffer(uv.tobytes())
        self._vao = ctx.vertex_array(self._program, [(self._vbo, "2f", "in_uv")])
        self._refresh_at = -1.0

    def tick(self, t: float, compositions: int, camera: str = "") -> None:
        """Count a drawn frame at wall time ``t``; ``compositions`` is the
        compositor's running count (:attr:`Compositor.compositions`)."""
        self.fps.add(t)
        if self._last_compositions is not None:
            self.cps.add(t, compositions - self._last_compositions)
        else:
            self.cps.add(t, 0)
        self._last_compositions = compositions
        if t >= self._refresh_at:               # the text changes four times a second
            self._refresh_at = t + 0.25
            self.set_text([f"fps {self.fps.rate():5.1f}", f"compositions/s {self.cps.rate():5.1f}",
                           f"camera {camera}"])

    @property
    def panel_size(self) -> tuple[int, int]:
        """The text panel's size in pixels (0, 0 before any text)."""
        return self._texture.size if self._texture is not None else (0, 0)

    @property
    def text(self) -> list[str]:
        return list(self._text)

    def set_text(self, lines: list[str]) -> None:
        if lines == self._text:
            return
        self._text = list(lines)
        img = text_image(self._text, self.scale)
        if self._texture is not None:
            self._texture.release()
        self._texture = self.ctx.texture((img.shape[1], img.shape[0]), 4, np.ascontiguousarray(img).tobytes())
        self._texture.filter = (moderngl.NEAREST, moderngl.NEAREST)

    def draw(self, size: tuple[int, int]) -> None:
        """Draw over the bound framebuffer of ``size`` pixels."""
        if not self.visible or self._texture is None:
            return
        w, h = size
        tw, th = self._texture.size
        x0, y1 = -1 + 2 * 8 / w, 1 - 2 * 8 / h
        if self.corner == "bottom-left":
            y1 = -1 + 2 * (8 + th) / h
        x1, y0 = x0 + 2 * tw / w, y1 - 2 * th / h
        self._program["rect"].value = (x0, y0, x1, y1)
        ctx = self.ctx
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self._texture.use(0)
        self._program["text"].value = 0
        self._vao.render(moderngl.TRIANGLES)
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)

    def release(self) -> None:
        for obj in (self._vao, self._vbo, self._program) + ((self._texture,) if self._texture else ()):
            obj.release()
