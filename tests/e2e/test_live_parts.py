"""The parts of a live performance without a window: a device thread that
crashes is restarted by the supervisor and the conductor keeps getting its
events; the router hands a new production the visitor's last seconds."""

from __future__ import annotations

import time

from aria.intelligence.devices.base import Adapter
from aria.intelligence.devices.events import Event
from aria.performing.baton import Baton
from aria.performing.live import LiveOptions, LiveShow


class Flaky(Adapter):
    """Samples a baton at rest; its first read after opening crashes with a bug (not DeviceLost)."""

    kind = "test"

    def __init__(self, clock):
        super().__init__("flaky", clock)
        self.opens = 0
        self.crashed = False

    def open(self) -> None:
        self.opens += 1

    def read(self, timeout: float) -> list[Event]:
        time.sleep(0.01)
        if not self.crashed:
            self.crashed = True
            raise ZeroDivisionError("a bug in the adapter")
        return [self._event("sample", {"pos": [0.0, 0.0, 0.4]})]

    def close(self) -> None:
        pass


def test_a_crashed_device_thread_is_restarted(e2e_cache, tmp_path):
    record = tmp_path / "rec.jsonl"
    live = LiveShow(None, Baton("test", "device"), LiveOptions(audio=False, record=record))
    adapter = Flaky(live.clock.now)
    live.baton.adapter = adapter
    live.supervisor.initial_delay = 0.05
    try:
        live.start_parts()
        deadline = time.monotonic() + 10
        while live.router.events < 5 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert live.router.events >= 5, "events flow again after the crash"
        (state,) = live.supervisor.states()
        assert state.crashes == 1 and state.starts == 2 and "ZeroDivisionError" in state.last_error
        live.production.show.step(live.clock.now())          # the show steps on meanwhile
    finally:
        live.close()
    lines = record.read_text().splitlines()
    assert len(lines) >= 6, "every event recorded through the hub"


def test_a_new_production_sees_the_visitors_last_seconds(e2e_cache):
    live = LiveShow(None, Baton("test", "window"), LiveOptions(audio=False))
    try:
        from aria.intelligence.conductor.simulate import Conducting, simulate
        sim = simulate(Conducting(bpm=90, bars=1, rest=0.3, seed=4))
        prep_end = 0.3 + 60 / 90 + 0.4          # the preparation and a little more
        for t, pos in zip(sim.t, sim.pos):
            if t > prep_end:
                break
            live.router.handle(Event(float(t), "baton", "sample", {"pos": [float(v) for v in pos]}))
        first = live.production
        assert first.conductor.follower.preparations, "the first production saw the preparation"
        fresh = live.new_production(conducted=True)
        live.play(fresh, replay_recent=True)
        assert fresh is not first and fresh.conductor.follower.preparations, "replayed to the new one"
        assert fresh.show is not first.show
    finally:
        live.close()


def test_the_ifp_server_is_started_again_when_it_dies(e2e_cache):
    from aria.ifp.client import Client
    live = LiveShow(None, Baton("test", "window"), LiveOptions(audio=False, ifp=True, ifp_port=0))
    live.supervisor.initial_delay = 0.05
    try:
        live.start_parts()
        first = live.ifp
        with Client("127.0.0.1", first.port) as client:
            assert client.actors() == ["Giggio", "Valquiria"]
        first.stop()                                   # the server's thread ends (as a crash would)
        deadline = time.monotonic() + 10
        while live.ifp is first and time.monotonic() < deadline:
            time.sleep(0.05)
        assert live.ifp is not first, "a new server thread"
        with Client("127.0.0.1", live.ifp.port) as client:
            assert client.actors() == ["Giggio", "Valquiria"]
        state = next(s for s in live.supervisor.states() if s.name == "ifp")
        assert state.crashes == 1 and "IFP server stopped" in state.last_error
    finally:
        live.close()


class VirtualClock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


def test_kiosk_back_to_the_start_after_a_performance_then_the_attract_loop(e2e_cache):
    """On a virtual clock, frame by frame: a visitor conducts the whole of
    Mattinata (fast), the kiosk goes back to the start, nobody comes, the
    attract loop plays the bundled log."""
    import io

    from aria.intelligence.conductor.simulate import Conducting, simulate
    from aria.performing.kiosk import Kiosk
    clock = VirtualClock()
    out = io.StringIO()
    live = LiveShow(None, Baton("test", "window"), LiveOptions(audio=False, kiosk=True, idle=4.0),
                    stream=out, clock=clock)
    try:
        live.start_parts()
        kiosk = Kiosk(live)
        # 6/8 beaten in 2 (Mattinata's 32 bars, 64 ictuses), fast: 94 dotted quarters, 141 quarters a minute
        sim = simulate(Conducting(bpm=94, meter="6/8", beats=2, bars=32, rest=0.5, seed=9, jitter=0.005))
        events = [Event(float(t) + 1.0, "baton", "sample", {"pos": [float(v) for v in p]})
                  for t, p in zip(sim.t, sim.pos)]
        performed = None
        k = 0
        fps = 30
        for i in range(int(62 * fps)):
            clock.t = t = i / fps
            while k < len(events) and events[k].t <= t:
                live.hub.handle(events[k])
                k += 1
            frame = live.production.show.step(t)
            kiosk.tick(frame)
            if kiosk.state == "performing":
                performed = live.production
        states = [s for _, s in kiosk.history]
        assert states[:4] == ["waiting", "performing", "waiting", "attract"], out.getvalue()
        assert "the performance has ended" in out.getvalue()
        sung = [s for s in performed.player.log if s.kind == "vowel"]
        assert len(sung) > 100 and performed.clock.beat_at(45.0) >= performed.end_beat
        attract_at = next(t for t, s in kiosk.history if s == "attract")
        assert live.production is not performed
        assert live.production.clock.beat_at(clock.t) > 4, "the attract loop's log conducts"
        assert 62 - attract_at > 6
    finally:
        live.close()


class SteppedWindow:
    """Stands in for the stage window in the frame loop: each frame steps the
    production on a virtual clock, 1/30 s later."""

    def __init__(self, live: LiveShow, clock: VirtualClock) -> None:
        self.live, self.clock = live, clock
        self.should_close = False

    def draw_frame(self) -> None:
        self.clock.t += 1 / 30
        self.live.step(self.clock.t)

    def close(self) -> None:
        self.should_close = True


def test_seconds_count_the_show_drawn_not_the_start_up(e2e_cache):
    """A loaded machine took longer to open the window and load the actors
    than the whole --seconds (perform --seconds 7 drew no frame at all)."""
    clock = VirtualClock()
    live = LiveShow(None, Baton("test", "window"), LiveOptions(audio=False, seconds=2.0),
                    stream=open("/dev/null", "w"), clock=clock)
    clock.t = 50.0                          # the start-up took 50 s on the show's clock
    live.window = SteppedWindow(live, clock)
    drawn = live.run()
    assert drawn in (60, 61) and abs(clock.t - 52.0) < 0.04     # 2 s of frames at 30 fps (float steps)


def test_the_optional_parts_start_in_order_work_and_close_once(e2e_cache):
    """IFP and VMC out asked for: the live show starts exactly those parts,
    VMC gets each actor's frames on its own port, IFP answers, and close()
    shuts both (the server refuses connections, the senders are closed)."""
    import socket

    from aria.ifp.client import Client
    from aria.performing.parts import IfpService, VmcOut

    receivers = []
    for _ in range(2):           # two neighbouring free UDP ports: Giggio's and Valquiria's
        receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        receiver.bind(("127.0.0.1", 0 if not receivers else receivers[0].getsockname()[1] + 1))
        receiver.settimeout(5)
        receivers.append(receiver)
    base = receivers[0].getsockname()[1]
    live = LiveShow(None, Baton("test", "window"),
                    LiveOptions(audio=False, ifp=True, ifp_port=0, vmc_out=("127.0.0.1", base)),
                    stream=open("/dev/null", "w"))
    try:
        live.start_parts()
        assert [type(part) for part in live.parts] == [IfpService, VmcOut]
        live.step(0.5)
        assert all(len(receiver.recv(65536)) > 0 for receiver in receivers)   # one actor per port
        port = live.ifp.port
        with Client("127.0.0.1", port) as client:
            assert client.actors() == ["Giggio", "Valquiria"]
        vmc = live.parts[1]
    finally:
        live.close()
        for receiver in receivers:
            receiver.close()
    live.close()                                        # a second close closes nothing twice
    assert all(sender._socket.fileno() == -1 for sender in vmc.senders)
    with socket.socket() as probe:
        assert probe.connect_ex(("127.0.0.1", port)) != 0
