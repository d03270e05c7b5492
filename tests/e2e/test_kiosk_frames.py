"""A kiosk frame does the same work whatever happens in it: building the
next production, collecting the last one, writing the state file and the
collector's own runs happen between frames, not inside the frame of a
visitor's start, a bow or an attract restart (together 15–16 ms of CPU
against a frame's 2–3 ms, in the frame a visitor sees first)."""

from __future__ import annotations

import gc

from aria.performing.production import Production
from aria.performing.soak import HeadlessKiosk, Visitor
from aria.performing.watchdog import StateFile


def test_no_collection_loading_or_writing_inside_a_frame(monkeypatch):
    kiosk = HeadlessKiosk(idle=0.5, ifp=True)
    inside: dict[str, int] = {"built": 0, "written": 0}
    built_between = [0]
    build, write = Production.__init__, StateFile.write

    def counted_build(self, *args, **kwargs):
        if kiosk._in_frame:
            inside["built"] += 1
        else:
            built_between[0] += 1
        build(self, *args, **kwargs)

    def counted_write(self):
        inside["written"] += kiosk._in_frame
        write(self)

    monkeypatch.setattr(Production, "__init__", counted_build)
    monkeypatch.setattr(StateFile, "write", counted_write)
    try:
        assert not gc.isenabled()      # the kiosk's loop runs the collector between frames
        assert kiosk.run_until(lambda: kiosk.kiosk.state == "attract", 10.0, 60.0)
        kiosk.run_for(1.0, 10.0)
        states: list[str] = []
        kiosk.kiosk.on_state.append(lambda state, t: states.append(state))
        kinds = ("simulated", "recorded", "tap", "device")
        for i in range(8):
            v = Visitor(0.0, kinds[i % 4], stay=2.5, seed=300 + i, unplug=0.8 if i % 4 == 3 else None,
                        unplugged=0.3, ifp_clients=i % 3)
            kiosk.visit(v, fps=10.0, away_fps=2.0)
        kiosk.run_for(80.0, 10.0)                     # an attract loop ends and starts again
        assert states.count("performing") == 8 and states.count("bow") == 8, states
        assert states.count("attract") >= 9, states
        assert kiosk.collections_in_frames == 0
        assert inside == {"built": 0, "written": 0}, inside
        # every change of state put on stage a production built before it, between frames
        assert built_between[0] >= states.count("performing") + states.count("attract")
        assert kiosk.exceptions == 0, kiosk.last_exception
        # the young generation was still collected, between frames, by the collector's counts
        assert gc.get_count()[0] < gc.get_threshold()[0]
    finally:
        kiosk.close()
    assert gc.isenabled()


def test_a_frame_late_in_the_attract_loop_does_the_work_of_an_early_one():
    """Counted, not timed: the Python calls of each frame of an attract loop.
    The clock's ``time_of`` walked every segment since the start, so the
    frames that schedule (notes, cues, singing) cost more with every beat:
    late in the loop they made the p99, and an hour's p99 depended on which
    part of the loop its minute fell in."""
    import cProfile
    import pstats

    import numpy as np

    kiosk = HeadlessKiosk(idle=0.5)
    try:
        assert kiosk.run_until(lambda: kiosk.kiosk.state == "attract", 10.0, 60.0)
        start = kiosk.kiosk.since
        calls: list[tuple[float, int]] = []
        while kiosk.clock.t - start < 62.0:
            profile = cProfile.Profile()
            profile.enable()
            kiosk.step(0.1)
            profile.disable()
            calls.append((kiosk.clock.t - start, sum(s[1] for s in pstats.Stats(profile).stats.values())))
        assert kiosk.kiosk.state == "attract" and kiosk.kiosk.since == start
        early = [n for t, n in calls if 5.0 <= t < 20.0]
        late = [n for t, n in calls if 45.0 <= t < 60.0]
        # the busiest frames (a beat, a note scheduled) late and early: within 10 %
        # (with the old walk over the segments: 2960 calls late against 2260 early)
        late_top, early_top = np.percentile(late, 95), np.percentile(early, 95)
        assert late_top < 1.1 * early_top, (early_top, late_top)
    finally:
        kiosk.close()
