"""Compositor speed: µs per actor-frame on one core.

Each actor runs what a singer runs: breathing and blinking (the defaults of
Tabela I.3's NaoIntencionais), one emotion, and a lip-sync sequence that starts
a new mouth shape every 150 ms (each superseding the last: a crossfade).
Printed per actor count; the 1000-actor figure comes last."""

from __future__ import annotations

import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from threadpoolctl import threadpool_limits  # noqa: E402

from aria.actions.compositor import Compositor, Overrides  # noqa: E402
from aria.actor import load_actor  # noqa: E402

SHAPES = ("AI", "E", "O", "U", "etc", "L", "WQ", "MBP", "FV", "rest")
FPS = 60.0


def measure(actors: int, seconds: float, warmup: float = 1.0) -> float:
    giggio = load_actor("giggio")
    comp = Compositor(seed=1)
    names = [f"giggio{i}" for i in range(actors)]
    for name in names:
        comp.add_actor(name, giggio.actions, giggio.expressions)
        comp.execute(name, "Emocoes", "feliz", Overrides(time_dur=1e6), at=0.0)
    frames = int((warmup + seconds) * FPS)
    syllable = 0.15
    next_shape = [0.002 * i for i in range(actors)]      # staggered
    shape_index = [i % len(SHAPES) for i in range(actors)]
    elapsed = 0.0
    counted = 0
    for k in range(frames):
        t = k / FPS
        for i, name in enumerate(names):
            while next_shape[i] <= t:
                comp.execute(name, "Labial", SHAPES[shape_index[i]],
                             Overrides(time_in=0.05, time_dur=syllable - 0.05, time_out=0.06), at=next_shape[i])
                shape_index[i] = (shape_index[i] + 1) % len(SHAPES)
                next_shape[i] += syllable
        start = time.perf_counter()
        comp.evaluate(t)
        if t >= warmup:
            elapsed += time.perf_counter() - start
            counted += 1
    return elapsed / counted / actors * 1e6


def main() -> int:
    with threadpool_limits(1):
        rows = []
        for actors, seconds in ((1, 4.0), (10, 4.0), (100, 3.0), (1000, 2.0)):
            us = measure(actors, seconds)
            rows.append((actors, us))
            print(f"{actors:>5} actors: {us:8.2f} us per actor-frame  ({us * actors / 1000:.2f} ms per frame)",
                  flush=True)
    print(f"compositor us per actor-frame: {rows[-1][1]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
