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
from aria.stage.antialias import LINE_FLOATS, EdgeTable, edge_table, outline_lines, silhouette
from aria.stage.assets import ActorAsset
from aria.stage.gltf import GltfError
from aria.stage.scene import Camera, Lights, Placement, StageLayout
from aria.stage.scenery import build_scenery, open_floor
from aria.stage.shading import LINE_VARIANTS, build_programs
from aria.stage.shadows import FloorShadows, caster_nodes

# Plain wide lines are widened along x or y, not across: three pixels hold the one-pixel
# coverage ramp either side of a diagonal edge (aria.stage.shading's outline variant).
OUTLINE_WIDTH = 3.0
HEAD_SIZE = 0.4      # metres: a cartoon singer's head, for choosing the level of detail

@dataclass
class _GpuMesh:
    """One level of detail of an actor on the GPU."""

    asset: ActorAsset
    dynamic: moderngl.Buffer          # stage-space position + normal, written every frame
    static: moderngl.Buffer
    index: moderngl.Buffer
    vaos: dict[str, moderngl.VertexArray]   # one per shader program (aria.stage.shading)
    edges: EdgeTable | None = None    # for the antialiased outline (aria.stage.antialias)
    outline: moderngl.Buffer | None = None   # its lines' vertices, written every frame
    outline_vao: moderngl.VertexArray | None = None
    attributes: np.ndarray | None = None     # colour + material per vertex, for the outline
    vertices: np.ndarray | None = None       # what the vertex buffer holds (stage space)
    posed: bool = False               # the vertex buffer holds the actor's current pose
    textured: object = None           # aria.stage.toon.TexturedParts: textured / MToon triangles

    def release(self) -> None:
        if self.textured is not None:
            self.textured.release()
        for obj in (*self.vaos.values(), self.outline_vao, self.outline, self.dynamic, self.static, self.index):
            if obj is not None:
                obj.release()


@dataclass
class _GpuActor:
    asset: ActorAsset                 # the full-detail asset (palette, node names)
    placement: Placement
    meshes: list[_GpuMesh]            # level 0 (full detail), then a far level if the actor has one
    casters: tuple[np.ndarray, np.ndarray]   # nodes that cast shadows, their radii (aria.stage.shadows)
    head_node: int
    palette: np.ndarray | None = None
    pose: RigPose | None = None
    lod: int = 0                      # the level the last draw used
    small: bool = False               # drawn small on screen: lit per vertex

    @property
    def mesh(self) -> _GpuMesh:
        return self.meshes[self.lod]


class Renderer:
    """Draws frames into a framebuffer of ``ctx``.

    The set never moves, so it is drawn once per camera and size into a
    cached colour + depth image; a frame starts by copying that (half a
    millisecond at 1280×720 on llvmpipe, against tens of milliseconds to
    shade the backdrop again) and then draws only shadows and actors."""

    def __init__(self, ctx: moderngl.Context, layout: StageLayout, scenery: bool = True,
                 antialias: bool = True):
        self.ctx = ctx
        self.layout = layout
        self.programs = build_programs(ctx)
        self.shadows = FloorShadows(ctx)
        self._actors: dict[str, _GpuActor] = {}
        self._scenery: _GpuActor | None = None
        self._backgrounds: dict[tuple, tuple] = {}
        self._toon_program: moderngl.Program | None = None    # made when a textured material comes
        if scenery:
            half = max([abs(pl.x) for pl in layout.placements.values()] or [0.0])
            self._open_floor = open_floor(half)
            self._scenery = self._upload(build_scenery(half), Placement(), outline=False)
            self._scenery.palette = np.eye(4)[None]
        self.clear_color = (0.02, 0.02, 0.035)
        # Heads smaller than this on screen are drawn from the far level of
        # detail; 0 always draws full detail.
        self.far_below_px = 170.0
        # Antialiased outlines over frames drawn into plain framebuffers (multisampled
        # ones need none); the cached set is multisampled with this many samples either way.
        self.antialias = antialias
        self.set_samples = min(4, ctx.max_samples)
        self._set_lights(layout.lights)

    @property
    def program(self) -> moderngl.Program:
        """The per-pixel program (close-ups and the set)."""
        return self.programs["pixel"]

    def _set_lights(self, lights: Lights) -> None:
        for program in self.programs.values():
            self._set_program_lights(program, lights)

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

    def _upload_mesh(self, asset: ActorAsset, outline: bool = True) -> _GpuMesh:
        dynamic = self.ctx.buffer(np.hstack([asset.positions, asset.normals]).astype("f4").tobytes(), dynamic=True)
        attributes = np.hstack([asset.colors, asset.material]).astype("f4")
        static = self.ctx.buffer(attributes.tobytes())
        # every triangle may be textured (drawn by aria.stage.toon): GL buffers cannot be empty
        index = self.ctx.buffer(asset.indices.astype("u4").tobytes() or bytes(12))
        vaos = {name: self.ctx.vertex_array(program, [
            (dynamic, "3f 3f", "in_position", "in_normal"),
            (static, "3f 3f", "in_color", "in_material"),
        ], index_buffer=index, index_element_size=4) for name, program in self.programs.items()
            if name not in LINE_VARIANTS}
        mesh = _GpuMesh(asset, dynamic, static, index, vaos, textured=self._textured_parts(asset, dynamic, static))
        if outline:
            mesh.edges = edge_table(asset.indices)
            mesh.attributes = attributes
            edges = max(1, len(mesh.edges.shared))
            mesh.outline = self.ctx.buffer(reserve=edges * 2 * LINE_FLOATS * 4, dynamic=True)
            mesh.outline_vao = self.ctx.vertex_array(self.programs["outline"], [
                (mesh.outline, "3f 3f 3f 3f 3f 1f", "in_position", "in_normal", "in_color", "in_material",
                 "in_other", "in_end"),
            ])
        return mesh

    def _textured_parts(self, asset: ActorAsset, dynamic: moderngl.Buffer, static: moderngl.Buffer) -> object:
        if not asset.batches:
            return None
        from aria.stage.toon import TexturedParts, textured_program
        if self._toon_program is None:
            self._toon_program = textured_program(self.ctx, self.layout.lights, self._set_program_lights)
        return TexturedParts(self.ctx, self._toon_program, asset, dynamic, static)

    def _upload(self, asset: ActorAsset, placement: Placement, far: ActorAsset | None = None,
                outline: bool = True) -> _GpuActor:
        names = [n.name for n in asset.model.nodes] if asset.model is not None else []
        if far is not None and (far.model is None or [n.name for n in far.model.nodes] != names):
            raise GltfError(far.model.path if far.model else "far model",
                            "the far level of detail must have the same nodes, in the same order, as the model")
        meshes = [self._upload_mesh(m, outline) for m in ([asset] if far is None else [asset, far])]
        casters = caster_nodes(names) if names else (np.zeros(1, int), np.array([0.3]))
        head_node = names.index("head") if "head" in names else int(casters[0][0])
        return _GpuActor(asset, placement, meshes, casters, head_node)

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
        mesh.vertices = mesh.asset.vertices(gpu.pose, gpu.palette)
        mesh.dynamic.write(mesh.vertices.tobytes())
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
        """Draw the set, shadows and every prepared actor into ``fbo``; on a
        plain (not multisampled) framebuffer the actors' outlines are
        antialiased when ``antialias`` is on."""
        ctx = self.ctx
        size = fbo.size
        view_proj = camera.view_projection(size[0] / size[1]).T.astype("f4").tobytes()
        eye = tuple(float(v) for v in camera.eye)
        for program in (*self.programs.values(), self._toon_program):
            if program is None:
                continue
            program["view_proj"].write(view_proj)
            if "eye" in program:
                program["eye"].value = eye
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
            gpu.small = self._head_pixels(gpu, camera, size) < self.far_below_px
            gpu.lod = 1 if gpu.small and len(gpu.meshes) > 1 else 0
            if not gpu.mesh.posed:
                self.prepare_morphs(name)
        if self._scenery is not None and placed:
            bodies = [np.hstack([g.palette[g.casters[0]][:, :3, 3], g.casters[1][:, None]]) for g in placed]
            self.shadows.draw(view_proj, np.asarray(self.layout.lights.spot_position, float), bodies,
                              self._open_floor)
        for gpu in placed:
            self._draw(gpu)
        if self.antialias and fbo.samples <= 1 and placed:
            self._draw_outlines(placed, camera, size)

    def _draw_outlines(self, placed: list[_GpuActor], camera: Camera, size: tuple[int, int]) -> None:
        """Antialiased lines along every actor's silhouette: plain lines three
        pixels wide whose alpha is a smooth line's coverage (aria.stage.antialias)."""
        ctx = self.ctx
        eye = np.asarray(camera.eye, np.float32)
        self.programs["outline"]["viewport"].value = tuple(float(v) for v in size)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        ctx.depth_mask = False
        ctx.depth_func = "<="
        ctx.line_width = OUTLINE_WIDTH
        for gpu in placed:
            mesh = gpu.mesh
            if mesh.edges is None or mesh.vertices is None:
                continue
            lines = silhouette(mesh.vertices[:, :3], mesh.asset.indices, mesh.edges, eye)
            if len(lines):
                mesh.outline.write(outline_lines(lines, mesh.vertices, mesh.attributes).tobytes())
                mesh.outline_vao.render(moderngl.LINES, vertices=2 * len(lines))
        ctx.line_width = 1.0
        ctx.depth_func = "<"
        ctx.depth_mask = True
        ctx.disable(moderngl.BLEND)

    def _head_pixels(self, gpu: _GpuActor, camera: Camera, size: tuple[int, int]) -> float:
        """How tall the actor's head is on screen: under ``far_below_px`` it is
        drawn from its far level of detail (if it has one) and lit per vertex."""
        head = gpu.palette[gpu.head_node][:3, 3]
        distance = float(np.linalg.norm(head - np.asarray(camera.eye, float)))
        visible = 2 * distance * np.tan(np.radians(camera.fov_y) / 2)
        return HEAD_SIZE / visible * size[1]

    def _background(self, camera: Camera, fbo: moderngl.Framebuffer) -> moderngl.Framebuffer:
        key = (camera, fbo.size, fbo.samples)
        cached = self._backgrounds.get(key)
        if cached is None:
            ctx = self.ctx
            color = ctx.renderbuffer(fbo.size, 4, samples=fbo.samples)
            depth = ctx.depth_renderbuffer(fbo.size, samples=fbo.samples)
            bg = ctx.framebuffer([color], depth)
            samples = fbo.samples if fbo.samples > 1 else self.set_samples
            # drawn once, so always multisampled; resolved into a plain cache for plain frames
            drawn = (bg,) if samples == fbo.samples else (ctx.renderbuffer(fbo.size, 4, samples=samples),
                                                         ctx.depth_renderbuffer(fbo.size, samples=samples))
            into = bg if len(drawn) == 1 else ctx.framebuffer(list(drawn[:1]), drawn[1])
            into.use()
            ctx.viewport = (0, 0) + fbo.size
            ctx.clear(*self.clear_color, 1.0)
            self._draw(self._scenery)
            if into is not bg:
                ctx.copy_framebuffer(bg, into)
                for obj in (into, *drawn):
                    obj.release()
            if len(self._backgrounds) > 8:      # cameras and window sizes come and go
                for old in self._backgrounds.pop(next(iter(self._backgrounds))):
                    old.release()
            cached = self._backgrounds[key] = (bg, color, depth)
        return cached[0]

    def _programs_for(self, gpu: _GpuActor) -> tuple[str, str]:
        """The shader programs of an actor's one-sided and two-sided triangles
        (the place where a material could choose its own)."""
        if gpu.small:
            return "vertex", "vertex_two_sided"
        return "pixel", "pixel"

    def _draw(self, gpu: _GpuActor) -> None:
        mesh = gpu.mesh
        one_program, two_program = self._programs_for(gpu)
        # Closed surfaces with back faces culled: on a CPU rasteriser the
        # hidden half of every mesh is most of the cost of a frame.
        total, one = len(mesh.asset.indices), mesh.asset.one_sided
        if one:
            self.ctx.enable(moderngl.CULL_FACE)
            mesh.vaos[one_program].render(moderngl.TRIANGLES, vertices=one, first=0)
            self.ctx.disable(moderngl.CULL_FACE)
        if total > one:
            mesh.vaos[two_program].render(moderngl.TRIANGLES, vertices=total - one, first=one)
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
        self.shadows.release()
        for program in (*self.programs.values(), self._toon_program):
            if program is not None:
                program.release()
