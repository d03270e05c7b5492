"""The actors' shadows on the floor: each body is a handful of spheres
(hips, torso, head, knees, feet, hands), and a floor quad under each actor
darkens the set by what they hide.

Two terms per sphere, per floor pixel: ambient occlusion (the share of the
sky the sphere covers, cosine-weighted: dark right under a foot, fading
within a few radii) and the key spot's shadow, soft: how close the ray from
the floor towards the spot passes the sphere, against a penumbra that widens
with the distance from the floor. The quad is fitted on the CPU to where the
shadows can fall, so the pixel work stays small on a CPU rasteriser."""

from __future__ import annotations

import moderngl
import numpy as np

MAX_CASTERS = 12
REACH = 6.0          # a sphere darkens the floor up to this many radii from its centre

# Node name: sphere radius in metres (the shipped rig's names; other rigs fall back to the hips or root).
CASTER_RADII = {
    "hips": 0.17, "torso": 0.2, "head": 0.14, "neck": 0.06,
    "knee_left": 0.08, "knee_right": 0.08, "foot_left": 0.07, "foot_right": 0.07,
    "hand_left": 0.055, "hand_right": 0.055, "elbow_left": 0.06, "elbow_right": 0.06,
}

_VERTEX = """
#version 330
uniform mat4 view_proj;
uniform vec4 rect;            // x0, z0, x1, z1 on the floor
in vec2 in_corner;            // 0..1
out vec3 v_floor;
void main() {
    v_floor = vec3(mix(rect.x, rect.z, in_corner.x), 0.0, mix(rect.y, rect.w, in_corner.y));
    gl_Position = view_proj * vec4(v_floor, 1.0);
}
"""

_FRAGMENT = """
#version 330
const float REACH = %.1f;      // occlusion reaches this many radii
uniform vec4 casters[%d];     // centre, radius
uniform int count;
uniform vec3 light;           // towards the key spot
uniform vec2 strength;        // of the occlusion, of the key's shadow
in vec3 v_floor;
out vec4 frag;
void main() {
    float lit = 1.0;
    for (int i = 0; i < count; i++) {
        vec3 c = casters[i].xyz - v_floor;
        float r = casters[i].w;
        float d2 = dot(c, c);
        // the sky a sphere hides, cosine-weighted, from a ball twice as wide: the wide soft pool stage lights leave
        float occlusion = min(4.0 * r * r / d2 * c.y * inversesqrt(d2), 1.0)
                        * max(1.0 - d2 / (REACH * REACH * r * r), 0.0);     // gone at the quad's edge
        float along = max(dot(c, light), 0.0);
        float miss = length(c - light * along);
        float penumbra = 0.3 * r + 0.12 * along;
        float shadow = 1.0 - smoothstep(r - penumbra, r + penumbra, miss);
        lit *= (1.0 - strength.x * occlusion) * (1.0 - strength.y * shadow);
    }
    frag = vec4(0.0, 0.0, 0.0, 1.0 - lit);
}
""" % (REACH, MAX_CASTERS)


def caster_nodes(node_names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The model nodes that cast shadows and their radii; a rig without the
    shipped names casts one sphere from its hips (or its first node)."""
    picked = [(i, CASTER_RADII[n]) for i, n in enumerate(node_names) if n in CASTER_RADII][:MAX_CASTERS]
    if not picked:
        picked = [(node_names.index("hips") if "hips" in node_names else 0, 0.3)]
    nodes, radii = zip(*picked)
    return np.array(nodes), np.array(radii, float)


def floor_rect(spheres: np.ndarray, light: np.ndarray, reach: float = REACH) -> tuple[float, float, float, float]:
    """The floor rectangle (x0, z0, x1, z1) holding the shadows of ``spheres``
    ((n, 4): centre, radius): their contact patches and, along the ray away
    from the light, where their centres project on the floor."""
    centres, radii = spheres[:, :3], spheres[:, 3]
    light = np.asarray(light, float)
    drop = centres[:, 1] / max(light[1], 0.2)            # how far along −light the centre meets the floor
    feet = centres - light[None, :] * drop[:, None]
    margin = (radii * reach)[:, None]
    points = np.concatenate([centres[:, [0, 2]] - margin, centres[:, [0, 2]] + margin,
                             feet[:, [0, 2]] - margin, feet[:, [0, 2]] + margin])
    low, high = points.min(axis=0), points.max(axis=0)
    return float(low[0]), float(low[1]), float(high[0]), float(high[1])


class FloorShadows:
    """Draws the shadows of posed actors over the set (before the actors)."""

    def __init__(self, ctx: moderngl.Context, strength: tuple[float, float] = (0.75, 0.5)):
        self.ctx = ctx
        self.program = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        corners = np.array([0, 0, 1, 0, 0, 1, 1, 1], dtype="f4")
        self._vbo = ctx.buffer(corners.tobytes())
        self._vao = ctx.vertex_array(self.program, [(self._vbo, "2f", "in_corner")])
        self.strength = strength

    def draw(self, view_proj: bytes, spot_position: np.ndarray, bodies: list[np.ndarray]) -> None:
        """``bodies``: per actor, its (n, 4) spheres in stage space."""
        ctx = self.ctx
        program = self.program
        program["view_proj"].write(view_proj)
        program["strength"].value = self.strength
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        ctx.depth_mask = False
        # the quad lies on the floor: pull it forward by its depth slope, or a grazing
        # view loses it to the floor's own depth (the cached set is multisampled)
        ctx.polygon_offset = (-4.0, -4.0)
        for spheres in bodies:
            light = np.asarray(spot_position, float) - spheres[:, :3].mean(axis=0)
            light /= np.linalg.norm(light)
            padded = np.zeros((MAX_CASTERS, 4), "f4")
            padded[:len(spheres)] = spheres
            program["casters"].write(padded.tobytes())
            program["count"].value = len(spheres)
            program["light"].value = tuple(light)
            program["rect"].value = floor_rect(spheres, light)
            self._vao.render(moderngl.TRIANGLE_STRIP)
        ctx.polygon_offset = (0.0, 0.0)
        ctx.depth_mask = True
        ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        for obj in (self._vao, self._vbo, self.program):
            obj.release()
