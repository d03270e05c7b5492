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
        raise FileError.single(doc.path, doc.headers("conductor")[0] if doc.headers("conductor") else 1,
                               f"conductor: {exc}") from None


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
