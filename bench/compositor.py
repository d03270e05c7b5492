"""Compositor speed: µs per actor-frame on one core, and against three.js.

Each actor runs what a singer runs: breathing and blinking (the defaults of
Tabela I.3's NaoIntencionais), one emotion, and a lip-sync sequence that starts
a new mouth shape every 150 ms (each superseding the last: a crossfade), on
Giggio's 17 channels. The time counted per frame is the frame's commands (the
new mouth shapes) and the composition of every actor.

With ``--peer`` (and node on the PATH) the same work runs on three.js's
AnimationMixer too (bench/peers/: one mixer per actor, NumberKeyframeTracks on
morphTargetInfluences, ``crossFadeTo`` for each new mouth shape), installed
with npm into a temporary folder, and both figures are printed side by side
with their ratio.

With ``--cpu`` each side is timed by its own process's CPU time over the
counted frames (node: ``process.cpuUsage``, its compiler and collector threads
included), not by wall time: on a loaded machine the time spent waiting for a
core then counts against neither.

With ``--against CHECKOUT`` another checkout's compositor module (e.g. main's,
to see what a change gains) runs the same work in the same process, frame by
frame alternately with this one, each frame timed by the thread's CPU time, so
a loaded machine slows both alike; only ``aria/actions/compositor.py`` is
taken from there (the modules it imports are this checkout's), and the two
outputs are compared every frame.

Run: .venv/bin/python bench/compositor.py [--peer] [--quick] [--cpu] [--against CHECKOUT]
The last line is ``compositor us per actor-frame: X`` (1000 actors) or, with
``--peer``, ``compositor aria/three.js worst ratio: X`` (goal: ≤ 1.0)."""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from aria.actions import compositor as this_compositor  # noqa: E402
from aria.actor import load_actor  # noqa: E402

SHAPES = ("AI", "E", "O", "U", "etc", "L", "WQ", "MBP", "FV", "rest")
FPS = 60.0
WARMUP = 1.0
SYLLABLE = 0.15         # a new mouth shape this often
CROSSFADE = 0.05        # its rise (and the last one's fall), as the lip-sync overrides give it
STAGGER = 0.002         # actors start their syllables this much apart
SECONDS = {1: 4.0, 10: 4.0, 100: 3.0, 1000: 2.0}
PEERS = Path(__file__).resolve().parent / "peers"


class Singers:
    """The workload on one compositor (``compositor``: a module with Compositor
    and Overrides): :meth:`frame` sends the mouth shapes due and composites."""

    def __init__(self, actors: int, compositor=None):
        module = compositor if compositor is not None else this_compositor
        giggio = load_actor("giggio")
        self.comp = module.Compositor(seed=1)
        self.names = [f"giggio{i}" for i in range(actors)]
        for name in self.names:
            self.comp.add_actor(name, giggio.actions, giggio.expressions)
            self.comp.execute(name, "Emocoes", "feliz", module.Overrides(time_dur=1e6), at=0.0)
        self.mouth = module.Overrides(time_in=CROSSFADE, time_dur=SYLLABLE - CROSSFADE, time_out=0.06)
        self.next_shape = [STAGGER * i for i in range(actors)]
        self.shape_index = [i % len(SHAPES) for i in range(actors)]

    def frame(self, t: float) -> np.ndarray:
        for i, name in enumerate(self.names):
            while self.next_shape[i] <= t:
                self.comp.execute(name, "Labial", SHAPES[self.shape_index[i]], self.mouth, at=self.next_shape[i])
                self.shape_index[i] = (self.shape_index[i] + 1) % len(SHAPES)
                self.next_shape[i] += SYLLABLE
        return self.comp.evaluate(t)


def measure(actors: int, seconds: float, warmup: float = WARMUP, cpu: bool = False) -> float:
    """Aria's µs per actor-frame for ``actors`` singers over ``seconds``: each
    frame's wall time summed, or with ``cpu`` the process's CPU time over all
    the counted frames (what other processes on a loaded machine cannot add to)."""
    singers = Singers(actors)
    frames = int(round((warmup + seconds) * FPS))
    elapsed = 0.0
    counted = 0
    first = int(math.ceil(warmup * FPS - 1e-9))       # the first frame with t >= warmup
    for k in range(frames):
        t = k / FPS
        if cpu and k == first:
            cpu_began = time.process_time()
        start = time.perf_counter()
        singers.frame(t)
        if t >= warmup:
            elapsed += time.perf_counter() - start
            counted += 1
    if cpu:
        elapsed = time.process_time() - cpu_began
    return elapsed / counted / actors * 1e6


def other_compositor(checkout: Path):
    """``checkout``'s aria/actions/compositor.py as a module of its own (its imports are this checkout's)."""
    spec = importlib.util.spec_from_file_location("other_compositor", checkout / "aria/actions/compositor.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module              # dataclasses look their module up
    writes, sys.dont_write_bytecode = sys.dont_write_bytecode, True    # leave the other checkout as it is
    try:
        spec.loader.exec_module(module)
    finally:
        sys.dont_write_bytecode = writes
    return module


def measure_against(other, actors: int, seconds: float, warmup: float = WARMUP) -> tuple[float, float, float]:
    """(this, other) µs per actor-frame by thread CPU time, the two run frame by
    frame alternately in this process, and the largest difference of their outputs."""
    ours, theirs = Singers(actors), Singers(actors, other)
    spent = {id(ours): 0.0, id(theirs): 0.0}
    counted, largest = 0, 0.0
    for k in range(int(round((warmup + seconds) * FPS))):
        t = k / FPS
        values = {}
        for side in ((ours, theirs) if k % 2 == 0 else (theirs, ours)):
            start = time.thread_time()
            values[id(side)] = side.frame(t)
            if t >= warmup:
                spent[id(side)] += time.thread_time() - start
        largest = max(largest, float(np.abs(values[id(ours)] - values[id(theirs)]).max()))
        counted += t >= warmup
    return spent[id(ours)] / counted / actors * 1e6, spent[id(theirs)] / counted / actors * 1e6, largest


def peer_workload(seconds: dict[int, float]) -> dict:
    """The same singer for three.js: Giggio's channels, his mouth shapes' weights,
    and looping keyframed clips standing in for breathing, blinking and the emotion."""
    giggio = load_actor("giggio")
    channels = list(giggio.expressions.channels)
    rng = np.random.default_rng(1)

    def weights(expression: str) -> dict[str, float]:
        return dict(giggio.expressions.resolve(expression).weights)

    def keyed(duration: float, rate: float, scale: dict[str, float], shape) -> list:
        times = np.arange(0.0, duration + 1e-9, 1.0 / rate)
        return [[c, times.tolist(), (w * shape(times)).tolist()] for c, w in scale.items()]

    def noise(times: np.ndarray) -> np.ndarray:
        values = rng.uniform(-1.0, 1.0, len(times))
        values[-1] = values[0]                      # loops without a jump
        return values

    def blink(times: np.ndarray) -> np.ndarray:
        return np.isin(np.round(times * 10).astype(int), (11, 31, 32)).astype(float)

    breathing = (keyed(8.0, 10.0, weights("rotx"), lambda t: 0.1 * np.sin(2 * np.pi * t / 8.0))
                 + keyed(8.0, 10.0, weights("rotz"), lambda t: 0.4 * noise(t))
                 + keyed(8.0, 10.0, weights("olho_hor"), lambda t: 3.0 * noise(t)))
    loops = [{"name": "respirar", "duration": 8.0, "tracks": breathing},
             {"name": "pisca", "duration": 4.0, "tracks": keyed(4.0, 10.0, weights("pisca"), blink)},
             {"name": "feliz", "duration": 6.0,
              "tracks": keyed(6.0, 10.0, weights("feliz"), lambda t: 1.0 + 0.7 * noise(t))}]
    shapes = []
    for name in SHAPES:
        scale = weights(name) or {"ahh": 0.0}       # "rest" moves nothing: a track at 0
        shapes.append({"name": name, "duration": 1.0,
                       "tracks": [[c, [0.0, 1.0], [w, w]] for c, w in scale.items()]})
    return {"channels": channels, "fps": FPS, "warmup": WARMUP, "seconds": {str(n): s for n, s in seconds.items()},
            "counts": list(seconds), "syllable": SYLLABLE, "crossfade": CROSSFADE, "stagger": STAGGER,
            "loops": loops, "shapes": shapes}


class Peer:
    """three.js installed into a temporary folder; :meth:`measure` runs one actor count in a fresh node."""

    def __init__(self, folder: Path, node: str):
        self.folder, self.node = folder, node

    @classmethod
    def install(cls, folder: Path) -> "Peer | None":
        node, npm = shutil.which("node"), shutil.which("npm")
        if node is None or npm is None:
            print("peer: node or npm not found, three.js not measured", flush=True)
            return None
        for name in ("package.json", "three_mixer.mjs"):
            shutil.copy(PEERS / name, folder / name)
        installed = subprocess.run([npm, "install", "--no-audit", "--no-fund", "--loglevel=error"],
                                   cwd=folder, capture_output=True, text=True)
        if installed.returncode != 0:
            print(f"peer: npm install failed: {installed.stderr.strip().splitlines()[-1:]}", flush=True)
            return None
        version = json.loads((folder / "node_modules/three/package.json").read_text())["version"]
        node_version = subprocess.run([node, "--version"], capture_output=True, text=True).stdout.strip()
        print(f"peer: three.js {version} (r{version.split('.')[1]}) on node {node_version}", flush=True)
        return cls(folder, node)

    def measure(self, actors: int, seconds: float, cpu: bool = False) -> float:
        work = self.folder / "workload.json"
        work.write_text(json.dumps(peer_workload({actors: seconds}) | {"clock": "cpu" if cpu else "wall"}))
        ran = subprocess.run([self.node, "three_mixer.mjs", str(work)], cwd=self.folder,
                             capture_output=True, text=True, check=True)
        return json.loads(ran.stdout.splitlines()[-1])["us_per_actor_frame"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--peer", action="store_true", help="also run three.js's AnimationMixer (needs node and npm)")
    parser.add_argument("--quick", action="store_true", help="a quarter of the frames")
    parser.add_argument("--repeat", type=int, default=2,
                        help="runs of each side per actor count, alternating; the best of each is shown "
                             "(other processes on a shared machine only ever add time)")
    parser.add_argument("--cpu", action="store_true",
                        help="time each side by its process's CPU time over the counted frames instead of "
                             "summing each frame's wall time (on a loaded machine, waiting for a core is not "
                             "counted against either side)")
    parser.add_argument("--against", type=Path, metavar="CHECKOUT",
                        help="also run CHECKOUT's aria/actions/compositor.py, frame by frame alternately with "
                             "this one in one process, and print both and their ratio")
    args = parser.parse_args(argv)
    seconds = {n: s / 4 if args.quick else s for n, s in SECONDS.items()}
    if args.against is not None:
        if not (args.against / "aria/actions/compositor.py").is_file():
            parser.error(f"{args.against}: no aria/actions/compositor.py there")
        return compare(other_compositor(args.against), args.against, seconds)
    with tempfile.TemporaryDirectory(prefix="aria-peer-") as tmp:
        peer = Peer.install(Path(tmp)) if args.peer else None
        print(f"{FPS:g} fps, {WARMUP:g} s warm-up, best of {args.repeat} runs each, "
              f"{'CPU time' if args.cpu else 'wall time'}", flush=True)
        rows = []
        with threadpool_limits(1):
            for actors, span in seconds.items():
                ours, theirs = [], []
                for _ in range(max(1, args.repeat)):
                    if peer is not None:
                        theirs.append(peer.measure(actors, span, args.cpu))
                    ours.append(measure(actors, span, cpu=args.cpu))
                us = min(ours)
                line = (f"{actors:>5} actors: aria {us:8.2f} us per actor-frame "
                        f"({us * actors / 1000:.3f} ms per frame)")
                if theirs:
                    line += f" | three.js {min(theirs):7.2f} | aria/three.js {us / min(theirs):6.2f}"
                rows.append((actors, us, min(theirs) if theirs else None))
                print(line, flush=True)
    if peer is not None:
        print(f"compositor aria/three.js worst ratio: {max(us / th for _, us, th in rows):.2f}")
    else:
        print(f"compositor us per actor-frame: {rows[-1][1]:.2f}")
    return 0


def compare(other, checkout: Path, seconds: dict[int, float]) -> int:
    print(f"{FPS:g} fps, {WARMUP:g} s warm-up, this checkout and {checkout}'s compositor frame by frame "
          "alternately, thread CPU time", flush=True)
    ratios = []
    with threadpool_limits(1):
        for actors, span in seconds.items():
            ours, theirs, largest = measure_against(other, actors, span)
            ratios.append(ours / theirs)
            print(f"{actors:>5} actors: this {ours:8.2f} us per actor-frame | {checkout} {theirs:8.2f} | "
                  f"this/that {ours / theirs:5.2f} | outputs differ by {largest:.1e} at most", flush=True)
    print(f"compositor this/other worst ratio: {max(ratios):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
