"""The moderngl renderer: the scenery and every actor of a frame, lit with a
key, fill and rim light.

Per frame the renderer uploads each actor's vertices, morphed and posed in
stage space on the CPU (one buffer write per actor); colours, materials and
triangles live on the GPU from the start. :meth:`Renderer.prepare` does the
CPU side (palettes; morphing and posing) and :meth:`Renderer.draw` the GL
side, so a benchmark can time them apart."""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from aria.expressions.rig import RigPose
from aria.stage.assets import ActorAsset
from aria.stage.gltf import GltfError
from aria.stage.scene import Camera, Lights, Placement, StageLayout
from aria.stage.scenery import build_scenery

HEAD_SIZE = 0.4      # metres: a cartoon singer's head, for choosing the level of detail

# Soft blob shadows: one floor quad per actor, blended over the cached set.
SHADOW_VERTEX = """
#version 330
uniform mat4 view_proj;
uniform vec3 center;      // x, z, radius
in vec2 in_corner;
out vec2 v_uv;
void main() {
    v_uv = in_corner;
    gl_Position = view_proj * vec4(center.x + in_corner.x * center.z, 0.004, center.y + in_corner.y * center.z, 1.0);
}
"""
SHADOW_FRAGMENT = """
#version 330
uniform float strength;
in vec2 v_uv;
out vec4 frag;
void main() {
    float a = strength * exp(-2.8 * dot(v_uv, v_uv));
    frag = vec4(0.0, 0.0, 0.0, a);
}
"""

VERTEX_SHADER = """
#version 330
uniform mat4 view_proj;
uniform vec3 spot_position; uniform vec3 spot_axis; uniform vec2 spot_cos;
uniform vec3 key_dir; uniform vec3 key_color;
uniform vec3 fill_dir; uniform vec3 fill_color;
uniform vec3 sky; uniform vec3 ground;
in vec3 in_position;                    // stage space: posed on the CPU (aria.stage.assets)
in vec3 in_normal;
in vec3 in_color;
in vec3 in_material;                    // gloss, emission, two-sided
out vec3 v_position;
out vec3 v_normal;
out vec3 v_front;                       // diffuse light (albedo excluded) for the front face
out vec3 v_back;                        // and for the back face of a two-sided shell
out vec3 v_color;
out vec2 v_material;
out float v_spot;

float wrap(vec3 n, vec3 l, float w) { return max((dot(n, l) + w) / (1.0 + w), 0.0); }

vec3 diffuse(vec3 n, float spot) {
    return key_color * wrap(n, key_dir, 0.25) * spot + fill_color * wrap(n, fill_dir, 0.5)
         + mix(ground, sky, n.y * 0.5 + 0.5);
}

void main() {
    vec3 normal = normalize(in_normal);
    v_normal = normal;
    v_position = in_position;
    // The key is a theatre spot with a soft edge. Diffuse light is smooth, so
    // it is lit per vertex; highlights and the rim stay per pixel. On a CPU
    // rasteriser the fragment shader is a third of the frame.
    vec3 to_vertex = normalize(in_position - spot_position);
    v_spot = 0.22 + 0.78 * smoothstep(spot_cos.y, spot_cos.x, dot(to_vertex, spot_axis));
    v_front = diffuse(normal, v_spot);
    // only two-sided shells show their backs: spare the rest the second lighting
    v_back = in_material.z > 0.5 ? diffuse(-normal, v_spot) : v_front;
    v_color = in_color;
    v_material = in_material.xy;
    gl_Position = view_proj * vec4(in_position, 1.0);
}
"""


FRAGMENT_SHADER = """
#version 330
uniform vec3 eye;
uniform vec3 key_dir; uniform vec3 key_color;
uniform vec3 rim_dir; uniform vec3 rim_color;
in vec3 v_position;
in vec3 v_normal;
in vec3 v_front;
in vec3 v_back;
in vec3 v_color;
in vec2 v_material;
in float v_spot;
out vec4 frag;

void main() {
    vec3 n = normalize(v_normal);
    vec3 light = v_front;
    if (!gl_FrontFacing) {                // thin shells (lids, the cape) are two-sided
        n = -n;
        light = v_back;
    }
    vec3 v = normalize(eye - v_position);
    float gloss = v_material.x;
    vec3 albedo = v_color;
    vec3 lit = albedo * light;
    // Blinn highlight; exp2 of a line approximates pow(n·h, power) near the peak for one instruction
    float nh = max(dot(n, normalize(key_dir + v)), 0.0);
    float power = mix(12.0, 120.0, gloss);
    lit += key_color * (v_spot * gloss * 0.45 * (power + 8.0) / 64.0) * exp2(power * 1.4427 * (nh - 1.0));
    float facing = 1.0 - max(dot(n, v), 0.0);
    lit += rim_color * albedo * 0.35 * (facing * facing * facing) * max(dot(n, rim_dir) + 0.4, 0.0);
    lit = mix(lit, albedo, v_material.y);  // emission: the painted sky, the moon
    lit = lit / (1.0 + 0.18 * lit);        // a soft shoulder instead of clipped highlights
    frag = vec4(sqrt(lit), 1.0);          // gamma 2.0: close to sRGB, far cheaper than pow
}
"""


@dataclass
class _GpuMesh:
    """One level of detail of an actor on the GPU."""

    asset: ActorAsset
    dynamic: moderngl.Buffer          # stage-space position + normal, written every frame
    static: moderngl.Buffer
    index: moderngl.Buffer
    vao: moderngl.VertexArray
    posed: bool = False               # the vertex buffer holds the actor's current pose
    textured: object = None           # aria.stage.toon.TexturedParts: textured / MToon triangles

    def release(self) -> None:
        if self.textured is not None:
            self.textured.release()
        for obj in (self.vao, self.dynamic, self.static, self.index):
            obj.release()


@dataclass
class _GpuActor:
    asset: ActorAsset                 # the full-detail asset (palette, node names)
    placement: Placement
    meshes: list[_GpuMesh]            # level 0 (full detail), then a far level if the actor has one
    shadow_node: int
    head_node: int
    palette: np.ndarray | None = None
    pose: RigPose | None = None
    lod: int = 0                      # the level the last draw used

    @property
    def mesh(self) -> _GpuMesh:
        return self.meshes[self.lod]


class Renderer:
    """Draws frames into a framebuffer of ``ctx``.

    The set never moves, so it is drawn once per camera and size into a
    cached colour + depth image; a frame starts by copying that (half a
    millisecond at 1280×720 on llvmpipe, against tens of milliseconds to
    shade the backdrop again) and then draws only shadows and actors."""

    def __init__(self, ctx: moderngl.Context, layout: StageLayout, scenery: bool = True):
        self.ctx = ctx
        self.layout = layout
        self.program = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        self.shadow_program = ctx.program(vertex_shader=SHADOW_VERTEX, fragment_shader=SHADOW_FRAGMENT)
        corners = np.array([-1, -1, 1, -1, 1, 1, -1, -1, 1, 1, -1, 1], dtype="f4") * 1.6
        self._shadow_vbo = ctx.buffer(corners.tobytes())
        self._shadow_vao = ctx.vertex_array(self.shadow_program, [(self._shadow_vbo, "2f", "in_corner")])
        self._actors: dict[str, _GpuActor] = {}
        self._scenery: _GpuActor | None = None
        self._backgrounds: dict[tuple, tuple] = {}
        self._toon_program: moderngl.Program | None = None    # made when a textured material comes
        if scenery:
            half = max([abs(pl.x) for pl in layout.placements.values()] or [0.0])
            self._scenery = self._upload(build_scenery(half), Placement())
            self._scenery.palette = np.eye(4)[None]
        self.clear_color = (0.02, 0.02, 0.035)
        # Heads smaller than this on screen are drawn from the far level of
        # detail; 0 always draws full detail.
        self.far_below_px = 170.0
        self._set_lights(layout.lights)

    def _set_lights(self, lights: Lights) -> None:
        self._set_program_lights(self.program, lights)

    @staticmethod
    def _set_program_lights(p: moderngl.Program, lights: Lights) -> None:
        def put(name, value):
            if name in p:          # the compiler drops what a shader does not use
                p[name].value = value
        for name in ("key", "fill", "rim"):
            light = getattr(lights, name)
            d = np.asarray(light.direction, float)
            put(f"{name}_dir", tuple(d / np.linalg.norm(d)))
            put(f"{name}_color", tuple(light.color))
        put("sky", tuple(lights.sky))
        put("ground", tuple(lights.ground))
        axis = np.asarray(lights.spot_target, float) - np.asarray(lights.spot_position, float)
        put("spot_position", tuple(lights.spot_position))
        put("spot_axis", tuple(axis / np.linalg.norm(axis)))
        a = np.radians(lights.spot_angle)
        put("spot_cos", (float(np.cos(a)), float(np.cos(a * 1.9))))

    def _upload_mesh(self, asset: ActorAsset) -> _GpuMesh:
        dynamic = self.ctx.buffer(np.hstack([asset.positions, asset.normals]).astype("f4").tobytes(), dynamic=True)
        static = self.ctx.buffer(np.hstack([asset.colors, asset.material]).astype("f4").tobytes())
        # every triangle may be textured (drawn by aria.stage.toon): GL buffers cannot be empty
        index = self.ctx.buffer(asset.indices.astype("u4").tobytes() or bytes(12))
        vao = self.ctx.vertex_array(self.program, [
            (dynamic, "3f 3f", "in_position", "in_normal"),
            (static, "3f 3f", "in_color", "in_material"),
        ], index_buffer=index, index_element_size=4)
        return _GpuMesh(asset, dynamic, static, index, vao, textured=self._textured_parts(asset, dynamic, static))

    def _textured_parts(self, asset: ActorAsset, dynamic: moderngl.Buffer, static: moderngl.Buffer) -> object:
        if not asset.batches:
            return None
        from aria.stage.toon import TexturedParts, textured_program
        if self._toon_program is None:
            self._toon_program = textured_program(self.ctx, self.layout.lights, self._set_program_lights)
        return TexturedParts(self.ctx, self._toon_program, asset, dynamic, static)

    def _upload(self, asset: ActorAsset, placement: Placement, far: ActorAsset | None = None) -> _GpuActor:
        names = [n.name for n in asset.model.nodes] if asset.model is not None else []
        if far is not None and (far.model is None or [n.name for n in far.model.nodes] != names):
            raise GltfError(far.model.path if far.model else "far model",
                            "the far level of detail must have the same nodes, in the same order, as the model")
        meshes = [self._upload_mesh(asset)] + ([self._upload_mesh(far)] if far is not None else [])
        shadow_node = names.index("hips") if "hips" in names else 0
        head_node = names.index("head") if "head" in names else shadow_node
        return _GpuActor(asset, placement, meshes, shadow_node, head_node)

    def add_actor(self, asset: ActorAsset, placement: Placement | None = None, far: ActorAsset | None = None) -> None:
        """Put an actor on stage; ``far`` is an optional lighter version of the
        same model, drawn when the actor's head is small on screen."""
        if asset.name in self._actors:
            raise ValueError(f"actor {asset.name!r} is already on stage")
        placement = placement or self.layout.placements.get(asset.name, Placement())
        self._actors[asset.name] = self._upload(asset, placement, far)

    def replace_actor(self, asset: ActorAsset, far: ActorAsset | None = None) -> None:
        """Swap an actor's geometry (a re-exported model) where it stands."""
        old = self._actors.pop(asset.name)
        for mesh in old.meshes:
            mesh.release()
        self._actors[asset.name] = self._upload(asset, old.placement, far)

    @property
    def actor_names(self) -> tuple[str, ...]:
        return tuple(self._actors)

    def placement(self, name: str) -> Placement:
        return self._actors[name].placement

    def place(self, name: str, placement: Placement) -> None:
        self._actors[name].placement = placement

    # -- per frame -----------------------------------------------------------
    def prepare_pose(self, name: str, pose: RigPose) -> None:
        """The matrix palette of one actor for its pose (stage space)."""
        gpu = self._actors[name]
        gpu.palette = gpu.asset.palette(pose, gpu.placement.matrix())
        gpu.pose = pose
        for mesh in gpu.meshes:
            mesh.posed = False

    def prepare_morphs(self, name: str) -> None:
        """CPU morph blending and posing every vertex in stage space, written
        to the GPU in one buffer upload (see :mod:`aria.stage.assets`)."""
        gpu = self._actors[name]
        if gpu.pose is None:
            return
        mesh = gpu.mesh      # the level of detail the last draw chose; draw() fixes a wrong guess
        mesh.dynamic.write(mesh.asset.vertices(gpu.pose, gpu.palette).tobytes())
        mesh.posed = True

    def prepare(self, actors: tuple[str, ...], poses: tuple[RigPose, ...]) -> None:
        for name, pose in zip(actors, poses):
            if name in self._actors:
                self.prepare_pose(name, pose)
                self.prepare_morphs(name)

    def world_position(self, actor: str, node: str) -> np.ndarray:
        """Where a node of a prepared actor is on stage (for tests, cameras that follow)."""
        gpu = self._actors[actor]
        names = [n.name for n in gpu.asset.model.nodes]
        return gpu.palette[names.index(node)][:3, 3].copy()

    def draw(self, camera: Camera, fbo: moderngl.Framebuffer) -> None:
        """Draw the set, shadows and every prepared actor into ``fbo``."""
        ctx = self.ctx
        size = fbo.size
        view_proj = camera.view_projection(size[0] / size[1]).T.astype("f4").tobytes()
        for program in (self.program, self._toon_program):
            if program is not None:
                program["view_proj"].write(view_proj)
                program["eye"].value = tuple(float(v) for v in camera.eye)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        if self._scenery is not None:
            background = self._background(camera, fbo)
            ctx.copy_framebuffer(fbo, background)
            fbo.use()
            ctx.viewport = (0, 0) + size
        else:
            fbo.use()
            ctx.viewport = (0, 0) + size
            ctx.clear(*self.clear_color, 1.0)
        placed = [g for g in self._actors.values() if g.palette is not None]
        for name, gpu in self._actors.items():
            if gpu.palette is None:
                continue
            gpu.lod = self._level_of_detail(gpu, camera, size)
            if not gpu.mesh.posed:
                self.prepare_morphs(name)
        if self._scenery is not None and placed:
            self.shadow_program["view_proj"].write(view_proj)
            self.shadow_program["strength"].value = 0.55
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
            ctx.depth_mask = False
            for gpu in placed:
                hips = gpu.palette[gpu.shadow_node][:3, 3]
                self.shadow_program["center"].value = (float(hips[0]), float(hips[2]), 0.42)
                self._shadow_vao.render(moderngl.TRIANGLES)
            ctx.depth_mask = True
            ctx.disable(moderngl.BLEND)
        for gpu in placed:
            self._draw(gpu)

    def _level_of_detail(self, gpu: _GpuActor, camera: Camera, size: tuple[int, int]) -> int:
        """The far level when the head would be under ``far_below_px`` pixels tall."""
        if len(gpu.meshes) < 2 or self.far_below_px <= 0:
            return 0
        head = gpu.palette[gpu.head_node][:3, 3]
        distance = float(np.linalg.norm(head - np.asarray(camera.eye, float)))
        visible = 2 * distance * np.tan(np.radians(camera.fov_y) / 2)
        head_px = HEAD_SIZE / visible * size[1]
        return 1 if head_px < self.far_below_px else 0

    def _background(self, camera: Camera, fbo: moderngl.Framebuffer) -> moderngl.Framebuffer:
        key = (camera, fbo.size, fbo.samples)
        cached = self._backgrounds.get(key)
        if cached is None:
            ctx = self.ctx
            color = ctx.renderbuffer(fbo.size, 4, samples=fbo.samples)
            depth = ctx.depth_renderbuffer(fbo.size, samples=fbo.samples)
            bg = ctx.framebuffer([color], depth)
            bg.use()
            ctx.viewport = (0, 0) + fbo.size
            ctx.clear(*self.clear_color, 1.0)
            self._draw(self._scenery)
            if len(self._backgrounds) > 8:      # cameras and window sizes come and go
                for old in self._backgrounds.pop(next(iter(self._backgrounds))):
                    old.release()
            cached = self._backgrounds[key] = (bg, color, depth)
        return cached[0]

    def _draw(self, gpu: _GpuActor) -> None:
        mesh = gpu.mesh
        # Closed surfaces with back faces culled: on a CPU rasteriser the
        # hidden half of every mesh is most of the cost of a frame.
        total, one = len(mesh.asset.indices), mesh.asset.one_sided
        if one:
            self.ctx.enable(moderngl.CULL_FACE)
            mesh.vao.render(moderngl.TRIANGLES, vertices=one, first=0)
            self.ctx.disable(moderngl.CULL_FACE)
        if total > one:
            mesh.vao.render(moderngl.TRIANGLES, vertices=total - one, first=one)
        if mesh.textured is not None:
            mesh.textured.render()

    def release(self) -> None:
        for gpu in list(self._actors.values()) + ([self._scenery] if self._scenery else []):
            for mesh in gpu.meshes:
                mesh.release()
        for objs in self._backgrounds.values():
            for obj in objs:
                obj.release()
        self._backgrounds.clear()
        self._actors.clear()
        for obj in (self._shadow_vao, self._shadow_vbo, self.shadow_program, self.program, self._toon_program):
            if obj is not None:
                obj.release()
