"""Rendering without a display: frames to numpy images, PNG files and video.

An :class:`OffscreenStage` owns an EGL context, a (multisampled) framebuffer
and a renderer holding the actors' geometry. ``render(frame)`` returns the
image as an (height, width, 3) uint8 array, top row first.

``submit(frame)`` and ``collect()`` split that in two for a pipeline: the
frame is drawn (the commands flushed, so a CPU rasteriser works on its own
threads) while the caller works on the next one, and ``collect`` waits for
the drawing without holding the GIL, then reads the pixels back through a
pixel-buffer object, bottom row first as GL has them."""

from __future__ import annotations

import ctypes
import ctypes.util
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import imageio.v3 as iio
import moderngl
import numpy as np

from aria.actor import ActorDefinition
from aria.errors import FileError
from aria.expressions.rig import RigPose
from aria.stage.assets import ActorAsset, build_asset, load_model
from aria.stage.context import headless_context
from aria.stage.renderer import Renderer
from aria.stage.scene import Camera, StageLayout, default_layout

if TYPE_CHECKING:
    from aria.show import Frame


class Overlay(Protocol):
    """Anything drawn over a finished frame (the HUD, the operator console)."""

    def draw(self, size: tuple[int, int]) -> None: ...


def load_actor_asset(actor: ActorDefinition) -> ActorAsset:
    """The actor's drawable model (``actors/<name>/<name>.glb`` as actor.toml names it)."""
    if actor.model_path is None:
        raise FileError.single(actor.folder / "actor.toml", 1, "the actor names no model (model = \"<file>.glb\")")
    return build_asset(actor.name, load_model(actor.model_path), actor.rig)


def far_model_path(model_path: Path) -> Path:
    """Where an actor's optional far level of detail lives: ``<name>.far.glb``
    next to ``<name>.glb`` (the same nodes, fewer triangles)."""
    return model_path.with_name(model_path.stem + ".far" + model_path.suffix)


def load_actor_assets(actor: ActorDefinition) -> tuple[ActorAsset, ActorAsset | None]:
    """The full model and, when the actor has one, its far level of detail."""
    asset = load_actor_asset(actor)
    far = far_model_path(actor.model_path)
    return asset, (build_asset(actor.name, load_model(far), actor.rig) if far.exists() else None)


def _gl_function(name: str) -> "ctypes._CFuncPtr | None":
    """A GL entry point moderngl has no call for (glFlush, glFinish), through
    ctypes: it lets go of the GIL while it runs, so other threads (the video
    writer, the sound) go on while the driver works. None where no GL library
    is found."""
    # find_library runs ldconfig (~20 ms a call): only when the usual names fail
    for library in ("libOpenGL.so.0", "libGL.so.1", None):
        library = library or ctypes.util.find_library("GL")
        try:
            return getattr(ctypes.CDLL(library), name) if library else None
        except (OSError, AttributeError):
            continue
    return None


class RenderTarget:
    """A colour + depth framebuffer, multisampled when asked, with a plain
    resolve target for reading pixels back."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], samples: int = 0):
        self.ctx = ctx
        self.size = size
        self.samples = min(samples, ctx.max_samples) if samples > 1 else 0
        self.color = ctx.renderbuffer(size, 4, samples=self.samples)
        self.depth = ctx.depth_renderbuffer(size, samples=self.samples)
        self.fbo = ctx.framebuffer([self.color], self.depth)
        if self.samples:
            self._resolved_rb = ctx.renderbuffer(size, 4)
            self.resolved = ctx.framebuffer([self._resolved_rb])
        else:
            self.resolved = self.fbo
        self._pixels: moderngl.Buffer | None = None     # the pixel-buffer object of read_start
        self._flush = _gl_function("glFlush")
        self._finish = _gl_function("glFinish")

    def use(self) -> None:
        self.fbo.use()
        self.ctx.viewport = (0, 0) + self.size

    def read(self) -> np.ndarray:
        """The image, top row first (GL rows come back bottom-up)."""
        if self.samples:
            self.ctx.copy_framebuffer(self.resolved, self.fbo)
        data = self.resolved.read(components=3, alignment=1)
        w, h = self.size
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1]

    def read_start(self) -> None:
        """Start reading the image into a pixel-buffer object; :meth:`read_finish` waits for it."""
        if self.samples:
            self.ctx.copy_framebuffer(self.resolved, self.fbo)
        w, h = self.size
        if self._pixels is None:
            self._pixels = self.ctx.buffer(reserve=w * h * 3)
        if self._finish is not None:
            # A CPU rasteriser finishes the frame inside the read, holding the GIL (moderngl keeps
            # it): waited for here without it, the video writer and the sound thread run meanwhile.
            self._finish()
        self.resolved.read_into(self._pixels, components=3, alignment=1)

    def read_rgba_into(self, out: np.ndarray) -> np.ndarray:
        """The image into ``out``, (h, w, 4) uint8, RGBA bottom row first, and
        ``out``. RGBA is the renderbuffer's own layout: llvmpipe copies it
        (~0.1 ms at 1280x720) where an RGB read converts every pixel (~1.4 ms);
        a CPU rasteriser reads synchronously, so a pixel-buffer object would
        only add a copy."""
        if self.samples:
            self.ctx.copy_framebuffer(self.resolved, self.fbo)
        if self._finish is not None:
            self._finish()          # without the GIL, as in read_start
        self.resolved.read_into(out, components=4, alignment=1)
        return out

    def flush(self) -> None:
        """Hand the queued drawing to the driver now (a CPU rasteriser starts on its threads)."""
        if self._flush is not None:
            self._flush()

    def read_finish(self) -> np.ndarray:
        """The image :meth:`read_start` began reading, bottom row first (as GL has it)."""
        w, h = self.size
        return np.frombuffer(self._pixels.read(), np.uint8).reshape(h, w, 3)

    def release(self) -> None:
        for obj in (self.fbo, self.color, self.depth) + ((self._pixels,) if self._pixels else ()):
            obj.release()
        if self.samples:
            self.resolved.release()
            self._resolved_rb.release()


class OffscreenStage:
    """Actors on the set, drawn through EGL. ``samples`` sets multisampling
    (4 is smooth; 0 is what a CPU renderer affords at high resolutions, and
    then ``antialias`` smooths the actors' outlines: aria.stage.antialias)."""

    def __init__(self, actors: Sequence[ActorDefinition], size: tuple[int, int] = (640, 480),
                 layout: StageLayout | None = None, samples: int = 4, ctx: moderngl.Context | None = None,
                 scenery: bool = True, antialias: bool = True):
        self.ctx = ctx or headless_context()
        self.layout = layout or default_layout([a.name for a in actors])
        self.renderer = Renderer(self.ctx, self.layout, scenery=scenery, antialias=antialias)
        for actor in actors:
            asset, far = load_actor_assets(actor)
            self.renderer.add_actor(asset, far=far)
        self.target = RenderTarget(self.ctx, size, samples)
        self.timings: dict[str, float] = {}

    @property
    def size(self) -> tuple[int, int]:
        return self.target.size

    def camera(self, camera: str | Camera) -> Camera:
        return camera if isinstance(camera, Camera) else self.layout.camera(camera)

    def render_poses(self, actors: Sequence[str], poses: Sequence[RigPose],
                     camera: str | Camera = "stage", overlay: Overlay | None = None) -> np.ndarray:
        """Draw the given poses and read the image back; ``timings`` gets the
        milliseconds of each phase (rig palette, morph, draw, readback)."""
        cam = self.camera(camera)
        t0 = time.perf_counter()
        for name, pose in zip(actors, poses):
            self.renderer.prepare_pose(name, pose)
        t1 = time.perf_counter()
        for name in actors:
            self.renderer.prepare_morphs(name)
        t2 = time.perf_counter()
        self.renderer.draw(cam, self.target.fbo)
        if overlay is not None:
            overlay.draw(self.size)
        self.ctx.finish()
        t3 = time.perf_counter()
        image = self.target.read()
        t4 = time.perf_counter()
        self.timings = {"palette": (t1 - t0) * 1e3, "morph": (t2 - t1) * 1e3, "draw": (t3 - t2) * 1e3,
                        "readback": (t4 - t3) * 1e3}
        return image

    def render(self, frame: Frame, camera: str | Camera = "stage", overlay: Overlay | None = None) -> np.ndarray:
        """Draw a :class:`aria.show.Frame`."""
        return self.render_poses(frame.actors, frame.poses, camera, overlay)

    def submit(self, frame: Frame, camera: str | Camera = "stage", overlay: Overlay | None = None) -> None:
        """Draw a frame and start reading it back; :meth:`collect` returns it.
        Between the two the caller may step the next frame (not submit it)."""
        self.renderer.prepare(frame.actors, frame.poses)
        self.renderer.draw(self.camera(camera), self.target.fbo)
        if overlay is not None:
            overlay.draw(self.size)
        # Rasterising starts now, on the driver's threads, while the caller steps the next frame;
        # the read-back waits in collect (a CPU rasteriser reads synchronously: nothing to gain earlier).
        self.target.flush()

    def collect(self) -> np.ndarray:
        """The submitted frame's image, (height, width, 3) uint8, bottom row first."""
        self.target.read_start()
        return self.target.read_finish()

    def collect_into(self, out: np.ndarray) -> np.ndarray:
        """The submitted frame's image read into ``out`` ((height, width, 4)
        uint8, RGBA, bottom row first: the fourth byte is not the picture's)."""
        return self.target.read_rgba_into(out)

    def release(self) -> None:
        self.renderer.release()
        self.target.release()

    def __enter__(self) -> "OffscreenStage":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def save_png(path: str | Path, image: np.ndarray) -> None:
    iio.imwrite(path, image)
