"""The stage's GLSL: one lighting model, compiled in four variants.

- ``pixel``: diffuse light per vertex, highlight and rim per pixel, two-sided
  shells lit on both faces. Close-ups and the cached set (drawn once per
  camera) use it.
- ``vertex`` and ``vertex_two_sided``: everything lit per vertex, one
  interpolated colour (two for shells seen from both sides). On a CPU
  rasteriser (llvmpipe) each interpolated value costs set-up per triangle and
  work per pixel block; an actor drawn small, from its far level of detail,
  looks the same either way and costs half (bench/stage.py).
- ``outline``: the antialiased silhouette lines of a plain framebuffer
  (aria.stage.antialias), lit per vertex; each fragment's alpha is its
  coverage by a one-pixel line between the edge's two ends.

The light: a warm key spot with a soft edge, a cool fill, a rim from behind,
a sky/floor ambient. Diffuse light wraps past the terminator, and what it
adds there comes back tinted by the albedo (subsurface-like: skin turns warm
at the shadow's edge, dark cloth does not glow). The rim is strongest at
grazing angles on the side facing the rim light, with a little white sheen so
that dark costumes still separate from the dark backdrop."""

from __future__ import annotations

import moderngl

# Uniforms and functions shared by every variant, in either stage.
LIGHTING = """
uniform vec3 spot_position; uniform vec3 spot_axis; uniform vec2 spot_cos;
uniform vec3 key_dir; uniform vec3 key_color;
uniform vec3 fill_dir; uniform vec3 fill_color;
uniform vec3 rim_dir; uniform vec3 rim_color;
uniform vec3 sky; uniform vec3 ground;
uniform vec3 eye;
const float SCATTER = 0.5;        // how far the key wraps past the terminator

float wrap(float nl, float w) { return max((nl + w) / (1.0 + w), 0.0); }

float spot_at(vec3 p) {
    return 0.22 + 0.78 * smoothstep(spot_cos.y, spot_cos.x, dot(normalize(p - spot_position), spot_axis));
}

// Diffuse light leaving a surface of this albedo (albedo included). The key wraps
// past the terminator, and what the wrap adds comes back tinted by the albedo once
// more, as light scattered under the surface would: skin warms at the shadow's edge.
vec3 diffuse(vec3 n, vec3 albedo, float spot) {
    float nl = dot(n, key_dir);
    float lambert = max(nl, 0.0);
    vec3 scattered = (wrap(nl, SCATTER) - lambert) * min(albedo * 1.8, vec3(1.0));
    return albedo * (key_color * spot * (lambert + scattered) + fill_color * wrap(dot(n, fill_dir), 0.5)
                     + mix(ground, sky, n.y * 0.5 + 0.5));
}

// Blinn highlight; exp2 of a line approximates pow(n.h, power) near the peak for one instruction.
vec3 highlight(vec3 n, vec3 v, float gloss, float spot) {
    float nh = max(dot(n, normalize(key_dir + v)), 0.0);
    float power = mix(12.0, 120.0, gloss);
    return key_color * (spot * gloss * 0.45 * (power + 8.0) / 64.0) * exp2(power * 1.4427 * (nh - 1.0));
}

// The rim: grazing angles on the side towards the rim light, the surface's colour
// plus a little white sheen, so dark costumes still part from the dark backdrop.
vec3 rim(vec3 n, vec3 v, vec3 albedo) {
    float facing = 1.0 - max(dot(n, v), 0.0);
    return rim_color * (albedo * 0.5 + 0.06) * (facing * facing * facing) * max(dot(n, rim_dir) + 0.6, 0.0);
}

// A soft shoulder instead of clipped highlights, then gamma 2.0 (close to sRGB, far cheaper than pow).
vec3 display(vec3 lit) { return sqrt(lit / (1.0 + 0.18 * lit)); }
"""

VERTEX_SHADER = """
uniform mat4 view_proj;
in vec3 in_position;                    // stage space: posed on the CPU (aria.stage.assets)
in vec3 in_normal;
in vec3 in_color;
in vec3 in_material;                    // gloss, emission, two-sided
#ifdef OUTLINE
// A silhouette edge drawn as a plain wide line (aria.stage.antialias.outline_lines):
// each end knows the other, so the fragment shader knows how far it lies from the edge.
uniform vec2 viewport;                  // pixels
in vec3 in_other;                       // the edge's other end (stage space)
in float in_end;                        // +1 at the edge's first end, -1 at its second
flat out vec4 v_ends;                   // both ends on screen, pixels, first end first
#endif
#ifdef VERTEX_LIT
out vec3 v_lit;
#ifdef TWO_SIDED
out vec3 v_lit_back;
#endif
vec3 shade(vec3 n, vec3 v, float spot) {
    vec3 lit = diffuse(n, in_color, spot) + highlight(n, v, in_material.x, spot) + rim(n, v, in_color);
    return display(mix(lit, in_color, in_material.y));
}
#else
out vec3 v_position;
out vec3 v_normal;
out vec3 v_front;                       // diffuse light for the front face
out vec3 v_back;                        // and for the back face of a two-sided shell
out vec3 v_color;
out vec2 v_material;
out float v_spot;
#endif

void main() {
    vec3 normal = normalize(in_normal);
    float spot = spot_at(in_position);
#ifdef VERTEX_LIT
    vec3 v = normalize(eye - in_position);
    v_lit = shade(normal, v, spot);
#ifdef TWO_SIDED
    v_lit_back = shade(-normal, v, spot);
#endif
#else
    v_normal = normal;
    v_position = in_position;
    v_spot = spot;
    v_front = diffuse(normal, in_color, spot);
    // only two-sided shells show their backs: spare the rest the second lighting
    v_back = in_material.z > 0.5 ? diffuse(-normal, in_color, spot) : v_front;
    v_color = in_color;
    v_material = in_material.xy;
#endif
    gl_Position = view_proj * vec4(in_position, 1.0);
#ifdef OUTLINE
    vec4 other = view_proj * vec4(in_other, 1.0);
    vec2 here = (gl_Position.xy / gl_Position.w * 0.5 + 0.5) * viewport;
    vec2 there = (other.xy / max(other.w, 1e-4) * 0.5 + 0.5) * viewport;
    v_ends = in_end > 0.0 ? vec4(here, there) : vec4(there, here);
#endif
}
"""

FRAGMENT_SHADER = """
out vec4 frag;
#ifdef OUTLINE
in vec3 v_lit;
flat in vec4 v_ends;
// alpha: the share of the pixel a one-pixel-wide line along the edge covers
void main() {
    vec2 along = v_ends.zw - v_ends.xy;
    vec2 to_pixel = gl_FragCoord.xy - v_ends.xy;
    float across = abs(along.x * to_pixel.y - along.y * to_pixel.x) * inversesqrt(max(dot(along, along), 1e-8));
    frag = vec4(v_lit, 1.0 - min(across, 1.0));
}
#elif defined(VERTEX_LIT)
in vec3 v_lit;
#ifdef TWO_SIDED
in vec3 v_lit_back;
void main() { frag = vec4(gl_FrontFacing ? v_lit : v_lit_back, 1.0); }
#else
void main() { frag = vec4(v_lit, 1.0); }
#endif
#else
in vec3 v_position;
in vec3 v_normal;
in vec3 v_front;
in vec3 v_back;
in vec3 v_color;
in vec2 v_material;
in float v_spot;

void main() {
    vec3 n = normalize(v_normal);
    vec3 lit = v_front;
    if (!gl_FrontFacing) {                // thin shells (lids, the cape) are two-sided
        n = -n;
        lit = v_back;
    }
    vec3 v = normalize(eye - v_position);
    lit += highlight(n, v, v_material.x, v_spot) + rim(n, v, v_color);
    lit = mix(lit, v_color, v_material.y);  // emission: the painted sky, the moon
    frag = vec4(display(lit), 1.0);
}
#endif
"""

# name: the #defines of that variant
VARIANTS: dict[str, tuple[str, ...]] = {
    "pixel": (),
    "vertex": ("VERTEX_LIT",),
    "vertex_two_sided": ("VERTEX_LIT", "TWO_SIDED"),
    "outline": ("VERTEX_LIT", "OUTLINE"),
}
# variants that draw lines of their own vertex data, not a mesh's triangles
LINE_VARIANTS = ("outline",)


def source(body: str, defines: tuple[str, ...]) -> str:
    """A variant's shader source: version, defines, the lighting model, the stage's body."""
    return "#version 330\n" + "".join(f"#define {d} 1\n" for d in defines) + LIGHTING + body


def build_programs(ctx: moderngl.Context) -> dict[str, moderngl.Program]:
    """Every variant of the stage's shader, compiled."""
    return {name: ctx.program(vertex_shader=source(VERTEX_SHADER, defines),
                              fragment_shader=source(FRAGMENT_SHADER, defines))
            for name, defines in VARIANTS.items()}
