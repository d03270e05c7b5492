"""Stage frame time, split into its phases, offscreen through EGL.

For 1, 2 and 8 actors at 640×480 and 1280×720: compositing (commands and
the compositor), rig (face rig, body clips, matrix palettes), morph (CPU
morph blending and posing the vertices in stage space, one buffer write per
actor), draw (GL commands until finished) and readback (pixels to numpy).
The actors idle (breathing, blinking, their idle clip) and half of them
dance, so every phase has work. One more row repeats 2 actors at 1280×720
with the operator console open (one actor's panel) and gives the time the
console adds (goal: ≤ 3 ms).

Last, the stage against its floor: 2 actors at 1280×720 with the HUD, frame
for frame beside the same frame of an empty scene (clear, HUD, read-back), the
two alternating in one loop so the machine's load falls on both alike; beside
them the stage drawing nothing (show stepped, actors posed, the set copied),
what the stage costs before it draws a triangle.

Run: .venv/bin/python bench/stage.py [--frames N] [--samples S]
``stage p95 ms 2 actors 1280x720: X`` (goal: ≤ 16.7 on llvmpipe, two cores)
comes before the last line, ``stage / empty-scene p95 ratio: X`` (goal: ≤ 2.0)."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aria.actor import load_actor  # noqa: E402
from aria.show import Show  # noqa: E402
from aria.stage.context import headless_context, pin_blas  # noqa: E402
from aria.stage.hud import Hud  # noqa: E402
from aria.stage.offscreen import OffscreenStage  # noqa: E402

PHASES = ("compositing", "rig", "morph", "draw", "readback")


def cast(n: int) -> list:
    base = [load_actor("giggio"), load_actor("valquiria")]
    if n <= 2:
        return base[:n]
    return [replace(base[i % 2], name=f"{base[i % 2].name}{i}") for i in range(n)]


def run(ctx, n: int, size: tuple[int, int], frames: int, samples: int,
        full_detail: bool = False, console: bool = False) -> dict[str, np.ndarray]:
    actors = cast(n)
    show = Show(actors, seed=11)
    overlay = None
    if console:     # the operator console open on the first actor's panel, drawn over the stage
        from aria.console.panels import ConsoleOverlay
        overlay = ConsoleOverlay(ctx, show, open_actors=[actors[0].name])
    for i, actor in enumerate(actors):
        if i % 2:
            show.body.play(actor.name, "dance")
    with OffscreenStage(actors, size=size, samples=samples, ctx=ctx) as stage:
        r = stage.renderer
        if full_detail:
            r.far_below_px = 0      # never the far level of detail
        names = tuple(a.name for a in actors)
        out = {k: [] for k in PHASES + ("console",)}
        for i in range(frames + 10):
            t = i / 60
            frame = show.step(t)
            t0 = time.perf_counter()
            for name, pose in zip(frame.actors, frame.poses):
                r.prepare_pose(name, pose)
            t1 = time.perf_counter()
            for name in names:
                r.prepare_morphs(name)
            t2 = time.perf_counter()
            r.draw(stage.camera("stage"), stage.target.fbo)
            stage.ctx.finish()
            t3 = time.perf_counter()
            if overlay is not None:
                overlay.draw(size)
                stage.ctx.finish()
            tc = time.perf_counter()
            stage.target.read()
            t4 = time.perf_counter()
            if i < 10:          # warm-up: shader compilation, the set's cached image
                continue
            out["compositing"].append(show.timings["compositing"])
            out["rig"].append(show.timings["rig"] + (t1 - t0) * 1e3)
            out["morph"].append((t2 - t1) * 1e3)
            out["draw"].append((t3 - t2) * 1e3)
            out["readback"].append((t4 - tc) * 1e3)
            out["console"].append((tc - t3) * 1e3)
    if overlay is not None:
        overlay.release()
    return {k: np.array(v) for k, v in out.items()}


def against_empty(ctx, frames: int, samples: int, size: tuple[int, int] = (1280, 720)) -> dict[str, np.ndarray]:
    """Milliseconds per frame of 2 actors with the HUD (antialiased outlines on, as by
    default, and off), of the same stage drawing nothing (its show stepped and posed,
    the set copied in) and of an empty scene with the HUD, the four alternating;
    wall-clock times, and the process's CPU time (all its threads: llvmpipe's too),
    which other processes on a loaded machine disturb far less."""
    actors = cast(2)
    show = Show(actors, seed=11)
    show.body.play(actors[1].name, "dance")
    hud = Hud(ctx)
    kinds = ("stage", "plain", "bare", "empty")
    out: dict[str, list[float]] = {k: [] for kind in kinds for k in (kind, kind + " cpu")}
    with OffscreenStage(actors, size=size, samples=samples, ctx=ctx) as stage:
        r, target = stage.renderer, stage.target
        for i in range(frames + 10):
            t = i / 60
            for kind in kinds:
                t0, c0 = time.perf_counter(), time.process_time()
                if kind == "empty":
                    target.use()
                    ctx.clear(0.0, 0.0, 0.0, 1.0)
                elif kind == "bare":        # the stage's own floor: the show stepped and posed, the set copied
                    frame = show.step(t)
                    r.prepare(frame.actors, frame.poses)
                    target.use()
                    ctx.copy_framebuffer(target.fbo, r._background(stage.camera("stage"), target.fbo))
                else:
                    r.antialias = kind == "stage"
                    frame = show.step(t)
                    r.prepare(frame.actors, frame.poses)
                    r.draw(stage.camera("stage"), target.fbo)
                hud.tick(t, show.compositor.compositions, "stage")
                hud.draw(size)
                target.read()
                if i >= 10:
                    out[kind].append((time.perf_counter() - t0) * 1e3)
                    out[kind + " cpu"].append((time.process_time() - c0) * 1e3)
    hud.release()
    return {k: np.array(v) for k, v in out.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--samples", type=int, default=0, help="multisampling (0: none)")
    parser.add_argument("--full-detail", action="store_true",
                        help="always draw the full models (no far level of detail)")
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs per configuration; the one with the lowest p95 is shown (other processes on a "
                             "shared machine only ever add time)")
    parser.add_argument("--floor-only", action="store_true", help="only the comparison with the empty scene")
    args = parser.parse_args(argv)
    pin_blas()
    ctx = headless_context()
    print(f"renderer: {ctx.info['GL_RENDERER']}, samples {args.samples}, {args.frames} frames each, "
          f"best of {args.repeat} runs, camera 'stage', "
          f"{'full detail' if args.full_detail else 'far level of detail when heads are small'}")
    if not args.floor_only:
        table(ctx, args)
    pairs = [against_empty(ctx, args.frames, args.samples) for _ in range(max(1, args.repeat))]
    best = min(pairs, key=lambda p: np.percentile(p["stage"], 95))
    f95, e95, p95 = (np.percentile(best[k], 95) for k in ("stage", "empty", "plain"))
    med = {k: np.median(v) for k, v in best.items()}
    print(f"2 actors 1280x720 with the HUD: med {med['stage']:.2f} p95 {f95:.2f} ms; "
          f"empty scene (clear, HUD, read-back): med {med['empty']:.2f} p95 {e95:.2f} ms")
    print(f"antialiasing (outlines): with med {med['stage']:.2f} p95 {f95:.2f}, without med {med['plain']:.2f} "
          f"p95 {p95:.2f} ms; CPU med {med['stage cpu']:.2f} against {med['plain cpu']:.2f} ms"
          + ("" if args.samples <= 1 else " (multisampled: no outlines either way)"))
    print(f"CPU time of the process (every thread): stage med {med['stage cpu']:.2f}, "
          f"empty scene med {med['empty cpu']:.2f} ms, ratio {med['stage cpu'] / med['empty cpu']:.2f}")
    b95 = np.percentile(best["bare"], 95)
    print(f"the stage drawing nothing (show stepped, actors posed, the set copied, HUD, read-back): med "
          f"{med['bare']:.2f} p95 {b95:.2f} ms, CPU med {med['bare cpu']:.2f} ms; / empty-scene p95 {b95 / e95:.2f} "
          "(the ratio's floor before any drawing)")
    print(f"stage without antialiasing / empty-scene p95 ratio: {p95 / e95:.2f}")
    print(f"stage / empty-scene p95 ratio: {f95 / e95:.2f}")
    return 0


def table(ctx, args) -> None:
    """The phases of every configuration, and the row with the console open."""
    print(f"{'actors':>6} {'size':>9} | " + " | ".join(f"{p:>11}" for p in PHASES) + " |  total med   p95")
    print(f"{'':>6} {'':>9} | " + " | ".join(f"{'med':>5} {'p95':>5}" for _ in PHASES) + " |")
    result = {}
    for size in ((640, 480), (1280, 720)):
        for n in (1, 2, 8):
            runs = [run(ctx, n, size, args.frames, args.samples, args.full_detail)
                    for _ in range(max(1, args.repeat))]
            times = min(runs, key=lambda r: np.percentile(sum(r[p] for p in PHASES), 95))
            total = sum(times[p] for p in PHASES)
            result[(n, size)] = total
            cells = " | ".join(f"{np.median(times[p]):5.2f} {np.percentile(times[p], 95):5.2f}" for p in PHASES)
            print(f"{n:>6} {size[0]:>4}x{size[1]:<4} | {cells} | {np.median(total):9.2f} "
                  f"{np.percentile(total, 95):5.2f}", flush=True)
    runs = [run(ctx, 2, (1280, 720), args.frames, args.samples, args.full_detail, console=True)
            for _ in range(max(1, args.repeat))]
    times = min(runs, key=lambda r: np.percentile(sum(r[p] for p in PHASES + ("console",)), 95))
    total = sum(times[p] for p in PHASES + ("console",))
    cells = " | ".join(f"{np.median(times[p]):5.2f} {np.percentile(times[p], 95):5.2f}" for p in PHASES)
    print(f"{2:>6} {1280:>4}x{720:<4} | {cells} | {np.median(total):9.2f} {np.percentile(total, 95):5.2f}"
          f"   with the console open: console med {np.median(times['console']):.2f} "
          f"p95 {np.percentile(times['console'], 95):.2f} ms", flush=True)
    p95 = float(np.percentile(result[(2, (1280, 720))], 95))
    print(f"stage p95 ms 2 actors 1280x720: {p95:.2f}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
