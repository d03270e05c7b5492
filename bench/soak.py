#!/usr/bin/env python3
"""Kiosk soak: ``aria perform --kiosk`` through a simulated season on a
virtual clock (no window), with scripted visitors — simulated and recorded
batons, taps, a device baton unplugged and plugged back in mid-piece, IFP
clients connecting and dropping — arriving at random (seeded).

    .venv/bin/python bench/soak.py                 # 7 days of 12 opening hours
    .venv/bin/python bench/soak.py --quick         # 1 day of 2 hours
    .venv/bin/python bench/soak.py --days 2 --hours 6 --visitors 3 --plot out/soak.png
    .venv/bin/python bench/soak.py --plot docs/kiosk-soak.png     # the figure in docs/kiosk.md (45 min here)

What is simulated, exactly (printed at the start): every opening hour has
its visitors (Poisson arrivals, ``--visitors`` an hour), each conducting
for ``--stay`` seconds (20–45), stepped frame by frame at ``--fps``; everything else in the hour
(the wait after a visitor walks away, the bow, the attract loop, the
waiting stage) is stepped at ``--idle-fps`` frames a simulated second. The
same kiosk code runs either way (productions, conductor, state machine, IFP
server thread, device runner); the larger steps only compute fewer frames.
Frames are computed, not drawn (no GL): frame time is the show's step plus
the kiosk's work. The hour's p99 is over a probe: the first ``--probe``
seconds of an attract loop near the hour's end at the full rate, the same
frames every hour (an hour ending with a visitor on stage has none: nan),
timed ``--repeats`` times (forked copies of the kiosk, the same frames).

Per simulated hour: RSS, open file descriptors, threads, the probe's p99
frame time (wall; the frame thread's CPU time, which leaves out what other
processes on a shared machine take; and "best": the p99 of each frame's
least CPU time over the repeats, which leaves out the moments the machine
ran the same work slower), the CPU p99 of the visitors' frames, what the
probe's slowest 1 % of frames were doing, a reference workload's CPU time,
and the musical-clock drift (the beat the attract replay reaches 20 s
into each loop, against the first loop's). Goals: RSS growth ≤ 5 % after the
first hour, descriptors and threads flat, no exceptions, p99 flat within
10 % hour to hour. The last line is
``soak N days: RSS growth X %, fds +N, threads +N, exceptions N``."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aria.performing.soak import HourRecord, Season, p99_by_day, summary_line  # noqa: E402

HEADER = f"{'day':>3} {'hour':>4} {'visitors':>8} {'frames':>7} {'RSS MB':>7} {'fds':>4} {'threads':>7} " \
         f"{'p99 ms':>7} {'cpu p99':>7} {'best p99':>8} {'perf p99':>8} {'drift beats':>11} {'exc':>4} " \
         f"{'wall s':>7} {'ref ms':>6} {'calls p99':>9}  slowest 1 % of the probe's frames"


def row(r: HourRecord) -> str:
    return (f"{r.day:>3} {r.hour:>4} {r.visitors:>8} {r.frames:>7} {r.rss_mb:>7.1f} {r.fds:>4} {r.threads:>7} "
            f"{r.p99_ms:>7.2f} {r.cpu_p99_ms:>7.2f} {r.best_p99_ms:>8.2f} {r.performing_p99_ms:>8.2f} "
            f"{r.drift_beats:>11.2e} {r.exceptions:>4} {r.seconds:>7.1f} {r.reference_ms:>6.3f} {r.calls_p99:>9.0f}  {r.slow_frames}")


def plot(records: list[HourRecord], path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    hours = [i + 1 for i in range(len(records))]
    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    axes[0].plot(hours, [r.rss_mb for r in records], color="tab:blue")
    axes[0].set_ylabel("RSS MB")
    axes[1].plot(hours, [r.fds for r in records], label="fds", color="tab:green")
    axes[1].plot(hours, [r.threads for r in records], label="threads", color="tab:orange")
    axes[1].legend(loc="upper right")
    axes[1].set_ylabel("count")
    axes[2].plot(hours, [r.p99_ms for r in records], color="tab:red", label="wall")
    axes[2].plot(hours, [r.cpu_p99_ms for r in records], color="tab:brown", label="frame thread CPU")
    axes[2].plot(hours, [r.best_p99_ms for r in records], color="black", label="CPU, each frame's best of the repeats")
    axes[2].set_yscale("log")
    axes[2].legend(loc="upper right")
    axes[2].set_ylabel("p99 frame ms")
    axes[3].plot(hours, [r.visitors for r in records], drawstyle="steps-mid", color="tab:purple")
    axes[3].set_ylabel("visitors")
    axes[3].set_xlabel("simulated opening hour")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--days", type=int, default=7)
    ap.add_argument("--hours", type=float, default=12.0, help="opening hours a day (default 12)")
    ap.add_argument("--quick", action="store_true", help="1 day of 2 hours")
    ap.add_argument("--visitors", type=float, default=0.5, help="visitors an hour on average (default 0.5)")
    ap.add_argument("--stay", type=float, nargs=2, default=(20.0, 45.0), metavar=("MIN", "MAX"),
                    help="seconds a visitor conducts, uniform (default 20 45)")
    ap.add_argument("--fps", type=float, default=30.0, help="frame rate while a visitor conducts (default 30)")
    ap.add_argument("--idle-fps", type=float, default=0.05,
                    help="frames a simulated second the rest of the time (default 0.05)")
    ap.add_argument("--probe", type=float, default=60.0,
                    help="seconds at the end of each hour stepped at the full rate for its p99 (default 60)")
    ap.add_argument("--repeats", type=int, default=3,
                    help="the probe minute timed this many times, forked copies of the kiosk (default 3)")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--plot", type=Path, default=Path("out/soak.png"), help="the PNG plot (default out/soak.png)")
    args = ap.parse_args()
    if args.quick:
        args.days, args.hours = 1, 2.0
    season = Season(days=args.days, hours=args.hours, visitors_per_hour=args.visitors, fps=args.fps,
                    idle_fps=args.idle_fps, seed=args.seed, stay=tuple(args.stay), probe=args.probe,
                    repeats=args.repeats)
    print(f"simulated: {args.days} days x {args.hours:g} opening hours on a virtual clock; visitors "
          f"~{args.visitors:g}/hour (seed {args.seed}), each conducting {args.stay[0]:g}-{args.stay[1]:g} s at "
          f"{args.fps:g} fps; the rest "
          f"of each hour (walk-away wait, bow, attract loop) at {args.idle_fps:g} frames/simulated s, but its "
          f"first {args.probe:g} s of an attract loop near its end at {args.fps:g} fps (the hour's p99; best p99: "
          f"each of those frames' least CPU time over {args.repeats} runs of the same frames); frames computed, "
          f"not drawn", flush=True)
    print(HEADER, flush=True)
    began = time.perf_counter()
    stopping = []       # SIGTERM or Ctrl-C: the table, the plot and the summary of the hours done
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(True))
    try:
        records = season.run(report=lambda r: print(row(r), flush=True), stop=lambda: bool(stopping))
    except KeyboardInterrupt:
        records = season.records
    if len(records) < args.days * args.hours:
        done = len(records) / max(args.hours, 1)
        print(f"stopped early: {len(records)} of {args.days * args.hours:g} simulated hours")
        args.days = done
    print(f"wall time {time.perf_counter() - began:.0f} s for {sum(r.frames for r in records)} frames, "
          f"{sum(r.visitors for r in records)} visitors; "
          f"clock drift at most {max(r.drift_beats for r in records):.1e} beats")
    for what, field in (("p99", "p99_ms"), ("cpu p99", "cpu_p99_ms"), ("best p99", "best_p99_ms"),
                        ("visitors' cpu p99", "performing_p99_ms"), ("calls p99", "calls_p99")):
        hourly = [getattr(r, field) for r in records[1:] or records]
        hourly = [v for v in hourly if v == v] or [math.nan]
        steps = [abs(b - a) / a * 100 for a, b in zip(hourly, hourly[1:]) if a > 0]
        by_day = p99_by_day(records, field=field)
        unit = "" if field == "calls_p99" else " ms"
        print(f"{what}: hourly {min(hourly):.2f}-{max(hourly):.2f}{unit}, largest hour-to-hour change "
              f"{max(steps, default=0):.0f} %; trend (median of each day's hours): first day {by_day[0]:.2f}{unit}, "
              f"last day {by_day[-1]:.2f}{unit}, ratio {by_day[-1] / by_day[0]:.2f}")
    plot(records, args.plot, f"kiosk soak: {args.days:g} days x {args.hours:g} h (simulated)")
    print(f"plot: {args.plot}")
    print(summary_line(records, args.days if args.hours >= 12 or args.days > 1 else args.hours / 12))
    return 0


if __name__ == "__main__":
    sys.exit(main())
