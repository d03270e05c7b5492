"""Serial baton trackers (Polhemus Fastrak ASCII/binary, Liberty, csv) over
any pyserial URL: a real port, ``socket://host:port``, ``loop://``, a pty."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import serial

from aria.intelligence.devices.base import Adapter, DeviceLost, close_quietly
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.profile import Axes, Profile
from aria.intelligence.devices.records import make_parser


class SerialTracker(Adapter):
    kind = "serial"

    def __init__(self, url: str, record_format: str, axes: Axes = Axes(), baudrate: int = 115200,
                 init: Sequence[str] = (), station: int | None = None, name: str | None = None,
                 clock: Callable[[], float] = time.monotonic):
        super().__init__(name or f"serial:{url}", clock)
        self.url = url
        self.record_format = record_format
        make_parser(record_format)   # fail now on a bad name, not at the first byte
        self.axes = axes
        self.baudrate = baudrate
        self.init = tuple(init)
        self.station = station
        self._port: serial.SerialBase | None = None
        self._parser = make_parser(record_format)
        self._offset: float | None = None   # device time → our clock

    @classmethod
    def from_profile(cls, profile: Profile, clock: Callable[[], float] = time.monotonic,
                     url: str | None = None) -> "SerialTracker":
        d = profile.device
        return cls(url or d["url"], d.get("format", "csv"), profile.axes, int(d.get("baudrate", 115200)),
                   d.get("init", ()), d.get("station"), name=profile.name, clock=clock)

    def open(self) -> None:
        try:
            self._port = serial.serial_for_url(self.url, baudrate=self.baudrate, timeout=0.05)
            for command in self.init:
                self._port.write(command.encode("ascii"))
        except (serial.SerialException, OSError, ValueError) as exc:
            self._port = None
            raise DeviceLost(f"cannot open {self.url}: {exc}") from None
        # a reopened device starts a fresh stream: no half record survives
        self._parser = make_parser(self.record_format)
        self._offset = None

    def read(self, timeout: float) -> list[Event]:
        port = self._port
        if port is None:
            raise DeviceLost("not open")
        try:
            port.timeout = timeout
            waiting = port.in_waiting
            data = port.read(max(1, min(waiting, 65536)))
        except (serial.SerialException, OSError) as exc:
            raise DeviceLost(str(exc)) from None
        if not data:
            return []
        arrival = self.clock()
        return self.decode(data, arrival)

    def decode(self, data: bytes, arrival: float) -> list[Event]:
        """Bytes → sample events; counts malformed records, never raises."""
        parser = self._parser
        before = parser.malformed
        try:
            records = parser.feed(data)
        except Exception as exc:   # a parser bug must not take the show down
            self.stats.errors += 1
            self.stats.last_error = f"decode: {exc}"
            self._parser = make_parser(self.record_format)
            return []
        self.stats.malformed += parser.malformed - before
        out = []
        for r in records:
            if self.station is not None and r.station != self.station:
                continue
            if r.time is not None:
                if self._offset is None:
                    self._offset = arrival - r.time
                t = r.time + self._offset
            else:
                t = arrival
            self.stats.records += 1
            out.append(Event(t, self.name, "sample", {"pos": [round(v, 6) for v in self.axes.to_aria(r.pos)],
                                                      "station": r.station}))
        return out

    def close(self) -> None:
        port, self._port = self._port, None
        close_quietly(port)
