"""The kiosk on a virtual clock, with scripted visitors: what ``bench/soak.py``
runs for a simulated season and the tests run for a few minutes.

A :class:`HeadlessKiosk` is the real :class:`~aria.performing.live.LiveShow`
in kiosk mode with no window: the same productions, router, device hub,
:class:`~aria.performing.kiosk.Kiosk` state machine and (optionally) the
IFP server, with frames stepped by hand on a :class:`VirtualClock` as fast
as the machine allows. Visitors are scripts of device events at virtual
times (:func:`season_plan`):

- **simulated** batons (the conducting simulator, seeded), **recorded** logs
  (``devices/logs/``), and **taps**, each visitor walking away after a while
  (often mid-piece); batons and taps beat the score's conducted beat
  (:class:`VisitorBeat`: Mattinata's 6/8 in 2 dotted quarters) at the
  score's tempo in it, up to 25 % faster or slower (seeded);
- a baton on a **device** plug-in that is unplugged and plugged back in mid-
  performance, read through the real :class:`DeviceRunner` (stepped on the
  frame loop, its backoff on the virtual clock);
- **IFP clients** that connect to the real server thread over TCP, ask
  something and drop (half of them without saying goodbye).

Compression (stated in every report): frames are stepped at the full frame
rate while a visitor conducts; the rest of each hour — the wait after they
walk away, the attract loop, the waiting stage — is stepped at ``idle_fps``
frames a simulated second (the same code with larger steps: every event of
the attract replay is delivered, fewer frames are computed), but for the
first minute of an attract loop near every hour's end, stepped at the full
rate: its frames give the hour's p99 frame time, the same frames every hour
(timed ``repeats`` times, in forked copies of the kiosk, for each frame's
least CPU time: what the frame costs, apart from the machine's moments)."""

from __future__ import annotations

import collections
import dataclasses
import functools
import gc
import math
import os
import random
import socket
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aria.intelligence.conductor.follower import FollowerSettings
from aria.intelligence.conductor.meter import NOTE_VALUES, BeatGrid, recorded_rule
from aria.intelligence.devices.base import Adapter, DeviceLost
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.log import read_log
from aria.performing.baton import Baton
from aria.performing.kiosk_profile import KioskProfile
from aria.performing.live import LiveOptions, LiveShow
from aria.intelligence.devices.log import shifted_to_zero
from aria.performing.production import LOGS


class VirtualClock:
    """Seconds that pass only when the harness says so."""

    def __init__(self, start: float = 0.0):
        self.t = start

    def now(self) -> float:
        return self.t


# -- visitors -------------------------------------------------------------------------
@dataclass(frozen=True)
class Visitor:
    """One visitor: arrives at ``arrival`` (seconds into the day), conducts with
    ``kind`` (simulated, recorded, tap, device) and walks away after ``stay``
    seconds; a device visitor's baton is unplugged ``unplug`` seconds in, for
    ``unplugged`` seconds. ``ifp_clients`` connect meanwhile."""

    arrival: float
    kind: str
    stay: float
    seed: int
    unplug: float | None = None
    unplugged: float = 0.0
    ifp_clients: int = 0


KINDS = ("simulated", "recorded", "tap", "device")


def day_plan(hours: float, visitors_per_hour: float, seed: int, stay: tuple[float, float] = (20.0, 75.0),
             gap: float = 45.0) -> list[Visitor]:
    """Visitors of one opening day: Poisson arrivals (seeded), at least
    ``gap`` seconds after the previous one has left."""
    rng = random.Random(seed)
    out: list[Visitor] = []
    t = 0.0
    end = hours * 3600.0
    while True:
        t += rng.expovariate(visitors_per_hour / 3600.0) if visitors_per_hour > 0 else math.inf
        if t >= end:
            return out
        kind = rng.choice(KINDS)
        length = rng.uniform(*stay)
        unplug = rng.uniform(3.0, length / 2) if kind == "device" else None
        out.append(Visitor(t, kind, length, rng.randrange(1 << 30), unplug, rng.uniform(0.5, 3.0) if unplug else 0.0,
                           ifp_clients=rng.randrange(3)))
        t += length + gap


@dataclass(frozen=True)
class VisitorBeat:
    """The beat a visitor conducts: ``per_bar`` beats a bar of ``quarters``
    quarter notes each, ``bpm`` of them a minute (the score's tempo in them);
    each visitor takes it :data:`TEMPO_SPREAD` faster or slower."""

    bpm: float = 100.0
    per_bar: int = 4
    quarters: float = 1.0


TEMPO_SPREAD = 0.25     # a visitor's tempo: the score's, up to this fraction faster or slower
UNMARKED_BPM = 100.0    # quarter notes a minute of a score with no tempo mark


def visitor_beat(settings: FollowerSettings) -> VisitorBeat:
    """What a visitor beats for a production's follower ``settings``: its
    grid's first conducted beat (Mattinata's 6/8: 2 dotted quarters a bar)
    at the score's tempo in those beats (its prior); no grid, 4/4 quarters."""
    grid = settings.grid if settings.grid is not None else BeatGrid()
    placed = grid.place(0)
    step = grid.step(0)
    bpm = settings.expected_bpm if settings.expected_bpm is not None else UNMARKED_BPM / step
    return VisitorBeat(bpm, placed[1] if placed is not None else 4, step)


def visitor_events(v: Visitor, source: str = "visitor", beat: VisitorBeat = VisitorBeat()) -> list[Event]:
    """The visitor's device events, times from 0 (their arrival) to ``stay``:
    taps and simulated strokes on ``beat`` at a tempo of the visitor's own
    (seeded); a recorded log as it was recorded."""
    from aria.intelligence.conductor.simulate import IN_BEATS, Conducting, simulate
    rng = random.Random(v.seed)
    if v.kind == "recorded":
        logs = sorted(p for p in LOGS.glob("*.jsonl") if "baton" in p.name)
        recorded, unit = _recorded(str(rng.choice(logs)))
        # a log beaten in another note value (the bundled one: quarters) is played
        # slower or faster, so that each of its ictuses is one of this score's beats
        stretch = beat.quarters / unit if unit else 1.0
        events = [dataclasses.replace(e, t=e.t * stretch, source=source) for e in recorded]
        return [e for e in events if e.t <= v.stay]
    bpm = beat.bpm * rng.uniform(1.0 - TEMPO_SPREAD, 1.0 + TEMPO_SPREAD)
    if v.kind == "tap":
        period = 60.0 / bpm
        return [Event(i * period, source, "tap", {}) for i in range(int(v.stay / period))]
    bars = max(1, int(v.stay / (beat.per_bar * 60.0 / bpm)))
    # a bar the simulator has no pattern for (5/8 in 5) is beaten as equal strokes: its count is right
    beats = beat.per_bar if beat.per_bar in IN_BEATS else 1
    p = simulate(Conducting(bpm=bpm, bars=bars * beat.per_bar // beats, rate_hz=50, rubato=0.05, rest=0.5,
                            seed=v.seed, beats=beats))
    return [Event(float(t), source, "sample", {"pos": [float(x), float(y), float(z)]})
            for t, (x, y, z) in zip(p.t, p.pos) if t <= v.stay]


@functools.lru_cache(maxsize=8)
def _recorded(path: str) -> tuple[tuple[Event, ...], float | None]:
    """A log's events from 0, and the note value (quarter notes) its
    conductor beat, when its header names one."""
    log = read_log(path)
    rule = recorded_rule(log.header)
    unit = NOTE_VALUES[rule.beat] if rule is not None and rule.beat is not None else None
    return tuple(shifted_to_zero(log.events)), unit


class ScriptedBaton(Adapter):
    """A device plug-in fed by the harness: events queued at virtual times,
    read as the clock reaches them; ``plugged = False`` makes it lost (read
    raises, open fails) until it is plugged back in."""

    kind = "scripted"

    def __init__(self, clock: Callable[[], float], name: str = "baton"):
        super().__init__(name, clock)
        self.plugged = True
        self.queue: list[Event] = []
        self._next = 0

    def feed(self, events: list[Event], offset: float) -> None:
        self.queue = [dataclasses.replace(e, t=e.t + offset, source=self.name) for e in events]
        self._next = 0

    def open(self) -> None:
        if not self.plugged:
            raise DeviceLost("unplugged")

    def read(self, timeout: float) -> list[Event]:
        if not self.plugged:
            raise DeviceLost("unplugged")
        now = self.clock()
        start = self._next
        while self._next < len(self.queue) and self.queue[self._next].t <= now:
            self._next += 1
        out = self.queue[start:self._next]
        if self._next >= len(self.queue):
            self.queue, self._next = [], 0
        return out

    def close(self) -> None:
        pass


class RecentLines:
    """A text stream keeping its last ``keep`` lines (the kiosk's messages over
    a season would otherwise be a memory leak of the harness's own)."""

    def __init__(self, keep: int = 20):
        self.lines: collections.deque[str] = collections.deque(maxlen=keep)

    def write(self, text: str) -> int:
        self.lines.extend(line for line in text.splitlines() if line)
        return len(text)

    def flush(self) -> None:
        pass

    def getvalue(self) -> str:
        return "\n".join(self.lines)


# -- the kiosk without a window ---------------------------------------------------------------
class HeadlessKiosk:
    """``aria perform --kiosk`` without a window, on a virtual clock."""

    def __init__(self, score: str | Path | None = None, idle: float = 30.0, ifp: bool = False,
                 seed: int = 0, profile: KioskProfile | None = None, source: str = "scripted"):
        self.clock = VirtualClock()
        self.stream = RecentLines()
        self.baton = ScriptedBaton(self.clock.now)
        self._state_dir = None
        if profile is None:      # the harness's state file goes to a folder of its own, not the user's
            self._state_dir = tempfile.TemporaryDirectory(prefix="aria-soak-")
            profile = KioskProfile(state_dir=Path(self._state_dir.name))
        opts = LiveOptions(kiosk=True, idle=idle, audio=False, console=False, ifp=ifp, ifp_port=0, seed=seed,
                           kiosk_profile=profile)
        self.live = LiveShow(score, Baton(source, "window"), opts, stream=self.stream, clock=self.clock)
        self.runner = self.live.hub.add(self.baton, sleep=lambda s: None)   # stepped here, not in a thread
        self.live.start_parts()
        self.live.begin()
        # what visitors beat: the score's conducted beat under the performance's own rule (what a
        # visitor's production follows; the attract log's may differ)
        production = self.live.production
        self.visitor_beat = visitor_beat(production.performance.follower_settings(production.score))
        self.frames = 0
        self.exceptions = 0
        self.last_exception = ""
        self.frame_ms: collections.deque[float] = collections.deque(maxlen=1 << 18)
        # The frame loop's own CPU time per timed frame: what the kiosk costs,
        # apart from what other processes on the machine take from it.
        self.frame_cpu_ms: collections.deque[float] = collections.deque(maxlen=1 << 18)
        # What each timed frame was: the kiosk's state and what happened in it
        # (a change of state, a glance, a collection): what the slowest frames were doing.
        self.frame_tags: collections.deque[tuple[str, str]] = collections.deque(maxlen=1 << 18)
        self.collections_in_frames = 0      # the collector run inside a frame (it should not be)
        self._in_frame = False
        gc.callbacks.append(self._on_collection)

    @property
    def kiosk(self):
        return self.live.kiosk

    def _on_collection(self, phase: str, info: dict) -> None:
        if phase == "start" and self._in_frame:
            self.collections_in_frames += 1
            self._collected.append(f"gc{info['generation']}")

    def step(self, dt: float, timed: bool = False) -> None:
        """One frame ``dt`` seconds after the last: the device read, then the
        frame (a failure is counted and the loop goes on, as a show must).
        ``timed``: a frame at the full rate, its time kept in ``frame_ms``
        (the large idle steps are not frames a visitor sees)."""
        self.clock.t += dt
        kiosk = self.kiosk
        state, changes, glances, self._collected = kiosk.state, kiosk.history[-1], kiosk.glances, []
        self._in_frame = True
        began, began_cpu = time.perf_counter(), time.thread_time()
        try:
            self.runner.step()
            self.live.step(self.clock.t)
        except Exception as exc:          # noqa: BLE001 — counted, reported: the harness measures them
            self.exceptions += 1
            self.last_exception = f"{type(exc).__name__}: {exc}"
        self._in_frame = False
        if timed:
            self.frame_ms.append((time.perf_counter() - began) * 1e3)
            self.frame_cpu_ms.append((time.thread_time() - began_cpu) * 1e3)
            happened = ([f"to {kiosk.state}"] if kiosk.history[-1] != changes else []) + \
                (["glance"] if kiosk.glances != glances else []) + self._collected
            self.frame_tags.append((state, ",".join(happened)))
        self.frames += 1
        try:
            self.live.between_frames()    # as the window's loop does after drawing: not the frame's time
        except Exception as exc:          # noqa: BLE001
            self.exceptions += 1
            self.last_exception = f"{type(exc).__name__}: {exc}"

    def clear_frame_times(self) -> None:
        self.frame_ms.clear()
        self.frame_cpu_ms.clear()
        self.frame_tags.clear()

    def run_for(self, seconds: float, fps: float) -> None:
        end = self.clock.t + seconds
        dt = 1.0 / fps
        while self.clock.t + dt <= end + 1e-9:
            self.step(dt)

    def run_until(self, done: Callable[[], bool], fps: float, limit: float,
                  on_frame: Callable[[], None] | None = None) -> bool:
        end = self.clock.t + limit
        dt = 1.0 / fps
        while self.clock.t < end:
            if done():
                return True
            self.step(dt)
            if on_frame is not None:
                on_frame()
        return done()

    def visit(self, v: Visitor, fps: float = 30.0, on_frame: Callable[[], None] | None = None,
              away_fps: float | None = None) -> None:
        """The visitor conducts (through the device for ``device`` visitors,
        through the window's mouse/keyboard path otherwise), walks away, and
        the kiosk is stepped (at ``away_fps``, default ``fps``) until it is
        back in its attract loop."""
        events = visitor_events(v, beat=self.visitor_beat)
        start = self.clock.t + 1.0 / fps
        if v.kind == "device":
            self.baton.feed(events, start)
        else:
            pending = [dataclasses.replace(e, t=e.t + start) for e in events]
        clients = [IfpVisitor(self.live.ifp.port, drop=i % 2 == 0) for i in range(v.ifp_clients)] \
            if self.live.ifp is not None else []
        dt = 1.0 / fps
        i = 0
        while self.clock.t < start + v.stay:
            if v.unplug is not None:
                self.baton.plugged = not (v.unplug <= self.clock.t - start < v.unplug + v.unplugged)
            if v.kind != "device":
                while i < len(pending) and pending[i].t <= self.clock.t + dt:
                    self.live.hub.handle(pending[i])
                    i += 1
            self.step(dt, timed=True)
            if on_frame is not None:
                on_frame()
            for c in clients:
                c.poke()
        for c in clients:
            c.leave()
        self.baton.plugged = True
        # walked away: the kiosk notices after ``idle`` seconds and goes back to attract
        self.run_until(lambda: self.kiosk.state == "attract", away_fps or fps, self.live.options.idle + 60.0,
                       on_frame)

    def close(self) -> None:
        if self._on_collection in gc.callbacks:
            gc.callbacks.remove(self._on_collection)
        self.live.close()
        if self._state_dir is not None:
            self._state_dir.cleanup()


def attract_screenshot(at: float, size: tuple[int, int], profile: KioskProfile | None = None,
                       source: str = "mouse", fps: float = 30.0) -> tuple[np.ndarray, str]:
    """The stage ``at`` seconds into the attract scene, drawn offscreen (EGL)
    with the kiosk's caption and curtain as the window draws them; returns
    the image and the caption's text."""
    from aria.stage.caption import Caption
    from aria.stage.offscreen import OffscreenStage
    kiosk = HeadlessKiosk(idle=1.0, profile=profile, source=source)
    try:
        kiosk.run_until(lambda: kiosk.kiosk.state == "attract", fps, 30.0)
        kiosk.run_for(at, fps)
        live = kiosk.live
        frame = live.production.show.step(kiosk.clock.t)
        with OffscreenStage(live.production.actors, size=size, layout=live.production.layout()) as stage:
            caption = Caption(stage.ctx)
            text, curtain = kiosk.kiosk.caption(kiosk.clock.t)
            caption.show(text, curtain)
            try:
                image = stage.render(frame, "stage", overlay=caption)
            finally:
                caption.release()
        return image, text
    finally:
        kiosk.close()


class IfpVisitor:
    """An IFP client over TCP: connects, asks for the actors, and leaves
    politely or drops the connection (``drop``)."""

    def __init__(self, port: int, drop: bool):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.drop = drop
        self.asked = False

    def poke(self) -> None:
        if not self.asked:
            self.sock.sendall(b"GET Actors IFP/1.0\r\n\r\n")
            self.asked = True

    def leave(self) -> None:
        try:
            if not self.drop:
                self.sock.settimeout(5)
                self.sock.recv(4096)
                self.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        finally:
            self.sock.close()


# -- measuring -----------------------------------------------------------------------------------
def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def thread_count() -> int:
    return threading.active_count()


@dataclass
class HourRecord:
    day: int
    hour: int
    visitors: int
    frames: int
    rss_mb: float
    fds: int
    threads: int
    p99_ms: float                  # the probe minute's frames (the same minute of the attract loop every hour)
    drift_beats: float
    exceptions: int
    seconds: float
    cpu_p99_ms: float = math.nan   # the same frames' CPU time in the frame thread: load on the machine left out
    # The probe minute run ``repeats`` times (copies of the kiosk, forked: the same frames),
    # each frame's least CPU time: what the frame costs, the machine's moments left out.
    best_p99_ms: float = math.nan
    performing_p99_ms: float = math.nan     # CPU p99 of the hour's visitors' frames (nan: none)
    slow_frames: str = ""          # what the probe frames at and above the CPU p99 were doing
    # A fixed piece of work (Python and small numpy, like a frame's) timed after each probe
    # frame: its median CPU time says how fast the machine ran the kiosk's thread that minute.
    reference_ms: float = math.nan
    # The probe's Python calls per frame (counted in another forked copy): the work itself, which
    # no load on the machine can change: its p99 flat means every hour's frames do the same work.
    calls_p99: float = math.nan


LOOP_WAIT = 100.0       # seconds before the probe within which an attract loop starts (a loop is ~75 s)
WAIT_FPS = 2.0          # frames a simulated second while waiting for the loop's start


@dataclass
class Season:
    """A soak run: the kiosk through ``days`` of ``hours`` opening hours."""

    days: int = 7
    hours: float = 12.0
    visitors_per_hour: float = 1.5
    fps: float = 30.0
    idle_fps: float = 0.1
    idle: float = 30.0
    ifp: bool = True
    seed: int = 2026
    score: str | None = None
    records: list[HourRecord] = field(default_factory=list)
    drift_probe: float = 20.0      # seconds into each attract loop where the beat is compared
    stay: tuple[float, float] = (20.0, 60.0)    # how long a visitor conducts, seconds (uniform)
    # Near the end of every hour, the first ``probe`` seconds of an attract loop are stepped
    # at the full rate: the hour's p99 is over these frames, the same work every hour (the
    # same seconds of the same replay), so hours compare like for like (visitors' frames
    # differ in number and kind from hour to hour: they are reported apart). 0: no probe.
    probe: float = 60.0
    repeats: int = 1               # the probe minute timed this many times (forked copies): best_p99_ms

    def run(self, report: Callable[[HourRecord], None] | None = None,
            stop: Callable[[], bool] = lambda: False) -> list[HourRecord]:
        """Every simulated hour, reported as it ends; ``stop()`` (checked
        between hours) ends the season early with the hours so far."""
        kiosk = HeadlessKiosk(self.score, idle=self.idle, ifp=self.ifp, seed=self.seed)
        self.kiosk = kiosk
        probe = _AttractDrift(kiosk, self.drift_probe)
        try:
            for day in range(self.days):
                plan = day_plan(self.hours, self.visitors_per_hour, seed=self.seed * 1000 + day, stay=self.stay)
                day_start = kiosk.clock.t
                for hour in range(math.ceil(self.hours)):
                    if stop():
                        return self.records
                    hour_end = day_start + min(self.hours, hour + 1) * 3600.0
                    here = [v for v in plan if hour_end - 3600.0 <= day_start + v.arrival < hour_end]
                    record = self._hour(kiosk, day_start, hour_end, here, probe, day + 1, hour + 1)
                    self.records.append(record)
                    if report is not None:
                        report(record)
        finally:
            kiosk.close()
        return self.records

    def _hour(self, kiosk: HeadlessKiosk, day_start: float, hour_end: float, here: list[Visitor],
              probe: "_AttractDrift", day: int, hour: int) -> HourRecord:
        began = time.perf_counter()
        kiosk.clear_frame_times()
        frames0, exc0 = kiosk.frames, kiosk.exceptions
        for v in here:
            self._idle_until(kiosk, day_start + v.arrival, probe)
            kiosk.visit(v, self.fps, on_frame=probe, away_fps=self.idle_fps)
        performing = [ms for ms, (state, _) in zip(kiosk.frame_cpu_ms, kiosk.frame_tags) if state == "performing"]
        kiosk.clear_frame_times()
        best = self._probe(kiosk, hour_end, probe) if self.probe > 0 else None
        slow = slow_frames(kiosk.frame_cpu_ms, kiosk.frame_tags)
        wall, cpu = _p99(kiosk.frame_ms), _p99(kiosk.frame_cpu_ms)
        self._idle_until(kiosk, hour_end, probe)
        gc.collect()
        reference = float(np.median(self._reference)) if best is not None and self._reference else math.nan
        return HourRecord(day, hour, len(here), kiosk.frames - frames0, rss_mb(), open_fds(), thread_count(),
                          wall, probe.take(), kiosk.exceptions - exc0, time.perf_counter() - began, cpu,
                          _p99(best) if best is not None else math.nan, _p99(performing), slow, reference,
                          _p99(self._calls) if best is not None else math.nan)

    def _probe(self, kiosk: HeadlessKiosk, hour_end: float, probe: "_AttractDrift") -> np.ndarray | None:
        """The first ``probe`` seconds of an attract loop starting near the
        hour's end, at the full rate (timed, in ``kiosk``'s frame times);
        returns each frame's least CPU time over ``repeats`` runs, or None
        when no loop started in time (a visitor late in the hour)."""
        self._idle_until(kiosk, hour_end - self.probe - LOOP_WAIT, probe)
        if not self._until_loop_starts(kiosk, hour_end - self.probe + 30.0, probe):
            return None
        runs = [self._forked_probe(kiosk) for _ in range(self.repeats - 1)]
        self._calls = self._forked_probe(kiosk, count=True) if self.repeats > 1 else np.zeros(0)
        kiosk.clear_frame_times()
        self._reference = []
        self._probe_for(kiosk, probe, reference=self._reference)
        runs = [r for r in runs if len(r) == len(kiosk.frame_cpu_ms)] + [np.asarray(kiosk.frame_cpu_ms)]
        return np.min(np.array(runs), axis=0)

    def _until_loop_starts(self, kiosk: HeadlessKiosk, limit: float, probe: "_AttractDrift") -> bool:
        """Steps (untimed) until the attract loop starts again; False if it has not by ``limit``."""
        waiting_from = kiosk.clock.t
        while kiosk.clock.t < limit:
            if kiosk.kiosk.state == "attract" and kiosk.kiosk.since > waiting_from:
                return True
            kiosk.step(1.0 / WAIT_FPS)
            probe()
        return False

    def _forked_probe(self, kiosk: HeadlessKiosk, count: bool = False, timeout: float = 300.0) -> np.ndarray:
        """The probe's frames timed (``count``: their Python calls counted) in
        a copy of the kiosk (:func:`os.fork`: the same state, so the same
        frames); empty if the copy fails."""
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:            # the copy: time the frames, send them, leave without cleaning up
            try:
                os.close(r)
                kiosk.clear_frame_times()
                calls: list[float] = []
                self._probe_for(kiosk, lambda: None, calls=calls if count else None)
                data = np.asarray(calls if count else kiosk.frame_cpu_ms, dtype=np.float64).tobytes()
                while data:
                    data = data[os.write(w, data):]
            finally:
                os._exit(0)
        os.close(w)
        return _read_child(r, pid, timeout)

    def _probe_for(self, kiosk: HeadlessKiosk, probe: Callable[[], None], reference: list | None = None,
                   calls: list | None = None) -> None:
        import cProfile
        dt = 1.0 / self.fps
        for _ in range(int(round(self.probe * self.fps))):
            if calls is not None:
                profile = cProfile.Profile()
                profile.enable()
            kiosk.step(dt, timed=True)
            if calls is not None:
                profile.disable()
                calls.append(sum(entry.callcount for entry in profile.getstats()))
            probe()
            if reference is not None:
                began = time.thread_time()
                reference_work()
                reference.append((time.thread_time() - began) * 1e3)

    def _idle_until(self, kiosk: HeadlessKiosk, t: float, probe: "_AttractDrift") -> None:
        dt = 1.0 / self.idle_fps
        while kiosk.clock.t + dt <= t:
            kiosk.step(dt)
            probe()
        if t > kiosk.clock.t:
            kiosk.step(t - kiosk.clock.t)
            probe()


def reference_work() -> float:
    """The same work every call (~0.6 ms here): a Python loop and small numpy
    operations, as a frame's mix is."""
    total = 0
    for i in range(3000):
        total += i * i
    a = np.arange(2000.0)
    for _ in range(20):
        a = np.sin(a) + 1.0
    return total + float(a[0])


def _read_child(fd: int, pid: int, timeout: float) -> np.ndarray:
    import select
    import signal
    chunks = []
    deadline = time.monotonic() + timeout
    with os.fdopen(fd, "rb") as f:
        while True:
            ready, _, _ = select.select([f], [], [], max(0.0, deadline - time.monotonic()))
            chunk = os.read(f.fileno(), 1 << 16) if ready else None
            if not chunk:
                break
            chunks.append(chunk)
    if chunk is None:             # timed out (a lock another thread held at the fork): no repeat
        os.kill(pid, signal.SIGKILL)
        chunks = []
    os.waitpid(pid, 0)
    data = b"".join(chunks)
    return np.frombuffer(data[:len(data) // 8 * 8], dtype=np.float64)


def slow_frames(cpu_ms: collections.deque[float], tags: collections.deque[tuple[str, str]]) -> str:
    """What the frames at and above the p99 CPU time were: ``state[/what happened]×count``."""
    if not cpu_ms:
        return ""
    p99 = np.percentile(cpu_ms, 99)
    seen = collections.Counter("/".join(x for x in tag if x) for ms, tag in zip(cpu_ms, tags) if ms >= p99)
    return " ".join(f"{what}x{n}" for what, n in seen.most_common())


class _AttractDrift:
    """The musical clock's beat ``at`` seconds into every attract loop: the
    same log replayed must reach the same beat on day 7 as in the first loop
    (the time base grows to hundreds of thousands of seconds)."""

    def __init__(self, kiosk: HeadlessKiosk, at: float):
        self.kiosk = kiosk
        self.at = at
        self.reference: float | None = None
        self.worst = 0.0
        self._production = None

    def __call__(self) -> None:
        kiosk = self.kiosk.kiosk
        if kiosk.state != "attract" or kiosk.live.production is self._production:
            return
        t = kiosk.since + self.at
        if self.kiosk.clock.t < t:
            return
        beat = kiosk.live.production.clock.beat_at(t)
        self._production = kiosk.live.production
        if self.reference is None:
            self.reference = beat
        self.worst = max(self.worst, abs(beat - self.reference))

    def take(self) -> float:
        worst, self.worst = self.worst, 0.0
        return worst


def _p99(values) -> float:
    return float(np.percentile(values, 99)) if len(values) else math.nan


def p99_by_day(records: list[HourRecord], cpu: bool = False, field: str | None = None) -> list[float]:
    """The median of each simulated day's hourly p99 frame times (hours with
    no probe left out), wall or (``cpu``) the frame thread's CPU time, or
    the record's ``field``: a slowdown over days shows here through the
    noise of single hours on a shared machine."""
    field = field or ("cpu_p99_ms" if cpu else "p99_ms")
    days: dict[int, list[float]] = {}
    for r in records:
        value = getattr(r, field)
        if value == value:
            days.setdefault(r.day, []).append(value)
    return [float(np.median(v)) for _, v in sorted(days.items())] or [math.nan]


def summary_line(records: list[HourRecord], days: float) -> str:
    """``soak N days: RSS growth X %, fds +N, threads +N, exceptions N`` —
    growth measured from the end of the first simulated hour."""
    first = records[0]
    growth = (max(r.rss_mb for r in records[1:]) - first.rss_mb) / first.rss_mb * 100 if len(records) > 1 else 0.0
    fds = max(r.fds for r in records) - first.fds
    threads = max(r.threads for r in records) - first.threads
    exceptions = sum(r.exceptions for r in records)
    return f"soak {days:g} days: RSS growth {growth:.1f} %, fds {fds:+d}, threads {threads:+d}, exceptions {exceptions}"
