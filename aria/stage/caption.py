"""Captions over the stage (a kiosk's invitation, its count-in) and a
curtain that closes over everything (the bow at the end of a performance).

The text uses the HUD's built-in pixel font (:func:`aria.stage.hud.text_image`:
capitals, digits, a little punctuation), so any installation's wording is
first folded to what that font has (:func:`printable`): accents dropped,
dashes and quotes made plain. The texture is rebuilt only when the text
changes; drawing is two quads a frame."""

from __future__ import annotations

import textwrap
import unicodedata

import moderngl
import numpy as np

from aria.stage.hud import _VERTEX, text_image     # the HUD's textured quad, placed by a rect uniform

_FOLD = str.maketrans({"—": "-", "–": "-", "‐": "-", "‑": "-", "’": "'", "‘": "'", "“": '"', "”": '"',
                       "«": '"', "»": '"', "·": ".", "…": "...", "¡": "", "¿": "", "!": ".", "'": "", '"': "",
                       ",": " ", ";": ".", "ß": "SS", "Ø": "O", "ø": "O", "Æ": "AE", "æ": "AE"})


def printable(text: str) -> str:
    """``text`` in the pixel font's alphabet: capitals without accents, plain
    dashes; anything else the font lacks becomes a space."""
    folded = "".join(c for c in unicodedata.normalize("NFKD", text.translate(_FOLD))
                     if not unicodedata.combining(c))
    return "".join(c if c.upper() in _ALPHABET or c == "\n" else " " for c in folded).upper()


_ALPHABET = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 .:/-()_%=?")


def wrap(text: str, columns: int) -> list[str]:
    """Lines of at most ``columns`` characters (explicit newlines kept)."""
    out: list[str] = []
    for paragraph in text.split("\n"):
        out.extend(textwrap.wrap(paragraph, max(1, columns)) or [""])
    return out


_FRAGMENT = """
#version 330
uniform sampler2D text;
uniform vec4 tint;        // a plain colour when use_texture is 0 (the curtain)
uniform int use_texture;
in vec2 v_uv;
out vec4 frag;
void main() {
    frag = use_texture == 1 ? texture(text, vec2(v_uv.x, 1.0 - v_uv.y)) * tint : tint;
}
"""

CURTAIN = (0.32, 0.02, 0.05)      # theatre red


class Caption:
    """Centred lines of large text near the bottom of the frame, and a curtain
    (``curtain`` 0 = open … 1 = closed) drawn under them."""

    def __init__(self, ctx: moderngl.Context, max_columns: int = 30):
        self.ctx = ctx
        self.max_columns = max_columns
        self.lines: list[str] = []
        self.curtain = 0.0
        self.alpha = 1.0
        self._texture: moderngl.Texture | None = None
        self._program = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        uv = np.array([0, 0, 1, 0, 1, 1, 0, 0, 1, 1, 0, 1], dtype="f4")
        self._vbo = ctx.buffer(uv.tobytes())
        self._vao = ctx.vertex_array(self._program, [(self._vbo, "2f", "in_uv")])
        self._key: tuple | None = None

    def show(self, text: str, curtain: float = 0.0, alpha: float = 1.0) -> None:
        """What to draw from the next frame on ("" for no caption)."""
        self.curtain = min(1.0, max(0.0, curtain))
        self.alpha = min(1.0, max(0.0, alpha))
        lines = wrap(printable(text), self.max_columns) if text.strip() else []
        self.lines = lines

    def _texture_for(self, scale: int) -> moderngl.Texture | None:
        key = (tuple(self.lines), scale)
        if key != self._key:
            self._key = key
            if self._texture is not None:
                self._texture.release()
                self._texture = None
            if self.lines:
                width = max(len(line) for line in self.lines)
                img = text_image([line.center(width) for line in self.lines], scale, pad=6 * scale)
                self._texture = self.ctx.texture((img.shape[1], img.shape[0]), 4, np.ascontiguousarray(img).tobytes())
                self._texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        return self._texture

    def draw(self, size: tuple[int, int]) -> None:
        w, h = size
        ctx = self.ctx
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        if self.curtain > 0:
            # two halves closing from the sides
            reach = self.curtain
            self._program["use_texture"].value = 0
            self._program["tint"].value = CURTAIN + (1.0,)
            for x0, x1 in ((-1.0, -1.0 + reach), (1.0 - reach, 1.0)):
                self._program["rect"].value = (x0, -1.0, x1, 1.0)
                self._vao.render(moderngl.TRIANGLES)
        # a scale that makes the caption about 70 % of the frame's width
        columns = max((len(line) for line in self.lines), default=0)
        scale = max(1, int(0.7 * w / max(1, columns * 6 + 12))) if columns else 1
        scale = min(scale, max(1, h // 40))
        texture = self._texture_for(scale)
        if texture is not None and self.alpha > 0:
            tw, th = texture.size
            cx, y0 = 0.0, -1 + 2 * (0.08 * h) / h
            x0, x1 = cx - tw / w, cx + tw / w
            self._program["rect"].value = (x0, y0, x1, y0 + 2 * th / h)
            self._program["use_texture"].value = 1
            self._program["tint"].value = (1.0, 1.0, 1.0, self.alpha)
            texture.use(0)
            self._program["text"].value = 0
            self._vao.render(moderngl.TRIANGLES)
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)

    def release(self) -> None:
        for obj in (self._vao, self._vbo, self._program) + ((self._texture,) if self._texture else ()):
            obj.release()
        self._texture = None
