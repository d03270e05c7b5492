"""The one device interface, and the runner that keeps a device alive.

An :class:`Adapter` opens, reads and closes one device and turns what it
reads into :class:`~aria.intelligence.devices.events.Event` objects. It
raises :class:`DeviceLost` when the device goes away and nothing else:
whatever the device sends, a malformed record is counted in ``stats`` and
dropped. The :class:`DeviceRunner` reopens a lost device with exponential
backoff and hands every event to a sink (the conductor, the dispatcher, a
log writer). Time comes from an injectable clock so replays and tests run
on virtual time."""

from __future__ import annotations

import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

from aria.intelligence.devices.events import Event


class DeviceLost(Exception):
    """The device disconnected or cannot be opened; the runner will retry."""


def close_quietly(port: object | None) -> None:
    """Close a port that may already be gone: closing never raises."""
    if port is not None:
        try:
            port.close()
        except Exception:
            pass


@dataclass
class AdapterStats:
    records: int = 0        # good records / messages
    malformed: int = 0      # records counted and dropped
    errors: int = 0         # unexpected failures while decoding (caught, counted)
    reconnects: int = 0     # successful reopenings after a loss
    losses: int = 0
    last_error: str = ""

    def as_dict(self) -> dict:
        return dict(self.__dict__)


class Adapter(ABC):
    """A device plug-in. Subclasses set ``kind`` and implement the three calls."""

    kind = "?"

    def __init__(self, name: str, clock: Callable[[], float] = time.monotonic):
        self.name = name
        self.clock = clock
        self.stats = AdapterStats()

    @abstractmethod
    def open(self) -> None:
        """Open the device; raise DeviceLost if it is not there."""

    @abstractmethod
    def read(self, timeout: float) -> list[Event]:
        """Events that arrived within about ``timeout`` seconds."""

    @abstractmethod
    def close(self) -> None:
        """Release the device; never raises."""

    def _event(self, kind: str, data: dict | None = None, t: float | None = None) -> Event:
        return Event(self.clock() if t is None else t, self.name, kind, data or {})


class DeviceRunner:
    """Reads one adapter forever (or until :meth:`stop`), reopening it with
    exponential backoff (``first`` doubling up to ``longest`` seconds) when it
    is lost. ``on_lost`` runs each time the device goes away (the
    accompaniment sends all notes off there). ``on_status`` gets one line
    when the device cannot be opened (once per different reason, not per
    retry), when it is back and, unless ``on_lost`` is given to say it with
    more context, when it is lost: no device fails silently, and a missing
    camera is not a flood of messages."""

    def __init__(self, adapter: Adapter, sink: Callable[[Event], object], first: float = 0.05,
                 longest: float = 2.0, sleep: Callable[[float], None] = time.sleep,
                 on_lost: Callable[[], object] | None = None, read_timeout: float = 0.05,
                 on_status: Callable[[str], object] | None = None):
        self.adapter = adapter
        self.sink = sink
        self.first = first
        self.longest = longest
        self.sleep = sleep
        self.on_lost = on_lost
        self.read_timeout = read_timeout
        self.on_status = on_status
        self._reported = ""          # the last reason said (a failure or a loss); "" while it works
        self.is_open = False
        self.delay = first
        self.sink_errors = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._ever_open = False

    def step(self) -> int:
        """One attempt: open if closed (sleeping the backoff after a failure),
        else one read. Returns the number of events delivered."""
        a = self.adapter
        if not self.is_open:
            try:
                a.open()
            except DeviceLost as exc:
                a.stats.last_error = str(exc)
                self._report(self._named(str(exc)), "; retrying (the show goes on)")
                self.sleep(self.delay)
                self.delay = min(self.longest, self.delay * 2.0)
                return 0
            self.is_open = True
            if self._ever_open:
                a.stats.reconnects += 1
            if self._reported:
                self._reported = ""
                self._status(f"{a.name}: connected")
            self._ever_open = True
        try:
            events = a.read(self.read_timeout)
        except DeviceLost as exc:
            self._lost(str(exc))
            return 0
        if events:
            self.delay = self.first   # it works again: the next loss starts the backoff afresh
        for event in events:
            try:
                self.sink(event)
            except Exception:   # a consumer's bug must not kill the device thread
                self.sink_errors += 1
        return len(events)

    @property
    def ever_open(self) -> bool:
        return self._ever_open

    def _named(self, reason: str) -> str:
        """``reason`` led by the device's name (a camera's own messages carry it)."""
        name = self.adapter.name
        return reason if reason.startswith(f"{name}:") else f"{name}: {reason}"

    def _report(self, reason: str, suffix: str = "") -> None:
        """Say ``reason`` (and ``suffix``) unless it was the last thing said."""
        if reason != self._reported:
            self._reported = reason
            self._status(reason + suffix)

    def _status(self, line: str) -> None:
        if self.on_status is not None:
            try:
                self.on_status(line)
            except Exception:
                self.sink_errors += 1

    def _lost(self, why: str) -> None:
        a = self.adapter
        a.stats.losses += 1
        a.stats.last_error = why
        if self.on_lost is None:
            self._status(f"{a.name}: lost ({why}); reconnecting (the show goes on)")
        a.close()
        self.is_open = False
        # on_lost (or the line above) has said it; a reopening that fails the same way says nothing more
        self._reported = self._named(why)
        if self.on_lost is not None:
            try:
                self.on_lost()
            except Exception:
                self.sink_errors += 1

    def run(self, until: Callable[[], bool] = lambda: False) -> None:
        while not self._stop.is_set() and not until():
            self.step()
        if self.is_open:
            self.adapter.close()
            self.is_open = False

    def start(self) -> None:
        self._thread = threading.Thread(target=self.run, name=f"device {self.adapter.name}", daemon=True)
        self._thread.start()

    def stop(self, wait: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(wait)
