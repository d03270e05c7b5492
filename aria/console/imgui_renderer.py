"""A small moderngl renderer for Dear ImGui draw data (imgui-bundle ≥ 1.92).

Dear ImGui 1.92 hands textures to the renderer (``ImTextureData``): the font
atlas grows as glyphs are needed, so the renderer creates, updates and
destroys textures when ImGui asks (``RendererHasTextures``). moderngl-window's
integration predates that API and is broken with imgui-bundle ≥ 1.92
(FIELD-NOTES), hence this one. It draws into whatever framebuffer is bound,
so it works on a window's screen and on an EGL offscreen target alike."""

from __future__ import annotations

import ctypes

import moderngl
import numpy as np
from imgui_bundle import imgui

_VERTEX = """
#version 330
uniform mat4 projection;
in vec2 in_position;
in vec2 in_uv;
in vec4 in_color;
out vec2 v_uv;
out vec4 v_color;
void main() {
    v_uv = in_uv;
    v_color = in_color;
    gl_Position = projection * vec4(in_position, 0.0, 1.0);
}
"""
_FRAGMENT = """
#version 330
uniform sampler2D atlas;
in vec2 v_uv;
in vec4 v_color;
out vec4 frag;
void main() { frag = v_color * texture(atlas, v_uv); }
"""


# Copies cached UI pixels onto the target, one quad per window, without blending.
_COPY_VERTEX = """
#version 330
in vec2 in_corner;      // clip space
void main() { gl_Position = vec4(in_corner, 0.0, 1.0); }
"""
_COPY_FRAGMENT = """
#version 330
uniform sampler2D cache;
out vec4 frag;
void main() { frag = texelFetch(cache, ivec2(gl_FragCoord.xy), 0); }
"""


def _view(address: int, size: int) -> memoryview:
    """Zero-copy view of ImGui's vertex or index memory (valid until the next frame)."""
    return memoryview((ctypes.c_char * size).from_address(address)).cast("B")


class ImGuiRenderer:
    """Draws the current ImGui context's draw data with ``ctx``.

    Construct it with the ImGui context current: it declares the renderer
    capabilities on that context's io."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.program = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        self.program["atlas"].value = 0
        self._vbo = ctx.buffer(reserve=64 * 1024, dynamic=True)
        self._ibo = ctx.buffer(reserve=32 * 1024, dynamic=True)
        self._vao = self._make_vao()
        self._textures: dict[int, moderngl.Texture] = {}
        # When set (an RGB colour), each window's background is cleared opaque
        # here instead of blended by ImGui (its style colour is made
        # transparent): a scissored clear costs llvmpipe a fraction of a
        # blended fill, and the window background is most of a panel's pixels.
        self.opaque_backgrounds: tuple[float, float, float] | None = None
        self._cache: tuple[moderngl.Texture, moderngl.Framebuffer] | None = None
        self._cache_key: bytes | None = None     # the picture in the cache
        self._last_key: bytes | None = None      # the picture of the previous frame
        self._copy_program = ctx.program(vertex_shader=_COPY_VERTEX, fragment_shader=_COPY_FRAGMENT)
        self._copy_program["cache"].value = 0
        self._copy_vbo = ctx.buffer(reserve=12 * 4 * 8, dynamic=True)
        self._copy_vao = ctx.vertex_array(self._copy_program, [(self._copy_vbo, "2f", "in_corner")])
        io = imgui.get_io()
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        platform = imgui.get_platform_io()
        size = int(ctx.info.get("GL_MAX_TEXTURE_SIZE", 4096))
        platform.renderer_texture_max_width = size
        platform.renderer_texture_max_height = size

    def _make_vao(self) -> moderngl.VertexArray:
        # ImDrawVert: pos (2 floats), uv (2 floats), col (RGBA bytes) = 20 bytes
        assert imgui.VERTEX_SIZE == 20 and imgui.VERTEX_BUFFER_COL_OFFSET == 16
        return self.ctx.vertex_array(
            self.program, [(self._vbo, "2f 2f 4f1", "in_position", "in_uv", "in_color")],
            index_buffer=self._ibo, index_element_size=imgui.INDEX_SIZE)

    # -- textures (the 1.92 protocol) -----------------------------------------
    def update_textures(self) -> None:
        for tex in imgui.get_platform_io().textures:
            status = tex.status
            if status == imgui.ImTextureStatus.want_create:
                self._create(tex)
            elif status == imgui.ImTextureStatus.want_updates:
                self._update(tex)
            elif status == imgui.ImTextureStatus.want_destroy and tex.unused_frames > 0:
                self._destroy(tex)

    def _create(self, tex: imgui.ImTextureData) -> None:
        if tex.format != imgui.ImTextureFormat.rgba32:
            raise RuntimeError("ImGui asked for a non-RGBA texture; only RGBA32 is supported")
        pixels = np.ascontiguousarray(tex.get_pixels_array())
        texture = self.ctx.texture((tex.width, tex.height), 4, pixels.tobytes())
        # Text is rasterised at its drawn size and placed on whole pixels, so
        # NEAREST is exact for it; ImGui's baked lines would need LINEAR, and
        # the layer turns them off (ImFontAtlasFlags_NoBakedLines)
        linear = not (imgui.get_io().fonts.flags & imgui.ImFontAtlasFlags_.no_baked_lines)
        mode = moderngl.LINEAR if linear else moderngl.NEAREST
        texture.filter = (mode, mode)
        texture.repeat_x = texture.repeat_y = False
        self._textures[texture.glo] = texture
        tex.set_tex_id(texture.glo)
        tex.status = imgui.ImTextureStatus.ok

    def _update(self, tex: imgui.ImTextureData) -> None:
        texture = self._textures.get(int(tex.tex_id))
        if texture is None:          # lost (context recreated): start again
            tex.set_tex_id(0)
            self._create(tex)
            return
        pixels = tex.get_pixels_array().reshape(tex.height, tex.width, 4)
        for r in tex.updates:        # only never-used regions are written: sub-uploads suffice
            block = np.ascontiguousarray(pixels[r.y:r.y + r.h, r.x:r.x + r.w])
            texture.write(block.tobytes(), viewport=(r.x, r.y, r.w, r.h))
        tex.status = imgui.ImTextureStatus.ok

    def _destroy(self, tex: imgui.ImTextureData) -> None:
        texture = self._textures.pop(int(tex.tex_id), None)
        if texture is not None:
            texture.release()
        tex.set_tex_id(0)
        tex.status = imgui.ImTextureStatus.destroyed

    # -- drawing ----------------------------------------------------------------
    def render(self, draw_data: imgui.ImDrawData, framebuffer_size: tuple[int, int]) -> None:
        """Draw over the bound framebuffer of ``framebuffer_size`` pixels."""
        self.update_textures()
        fb_w, fb_h = framebuffer_size
        if fb_w <= 0 or fb_h <= 0 or draw_data.total_vtx_count == 0:
            return
        ctx = self.ctx
        x0, y0 = draw_data.display_pos.x, draw_data.display_pos.y
        w, h = draw_data.display_size.x, draw_data.display_size.y
        scale_x, scale_y = fb_w / w, fb_h / h
        # orthographic: ImGui's top-left origin onto GL clip space
        projection = np.array([[2 / w, 0, 0, 0], [0, -2 / h, 0, 0], [0, 0, -1, 0],
                               [-(2 * x0 + w) / w, (2 * y0 + h) / h, 0, 1]], dtype="f4")
        self.program["projection"].write(projection.tobytes())
        ctx.viewport = (0, 0, fb_w, fb_h)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.enable(moderngl.BLEND)
        # premultiplied-style alpha for the destination keeps offscreen images' alpha sane
        ctx.blend_func = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA,
                          moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
        ctx.blend_equation = moderngl.FUNC_ADD
        bound: int | None = None
        try:
            for commands in draw_data.cmd_lists:
                vsize = commands.vtx_buffer.size() * imgui.VERTEX_SIZE
                isize = commands.idx_buffer.size() * imgui.INDEX_SIZE
                self._reserve(vsize, isize)
                self._vbo.write(_view(commands.vtx_buffer.data_address(), vsize))
                self._ibo.write(_view(commands.idx_buffer.data_address(), isize))
                if self.opaque_backgrounds is not None:
                    # each window's background right before its own drawing, so
                    # windows keep their stacking order
                    box = self._window_box(commands, x0, y0, scale_x, scale_y, fb_w, fb_h)
                    if box is not None:
                        ctx.scissor = None
                        r, g, b = self.opaque_backgrounds
                        ctx.clear(r, g, b, 1.0, viewport=(box[0], fb_h - box[3], box[2] - box[0], box[3] - box[1]))
                for cmd in commands.cmd_buffer:
                    box = self._pixels(cmd.clip_rect, x0, y0, scale_x, scale_y, fb_w, fb_h)
                    if box is None or cmd.elem_count == 0:
                        continue
                    sx0, sy0, sx1, sy1 = box
                    tex_id = int(cmd.tex_ref.get_tex_id())
                    if tex_id != bound:
                        texture = self._textures.get(tex_id)
                        if texture is None:
                            continue
                        texture.use(0)
                        bound = tex_id
                    ctx.scissor = (sx0, fb_h - sy1, sx1 - sx0, sy1 - sy0)
                    self._vao.render(moderngl.TRIANGLES, vertices=cmd.elem_count, first=cmd.idx_offset)
        finally:
            ctx.scissor = None
            ctx.disable(moderngl.BLEND)
            ctx.blend_func = moderngl.DEFAULT_BLENDING
            ctx.enable(moderngl.DEPTH_TEST)

    def _window_box(self, commands, x0, y0, sx, sy, fb_w, fb_h):
        """The framebuffer rectangle of the (non-child) window that owns a draw list."""
        window = imgui.internal.find_window_by_name(commands._owner_name)
        if window is None or window.flags & imgui.WindowFlags_.child_window:
            return None
        clip = imgui.ImVec4(window.pos.x, window.pos.y, window.pos.x + window.size.x, window.pos.y + window.size.y)
        return self._pixels(clip, x0, y0, sx, sy, fb_w, fb_h)

    @staticmethod
    def _pixels(clip, x0: float, y0: float, sx: float, sy: float, fb_w: int, fb_h: int):
        """A clip rectangle in framebuffer pixels (x0, y0, x1, y1, top-left origin), or None when empty."""
        cx0, cy0, cx1, cy1 = clip.x, clip.y, clip.z, clip.w
        px0 = max(0, int((cx0 - x0) * sx))
        py0 = max(0, int((cy0 - y0) * sy))
        px1 = min(fb_w, int((cx1 - x0) * sx + 0.999))
        py1 = min(fb_h, int((cy1 - y0) * sy + 0.999))
        if px1 <= px0 or py1 <= py0:
            return None
        return px0, py0, px1, py1

    def _reserve(self, vsize: int, isize: int) -> None:
        grown = False
        if vsize > self._vbo.size:
            self._vbo.orphan(max(vsize, 2 * self._vbo.size))
            grown = True
        if isize > self._ibo.size:
            self._ibo.orphan(max(isize, 2 * self._ibo.size))
            grown = True
        if grown:       # orphaning keeps the buffer object, but be explicit about the binding
            self._vao.release()
            self._vao = self._make_vao()

    # -- cached drawing -------------------------------------------------------
    def render_cached(self, draw_data: imgui.ImDrawData, framebuffer_size: tuple[int, int]) -> bool:
        """Like :meth:`render`, but a picture that stays the same is drawn
        once into a cache and from then on each window's pixels are copied
        from it onto the bound framebuffer; a changing UI is drawn directly. Needs
        :attr:`opaque_backgrounds` (cached windows are opaque rectangles).
        Returns True when the UI was rasterised this frame (onto the target
        or into the cache), False when its pixels were copied.

        Why: on a CPU rasteriser filling a panel costs milliseconds, and most
        frames show the very same panels (steady bars, no hover change)."""
        if self.opaque_backgrounds is None:
            raise RuntimeError("render_cached needs opaque_backgrounds")
        target = self.ctx.fbo
        w, h = framebuffer_size
        boxes = self._all_window_boxes(draw_data, framebuffer_size)
        if boxes is None:          # something not in a window: no safe rectangle to copy
            self.render(draw_data, framebuffer_size)
            return True
        dirty = any(t.status != imgui.ImTextureStatus.ok for t in imgui.get_platform_io().textures)
        key = self._draw_key(draw_data)
        if dirty or key != self._last_key:
            # The UI is changing: draw it straight onto the target. Filling the
            # cache and copying it out in the same frame costs more (the copy
            # waits for the cache's raster), so the cache is filled only once
            # the same picture comes a second time.
            self._last_key = key
            self.render(draw_data, framebuffer_size)
            return True
        redraw = False
        if self._cache is None or self._cache[0].size != (w, h):
            self._release_cache()
            texture = self.ctx.texture((w, h), 4)
            self._cache = (texture, self.ctx.framebuffer([texture]))
        if key != self._cache_key:
            self._cache[1].use()
            # no full clear: every window clears its own rectangle before it is
            # drawn, and only those rectangles are ever copied out
            self.render(draw_data, framebuffer_size)
            self._cache_key = key
            target.use()
            redraw = True
        if boxes:
            corners = []
            for x0, y0, x1, y1 in boxes:      # top-left pixel rectangles → clip space quads
                a, b = 2 * x0 / w - 1, 1 - 2 * y1 / h
                c, d = 2 * x1 / w - 1, 1 - 2 * y0 / h
                corners += [a, b, c, b, c, d, a, b, c, d, a, d]
            data = np.array(corners, dtype="f4").tobytes()
            if self._copy_vbo.size < len(data):
                self._copy_vbo.orphan(len(data) * 2)
                self._copy_vao.release()
                self._copy_vao = self.ctx.vertex_array(self._copy_program, [(self._copy_vbo, "2f", "in_corner")])
            self._copy_vbo.write(data)
            self.ctx.viewport = (0, 0, w, h)
            self.ctx.disable(moderngl.BLEND | moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            self._cache[0].use(0)
            self._copy_vao.render(moderngl.TRIANGLES, vertices=6 * len(boxes))
            self.ctx.enable(moderngl.DEPTH_TEST)
        return redraw

    def _all_window_boxes(self, draw_data, size) -> list[tuple[int, int, int, int]] | None:
        x0, y0 = draw_data.display_pos.x, draw_data.display_pos.y
        sx, sy = size[0] / draw_data.display_size.x, size[1] / draw_data.display_size.y
        boxes = []
        for commands in draw_data.cmd_lists:
            window = imgui.internal.find_window_by_name(commands._owner_name)
            if window is None:
                return None
            if window.flags & imgui.WindowFlags_.child_window:
                continue                    # inside its parent's rectangle
            box = self._window_box(commands, x0, y0, sx, sy, size[0], size[1])
            if box is not None:
                boxes.append(box)
        return boxes

    @staticmethod
    def _draw_key(draw_data) -> bytes:
        """Everything that decides the UI's pixels, as bytes to compare."""
        parts = []
        for commands in draw_data.cmd_lists:
            parts.append(bytes(_view(commands.vtx_buffer.data_address(),
                                     commands.vtx_buffer.size() * imgui.VERTEX_SIZE)))
            parts.append(bytes(_view(commands.idx_buffer.data_address(),
                                     commands.idx_buffer.size() * imgui.INDEX_SIZE)))
            parts.append(repr([(c.clip_rect.x, c.clip_rect.y, c.clip_rect.z, c.clip_rect.w, c.elem_count,
                                c.idx_offset, int(c.tex_ref.get_tex_id())) for c in commands.cmd_buffer]).encode())
        parts.append(repr((draw_data.display_size.x, draw_data.display_size.y)).encode())
        return b"".join(parts)

    def _release_cache(self) -> None:
        if self._cache is not None:
            self._cache[1].release()
            self._cache[0].release()
            self._cache = None
            self._cache_key = None

    def release(self) -> None:
        self._release_cache()
        for obj in (self._copy_vao, self._copy_vbo, self._copy_program):
            obj.release()
        for texture in self._textures.values():
            texture.release()
        self._textures.clear()
        for obj in (self._vao, self._vbo, self._ibo, self.program):
            obj.release()
