#!/usr/bin/env python3
"""The window screenshots in docs/, drawn offscreen (EGL) exactly as the
window draws them (the same overlays over the same stage):

    .venv/bin/python tools/screenshots.py [--out docs] [--at 14]

- ``hud-conducting.png``: the default performance conducted by the bundled
  (simulated) baton log, ``--at`` seconds in: the conductor's HUD with the
  beat light, the baton's path with its ictuses, following, tempo, bar:beat;
- ``hud-waiting.png``: the same before the first beat (waiting, the hint);
- ``console-beside-actors.png``: the operator console open with both actors'
  panels, docked beside the stage, which shrinks to the rest of the window."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

SIZE = (960, 540)
FPS = 30.0


def conducted(seconds: float):
    """The default production stepped to ``seconds`` on the bundled log, with
    the baton's trace fed as the window's hub feeds it; (production, trace, frame)."""
    from aria.intelligence.conductor.meter import recorded_rule
    from aria.intelligence.conductor.status import BatonTrace
    from aria.intelligence.devices.log import EventFeeder
    from aria.performing.production import DEFAULT_LOG, Production
    from aria.performing.render import open_recording

    events, header = open_recording(f"log:{DEFAULT_LOG}")
    production = Production(None, fps=FPS, conducted=True, anticipation=header.get("anticipation"),
                            beat_rule=recorded_rule(header))
    trace = BatonTrace()

    def handle(event):
        trace.add(event)
        production.conductor.handle(event)
    production.add_feeder(EventFeeder(events, handle))
    frame = production.show.step(0.0)
    for i in range(1, int(round(seconds * FPS)) + 1):
        frame = production.show.step(i / FPS)
    return production, trace, frame


def hud_png(path: Path, seconds: float) -> None:
    from aria.performing.live import production_status
    from aria.stage.conductor_hud import ConductorHud
    from aria.stage.offscreen import OffscreenStage, save_png

    production, trace, frame = conducted(seconds)
    t = frame.time
    # once beats come, the next frame that sounds one: the light is lit
    for _ in range(int(FPS)):
        if not production.conductor.beats or production_status(production, t, "").flash > 0.7:
            break
        t += 1 / FPS
        frame = production.show.step(t)
    with OffscreenStage(production.actors, size=SIZE, layout=production.layout(), samples=4) as stage:
        hud = ConductorHud(stage.ctx, lambda now: production_status(production, now, "log baton-default.jsonl"),
                           trace, now=lambda: t)
        try:
            save_png(path, stage.render(frame, "stage", overlay=hud))
        finally:
            hud.release()
    print(f"wrote {path} ({hud.last.state}, {hud.last.bpm:.1f} bpm, bar {hud.last.bar}:{hud.last.beat}, t {t:.2f} s)")


def console_png(path: Path, seconds: float) -> None:
    """The window as it is with the console open: the stage beside the dock
    column (its camera widened to keep the actors in view), the console's
    windows in the column, the conductor's HUD over the stage."""
    import numpy as np

    from aria.console.panels import ConsoleOverlay
    from aria.performing.live import production_status
    from aria.stage.conductor_hud import ConductorHud
    from aria.stage.dock import fit_camera, stage_viewport
    from aria.stage.offscreen import OffscreenStage, RenderTarget, save_png

    production, trace, frame = conducted(seconds)
    t = frame.time
    layout = production.layout()
    with OffscreenStage(production.actors, size=SIZE, layout=layout, samples=4) as full:
        console = ConsoleOverlay(full.ctx, production.show, clock=production.clock,
                                 open_actors=[a.name for a in production.actors], position=production.position)
        target = RenderTarget(full.ctx, SIZE, 0)
        try:
            for _ in range(3):              # ImGui sizes auto-resized windows over a few frames
                target.use()
                full.ctx.viewport = (0, 0) + SIZE
                full.ctx.clear(0.08, 0.08, 0.1)
                console.draw(SIZE)
            window = target.read()
            stage_size = stage_viewport(SIZE, console.reserved_right)
        finally:
            console.release()
            target.release()
    with OffscreenStage(production.actors, size=stage_size, layout=layout, samples=4) as stage:
        hud = ConductorHud(stage.ctx, lambda now: production_status(production, now, "log baton-default.jsonl"),
                           trace, now=lambda: t)
        try:
            picture = stage.render(frame, fit_camera(layout.camera("stage"), SIZE, stage_size), overlay=hud)
        finally:
            hud.release()
    window = np.array(window)
    window[:, :stage_size[0]] = picture
    save_png(path, window)
    print(f"wrote {path} (stage {stage_size[0]}x{stage_size[1]} beside a {console.reserved_right} px column)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent.parent / "docs")
    parser.add_argument("--at", type=float, default=14.0, help="seconds into the performance (default 14)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    hud_png(args.out / "hud-conducting.png", args.at)
    hud_png(args.out / "hud-waiting.png", 1.0)
    console_png(args.out / "console-beside-actors.png", args.at)
    return 0


if __name__ == "__main__":
    sys.exit(main())
