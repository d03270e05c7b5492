"""All the devices of a performance in one place: each adapter runs in its
own thread under a :class:`DeviceRunner`; every event they send is written
to the log (``--record``) and handed to the conductor (which passes action
events on to the dispatcher) under one lock, so the log's order is the
order things happened in, and replaying it gives the same beats, tempo and
actions.

Give the hub the clock the show uses (``clock``): adapters stamp events with
it, so the musical clock, the scheduler and the frame loop share one time
base."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from aria.intelligence.conductor.session import Conductor
from aria.intelligence.devices.base import Adapter, DeviceRunner
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.log import LogWriter, read_log, replay
from aria.intelligence.devices.profile import Profile, load_profile
from aria.intelligence.devices.registry import adapter_from_profile


class DeviceHub:
    def __init__(self, conductor: Conductor, clock: Callable[[], float] = time.monotonic,
                 record: str | Path | None = None, header: dict[str, Any] | None = None,
                 on_lost: Callable[[], object] | None = None, on_status: Callable[[str], object] | None = None):
        self.conductor = conductor
        self.clock = clock
        self.on_lost = on_lost
        self.on_status = on_status
        self.runners: list[DeviceRunner] = []
        self.writer = LogWriter(record, header) if record is not None else None
        self._lock = threading.Lock()
        self.events = 0

    def handle(self, event: Event) -> None:
        with self._lock:
            self.events += 1
            if self.writer is not None:
                self.writer.write(event)
            self.conductor.handle(event)

    __call__ = handle

    def add(self, adapter: Adapter, **runner: Any) -> DeviceRunner:
        r = DeviceRunner(adapter, self.handle, on_lost=self.on_lost, on_status=self.on_status, **runner)
        self.runners.append(r)
        return r

    def add_profile(self, profile: Profile | str | Path, **overrides: Any) -> DeviceRunner:
        p = profile if isinstance(profile, Profile) else load_profile(profile)
        return self.add(adapter_from_profile(p, clock=self.clock, **overrides))

    def start(self) -> None:
        for r in self.runners:
            r.start()

    def stop(self) -> None:
        for r in self.runners:
            r.stop()
        if self.writer is not None:
            self.writer.close()

    def stats(self) -> dict[str, dict]:
        return {r.adapter.name: r.adapter.stats.as_dict() for r in self.runners}

    def replay(self, source: str | Path | Iterable[Event], speed: float | None = None, live: bool = False,
               sleep: Callable[[float], None] = time.sleep) -> int:
        """Feed a log (path or events) through the same path as live input:
        as fast as possible on its own times, or ``live`` — in real time,
        re-stamped on the hub's clock, so it conducts a show running now."""
        events = read_log(source).events if isinstance(source, (str, Path)) else list(source)
        if live:
            return replay(events, self.handle, speed=1.0, clock=self.clock, sleep=sleep, restamp=True)
        return replay(events, self.handle, speed=speed, clock=self.clock, sleep=sleep)
