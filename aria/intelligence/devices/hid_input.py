"""HID devices through hidapi, behind a small transport interface so tests
(and anything without the hardware) use :class:`ScriptedHid`.

- :class:`WiiRemote` (057E:0306): in IR mode an IR-LED baton seen by the
  remote's camera (1024×768, up to 100 reports/s) is a baton tracker —
  ``sample`` events from the brightest dot; in accelerometer mode a sharp
  stroke (acceleration above a threshold, with a refractory time) is a
  ``tap``. Buttons map to events by profile (A = tap, B = start …).
- :class:`GenericHid`: a profile maps report bytes to axes (``sample``
  positions) and bits to buttons (events on press).

A short, unknown or garbled report is counted as malformed and dropped; a
read or write error means the device is lost and the runner reopens it."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from aria.intelligence.devices.base import Adapter, DeviceLost, close_quietly
from aria.intelligence.devices.events import KINDS, Event

WIIMOTE_VENDOR, WIIMOTE_PRODUCT = 0x057E, 0x0306


class HidTransport(Protocol):
    def open(self, vendor_id: int, product_id: int, path: bytes | None = None) -> None: ...
    def read(self, size: int, timeout_ms: int) -> bytes: ...
    def write(self, data: bytes) -> int: ...
    def close(self) -> None: ...


class HidapiTransport:
    """The real thing: the ``hid`` module (hidapi)."""

    def __init__(self) -> None:
        self._dev = None

    def open(self, vendor_id: int, product_id: int, path: bytes | None = None) -> None:
        import hid
        dev = hid.device()
        if path:
            dev.open_path(path)
        else:
            dev.open(vendor_id, product_id)
        self._dev = dev

    def read(self, size: int, timeout_ms: int) -> bytes:
        return bytes(self._dev.read(size, timeout_ms))

    def write(self, data: bytes) -> int:
        return self._dev.write(list(data))

    def close(self) -> None:
        if self._dev is not None:
            self._dev.close()
            self._dev = None


class ScriptedHid:
    """A fake HID device playing a script: each step is report bytes, an
    exception instance to raise from ``read`` (a device error), or None
    (nothing this time). ``open_failures`` makes the first opens fail."""

    def __init__(self, script: Iterable[bytes | BaseException | None], open_failures: int = 0):
        self.script = list(script)
        self.open_failures = open_failures
        self.opens = 0
        self.written: list[bytes] = []
        self.is_open = False

    def open(self, vendor_id: int, product_id: int, path: bytes | None = None) -> None:
        self.opens += 1
        if self.open_failures > 0:
            self.open_failures -= 1
            raise OSError("open failed")
        self.is_open = True

    def read(self, size: int, timeout_ms: int) -> bytes:
        if not self.is_open:
            raise OSError("read on a closed device")
        if not self.script:
            return b""
        step = self.script.pop(0)
        if isinstance(step, BaseException):
            raise step
        return b"" if step is None else bytes(step[:size])

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise OSError("write on a closed device")
        self.written.append(bytes(data))
        return len(data)

    def close(self) -> None:
        self.is_open = False


class HidAdapter(Adapter):
    kind = "hid"
    report_size = 64

    def __init__(self, vendor_id: int, product_id: int, transport: HidTransport | None = None,
                 path: bytes | None = None, name: str | None = None,
                 clock: Callable[[], float] = time.monotonic):
        super().__init__(name or f"hid:{vendor_id:04X}:{product_id:04X}", clock)
        self.vendor_id = vendor_id
        self.product_id = product_id
        self.path = path
        self.transport = transport if transport is not None else HidapiTransport()

    def open(self) -> None:
        try:
            self.transport.open(self.vendor_id, self.product_id, self.path)
            self.setup()
        except (OSError, IOError, ValueError) as exc:
            self.close()
            raise DeviceLost(f"cannot open HID {self.vendor_id:04X}:{self.product_id:04X}: {exc}") from None

    def setup(self) -> None:
        """Commands sent after opening (none for a generic device)."""

    def read(self, timeout: float) -> list[Event]:
        try:
            report = self.transport.read(self.report_size, max(0, int(timeout * 1000)))
        except (OSError, IOError, ValueError) as exc:
            raise DeviceLost(str(exc)) from None
        if not report:
            return []
        t = self.clock()
        try:
            events = self.decode(report, t)
        except (IndexError, ValueError, KeyError, TypeError) as exc:
            self.stats.malformed += 1
            self.stats.last_error = f"report: {exc}"
            return []
        if events is None:
            self.stats.malformed += 1
            return []
        self.stats.records += 1
        return events

    def decode(self, report: bytes, t: float) -> list[Event] | None:   # pragma: no cover - abstract
        raise NotImplementedError

    def close(self) -> None:
        close_quietly(self.transport)


# -- Wii Remote -------------------------------------------------------------------
WII_BUTTONS = {"LEFT": (0, 0), "RIGHT": (0, 1), "DOWN": (0, 2), "UP": (0, 3), "PLUS": (0, 4),
               "TWO": (1, 0), "ONE": (1, 1), "B": (1, 2), "A": (1, 3), "MINUS": (1, 4), "HOME": (1, 7)}


def wii_write_register(address: int, data: bytes) -> bytes:
    """Output report 0x16: write up to 16 bytes to the remote's registers."""
    return bytes([0x16, 0x04, (address >> 16) & 0xFF, (address >> 8) & 0xFF, address & 0xFF, len(data)]) \
        + data.ljust(16, b"\x00")


def wii_ir_dots(block: bytes) -> list[tuple[int, int, int]]:
    """Extended IR format: four 3-byte dots (x, y, size); 0x3FF means none."""
    dots = []
    for i in range(4):
        b0, b1, b2 = block[3 * i: 3 * i + 3]
        x = b0 | ((b2 >> 4) & 0x03) << 8
        y = b1 | ((b2 >> 6) & 0x03) << 8
        if x != 0x3FF and y != 0x3FF:
            dots.append((x, y, b2 & 0x0F))
    return dots


@dataclass(frozen=True)
class WiiSettings:
    mode: str = "ir"                 # "ir" (IR-LED baton) or "accel" (strokes as taps)
    metres_per_pixel: float = 0.002  # the camera's view of the baton at its distance
    tap_threshold_g: float = 2.2
    tap_refractory: float = 0.25
    zero: int = 0x80                 # accelerometer calibration (per remote; EEPROM 0x16)
    one_g: int = 0x1A
    buttons: tuple[tuple[str, str], ...] = (("A", "tap"), ("B", "start"), ("HOME", "stop"))


class WiiRemote(HidAdapter):
    report_size = 22

    def __init__(self, transport: HidTransport | None = None, settings: WiiSettings = WiiSettings(), **kw: Any):
        super().__init__(WIIMOTE_VENDOR, WIIMOTE_PRODUCT, transport, name=kw.pop("name", "wiimote"), **kw)
        self.settings = settings
        self._buttons = 0
        self._last_tap = -math.inf

    def setup(self) -> None:
        w = self.transport.write
        if self.settings.mode == "ir":
            # IR camera on (0x13, 0x1A), then the documented init sequence
            w(bytes([0x13, 0x04]))
            w(bytes([0x1A, 0x04]))
            w(wii_write_register(0xB00030, b"\x08"))
            w(wii_write_register(0xB00000, bytes([0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x90, 0x00, 0x41])))
            w(wii_write_register(0xB0001A, bytes([0x40, 0x00])))
            w(wii_write_register(0xB00033, b"\x03"))   # extended IR mode
            w(wii_write_register(0xB00030, b"\x08"))
            w(bytes([0x12, 0x04, 0x33]))                # continuous: buttons + accelerometer + IR
        else:
            w(bytes([0x12, 0x04, 0x31]))                # continuous: buttons + accelerometer

    def decode(self, report: bytes, t: float) -> list[Event] | None:
        kind = report[0]
        if kind == 0x30 and len(report) >= 3:
            return self._buttons_events(report[1:3], t)
        if kind == 0x31 and len(report) >= 6:
            return self._buttons_events(report[1:3], t) + self._accel(report, t)
        if kind == 0x33 and len(report) >= 18:
            out = self._buttons_events(report[1:3], t) + self._accel(report, t)
            dots = wii_ir_dots(report[6:18])
            if dots:
                x, y, _ = max(dots, key=lambda d: d[2])
                m = self.settings.metres_per_pixel
                out.append(Event(t, self.name, "sample", {"pos": [round((x - 512) * m, 6), round((767 - y) * m, 6), 0.0]}))
            return out
        if kind in (0x20, 0x21, 0x22):   # status, read data, acknowledge: not input
            return []
        return None

    def _buttons_events(self, two: bytes, t: float) -> list[Event]:
        state = (two[0] & 0x1F) | (two[1] & 0x9F) << 8
        pressed = state & ~self._buttons
        self._buttons = state
        out = []
        for name, event in self.settings.buttons:
            byte, bit = WII_BUTTONS[name]
            if pressed & (1 << (bit + 8 * byte)):
                out.append(Event(t, self.name, event, {}))
        return out

    def _accel(self, report: bytes, t: float) -> list[Event]:
        if self.settings.mode != "accel":
            return []
        s = self.settings
        # 8 high bits per axis; the two low bits of x ride in the buttons bytes
        ax = ((report[3] << 2) | ((report[1] >> 5) & 0x03)) / 4.0
        ay, az = float(report[4]), float(report[5])
        g = [(v - s.zero) / s.one_g for v in (ax, ay, az)]
        magnitude = math.sqrt(sum(v * v for v in g))
        if magnitude >= s.tap_threshold_g and t - self._last_tap >= s.tap_refractory:
            self._last_tap = t
            return [Event(t, self.name, "tap", {"g": round(magnitude, 3)})]
        return []


# -- generic HID ----------------------------------------------------------------------
@dataclass(frozen=True)
class HidAxis:
    axis: int            # 0 x, 1 y (up), 2 z
    byte: int
    size: int = 1        # bytes, little-endian
    signed: bool = False
    scale: float = 1.0   # metres per count
    offset: float = 0.0


@dataclass(frozen=True)
class HidButton:
    byte: int
    bit: int
    event: str           # tap | start | stop | …


class GenericHid(HidAdapter):
    def __init__(self, vendor_id: int, product_id: int, axes: Sequence[HidAxis], buttons: Sequence[HidButton] = (),
                 report_id: int | None = None, report_size: int = 64, **kw: Any):
        super().__init__(vendor_id, product_id, **kw)
        self.axes = tuple(axes)
        self.buttons = tuple(buttons)
        self.report_id = report_id
        self.report_size = report_size
        self._pressed: set[int] = set()
        need = [a.byte + a.size for a in self.axes] + [b.byte + 1 for b in self.buttons]
        self._min_len = max(need, default=1)

    @classmethod
    def from_profile(cls, device: dict, **kw: Any) -> "GenericHid":
        axes = [HidAxis(axis="xyz".index(a["axis"]), byte=int(a["byte"]), size=int(a.get("size", 1)),
                        signed=bool(a.get("signed", False)), scale=float(a.get("scale", 1.0)),
                        offset=float(a.get("offset", 0.0))) for a in device.get("axis", [])]
        buttons = [HidButton(byte=int(b["byte"]), bit=int(b["bit"]), event=str(b["event"]))
                   for b in device.get("button", [])]
        for b in buttons:
            if b.event not in KINDS:
                raise ValueError(f"button event {b.event!r} is not an event kind")
        return cls(int(device["vendor_id"]), int(device["product_id"]), axes, buttons,
                   report_id=device.get("report_id"), report_size=int(device.get("report_size", 64)),
                   name=device.get("name"), **kw)

    def decode(self, report: bytes, t: float) -> list[Event] | None:
        if self.report_id is not None:
            if report[0] != self.report_id:
                return None
        if len(report) < self._min_len:
            return None
        out: list[Event] = []
        if self.axes:
            pos = [0.0, 0.0, 0.0]
            for a in self.axes:
                raw = int.from_bytes(report[a.byte:a.byte + a.size], "little", signed=a.signed)
                pos[a.axis] = raw * a.scale + a.offset
            out.append(Event(t, self.name, "sample", {"pos": [round(v, 6) for v in pos]}))
        for i, b in enumerate(self.buttons):
            down = bool(report[b.byte] & (1 << b.bit))
            if down and i not in self._pressed:
                out.append(Event(t, self.name, b.event, {}))
            (self._pressed.add if down else self._pressed.discard)(i)
        return out
