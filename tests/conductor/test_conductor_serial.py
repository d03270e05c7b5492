"""Serial tracker records from real-looking bytes, garbage in between, and
ports that vanish and return: pyserial loop://, socket:// to a fake device
that is killed and restarted, and a pty pair."""

from __future__ import annotations

import os
import socket
import struct
import threading
import time

import numpy as np
import pytest

from aria.intelligence.devices.base import DeviceRunner
from aria.intelligence.devices.profile import Axes
from aria.intelligence.devices.records import CsvRecords, FastrakAscii, FastrakBinary, Liberty, make_parser
from aria.intelligence.devices.serial_tracker import SerialTracker

# A Fastrak ASCII record exactly as the manual prints them: fixed 7-column
# fields, and negative numbers that run into the field before them.
ASCII_RECORDS = (
    b"01   12.34  -5.67  89.01 -45.00  10.50 179.99\r\n"
    b"01 -123.45-101.20  -0.01-179.99 -89.99-180.00\r\n"
)


def test_fastrak_ascii_fixed_columns_with_fields_that_run_together():
    p = FastrakAscii()
    recs = p.feed(ASCII_RECORDS)
    assert len(recs) == 2 and p.malformed == 0
    assert recs[0].pos == (12.34, -5.67, 89.01)
    assert recs[0].orientation == (-45.0, 10.5, 179.99)
    assert recs[1].pos == (-123.45, -101.2, -0.01)
    assert recs[1].orientation == (-179.99, -89.99, -180.0)
    assert recs[1].station == 1


def test_fastrak_ascii_any_chunking_and_garbage():
    stream = b"\x00\xffxx" + ASCII_RECORDS[:47] + b"garbage 0 9 \r\n" + ASCII_RECORDS[47:] + b"01 trunc"
    for chunk in (1, 3, 7, 47, 1000):
        p = FastrakAscii()
        recs = []
        for i in range(0, len(stream), chunk):
            recs += p.feed(stream[i:i + chunk])
        assert [r.pos[0] for r in recs] == [12.34, -123.45]
        assert p.malformed == 2     # the two stretches of garbage; the truncated tail waits


def test_fastrak_ascii_rejects_bad_fields():
    bad = bytearray(ASCII_RECORDS[:47])
    bad[5] = ord("x")
    p = FastrakAscii()
    assert p.feed(bytes(bad)) == [] and p.malformed == 1


def test_fastrak_ascii_format_round_trip():
    rec = FastrakAscii.format(2, (-101.2, 3.5, -0.25), (10.0, -20.0, 30.0))
    assert len(rec) == 47
    (r,) = FastrakAscii().feed(rec)
    assert r.station == 2 and r.pos == (-101.2, 3.5, -0.25)


def test_fastrak_binary_records_and_resync():
    a = FastrakBinary.format(1, (1.5, -2.25, 30.0), (1.0, 0.0, 0.0, 0.0))
    b = FastrakBinary.format(3, (-10.0, 0.5, 2.0), (0.0, 0.6, 0.8, 0.0))
    assert len(a) == 31
    noise = b"0\x01" + struct.pack("<f", float("nan")) + b"\x30\x31\x30"   # looks like a header, is not
    p = FastrakBinary()
    recs = p.feed(a + noise + b)
    assert [r.station for r in recs] == [1, 3]
    assert recs[0].pos == pytest.approx((1.5, -2.25, 30.0))
    assert recs[1].orientation == pytest.approx((0.0, 0.6, 0.8, 0.0))
    assert p.malformed >= 1


def test_liberty_records_times_and_garbage():
    recs_in = [Liberty.format(1, (1.0 * k, 2.0, -3.0), (1, 0, 0, 0), ms=1000 + 4 * k) for k in range(5)]
    stream = recs_in[0] + b"LYjunk\x00\x00" + b"".join(recs_in[1:3]) + b"\xfe\xfe" + b"".join(recs_in[3:])
    stream += Liberty.format(2, (0, 0, 0), (0, 0, 0, 1), ms=1020, preamble=b"PA")
    p = Liberty()
    recs = []
    for i in range(0, len(stream), 5):
        recs += p.feed(stream[i:i + 5])
    assert [r.pos[0] for r in recs[:5]] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert [r.time for r in recs[:5]] == pytest.approx([1.0, 1.004, 1.008, 1.012, 1.016])
    assert recs[5].station == 2
    assert p.malformed == 2


def test_liberty_timestamp_wraps():
    p = Liberty()
    recs = p.feed(Liberty.format(1, (0, 0, 0), ms=2 ** 32 - 2) + Liberty.format(1, (0, 0, 0), ms=3))
    assert recs[1].time - recs[0].time == pytest.approx(0.005)


def test_csv_lines():
    p = CsvRecords()
    recs = p.feed(b"t,x,y,z\n0.0,0.1,0.2,0.3\n# comment\n\n0.01,0.1,0.19,0.3\nbad,line\n1,2\n0.2,0.3,0.4\n")
    assert [r.time for r in recs] == [0.0, 0.01, None]
    assert recs[2].pos == (0.2, 0.3, 0.4)
    assert p.malformed == 2


def test_unknown_format():
    with pytest.raises(ValueError, match="fastrak-ascii"):
        make_parser("nope")


# -- transports ---------------------------------------------------------------
def _drain(tracker: SerialTracker, want: int, seconds: float = 2.0):
    got = []
    end = time.monotonic() + seconds
    while len(got) < want and time.monotonic() < end:
        got += tracker.read(0.02)
    return got


def test_loop_url_with_inch_units_and_axes():
    axes = Axes(scale=0.0254, map=((0, 1.0), (2, -1.0), (1, 1.0)))   # tracker z points down
    tr = SerialTracker("loop://", "fastrak-ascii", axes)
    tr.open()
    tr._port.write(b"\x00junk" + ASCII_RECORDS)
    events = _drain(tr, 2)
    tr.close()
    assert len(events) == 2
    assert events[0].kind == "sample"
    assert events[0].data["pos"] == pytest.approx([12.34 * 0.0254, -89.01 * 0.0254, -5.67 * 0.0254])
    assert tr.stats.malformed == 1 and tr.stats.records == 2


class FakeDevice:
    """A tracker on a TCP port that streams Liberty records until killed."""

    def __init__(self, port: int = 0):
        self.server = socket.create_server(("127.0.0.1", port))
        self.port = self.server.getsockname()[1]
        self.alive = True
        self.sent = 0
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        try:
            conn, _ = self.server.accept()
        except OSError:
            return
        self.conn = conn
        ms = 0
        while self.alive:
            try:
                conn.sendall(Liberty.format(1, (ms / 100.0, 1.0, 2.0), ms=ms) + (b"\x13" if ms % 40 == 0 else b""))
            except OSError:
                return
            self.sent += 1
            ms += 4
            time.sleep(0.004)

    def kill(self):
        self.alive = False
        for s in (getattr(self, "conn", None), self.server):
            if s is not None:
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                s.close()
        self.thread.join(2)


def test_socket_device_killed_and_restarted_is_reopened_with_backoff():
    dev = FakeDevice()
    port = dev.port
    events, sleeps = [], []
    tr = SerialTracker(f"socket://127.0.0.1:{port}", "liberty")
    lost = []
    runner = DeviceRunner(tr, events.append, first=0.02, longest=0.1,
                          sleep=lambda s: (sleeps.append(s), time.sleep(s)), on_lost=lambda: lost.append(1))
    end = time.monotonic() + 3
    while len(events) < 20 and time.monotonic() < end:
        runner.step()
    assert len(events) >= 20
    dev.kill()
    end = time.monotonic() + 3
    while not lost and time.monotonic() < end:
        runner.step()
    assert lost and tr.stats.losses == 1
    for _ in range(5):        # refused while the device is down: the backoff grows
        runner.step()
    assert sleeps[:5] == pytest.approx([0.02, 0.04, 0.08, 0.1, 0.1])
    dev2 = FakeDevice(port)
    before = len(events)
    end = time.monotonic() + 5
    while len(events) < before + 20 and time.monotonic() < end:
        runner.step()
    dev2.kill()
    assert len(events) >= before + 20
    assert tr.stats.reconnects == 1
    assert tr.stats.malformed >= 1          # the stray \x13 bytes
    times = [e.t for e in events]
    assert all(b > a for a, b in zip(times, times[1:]))


def test_pty_pair_and_a_port_that_vanishes():
    master, slave = os.openpty()
    name = os.ttyname(slave)
    tr = SerialTracker(name, "csv")
    tr.open()
    os.write(master, b"0.0,0.1,0.2,0.3\nnot a record\n0.1,0.1,0.25,0.3\n")
    events = _drain(tr, 2)
    assert [e.data["pos"][1] for e in events] == [0.2, 0.25]
    assert tr.stats.malformed == 1
    os.close(master)
    os.close(slave)
    from aria.intelligence.devices.base import DeviceLost
    with pytest.raises(DeviceLost):
        for _ in range(50):
            tr.read(0.01)
    tr.close()
    # the port is gone for good: opening again is a DeviceLost, not a crash
    missing = SerialTracker("/dev/does-not-exist", "csv")
    with pytest.raises(DeviceLost):
        missing.open()


def test_nothing_a_device_sends_raises():
    import random
    rng = random.Random(5)
    for fmt in ("fastrak-ascii", "fastrak-binary", "liberty", "csv"):
        tr = SerialTracker("loop://", fmt)
        for _ in range(200):
            blob = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80)))
            tr.decode(blob, 0.0)
        assert tr.stats.errors == 0


from hypothesis import given, settings, strategies as st  # noqa: E402

_positions = st.tuples(*[st.floats(-99.0, 99.0, allow_nan=False).map(lambda v: round(v, 2))] * 3)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(_positions, st.binary(max_size=20)), min_size=1, max_size=8), st.integers(1, 50))
def test_every_record_is_recovered_from_garbage_without_record_starts(items, chunk):
    for parser_type, make, starts in (
        (FastrakAscii, lambda p: FastrakAscii.format(1, p, (0.0, 0.0, 0.0)), b"0"),
        (FastrakBinary, lambda p: FastrakBinary.format(2, p), b"0"),
        (Liberty, lambda p: Liberty.format(1, p), b"LP"),
    ):
        stream = b""
        for pos, junk in items:
            junk = bytes(b for b in junk if b not in starts)
            stream += junk + make(pos)
        parser = parser_type()
        got = []
        for i in range(0, len(stream), chunk):
            got += parser.feed(stream[i:i + chunk])
        assert len(got) == len(items), parser_type.name
        assert np.allclose([r.pos for r in got], [p for p, _ in items], atol=1e-4), parser_type.name


@settings(max_examples=80, deadline=None)
@given(st.binary(max_size=400))
def test_arbitrary_bytes_never_raise(blob):
    for parser in (FastrakAscii(), FastrakBinary(), Liberty(), CsvRecords()):
        parser.feed(blob)
        parser.feed(blob[::-1])
