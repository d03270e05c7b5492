"""The kiosk over many visitors, on a virtual clock (no window): nothing a
visitor leaves behind stays, the soak harness's short version keeps memory,
file descriptors and threads flat."""

from __future__ import annotations

import dataclasses
import gc
import tracemalloc
import weakref

import numpy as np

from aria.performing.soak import HeadlessKiosk, Season, Visitor, p99_by_day, summary_line


def _visitors(n: int, first_seed: int) -> list[Visitor]:
    kinds = ("simulated", "recorded", "tap", "device")
    return [Visitor(0.0, kinds[i % 4], stay=2.5, seed=first_seed + i,
                    unplug=0.8 if kinds[i % 4] == "device" else None, unplugged=0.3) for i in range(n)]


def test_a_hundred_visitors_leave_nothing_behind():
    kiosk = HeadlessKiosk(idle=0.5)
    try:
        gone: list[weakref.ref] = []

        def visit(v: Visitor) -> weakref.ref:
            seen = []

            def watch() -> None:
                if kiosk.kiosk.state == "performing" and not seen:
                    seen.append(weakref.ref(kiosk.live.production))
            kiosk.visit(v, fps=2.0, away_fps=0.5, on_frame=watch)
            assert kiosk.kiosk.state == "attract" and seen
            return seen[0]

        for v in _visitors(4, 1):                      # warm-up: caches filled, first loops done
            visit(v)
        tracemalloc.start(1)
        for v in _visitors(4, 50):                     # the production on stage now is traced too
            visit(v)
        kiosk.clear_frame_times()                      # the harness's own bounded buffers
        gc.collect()
        before = tracemalloc.take_snapshot()
        visitors = kiosk.kiosk.visitors
        for v in _visitors(100, 100):
            gone.append(visit(v))
        kiosk.clear_frame_times()
        gc.collect()
        after = tracemalloc.take_snapshot()
        tracemalloc.stop()
        grown = sorted(after.compare_to(before, "lineno"), key=lambda s: -s.size_diff)
        total = sum(s.size_diff for s in grown)
        top = "\n".join(str(s) for s in grown[:8])
        # the 100 visitors' productions (show, compositor, conductor, player) are all freed …
        alive = sum(r() is not None for r in gone)
        assert alive <= 1, f"{alive} of 100 visitors' productions still alive"
        # … and the heap is where it was, give or take 640 bytes a visitor
        assert total < 64_000, f"the heap grew {total} bytes over 100 visitors:\n{top}"
        assert kiosk.kiosk.visitors - visitors == 100
        assert kiosk.exceptions == 0, kiosk.last_exception
        # the device visitors' baton was lost and came back every time
        stats = kiosk.baton.stats
        assert stats.losses >= 25 and stats.reconnects >= 25, stats
    finally:
        kiosk.close()


def test_short_soak_stays_flat():
    """The soak harness's short version: two simulated hours with visitors
    (IFP clients among them), memory, descriptors and threads per hour."""
    season = Season(days=1, hours=2, visitors_per_hour=3, idle=5.0, fps=10.0, idle_fps=0.02, seed=7,
                    stay=(3.0, 5.0))
    records = season.run()
    line = summary_line(records, 2 / 12)
    assert len(records) == 2 and sum(r.visitors for r in records) >= 2, records
    assert records[-1].fds == records[0].fds, records
    assert records[-1].threads == records[0].threads, records
    assert (records[-1].rss_mb - records[0].rss_mb) / records[0].rss_mb < 0.05, records
    assert sum(r.exceptions for r in records) == 0
    assert all(r.drift_beats < 1e-6 for r in records), records
    assert line.startswith("soak 0.166667 days: RSS growth"), line
    # each hour ends with its probe minute at the full rate: 60 s × 10 fps timed frames, a p99 per hour
    assert all(r.p99_ms > 0 for r in records), records
    assert p99_by_day(records) == [float(np.median([r.p99_ms for r in records]))]


def test_the_beat_does_not_move_after_days_of_uptime():
    """The soak found it: 20 s into the attract replay the beat was 1.7e-3
    beats off after 34 simulated hours (5.7e-3 at 8 s): at absolute times of
    ~1e5 s the ictus detector's 1e-12 s tolerances vanished and samples on a
    window's edge fell in or out by rounding alone."""
    import dataclasses

    from aria.intelligence.devices.log import read_log
    from aria.intelligence.devices.log import shifted_to_zero
    from aria.intelligence.conductor.meter import recorded_rule
    from aria.performing.production import DEFAULT_LOG, Production, conducted_clock
    events = [e for e in shifted_to_zero(read_log(DEFAULT_LOG).events) if e.t < 25.0]
    settings = Production(None, beat_rule=recorded_rule(read_log(DEFAULT_LOG).header)).settings
    start = conducted_clock(events, settings)
    for uptime in (123_456.7, 302_400.0, 3_888_000.0):      # a day and a half, a week, a season of 12 h days
        later = conducted_clock([dataclasses.replace(e, t=e.t + uptime) for e in events], settings)
        for t in (8.0, 20.0):
            assert abs(later.beat_at(uptime + t) - start.beat_at(t)) < 1e-6, (uptime, t)


def test_the_attract_minute_costs_the_same_work_after_visitors_and_hours():
    """What a quiet machine's soak could not settle (its hourly p99 rose over
    four simulated days): whether the kiosk's own work per frame grows with
    uptime. Counted, not timed, so the machine's load cannot blur it: the
    Python calls of the first 20 s of an attract loop at 10 fps, and the
    objects the collector tracks, after warm-up and again after ten more
    visitors and two idle stretches."""
    import cProfile
    import pstats

    kiosk = HeadlessKiosk(idle=0.5, ifp=True)

    def attract_calls() -> int:
        assert kiosk.run_until(lambda: kiosk.kiosk.state == "attract", 10.0, 120.0)
        profile = cProfile.Profile()
        profile.enable()
        kiosk.run_for(20.0, 10.0)
        profile.disable()
        return sum(stat[1] for stat in pstats.Stats(profile).stats.values())

    try:
        for v in _visitors(4, 1):
            kiosk.visit(v, fps=2.0, away_fps=0.5)
        before = attract_calls()
        gc.collect()
        tracked = len(gc.get_objects())
        for i, v in enumerate(_visitors(10, 20)):
            if i % 5 == 4:
                kiosk.run_for(600.0, 0.1)                  # ten minutes with nobody there
            # each visit ends as the attract loop begins again: both counts start there
            kiosk.visit(dataclasses.replace(v, ifp_clients=i % 3), fps=2.0, away_fps=0.5)
        after = attract_calls()
        gc.collect()
        # both counts start on the attract loop's first frame, so only work that
        # grew with uptime (a hook, a history walked per frame) moves the count;
        # 1 % leaves room for a trigger landing a frame earlier or later
        assert abs(after - before) / before < 0.01, (before, after)
        # a production left alive is tens of thousands of objects; 200 a visitor
        # is what the bounded histories (state changes, recent lines) may still hold
        assert len(gc.get_objects()) - tracked < 10 * 200, (tracked, len(gc.get_objects()))
        assert kiosk.exceptions == 0, kiosk.last_exception
    finally:
        kiosk.close()
