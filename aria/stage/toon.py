"""Textured and MToon-like materials: the triangles of an actor whose glTF
material has textures (base colour, normal, emissive) or VRM's MToon, drawn
with their own program after the renderer's own pass, from the same posed
vertex buffer.

MToon, briefly: the light's n·l, shifted by ``shading_shift``, goes through a
ramp whose width ``shading_toony`` narrows to a hard edge, and mixes the
shade colour (× the base colour) into the lit one; a fresnel rim adds its
colour; emission adds on top. Plain textured materials keep the renderer's
wrap lighting. Normal maps perturb the normal in a frame made from the
screen-space derivatives of position and UV (no tangents needed)."""

from __future__ import annotations

import moderngl
import numpy as np

from aria.stage.assets import ActorAsset
from aria.stage.scene import Lights

VERTEX = """
#version 330
uniform mat4 view_proj;
in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;
in vec2 in_uv;
out vec3 v_position;
out vec3 v_normal;
out vec3 v_color;
out vec2 v_uv;
void main() {
    v_position = in_position;
    v_normal = in_normal;
    v_color = in_color;
    v_uv = in_uv;
    gl_Position = view_proj * vec4(in_position, 1.0);
}
"""

FRAGMENT = """
#version 330
uniform vec3 eye;
uniform vec3 spot_position; uniform vec3 spot_axis; uniform vec2 spot_cos;
uniform vec3 key_dir; uniform vec3 key_color;
uniform vec3 fill_dir; uniform vec3 fill_color;
uniform vec3 rim_dir; uniform vec3 rim_color;
uniform vec3 sky; uniform vec3 ground;
uniform sampler2D base_texture; uniform sampler2D normal_texture; uniform sampler2D emissive_texture;
uniform vec3 has;                       // base, normal, emissive textures present (0 or 1)
uniform vec4 base_factor;
uniform vec3 emissive_factor;
uniform float normal_scale;
uniform float toon;                     // 1: MToon-like, 0: the stage's wrap lighting
uniform vec3 shade_color;
uniform float shading_shift;
uniform float shading_toony;
uniform vec3 toon_rim_color;
uniform float toon_rim_power;
in vec3 v_position;
in vec3 v_normal;
in vec3 v_color;
in vec2 v_uv;
out vec4 frag;

float wrap(vec3 n, vec3 l, float w) { return max((dot(n, l) + w) / (1.0 + w), 0.0); }

vec3 perturbed(vec3 n) {
    vec3 dp1 = dFdx(v_position), dp2 = dFdy(v_position);
    vec2 du1 = dFdx(v_uv), du2 = dFdy(v_uv);
    vec3 t = dp1 * du2.y - dp2 * du1.y;
    vec3 b = dp2 * du1.x - dp1 * du2.x;
    float scale = inversesqrt(max(max(dot(t, t), dot(b, b)), 1e-20));
    vec3 m = texture(normal_texture, v_uv).xyz * 2.0 - 1.0;
    m.xy *= normal_scale;
    return normalize(mat3(t * scale, b * scale, n) * m);
}

void main() {
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;
    if (has.y > 0.5) n = perturbed(n);
    vec4 texel = has.x > 0.5 ? texture(base_texture, v_uv) : vec4(1.0);
    if (texel.a * base_factor.a < 0.5) discard;      // alpha mask (hair cards, eyelashes)
    vec3 albedo = v_color * base_factor.rgb * texel.rgb * texel.rgb;   // sRGB texel to linear (gamma 2)
    vec3 v = normalize(eye - v_position);
    float spot = 0.22 + 0.78 * smoothstep(spot_cos.y, spot_cos.x, dot(normalize(v_position - spot_position), spot_axis));
    vec3 ambient = mix(ground, sky, n.y * 0.5 + 0.5);
    vec3 lit;
    if (toon > 0.5) {
        float width = max(1.0 - shading_toony, 1e-3);
        float ramp = smoothstep(-width, width, dot(n, key_dir) + shading_shift);
        vec3 shaded = mix(shade_color * albedo, albedo, ramp);
        lit = shaded * (key_color * spot + fill_color * 0.5 * wrap(n, fill_dir, 0.5)) + albedo * ambient;
        float fresnel = pow(clamp(1.0 - dot(n, v), 0.0, 1.0), toon_rim_power);
        lit += toon_rim_color * fresnel;
    } else {
        lit = albedo * (key_color * wrap(n, key_dir, 0.25) * spot + fill_color * wrap(n, fill_dir, 0.5) + ambient);
    }
    float facing = 1.0 - max(dot(n, v), 0.0);
    lit += rim_color * albedo * 0.35 * (facing * facing * facing) * max(dot(n, rim_dir) + 0.4, 0.0);
    vec3 glow = emissive_factor * (has.z > 0.5 ? texture(emissive_texture, v_uv).rgb : vec3(1.0));
    lit += glow * glow;
    lit = lit / (1.0 + 0.18 * lit);
    frag = vec4(sqrt(lit), 1.0);
}
"""


class TexturedParts:
    """One level of detail's textured triangles on the GPU: a VAO per material."""

    def __init__(self, ctx: moderngl.Context, program: moderngl.Program, asset: ActorAsset,
                 dynamic: moderngl.Buffer, static: moderngl.Buffer):
        self.ctx, self.program = ctx, program
        self._uv = ctx.buffer(asset.uvs.astype("f4").tobytes())
        self._textures: dict[int, moderngl.Texture] = {}
        white = ctx.texture((1, 1), 4, bytes([255, 255, 255, 255]))
        self._white = white
        self.parts = []
        for batch in asset.batches:
            material = asset.model.materials[batch.material]
            index = ctx.buffer(batch.indices.astype("u4").tobytes())
            vao = ctx.vertex_array(program, [(dynamic, "3f 3f", "in_position", "in_normal"),
                                             (static, "3f 12x", "in_color"), (self._uv, "2f", "in_uv")],
                                   index_buffer=index, index_element_size=4)
            textures = tuple(self._texture(asset, number) for number in
                             (material.base_texture, material.normal_texture, material.emissive_texture))
            self.parts.append((material, batch.double_sided, vao, index, textures))

    def _texture(self, asset: ActorAsset, number: int | None) -> moderngl.Texture | None:
        if number is None or not 0 <= number < len(asset.model.images):
            return None
        if number not in self._textures:
            image = asset.model.images[number]
            texture = self.ctx.texture((image.shape[1], image.shape[0]), 4, np.ascontiguousarray(image).tobytes())
            texture.build_mipmaps()
            texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            self._textures[number] = texture
        return self._textures[number]

    def render(self) -> None:
        p = self.program
        for material, double_sided, vao, _, textures in self.parts:
            for unit, (name, texture) in enumerate(zip(("base_texture", "normal_texture", "emissive_texture"),
                                                       textures)):
                (texture or self._white).use(unit)
                if name in p:
                    p[name].value = unit
            _put(p, "has", tuple(0.0 if t is None else 1.0 for t in textures))
            _put(p, "base_factor", material.base_color)
            _put(p, "emissive_factor", material.emissive)
            _put(p, "normal_scale", material.normal_scale)
            toon = material.toon
            _put(p, "toon", 1.0 if toon is not None else 0.0)
            if toon is not None:
                _put(p, "shade_color", toon.shade_color)
                _put(p, "shading_shift", toon.shading_shift)
                _put(p, "shading_toony", toon.shading_toony)
                _put(p, "toon_rim_color", toon.rim_color)
                _put(p, "toon_rim_power", toon.rim_power)
            if not double_sided:
                self.ctx.enable(moderngl.CULL_FACE)
            vao.render(moderngl.TRIANGLES)
            self.ctx.disable(moderngl.CULL_FACE)

    def release(self) -> None:
        for _, _, vao, index, _ in self.parts:
            vao.release()
            index.release()
        for texture in list(self._textures.values()) + [self._white]:
            texture.release()
        self._uv.release()


def _put(program: moderngl.Program, name: str, value) -> None:
    if name in program:          # the compiler drops what a shader does not use
        program[name].value = value


def textured_program(ctx: moderngl.Context, lights: Lights, set_lights) -> moderngl.Program:
    program = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
    set_lights(program, lights)
    return program
