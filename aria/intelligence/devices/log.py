"""JSON-lines device logs: ``--record FILE`` writes them, ``log:FILE`` replays.

The first line is a header object ``{"aria_log": 1, ...}`` (what made the
log; bundled logs say ``"simulated": true`` there), then one event per line
(:meth:`Event.to_json`). Times are seconds on the recording's clock.
Reading never raises for a bad line: it is counted and skipped."""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aria.intelligence.devices.events import BadEvent, Event
from aria.jsonlines import JsonLinesWriter

LOG_VERSION = 1


@dataclass
class FileSource:
    """Events read from a file (a log, a CSV, a tracked video) on its own
    clock, with how many lines were malformed and the file's header."""

    events: list[Event]
    malformed: int
    header: dict


class LogWriter(JsonLinesWriter):
    """Appends events from any thread; each line is flushed as written so a
    crash loses at most the line being written."""

    def __init__(self, path: str | Path, header: dict[str, Any] | None = None):
        super().__init__(path, {"aria_log": LOG_VERSION, **(header or {})})

    def write(self, event: Event) -> None:
        self.write_line(event.to_json())

    __call__ = write


@dataclass
class DeviceLog:
    header: dict[str, Any]
    events: list[Event]
    malformed: int = 0
    problems: list[str] = field(default_factory=list)   # "line N: why", the first few


def parse_log(lines: Iterable[str], name: str = "<log>") -> DeviceLog:
    header: dict[str, Any] = {}
    events: list[Event] = []
    malformed = 0
    problems: list[str] = []
    for number, line in enumerate(lines, 1):
        line = line.strip()
        if not line:
            continue
        try:
            record = json.loads(line)
            if number == 1 and isinstance(record, dict) and "aria_log" in record:
                header = record
                continue
            events.append(Event.from_record(record))
        except (json.JSONDecodeError, BadEvent, TypeError, ValueError) as exc:
            malformed += 1
            if len(problems) < 10:
                problems.append(f"{name}:{number}: {exc}")
    return DeviceLog(header, events, malformed, problems)


def read_log(path: str | Path) -> DeviceLog:
    with open(path, encoding="utf-8", errors="replace") as f:
        return parse_log(f, str(path))


def replay(events: Iterable[Event], sink: Callable[[Event], Any], speed: float | None = None,
           clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep,
           restamp: bool = False) -> int:
    """Send ``events`` to ``sink`` in order. ``speed`` None: as fast as
    possible (the events' own times are the virtual clock); 1.0: live speed;
    2.0 twice as fast. ``restamp`` (live speed only) gives each event the
    time on ``clock`` at which it is replayed, so a recording can conduct a
    show running on that clock. Returns how many were sent."""
    if restamp and speed != 1.0:
        raise ValueError("restamp needs speed 1.0: the recording's times are moved, not scaled")
    sent = 0
    origin_wall: float | None = None
    origin_t = 0.0
    for event in events:
        if speed is not None:
            if origin_wall is None:
                origin_wall, origin_t = clock(), event.t
            due = origin_wall + (event.t - origin_t) / speed
            delay = due - clock()
            if delay > 0:
                sleep(delay)
            if restamp:
                event = dataclasses.replace(event, t=due)
        sink(event)
        sent += 1
    return sent


def iter_events(log: DeviceLog, kinds: Iterable[str] | None = None) -> Iterator[Event]:
    wanted = None if kinds is None else set(kinds)
    return (e for e in log.events if wanted is None or e.kind in wanted)


class EventFeeder:
    """A recorded list of events handed to a sink (the conductor, a hub) as
    the show's time reaches them: ``feeder(t)`` sends every event with a
    (shifted) time ≤ t. Deterministic: the same frames get the same events."""

    def __init__(self, events: Iterable[Event], sink: Callable[[Event], object], offset: float = 0.0,
                 name: str = ""):
        # shared, not copied: a kiosk replays its attract log every few minutes for a season;
        # each event is shifted when it is sent
        self.events = events if isinstance(events, (list, tuple)) else list(events)
        self.offset = offset
        self.sink = sink
        self.position = 0
        self.name = name          # what the console lists it as ("" for an internal feed)

    def __call__(self, t: float) -> int:
        sent = 0
        due = t + 1e-9 - self.offset
        while self.position < len(self.events) and self.events[self.position].t <= due:
            event = self.events[self.position]
            self.sink(dataclasses.replace(event, t=event.t + self.offset) if self.offset else event)
            self.position += 1
            sent += 1
        return sent

    @property
    def done(self) -> bool:
        return self.position >= len(self.events)

    @property
    def last_time(self) -> float:
        return self.events[-1].t + self.offset if self.events else 0.0


def shifted_to_zero(events: Sequence[Event]) -> list[Event]:
    """The events with the first at time 0 (a log's own clock may start anywhere)."""
    if not events:
        return []
    t0 = events[0].t
    return [dataclasses.replace(e, t=e.t - t0) for e in events]
