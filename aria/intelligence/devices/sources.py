"""Conductor sources named on the command line: ``csv:FILE``, ``log:FILE``,
``video:FILE``, ``serial:URL``, ``midi:PORT``, ``osc:PORT``, ``camera:N``.
File sources are lists of events on their own (virtual) time; live ones are
adapters to run."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from aria.errors import FileError
from aria.intelligence.devices.base import Adapter
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.log import FileSource, read_log
from aria.intelligence.devices.profile import Axes, Profile
from aria.intelligence.devices.records import CsvRecords

SCHEMES = ("csv", "log", "video", "serial", "midi", "osc", "camera")


class SourceError(ValueError):
    pass


def read_csv_file(path: str | Path, axes: Axes = Axes(), rate: float = 100.0) -> FileSource:
    """``t,x,y,z`` lines keep their times; ``x,y,z`` lines get ``i / rate``."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise FileError.single(path, 0, f"cannot read: {exc.strerror}") from None
    parser = CsvRecords()
    records = parser.feed(data + b"\n")
    events = []
    last = -float("inf")
    for i, r in enumerate(records):
        t = r.time if r.time is not None else i / rate
        if t <= last:
            parser.malformed += 1   # time must move forward
            continue
        last = t
        events.append(Event(t, f"csv:{Path(path).name}", "sample", {"pos": axes.to_aria(r.pos)}))
    return FileSource(events, parser.malformed, {"source": str(path)})


def split_source(spec: str) -> tuple[str, str]:
    scheme, sep, rest = spec.partition(":")
    if not sep or scheme not in SCHEMES or not rest:
        raise SourceError(f"source must be one of {', '.join(s + ':…' for s in SCHEMES)}, got {spec!r}")
    return scheme, rest


def open_source(spec: str, profile: Profile | None = None,
                clock: Callable[[], float] = time.monotonic) -> FileSource | Adapter:
    scheme, rest = split_source(spec)
    axes = profile.axes if profile is not None else Axes()
    if scheme == "csv":
        rate = float(profile.device.get("rate", 100.0)) if profile is not None else 100.0
        return read_csv_file(rest, axes, rate)
    if scheme == "log":
        if not Path(rest).is_file():
            raise FileError.single(rest, 0, "no such log file")
        log = read_log(rest)
        return FileSource(log.events, log.malformed, log.header)
    if scheme in ("video", "camera"):
        from aria.intelligence.devices.camera import CameraBaton, TrackerSettings, read_video_file
        try:
            settings = TrackerSettings.from_device(profile.device) if profile is not None else TrackerSettings()
        except (TypeError, ValueError) as exc:
            raise SourceError(f"{profile.path}: {exc}") from None
        if scheme == "video":
            return read_video_file(rest, settings)
        try:
            index: int | str = int(rest)
        except ValueError:
            index = rest             # a device path or a stream URL
        return CameraBaton(index, settings, clock=clock)
    if scheme == "serial":
        from aria.intelligence.devices.serial_tracker import SerialTracker
        if profile is not None and profile.adapter == "serial":
            return SerialTracker.from_profile(profile, clock=clock, url=rest)
        return SerialTracker(rest, "csv", axes, clock=clock)
    if scheme == "midi":
        from aria.intelligence.devices.midi_input import MidiInput
        mappings = profile.mappings if profile is not None else ()
        api = profile.device.get("api") if profile is not None else None
        return MidiInput(None if rest == "default" else rest, mappings, clock=clock, api=api)
    from aria.intelligence.devices.osc_input import OscInput
    try:
        port = int(rest)
    except ValueError:
        raise SourceError(f"osc: needs a UDP port number, got {rest!r}") from None
    if not 1 <= port <= 65535:
        raise SourceError(f"osc: the UDP port must be 1 to 65535, got {port}")
    vmc_actor = profile.device.get("vmc_actor") if profile is not None else None
    return OscInput(port, host=str(profile.device.get("host", "127.0.0.1")) if profile else "127.0.0.1",
                    vmc_actor=vmc_actor, clock=clock)
