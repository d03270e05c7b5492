"""The actors' shadows on the floor: each body is a handful of spheres
(hips, torso, head, knees, feet, hands), and a floor quad under each actor
darkens the set by what they hide: one small quad per sphere.

Two terms per sphere, per floor pixel: ambient occlusion (the share of the
sky the sphere covers, cosine-weighted: dark right under a foot, fading
within a few radii) and the key spot's shadow, soft: how close the ray from
the floor towards the spot passes the sphere, against a penumbra that widens
with the distance from the floor. Each quad is fitted on the CPU to where its
sphere's shadow can fall, so the pixel work stays small on a CPU rasteriser
(one quad over the whole body, looping over the spheres per pixel, cost
twenty times more on llvmpipe)."""

from __future__ import annotations

import moderngl
import numpy as np

MAX_CASTERS = 12
REACH = 4.5          # a sphere darkens the floor up to this many radii from its centre

# Node name: sphere radius in metres (the shipped rig's names; other rigs fall back to the hips or root).
CASTER_RADII = {
    "hips": 0.17, "torso": 0.2, "head": 0.14,
    "knee_left": 0.08, "knee_right": 0.08, "foot_left": 0.07, "foot_right": 0.07,
    "hand_left": 0.055, "hand_right": 0.055,
}

_VERTEX = """
#version 330
uniform mat4 view_proj;
in vec2 in_corner;            // 0..1
in vec4 in_sphere;            // per instance: centre, radius
in vec4 in_rect;              // x0, z0, x1, z1 on the floor
out vec3 v_floor;
flat out vec4 v_sphere;
void main() {
    v_floor = vec3(mix(in_rect.x, in_rect.z, in_corner.x), 0.0, mix(in_rect.y, in_rect.w, in_corner.y));
    v_sphere = in_sphere;
    gl_Position = view_proj * vec4(v_floor, 1.0);
}
"""

_FRAGMENT = """
#version 330
const float REACH = %.1f;      // occlusion reaches this many radii
uniform vec3 light;           // towards the key spot
uniform vec2 strength;        // of the occlusion, of the key's shadow
in vec3 v_floor;
flat in vec4 v_sphere;
out vec4 frag;
void main() {
    vec3 c = v_sphere.xyz - v_floor;
    float r = v_sphere.w;
    float d2 = dot(c, c);
    // the sky the sphere hides, cosine-weighted, from a ball twice as wide (the soft pool
    // stage lights leave), gone at REACH radii
    float occlusion = min(4.0 * r * r / d2 * c.y * inversesqrt(d2), 1.0) * max(1.0 - d2 / (REACH * REACH * r * r), 0.0);
    float along = max(dot(c, light), 0.0);
    float miss = length(c - light * along);
    float penumbra = 0.2 * r + 0.07 * along;
    float shadow = 1.0 - smoothstep(r - penumbra, r + penumbra, miss);
    // blended over the set as black at this alpha: the quads of all spheres multiply
    frag = vec4(0.0, 0.0, 0.0, 1.0 - (1.0 - strength.x * occlusion) * (1.0 - strength.y * shadow));
}
""" % REACH


def caster_nodes(node_names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The model nodes that cast shadows and their radii; a rig without the
    shipped names casts one sphere from its hips (or its first node)."""
    picked = [(i, CASTER_RADII[n]) for i, n in enumerate(node_names) if n in CASTER_RADII][:MAX_CASTERS]
    if not picked:
        picked = [(node_names.index("hips") if "hips" in node_names else 0, 0.3)]
    nodes, radii = zip(*picked)
    return np.array(nodes), np.array(radii, float)


def floor_rects(spheres: np.ndarray, light: np.ndarray, reach: float = REACH) -> np.ndarray:
    """(n, 4) floor rectangles (x0, z0, x1, z1), one per sphere of ``spheres``
    ((n, 4): centre, radius), holding its shadow: the occlusion round it (none
    beyond ``reach`` radii from the centre) and its soft shadow where the ray
    away from the light meets the floor."""
    centres, radii = spheres[:, :3], spheres[:, 3]
    light = np.asarray(light, float)
    rise = max(light[1], 0.2)
    drop = centres[:, 1] / rise                          # how far along −light the centre meets the floor
    feet = centres - light[None, :] * drop[:, None]
    # the shadow: an ellipse, its radius and penumbra (as the shader's) across the light's
    # horizontal direction, stretched by the ray's slant along it
    across = 1.2 * radii + 0.07 * drop
    flat = np.array([light[0], light[2]])
    ux, uz = np.abs(flat / max(np.linalg.norm(flat), 1e-9))
    half = np.stack([np.hypot(across / rise * ux, across * uz), np.hypot(across / rise * uz, across * ux)], 1)
    lo, hi = feet[:, [0, 2]] - half, feet[:, [0, 2]] + half
    # the occlusion: zero beyond reach radii from the centre, so on the floor within this circle
    circle = np.sqrt(np.maximum((reach * radii) ** 2 - centres[:, 1] ** 2, 0.0))[:, None]
    low = circle[:, 0] > 0                                # higher spheres darken only by their shadow
    lo[low] = np.minimum(lo[low], centres[low][:, [0, 2]] - circle[low])
    hi[low] = np.maximum(hi[low], centres[low][:, [0, 2]] + circle[low])
    return np.hstack([lo, hi])


class FloorShadows:
    """Draws the shadows of posed actors over the set (before the actors):
    one small floor quad per sphere, all in one instanced draw."""

    def __init__(self, ctx: moderngl.Context, strength: tuple[float, float] = (0.75, 0.5)):
        self.ctx = ctx
        self.program = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        corners = np.array([0, 0, 1, 0, 0, 1, 1, 1], dtype="f4")
        self._vbo = ctx.buffer(corners.tobytes())
        self._instances = ctx.buffer(reserve=8 * 4 * MAX_CASTERS * 16, dynamic=True)
        self._vao = ctx.vertex_array(self.program, [(self._vbo, "2f", "in_corner"),
                                                    (self._instances, "4f 4f/i", "in_sphere", "in_rect")])
        self.strength = strength

    def draw(self, view_proj: bytes, spot_position: np.ndarray, bodies: list[np.ndarray],
             floor: tuple[float, float, float, float]) -> None:
        """``bodies``: per actor, its (n, 4) spheres in stage space; ``floor``:
        the open floor (x0, z0, x1, z1) the quads are kept to. They are drawn
        before the actors, which cover them, without the depth test (against
        the floor's own depth, taken from the multisampled set, a quad lying on
        it loses in rows of pixels on llvmpipe)."""
        ctx = self.ctx
        program = self.program
        # one light direction for all (the spot is far: per actor it differs by a few degrees,
        # and the quads must be fitted with the light the shader uses)
        spheres = np.concatenate(bodies)
        light = np.asarray(spot_position, float) - spheres[:, :3].mean(axis=0)
        light /= np.linalg.norm(light)
        instances = np.empty((len(spheres), 8), np.float32)
        instances[:, :4] = spheres
        instances[:, 4:] = np.clip(floor_rects(spheres, light), floor[:2] * 2, floor[2:] * 2)
        if len(instances) * 32 > self._instances.size:
            self._instances.orphan(len(instances) * 32)
        self._instances.write(instances.tobytes())
        program["view_proj"].write(view_proj)
        program["strength"].value = self.strength
        program["light"].value = tuple(light)
        ctx.enable(moderngl.BLEND)
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self._vao.render(moderngl.TRIANGLE_STRIP, instances=len(instances))
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        for obj in (self._vao, self._vbo, self._instances, self.program):
            obj.release()
