"""The stage in a glfw window: resizable, vsync, optional fullscreen for
kiosks, keys to switch cameras and toggle the HUD.

Keys: C or Tab next camera, 1–9 a camera by number, H the HUD, F
fullscreen, R reload the actors' models and clips (after re-exporting
them), Esc or Q quit. Each frame reads the clock once, steps the show
at that time and draws the result — the one-time-per-frame rule."""

from __future__ import annotations

import sys
from collections.abc import Callable

import glfw
import moderngl

from aria.errors import FileError
from aria.show import Frame, RealTimeClock, Show
from aria.stage.context import pin_blas
from aria.stage.dock import fit_camera, reserved_right, stage_viewport
from aria.stage.hud import Hud
from aria.stage.offscreen import Overlay, RenderTarget, load_actor_assets
from aria.stage.renderer import Renderer
from aria.stage.scene import StageLayout, default_layout


class WindowError(RuntimeError):
    """No window could be opened (no display, no OpenGL 3.3)."""


class StageWindow:
    def __init__(self, show: Show, size: tuple[int, int] = (1280, 720), fullscreen: bool = False,
                 vsync: bool = True, samples: int | None = None, layout: StageLayout | None = None,
                 camera: str = "stage", title: str = "Aria", hud: bool = True):
        pin_blas()
        if not glfw.init():
            raise WindowError("cannot start glfw (is there a display? try DISPLAY=:0 or Xvfb)")
        self.show = show
        self.layout = layout or default_layout([a.name for a in show.actors])
        self.camera_names = tuple(c.name for c in self.layout.cameras)
        if camera not in self.camera_names:
            raise KeyError(camera)
        self.camera = camera
        self._windowed_size = size
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        glfw.window_hint(glfw.RESIZABLE, True)
        glfw.window_hint(glfw.SAMPLES, 0)     # we draw multisampled offscreen and resolve onto the window
        monitor = glfw.get_primary_monitor() if fullscreen else None
        w, h = size
        if monitor is not None:
            mode = glfw.get_video_mode(monitor)
            w, h = mode.size.width, mode.size.height
        self.window = glfw.create_window(w, h, title, monitor, None)
        if not self.window:
            glfw.terminate()
            raise WindowError("cannot open an OpenGL 3.3 window")
        glfw.make_context_current(self.window)
        glfw.swap_interval(1 if vsync else 0)
        self.ctx = moderngl.create_context()
        # Live drawing must keep up: multisample on a GPU, not on a CPU
        # rasteriser, where 4× samples cost about four times the pixel work.
        software = any(name in self.ctx.info.get("GL_RENDERER", "").lower()
                       for name in ("llvmpipe", "softpipe", "swiftshader", "software"))
        self.samples = samples if samples is not None else (0 if software else 4)
        try:
            self.renderer = Renderer(self.ctx, self.layout)
            for actor in show.actors:
                asset, far = load_actor_assets(actor)
                self.renderer.add_actor(asset, far=far)
        except BaseException:        # a broken model: close the window before reporting it
            glfw.destroy_window(self.window)
            glfw.terminate()
            raise
        self.hud = Hud(self.ctx)
        self.hud.visible = hud
        self.target: RenderTarget | None = None
        self.frames = 0
        self.reloads = 0
        self.clock = RealTimeClock()
        self._fullscreen = monitor is not None
        glfw.set_key_callback(self.window, self._on_key)
        self.on_frame: Callable[[Frame], None] | None = None
        # what R does in place of reload_actors (a live show: that, and the productions to come)
        self.on_reload: Callable[[], object] | None = None
        # Drawn over the stage after the HUD, in order (the operator console, the editor);
        # each has draw(size) and release(); the window releases them when it closes.
        self.overlays: list[Overlay] = []

    # -- input ---------------------------------------------------------------
    def _on_key(self, window, key: int, scancode: int, action: int, mods: int) -> None:
        if action != glfw.PRESS:
            return
        if key in (glfw.KEY_ESCAPE, glfw.KEY_Q):
            glfw.set_window_should_close(window, True)
        elif key in (glfw.KEY_C, glfw.KEY_TAB):
            self.next_camera()
        elif glfw.KEY_1 <= key <= glfw.KEY_9 and key - glfw.KEY_1 < len(self.camera_names):
            self.camera = self.camera_names[key - glfw.KEY_1]
        elif key == glfw.KEY_H:
            self.hud.visible = not self.hud.visible
        elif key == glfw.KEY_F:
            self.toggle_fullscreen()
        elif key == glfw.KEY_R:
            (self.on_reload or self.reload_actors)()

    def reload_actors(self) -> list[str]:
        """Re-read every actor's model and clips files; a broken file is
        reported (one line, returned and printed) and the old one stays."""
        from aria.stage.clips import ClipPlayer, load_actor_clips
        problems = []
        for actor in self.show.actors:
            try:
                asset, far = load_actor_assets(actor)
                clips = load_actor_clips(actor)
            except FileError as exc:
                problems.append(str(exc))
                continue
            self.renderer.replace_actor(asset, far)
            if isinstance(self.show.body, ClipPlayer):
                self.show.body.set_clips(actor.name, clips)
        for problem in problems:
            print(problem, file=sys.stderr)
        self.reloads += 1
        return problems

    def next_camera(self) -> None:
        i = self.camera_names.index(self.camera)
        self.camera = self.camera_names[(i + 1) % len(self.camera_names)]

    def toggle_fullscreen(self) -> None:
        monitor = glfw.get_primary_monitor()
        if self._fullscreen or not monitor:
            w, h = self._windowed_size
            glfw.set_window_monitor(self.window, None, 60, 60, w, h, 0)
            self._fullscreen = False
        else:
            self._windowed_size = glfw.get_window_size(self.window)
            mode = glfw.get_video_mode(monitor)
            glfw.set_window_monitor(self.window, monitor, 0, 0, mode.size.width, mode.size.height,
                                    mode.refresh_rate)
            self._fullscreen = True

    # -- frames ----------------------------------------------------------------
    @property
    def should_close(self) -> bool:
        return bool(glfw.window_should_close(self.window))

    def draw_frame(self) -> Frame:
        """Read the clock once, step the show, draw, swap, poll input."""
        t = self.clock.now()
        frame = self.show.step(t)
        size = glfw.get_framebuffer_size(self.window)
        size = (max(1, size[0]), max(1, size[1]))
        # docked panels (the console) reserve a column: the stage is drawn beside it
        stage = stage_viewport(size, reserved_right(self.overlays))
        if self.target is None or self.target.size != stage:    # resized, or panels docked
            if self.target is not None:
                self.target.release()
            self.target = RenderTarget(self.ctx, stage, self.samples)
        self.renderer.prepare(frame.actors, frame.poses)
        self.renderer.draw(fit_camera(self.layout.camera(self.camera), size, stage), self.target.fbo)
        screen = self.ctx.screen
        if stage != size:
            screen.use()
            self.ctx.viewport = (0, 0) + size
            self.ctx.clear(0.08, 0.08, 0.1)
        self.ctx.copy_framebuffer(screen, self.target.fbo)    # resolves multisampling too; to the left
        screen.use()
        self.ctx.viewport = (0, 0) + size
        self.hud.tick(t, self.show.compositor.compositions, self.camera)
        self.hud.draw(size)
        for overlay in self.overlays:
            overlay.draw(size)
        glfw.swap_buffers(self.window)
        glfw.poll_events()
        self.frames += 1
        if self.on_frame is not None:
            self.on_frame(frame)
        return frame

    def run(self, frames: int | None = None, seconds: float | None = None,
            should_stop: Callable[[], bool] | None = None) -> int:
        """Draw until the window closes, ``frames`` or ``seconds`` pass, or
        ``should_stop()`` (a signal handler's flag); returns frames drawn."""
        start = self.frames
        while not self.should_close and not (should_stop is not None and should_stop()):
            if frames is not None and self.frames - start >= frames:
                break
            if seconds is not None and self.clock.now() >= seconds:
                break
            self.draw_frame()
        return self.frames - start

    def close(self) -> None:
        if self.window is None:
            return
        if self.target is not None:
            self.target.release()
        self.hud.release()
        for overlay in self.overlays:
            overlay.release()
        self.overlays.clear()
        self.renderer.release()
        self.ctx.release()
        glfw.destroy_window(self.window)
        self.window = None
        glfw.terminate()

    def __enter__(self) -> "StageWindow":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
