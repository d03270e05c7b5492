"""Record formats of serial baton trackers, as stream parsers.

Each parser takes bytes as they come (any chunking, garbage in between) and
returns the records it could complete. A stretch of bytes that is not a
record is skipped and counted once in ``malformed``; nothing here raises for
what a device sends.

- ``fastrak-ascii``: 47 bytes — ``0``, station ``1``–``4``, an error/status
  character, then six fixed 7-column fields (x y z in the tracker's units,
  azimuth elevation roll in degrees), CR LF. Negative fields can run together
  (``-12.34-101.20``), so fields are cut by column, never split on spaces.
- ``fastrak-binary``: 31 bytes — ``0``, station, status, then seven
  little-endian float32: x y z and the orientation quaternion W X Y Z
  (output list 2,11 in binary mode). No terminator: a record is accepted when
  its header is right and its numbers are plausible.
- ``liberty``: an 8-byte header — preamble ``LY`` (``PA``, ``LU`` on Patriot
  and other models), station, command, error, reserved, payload size
  (uint16 LE) — then position x y z (float32, inches), quaternion W X Y Z
  (float32) and a uint32 millisecond timestamp.
- ``csv``: text lines ``t,x,y,z`` (seconds, metres) or ``x,y,z`` (stamped on
  arrival); ``#`` comments and a header line are skipped."""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Record:
    """One position record in the tracker's own units."""

    station: int
    pos: tuple[float, float, float]
    orientation: tuple[float, ...] = ()
    time: float | None = None    # the device's own time in seconds, if it sends one


class RecordParser:
    name = "?"

    def __init__(self) -> None:
        self._buf = bytearray()
        self.malformed = 0
        self.records = 0
        self._skipping = False

    def feed(self, data: bytes) -> list[Record]:
        self._buf += data
        out: list[Record] = []
        while True:
            status, record, used = self._next()
            if status == "need":
                break
            if status == "skip":
                if not self._skipping:
                    self.malformed += 1
                    self._skipping = True
                del self._buf[:max(1, used)]
                continue
            self._skipping = False
            del self._buf[:used]
            if record is not None:
                self.records += 1
                out.append(record)
        # a device spewing garbage with no record start must not grow memory
        if len(self._buf) > 65536:
            del self._buf[:-1024]
            self.malformed += 1
        return out

    def _next(self) -> tuple[str, Record | None, int]:   # pragma: no cover - abstract
        raise NotImplementedError


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


class _FastrakRecords(RecordParser):
    """Fastrak records, ASCII or binary: ``SIZE`` bytes starting with ``0``,
    checked whole by ``parse``; a start that does not parse is skipped by one
    byte, so the next ``0`` is tried."""

    SIZE = 0

    def _next(self):
        buf = self._buf
        start = buf.find(b"0")
        if start < 0:
            return ("skip", None, len(buf)) if buf else ("need", None, 0)
        if start > 0:
            return "skip", None, start
        if len(buf) < self.SIZE:
            return "need", None, 0
        parsed = self.parse(bytes(buf[:self.SIZE]))
        if parsed is None:
            return "skip", None, 1
        return "ok", parsed, self.SIZE

    @classmethod
    def parse(cls, record: bytes) -> Record | None:   # pragma: no cover - abstract
        raise NotImplementedError


class FastrakAscii(_FastrakRecords):
    name = "fastrak-ascii"
    SIZE = 47
    FIELD = 7

    @classmethod
    def parse(cls, record: bytes) -> Record | None:
        if len(record) != cls.SIZE or record[0:1] != b"0" or record[-2:] != b"\r\n":
            return None
        if not (b"1"[0] <= record[1] <= b"4"[0]):
            return None
        values = []
        for i in range(6):
            field = record[3 + cls.FIELD * i: 3 + cls.FIELD * (i + 1)]
            try:
                text = field.decode("ascii").strip()
                if not text or " " in text:
                    return None
                values.append(float(text))
            except (UnicodeDecodeError, ValueError):
                return None
        if not _finite(values):
            return None
        return Record(station=record[1] - 48, pos=tuple(values[:3]), orientation=tuple(values[3:]))

    @classmethod
    def format(cls, station: int, pos: Sequence[float], angles: Sequence[float], status: str = " ") -> bytes:
        """A record as the tracker writes it (tests and the simulator)."""
        fields = "".join(f"{v:7.2f}"[-7:] if len(f"{v:7.2f}") <= 7 else f"{v:7.1f}" for v in (*pos, *angles))
        return f"0{station}{status}{fields}\r\n".encode("ascii")


class FastrakBinary(_FastrakRecords):
    name = "fastrak-binary"
    SIZE = 31
    _floats = struct.Struct("<7f")
    LIMIT = 400.0     # inches: well beyond the Fastrak's range, so anything past it is noise

    @classmethod
    def parse(cls, record: bytes) -> Record | None:
        if len(record) != cls.SIZE or record[0:1] != b"0" or not (49 <= record[1] <= 52):
            return None
        v = cls._floats.unpack(record[3:])
        if not _finite(v) or max(abs(x) for x in v[:3]) > cls.LIMIT:
            return None
        norm = math.sqrt(sum(q * q for q in v[3:]))
        if not 0.9 <= norm <= 1.1:
            return None
        return Record(station=record[1] - 48, pos=tuple(v[:3]), orientation=tuple(v[3:]))

    @classmethod
    def format(cls, station: int, pos: Sequence[float], quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
               status: bytes = b" ") -> bytes:
        return b"0" + str(station).encode() + status + cls._floats.pack(*pos, *quat)


class Liberty(RecordParser):
    name = "liberty"
    PREAMBLES = (b"LY", b"PA", b"LU")
    HEADER = struct.Struct("<2sBBBBH")
    PAYLOAD = struct.Struct("<7fI")
    LIMIT = 400.0

    def __init__(self) -> None:
        super().__init__()
        self._last_ms: int | None = None
        self._wraps = 0

    def _next(self):
        buf = self._buf
        starts = [i for i in (buf.find(p) for p in self.PREAMBLES) if i >= 0]
        if not starts:
            keep = 1 if buf[-1:] in (b"L", b"P") else 0
            return ("skip", None, len(buf) - keep) if len(buf) > keep else ("need", None, 0)
        start = min(starts)
        if start > 0:
            return "skip", None, start
        if len(buf) < self.HEADER.size:
            return "need", None, 0
        _, station, _cmd, err, _res, size = self.HEADER.unpack_from(buf)
        if size != self.PAYLOAD.size or not 1 <= station <= 16:
            return "skip", None, 2
        total = self.HEADER.size + size
        if len(buf) < total:
            return "need", None, 0
        *v, ms = self.PAYLOAD.unpack_from(buf, self.HEADER.size)
        norm = math.sqrt(sum(q * q for q in v[3:]))
        if not _finite(v) or max(abs(x) for x in v[:3]) > self.LIMIT or not 0.9 <= norm <= 1.1:
            return "skip", None, 2
        # the millisecond counter is 32 bits: unwrap it
        if self._last_ms is not None and ms < self._last_ms and self._last_ms - ms > 2 ** 31:
            self._wraps += 1
        self._last_ms = ms
        seconds = (ms + self._wraps * 2 ** 32) / 1000.0
        return "ok", Record(station=station, pos=tuple(v[:3]), orientation=tuple(v[3:]), time=seconds), total

    @classmethod
    def format(cls, station: int, pos: Sequence[float], quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0), ms: int = 0,
               preamble: bytes = b"LY") -> bytes:
        return (cls.HEADER.pack(preamble, station, 0x43, 0, 0, cls.PAYLOAD.size)
                + cls.PAYLOAD.pack(*pos, *quat, ms & 0xFFFFFFFF))


class CsvRecords(RecordParser):
    name = "csv"

    def __init__(self) -> None:
        super().__init__()
        self._lines = 0

    def _next(self):
        buf = self._buf
        end = buf.find(b"\n")
        if end < 0:
            if len(buf) > 4096:
                return "skip", None, len(buf)
            return "need", None, 0
        line = bytes(buf[:end]).strip(b"\r \t")
        self._lines += 1
        first = self._lines == 1
        self._skipping = False   # each bad line is its own malformed record
        if not line or line.startswith(b"#"):
            return "ok", None, end + 1
        try:
            values = [float(x) for x in line.decode("ascii").split(",")]
        except (UnicodeDecodeError, ValueError):
            if first:
                return "ok", None, end + 1   # a header line like "t,x,y,z"
            return "skip", None, end + 1
        if len(values) not in (3, 4) or not _finite(values):
            return "skip", None, end + 1
        if len(values) == 4:
            return "ok", Record(station=1, pos=tuple(values[1:]), time=values[0]), end + 1
        return "ok", Record(station=1, pos=tuple(values)), end + 1


PARSERS: dict[str, type[RecordParser]] = {
    p.name: p for p in (FastrakAscii, FastrakBinary, Liberty, CsvRecords)
}


def make_parser(name: str) -> RecordParser:
    try:
        return PARSERS[name]()
    except KeyError:
        raise ValueError(f"unknown record format {name!r} (known: {', '.join(sorted(PARSERS))})") from None
