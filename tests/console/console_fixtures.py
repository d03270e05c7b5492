"""Helpers for the console tests (a module name no other folder uses).

:func:`drive` runs a GUI under hello_imgui's null platform and renderer with
the ImGui Test Engine driving it: no display, no GL. The engine runs the
test function on its own coroutine thread and hello_imgui hands the GIL
between the two threads, so the GUI and the test may both call Python."""

from __future__ import annotations

import faulthandler
import shutil
import signal
import sys
from collections.abc import Callable
from pathlib import Path

from imgui_bundle import hello_imgui, imgui
from imgui_bundle.immapp import testing

from aria.actor import load_actor


def _textures_ok() -> None:
    """The null renderer draws nothing, but ImGui 1.92 waits for a renderer
    to accept its font atlas: accept every texture request at once."""
    for tex in imgui.get_platform_io().textures:
        if tex.status == imgui.ImTextureStatus.want_create:
            tex.set_tex_id(1)
            tex.status = imgui.ImTextureStatus.ok
        elif tex.status == imgui.ImTextureStatus.want_updates:
            tex.status = imgui.ImTextureStatus.ok
        elif tex.status == imgui.ImTextureStatus.want_destroy:
            tex.set_tex_id(0)
            tex.status = imgui.ImTextureStatus.destroyed


def drive(gui: Callable[[], None], test: Callable[[imgui.test_engine.TestContext], None],
          size: tuple[int, int] = (1280, 720)) -> None:
    """Run ``gui`` every frame while ``test(ctx)`` drives it; raises when
    the test or the engine reports a failure."""
    params = hello_imgui.RunnerParams()
    params.callbacks.show_gui = gui
    params.platform_backend_type = hello_imgui.PlatformBackendType.null
    params.renderer_backend_type = hello_imgui.RendererBackendType.null
    params.app_window_params.window_geometry.size = size
    params.ini_disable = True
    params.fps_idling.enable_idling = False

    def post_init() -> None:
        imgui.get_io().backend_flags |= imgui.BackendFlags_.renderer_has_textures

    def unbind() -> None:
        # hello_imgui's null runner destroys the engine before the ImGui
        # context; unbinding first keeps the engine's own assertion quiet
        imgui.test_engine.unbind_im_gui_context(hello_imgui.get_imgui_test_engine(),
                                                imgui.get_current_context())

    params.callbacks.post_init = post_init
    params.callbacks.before_imgui_render = _textures_ok
    params.callbacks.before_exit_post_cleanup = unbind
    try:
        testing.run(test_function=test, runner_params=params)
    finally:
        _restore_signals()


# The ImGui Test Engine installs its crash handler for these and leaves it
# behind; once the engine is gone the handler itself crashes, so a later
# test whose thread writes to a closed pipe died with SIGSEGV instead of
# getting BrokenPipeError (as Python, which ignores SIGPIPE, promises).
_CRASH_SIGNALS = (signal.SIGSEGV, signal.SIGABRT, signal.SIGFPE, signal.SIGILL, signal.SIGBUS)


def _restore_signals() -> None:
    signal.signal(signal.SIGPIPE, signal.SIG_IGN)
    for number in _CRASH_SIGNALS:
        signal.signal(number, signal.SIG_DFL)
    if faulthandler.is_enabled():
        faulthandler.disable()
        faulthandler.enable(file=sys.__stderr__)


def actor_copy(name: str, tmp_path: Path):
    """A shipped actor loaded from a copy in ``tmp_path`` (saving must not touch the repository)."""
    source = Path(__file__).resolve().parents[2] / "actors" / name
    target = tmp_path / name
    shutil.copytree(source, target, ignore=shutil.ignore_patterns("*.glb"))
    for glb in source.glob("*.glb"):        # models are big and read-only: link them
        (target / glb.name).symlink_to(glb)
    return load_actor(target)
