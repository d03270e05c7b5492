"""A kiosk frame does the same work whatever happens in it: building the
next production, collecting the last one, writing the state file and the
collector's own runs happen between frames, not inside the frame of a
visitor's start, a bow or an attract restart (each cost ~15 ms against a
frame's 2–3 ms, and decided the hour's p99)."""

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
