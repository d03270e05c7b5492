"""Frame time the operator console adds, offscreen through EGL at 1280×720.

Two actors on stage, actions running in several groups (so live bars are drawn), a musical
clock and two devices in the readouts. Per frame the stage is drawn and
finished first; then the console is timed from the start of its ImGui
frame to the end of its GL work (``ctx.finish()``): building the widgets,
uploading the draw lists and blending them over the image. The expression
editor over its close-up is measured the same way.

Run: .venv/bin/python bench/console.py [--frames N]
Rows: the main window alone, with one actor's panel, with two, and with
one panel rasterised anew every frame (no pixel cache: what a frame costs
while the panels keep changing). The last
line is ``console ms per frame 1280x720: X``: the median with one actor's
panel open, the console as an operator works it (goal ≤ 3 on llvmpipe, two
cores). Nearly all of it is llvmpipe filling the panels' pixels: the cost
grows with the screen area the open panels cover."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aria.actor import load_actor  # noqa: E402
from aria.clock import MusicalClock  # noqa: E402
from aria.console.editor import EditorOverlay, ExpressionEditor, PreviewShow, editor_layout  # noqa: E402
from aria.console.panels import ConsoleOverlay  # noqa: E402
from aria.show import Show  # noqa: E402
from aria.stage.context import headless_context  # noqa: E402
from aria.stage.offscreen import OffscreenStage  # noqa: E402

SIZE = (1280, 720)


class _Device:
    def __init__(self, name: str, state: str):
        self.name, self.state = name, state


def timed(stage: OffscreenStage, frames: int, step, overlay, camera: str) -> np.ndarray:
    """Milliseconds per frame; ``timed.redrawn`` holds which frames rasterised the UI anew."""
    ms, redrawn = [], []
    for i in range(frames + 10):
        frame = step(i / 60)
        stage.renderer.prepare(frame.actors, frame.poses)
        stage.renderer.draw(stage.camera(camera), stage.target.fbo)
        stage.ctx.finish()
        t0 = time.perf_counter()
        overlay.draw(SIZE)
        stage.ctx.finish()
        if i >= 10:        # warm-up: shaders, the font atlas, window layout
            ms.append((time.perf_counter() - t0) * 1e3)
            redrawn.append(overlay.redrawn)
    timed.redrawn = np.array(redrawn)
    return np.array(ms)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    args = parser.parse_args(argv)
    ctx = headless_context()
    print(f"renderer: {ctx.info['GL_RENDERER']}")
    actors = [load_actor("giggio"), load_actor("valquiria")]

    clock = MusicalClock()
    clock.start(0.0, 0.5)
    devices = [_Device("baton", "connected"), _Device("midi", "reconnecting")]
    results: dict[str, np.ndarray] = {}
    redrawn: dict[str, np.ndarray] = {}
    for label, panels, cached in (("console, main window only", [], True),
                                  ("console + 1 actor panel", ["Giggio"], True),
                                  ("console + 2 actor panels", ["Giggio", "Valquiria"], True),
                                  ("1 panel, no pixel cache", ["Giggio"], False)):
        show = Show(actors, seed=5)
        c = show.compositor
        for actor in ("Giggio", "Valquiria"):
            c.execute(actor, "Emocoes", "feliz")
            c.execute(actor, "Olhos", "olhar_em_volta")
            c.execute(actor, "Cabeca", "inclinar")
        with OffscreenStage(actors, size=SIZE, samples=0, ctx=ctx) as stage:
            overlay = ConsoleOverlay(ctx, show, clock=clock, devices=devices, open_actors=panels)
            overlay.cached = cached      # False: every frame rasterised anew (a panel that keeps changing)
            results[label] = timed(stage, args.frames, show.step, overlay, "stage")
            redrawn[label] = timed.redrawn
            build = overlay.build_ms
            overlay.release()

    editor = ExpressionEditor(actors[0])
    editor.load("surpresa")
    preview = PreviewShow(actors[0], editor)
    layout, camera = editor_layout(actors[0].name)
    with OffscreenStage(actors[:1], size=SIZE, samples=0, ctx=ctx, layout=layout) as stage:
        overlay = EditorOverlay(ctx, editor)
        results["expression editor"] = timed(stage, args.frames, preview.step, overlay, camera)
        redrawn["expression editor"] = timed.redrawn
        overlay.release()

    for name, ms in results.items():
        r = redrawn[name]
        split = (f"  redrawn {r.mean():4.0%}: {np.median(ms[r]):5.2f} ms, copied {np.median(ms[~r]):5.2f} ms"
                 if r.any() and not r.all() else "")
        print(f"{name:28s} median {np.median(ms):5.2f} ms  p95 {np.percentile(ms, 95):5.2f} ms  "
              f"max {ms.max():5.2f} ms{split}")
    print(f"(last console frame: widgets {build:.2f} ms of Python, the rest upload and blending)")
    # the headline: the console as an operator uses it, main window and one actor's panel
    print(f"console ms per frame 1280x720: {np.median(results['console + 1 actor panel']):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
