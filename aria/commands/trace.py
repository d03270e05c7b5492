"""``aria trace ACTOR``: an animator's view of the layers — run and stop actions
at chosen times and see every channel, frame by frame, as CSV and a plot."""

from __future__ import annotations

import argparse
import csv
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aria.actions.compositor import Compositor, UnknownAction, UnknownGroup
from aria.actor import ActorDefinition, load_actor
from aria.commands.arguments import FINITE, SEED, writable_file
from aria.limits import MAX_TRACE_FRAMES

NAME = "trace"
HELP = "composite an actor's actions over time and write every channel as CSV and a plot"


@dataclass(frozen=True)
class Timed:
    group: str
    name: str
    time: float


def _timed(text: str, need_time: bool) -> Timed:
    target, at, when = text.partition("@")
    group, slash, action = target.partition("/")
    if not slash or not group or not action:
        raise argparse.ArgumentTypeError(f"{text!r}: expected GROUP/ACTION{'@T' if need_time else '[@T]'}")
    if need_time and not at:
        raise argparse.ArgumentTypeError(f"{text!r}: expected GROUP/ACTION@T")
    try:
        time = float(when) if at else 0.0
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: time {when!r} is not a number") from None
    if not math.isfinite(time) or time < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: time must be a non-negative number")
    return Timed(group, action, time)


def _run_arg(text: str) -> Timed:
    return _timed(text, need_time=False)


def _stop_arg(text: str) -> Timed:
    return _timed(text, need_time=True)


def _transparency_arg(text: str) -> tuple[str, float, float]:
    group, eq, rest = text.partition("=")
    value, at, when = rest.partition("@")
    try:
        t = float(value)
        time = float(when) if at else 0.0
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected GROUP=T[@TIME] with numbers") from None
    if not eq or not group or not 0.0 <= t <= 1.0 or time < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected GROUP=T[@TIME], T in [0, 1]")
    return group, t, time


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("actor", metavar="ACTOR", help="a name under actors/ or an actor folder")
    parser.add_argument("--actions", metavar="FILE", help="use this action file instead of the actor's own")
    parser.add_argument("--run", metavar="GROUP/ACTION[@T]", action="append", type=_run_arg, default=[],
                        help="start an action at T seconds (default 0); repeatable")
    parser.add_argument("--stop", metavar="GROUP/ACTION@T", action="append", type=_stop_arg, default=[],
                        help="stop an action at T seconds; repeatable")
    parser.add_argument("--transparency", metavar="GROUP=T[@TIME]", action="append", type=_transparency_arg,
                        default=[], help="set a group's transparency (0 opaque .. 1 no influence); repeatable")
    parser.add_argument("--no-defaults", action="store_true", help="do not start the groups' default actions")
    parser.add_argument("--seconds", type=FINITE, default=10.0, help="length of the trace (default 10)")
    parser.add_argument("--fps", type=FINITE, default=30.0, help="frames per second (default 30)")
    parser.add_argument("--seed", type=SEED, default=None, help="seed for noise and impulses (reproducible runs)")
    parser.add_argument("--csv", type=writable_file, metavar="FILE", help="write t and every channel per frame")
    parser.add_argument("--png", type=writable_file, metavar="FILE", help="plot the channels that moved")


def trace(actor: ActorDefinition, runs: list[Timed], stops: list[Timed],
          transparencies: list[tuple[str, float, float]], seconds: float, fps: float,
          seed: int | None, defaults: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Composite ``actor`` at t = k/fps; returns (times, values[frames, channels])."""
    compositor = Compositor(seed=seed)
    compositor.add_actor(actor.name, actor.actions, actor.expressions, start_defaults=defaults)
    for run in runs:
        compositor.execute(actor.name, run.group, run.name, at=run.time)
    for stop in stops:
        compositor.stop_action(actor.name, stop.group, stop.name, at=stop.time)
    for group, value, time in transparencies:
        compositor.set_transparency(actor.name, group, value, at=time)
    frames = max(1, int(round(seconds * fps)))
    times = np.arange(frames) / fps
    values = np.empty((frames, len(actor.channels)))
    for k, t in enumerate(times):
        values[k] = compositor.actor_vector(compositor.evaluate(float(t)), actor.name)
    return times, values


def write_csv(path: str | Path, channels: tuple[str, ...], times: np.ndarray, values: np.ndarray) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as out:
        writer = csv.writer(out)
        writer.writerow(("t",) + tuple(channels))
        for t, row in zip(times, values):
            writer.writerow([f"{t:.6f}"] + [f"{v:.6g}" for v in row])


def moved_channels(values: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    return np.nonzero(np.ptp(values, axis=0) > tolerance)[0] if len(values) else np.zeros(0, int)


def write_png(path: str | Path, title: str, channels: tuple[str, ...], times: np.ndarray,
              values: np.ndarray) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    moved = moved_channels(values)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = max(1, len(moved))
    fig, axes = plt.subplots(rows, 1, figsize=(10, 1.2 + 1.1 * rows), sharex=True, squeeze=False)
    if not len(moved):
        axes[0, 0].text(0.5, 0.5, "no channel moved", ha="center", va="center", transform=axes[0, 0].transAxes)
    for ax, c in zip(axes[:, 0], moved):
        ax.plot(times, values[:, c], lw=1.3, color="#1f5f99")
        ax.axhline(0.0, color="#999999", lw=0.6)
        ax.set_ylabel(channels[c], rotation=0, ha="right", va="center", fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("seconds")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    if not (args.fps > 0 and math.isfinite(args.fps)):
        print("aria trace: --fps must be a positive number", file=sys.stderr)
        return 2
    if not (args.seconds > 0 and math.isfinite(args.seconds)):
        print("aria trace: --seconds must be a positive number", file=sys.stderr)
        return 2
    if args.seconds * args.fps > MAX_TRACE_FRAMES:     # frames × channels floats are held in memory
        print(f"aria trace: --seconds × --fps must be at most {MAX_TRACE_FRAMES} frames, "
              f"got {args.seconds * args.fps:.0f}", file=sys.stderr)
        return 2
    actor = load_actor(args.actor, args.actions)
    try:
        times, values = trace(actor, args.run, args.stop, args.transparency, args.seconds, args.fps,
                              args.seed, defaults=not args.no_defaults)
    except UnknownGroup as exc:       # a name the file does not have: the argument is wrong (2)
        groups = " ".join(g.name for g in actor.actions.groups)
        print(f"aria trace: {actor.actions_path}: no action group {exc.args[0]!r} (groups: {groups})",
              file=sys.stderr)
        return 2
    except UnknownAction as exc:
        group = next((r.group for r in [*args.run, *args.stop] if r.name == exc.args[0]), None)
        names = " ".join(actor.actions.action_names_of(group))
        print(f"aria trace: {actor.actions_path}: no action {exc.args[0]!r} in {group} (actions: {names})",
              file=sys.stderr)
        return 2
    channels = actor.channels.names
    if args.csv:
        write_csv(args.csv, channels, times, values)
    if args.png:
        runs = ", ".join(f"{r.group}/{r.name}@{r.time:g}" for r in args.run) or "defaults only"
        write_png(args.png, f"{actor.name}: {runs}", channels, times, values)
    moved = moved_channels(values)
    print(f"{actor.name}: {len(times)} frames at {args.fps:g} fps; {len(moved)} channels moved")
    for c in moved:
        column = values[:, c]
        print(f"  {channels[c]:<16} min {column.min():+.3f} at {times[column.argmin()]:.2f}s"
              f"   max {column.max():+.3f} at {times[column.argmax()]:.2f}s")
    return 0
