"""Device profiles: the TOML files in ``devices/`` that choose an adapter
and say how its input maps onto Aria (see docs/devices.md).

```toml
[device]
name = "Polhemus Fastrak (ASCII)"
adapter = "serial"              # serial | hid | midi | osc | camera
url = "socket://127.0.0.1:7007" # any pyserial URL, or a port name
baudrate = 115200
format = "fastrak-ascii"        # fastrak-binary | liberty | csv
init = ["F", "C"]               # bytes sent after opening (ASCII, continuous)
station = 1

[axes]
units = "inch"                  # m | cm | mm | inch
up = "-z"                       # the tracker axis (with sign) that points up
map = ["x", "-z", "y"]          # tracker axes giving Aria's x, y (up), z

[conductor]                     # FollowerSettings fields
anticipation = 0.12

[[mapping]]                     # MIDI / OSC input → events (see the docs)
```"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from aria.errors import FileError, Problem
from aria.intelligence.conductor.follower import FollowerSettings
from aria.tomlfile import TomlDocument

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "in": 0.0254}
ADAPTERS = ("serial", "hid", "midi", "osc", "camera")
_AXES = {"x": 0, "y": 1, "z": 2}


def parse_axis(text: str) -> tuple[int, float]:
    """``"-z"`` → (2, −1.0)."""
    t = text.strip().lower()
    sign = -1.0 if t.startswith("-") else 1.0
    t = t.lstrip("+-")
    if t not in _AXES:
        raise ValueError(f"axis must be x, y or z with an optional sign, got {text!r}")
    return _AXES[t], sign


@dataclass(frozen=True)
class Axes:
    scale: float = 1.0
    map: tuple[tuple[int, float], ...] = ((0, 1.0), (1, 1.0), (2, 1.0))

    def to_aria(self, pos: tuple[float, ...]) -> list[float]:
        """Tracker units and axes → metres with y up."""
        return [sign * pos[i] * self.scale for i, sign in self.map]


@dataclass(frozen=True)
class Profile:
    path: str
    name: str
    adapter: str
    device: dict[str, Any]
    axes: Axes
    conductor: FollowerSettings
    mappings: tuple[dict[str, Any], ...] = ()
    raw: dict[str, Any] = field(default_factory=dict)


# What a [device] table may hold, per adapter: key → (what it is, check).
# Checked when the profile loads, so `aria check` and the show refuse the
# same files and no adapter meets a value it cannot use.
def _integer(low: int, high: int) -> tuple[str, Callable[[Any], bool]]:
    return (f"an integer from {low} to {high}",
            lambda v: isinstance(v, int) and not isinstance(v, bool) and low <= v <= high)


def _number(low: float, high: float) -> tuple[str, Callable[[Any], bool]]:
    return (f"a number from {low:g} to {high:g}",
            lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            and low <= v <= high)


_TEXT = ("a string", lambda v: isinstance(v, str) and 0 < len(v) <= 1024)
_TABLE = ("a table", lambda v: isinstance(v, dict))
_TABLES = ("a list of tables", lambda v: isinstance(v, list) and all(isinstance(t, dict) for t in v))
_COMMON: dict[str, tuple[str, Callable[[Any], bool]]] = {"name": _TEXT, "adapter": _TEXT, "api": _TEXT}
_HSV = ("three integers from 0 to 255 (OpenCV HSV)", lambda v: isinstance(v, list) and len(v) == 3 and all(
    isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= 255 for c in v))


def _is_tracker(value: Any) -> bool:
    from aria.intelligence.devices.camera import TRACKERS     # late: the camera module is the one list
    return value in TRACKERS


_TRACKER = ("bright, colour or motion", _is_tracker)
DEVICE_FIELDS: dict[str, dict[str, tuple[str, Callable[[Any], bool]]]] = {
    "serial": {"url": _TEXT, "baudrate": _integer(50, 4_000_000), "format": _TEXT,
               "init": ("a list of ASCII strings", lambda v: isinstance(v, list) and all(
                   isinstance(c, str) and c.isascii() and len(c) <= 256 for c in v)),
               "station": _integer(1, 16), "rate": _number(0.1, 100_000.0)},
    "hid": {"kind": ("generic or wiimote", lambda v: v in ("generic", "wiimote")),
            "vendor_id": _integer(0, 0xFFFF), "product_id": _integer(0, 0xFFFF), "report_id": _integer(0, 255),
            "report_size": _integer(1, 4096), "mode": ("ir or accel", lambda v: v in ("ir", "accel")),
            "metres_per_pixel": _number(1e-6, 1.0), "tap_threshold_g": _number(0.01, 100.0),
            "tap_refractory": _number(0.0, 10.0), "zero": _integer(0, 255), "one_g": _integer(1, 255),
            "buttons": _TABLE, "axis": _TABLES, "button": _TABLES, "path": _TEXT},
    "midi": {"port": _TEXT},
    "osc": {"host": _TEXT, "port": _integer(1, 65535), "vmc_actor": _TEXT, "blend_map": _TABLE},
    "camera": {"index": _integer(0, 63), "tracker": _TRACKER, "threshold": _integer(0, 255),
               "hsv_low": _HSV, "hsv_high": _HSV, "motion_threshold": _integer(0, 255),
               "min_area": _integer(1, 1_000_000), "mirror": ("true or false", lambda v: isinstance(v, bool)),
               "width": _integer(16, 7680), "height": _integer(16, 4320), "preview_width": _integer(16, 1024)},
}


def _device_problems(doc: TomlDocument, device: dict[str, Any], adapter: str) -> list[Problem]:
    known = {**_COMMON, **DEVICE_FIELDS[adapter]}
    problems = []
    for key, value in device.items():
        line = doc.line_of(key, "device")
        if key not in known:
            problems.append(Problem(doc.path, line, f"unknown {adapter} device field {key!r} "
                                                    f"(known: {', '.join(sorted(known))})"))
        elif not known[key][1](value):
            problems.append(Problem(doc.path, line, f"device {key} must be {known[key][0]}, got {value!r:.60}"))
    if adapter == "serial" and not problems:
        from aria.intelligence.devices.records import make_parser
        try:
            make_parser(device.get("format", "csv"))
        except ValueError as exc:
            problems.append(Problem(doc.path, doc.line_of("format", "device"), str(exc)))
    return problems


def _conductor_settings(doc: TomlDocument, table: dict[str, Any]) -> FollowerSettings:
    known = {f.name for f in fields(FollowerSettings)}
    problems = []
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        if key not in known:
            problems.append(Problem(doc.path, doc.line_of(key, "conductor"),
                                    f"unknown conductor setting {key!r} (known: {', '.join(sorted(known))})"))
            continue
        kwargs[key] = tuple(value) if isinstance(value, list) else value
    if problems:
        raise FileError(problems)
    try:
        return FollowerSettings(**kwargs)
    except (TypeError, ValueError) as exc:
        named = next((k for k in kwargs if str(exc).startswith(k)), None)
        line = doc.line_of(named, "conductor") if named else (doc.headers("conductor") or (1,))[0]
        raise FileError.single(doc.path, line, f"conductor: {exc}") from None


def load_profile(path: str | Path) -> Profile:
    doc = TomlDocument.load(path)
    return profile_from_document(doc)


def profile_from_document(doc: TomlDocument) -> Profile:
    data = doc.data
    device = data.get("device")
    if not isinstance(device, dict):
        raise FileError.single(doc.path, 1, "a device profile needs a [device] table")
    adapter = device.get("adapter")
    if adapter not in ADAPTERS:
        raise FileError.single(doc.path, doc.line_of("adapter", "device"),
                               f"adapter must be one of {', '.join(ADAPTERS)}, got {adapter!r}")
    problems = _device_problems(doc, device, adapter)
    if problems:
        raise FileError(problems)
    if "api" in device:             # the MIDI system (a midi: source may take it from any profile)
        from aria.intelligence.devices.midi_input import midi_api_problem
        problem = midi_api_problem(device["api"])
        if problem is not None:
            raise FileError.single(doc.path, doc.line_of("api", "device"), problem)
    axes_table = data.get("axes", {})
    try:
        units = axes_table.get("units", "m")
        if units not in UNITS:
            raise ValueError(f"units must be one of {', '.join(UNITS)}, got {units!r}")
        if "map" in axes_table:
            mapping = tuple(parse_axis(a) for a in axes_table["map"])
            if len(mapping) != 3:
                raise ValueError("map must name three axes")
        elif "up" in axes_table:
            up = parse_axis(axes_table["up"])
            rest = [(i, 1.0) for i in range(3) if i != up[0]]
            mapping = (rest[0], up, rest[1])
        else:
            mapping = ((0, 1.0), (1, 1.0), (2, 1.0))
        axes = Axes(scale=UNITS[units], map=mapping)
    except (ValueError, AttributeError, TypeError) as exc:
        raise FileError.single(doc.path, doc.headers("axes")[0] if doc.headers("axes") else 1,
                               f"axes: {exc}") from None
    if adapter == "camera":
        from aria.intelligence.devices.camera import TrackerSettings
        try:
            TrackerSettings.from_device(device)
        except (TypeError, ValueError) as exc:
            raise FileError.single(doc.path, doc.headers("device")[0] if doc.headers("device") else 1,
                                   f"device: {exc}") from None
    conductor = _conductor_settings(doc, data.get("conductor", {}))
    mappings = data.get("mapping", [])
    if not isinstance(mappings, list):
        raise FileError.single(doc.path, doc.line_of("mapping"), "mapping must be [[mapping]] tables")
    from aria.intelligence.devices.mapping import validate_mapping   # late: mapping imports events only
    problems = []
    for i, m in enumerate(mappings):
        why = validate_mapping(m)
        if why:
            problems.append(Problem(doc.path, (doc.headers("mapping") or [1] * (i + 1))[i]
                                    if i < len(doc.headers("mapping")) else 1, f"mapping: {why}"))
    if problems:
        raise FileError(problems)
    return Profile(path=doc.path, name=str(device.get("name", Path(doc.path).stem)), adapter=adapter,
                   device=device, axes=axes, conductor=conductor, mappings=tuple(mappings), raw=data)
