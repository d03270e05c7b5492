"""MIDI input through mido: clock and transport as a tempo source, notes and
control changes mapped to events by the profile, and MIDI-learn.

Every message is stamped on arrival (rtmidi drops timestamps). Clock (F8),
Start, Continue, Stop and Song Position become ``clock``, ``start``,
``continue``, ``stop`` and ``position`` events; notes and control changes
become raw ``note``/``cc`` events (kept in logs, used by MIDI-learn) plus
whatever the profile's mappings make of them."""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import mido

from aria.intelligence.devices.base import Adapter, DeviceLost, close_quietly
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.mapping import apply_mapping, matches, validate_mapping
from aria.tomlfile import TomlDocument, dumps, write_atomically


_TABLE_HEADER = re.compile(r"^\s*\[")

# A profile's ``device.api``: which of rtmidi's MIDI systems to open ports on.
MIDI_APIS = {"alsa": "LINUX_ALSA", "jack": "UNIX_JACK", "coremidi": "MACOSX_CORE", "windows": "WINDOWS_MM"}


def midi_api_problem(api: object) -> str | None:
    """Why ``api`` names no MIDI system (a profile's ``api``, ``--api``), or None."""
    if api in (None, "", "default") or api in MIDI_APIS:
        return None
    return f"api must be one of default, {', '.join(MIDI_APIS)}, got {api!r}"


def midi_backend(api: str | None) -> Any:
    """The mido backend for ``api`` (one of :data:`MIDI_APIS`), or mido's
    default (``$MIDO_BACKEND``, else rtmidi's first) for None/"default"."""
    problem = midi_api_problem(api)
    if problem is not None:
        raise ValueError(problem)
    if api in (None, "", "default"):
        return mido
    return mido.Backend(f"mido.backends.rtmidi/{MIDI_APIS[api]}", load=True)


class MidiInput(Adapter):
    kind = "midi"

    def __init__(self, port: str | None, mappings: Iterable[dict[str, Any]] = (),
                 opener: Callable[[str | None], Any] | None = None, name: str | None = None,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep,
                 names: Callable[[], Iterable[str]] | None = None, check_every: float = 1.0,
                 api: str | None = None):
        super().__init__(name or f"midi:{port or 'default'}", clock)
        self.port_name = None if port == "default" else port
        self.mappings = [dict(m) for m in mappings]
        self.api = api
        self.opener = opener or (lambda n: midi_backend(api).open_input(n))
        # rtmidi says nothing when a USB device is unplugged: the port just
        # falls silent. Looking for its name now and then notices.
        self.names = names if names is not None else (
            (lambda: midi_backend(api).get_input_names()) if opener is None else None)
        self.check_every = check_every
        self.sleep = sleep
        self._port = None
        self._checked = -float("inf")
        self._cc: dict[tuple[int, int], int] = {}

    def open(self) -> None:
        self._checked = -float("inf")
        try:
            if self.names is not None and self.port_name is not None and self.port_name not in list(self.names()):
                raise OSError("no such port")
            self._port = self.opener(self.port_name)
        except (OSError, IOError, ValueError, RuntimeError, SystemError) as exc:
            self._port = None
            raise DeviceLost(f"cannot open MIDI input {self.port_name!r}: {exc}") from None

    def read(self, timeout: float) -> list[Event]:
        port = self._port
        if port is None:
            raise DeviceLost("not open")
        out: list[Event] = []
        self._check_present()
        end = self.clock() + timeout
        while True:
            try:
                if getattr(port, "closed", False):
                    raise DeviceLost("port closed")
                msg = port.poll()
            except DeviceLost:
                raise
            except (OSError, IOError, RuntimeError) as exc:
                raise DeviceLost(str(exc)) from None
            if msg is None:
                if out or self.clock() >= end:
                    return out
                self.sleep(0.001)
                continue
            out += self.message(msg, self.clock())

    def _check_present(self) -> None:
        if self.names is None or self.port_name is None:
            return
        now = self.clock()
        if now - self._checked < self.check_every:
            return
        self._checked = now
        try:
            # ask the open port's own client: listing through mido makes two
            # new MIDI clients each time, and under JACK each new client
            # reshuffles the graph and can drop that cycle's MIDI
            listing = getattr(getattr(self._port, "_rt", None), "get_ports", None)
            present = self.port_name in list(listing() if callable(listing) else self.names())
        except Exception:   # the MIDI system itself went away
            present = False
        if not present:
            raise DeviceLost(f"MIDI port {self.port_name!r} is gone")

    def message(self, msg: Any, t: float) -> list[Event]:
        """One mido message → events; anything odd is counted, never raised."""
        try:
            return self._message(msg, t)
        except (AttributeError, TypeError, ValueError, KeyError) as exc:
            self.stats.malformed += 1
            self.stats.last_error = f"bad message: {exc}"
            return []

    def _message(self, msg: Any, t: float) -> list[Event]:
        kind = msg.type
        ev = lambda k, d=None: Event(t, self.name, k, d or {})   # noqa: E731
        if kind == "clock":
            self.stats.records += 1
            return [ev("clock")]
        if kind in ("start", "continue", "stop"):
            self.stats.records += 1
            return [ev(kind)]
        if kind == "songpos":
            self.stats.records += 1
            return [ev("position", {"sixteenths": int(msg.pos)})]
        if kind in ("note_on", "note_off"):
            on = kind == "note_on" and msg.velocity > 0
            channel = msg.channel + 1
            out = [ev("note", {"channel": channel, "number": msg.note, "value": msg.velocity if on else 0})]
            for m in self.mappings:
                if matches(m, "note", channel, msg.note):
                    out += apply_mapping(m, "note", msg.velocity, on, t, self.name)
            self.stats.records += 1
            return out
        if kind == "control_change":
            channel = msg.channel + 1
            key = (channel, msg.control)
            previous = self._cc.get(key)
            self._cc[key] = msg.value
            out = [ev("cc", {"channel": channel, "number": msg.control, "value": msg.value})]
            for m in self.mappings:
                if matches(m, "cc", channel, msg.control):
                    out += apply_mapping(m, "cc", msg.value, True, t, self.name, previous)
            self.stats.records += 1
            return out
        return []   # other messages (pitch bend, sysex …) mean nothing here

    def decode_bytes(self, data: bytes, t: float) -> list[Event]:
        """Raw MIDI bytes (e.g. from a serial MIDI interface) → events; bytes
        that make no message are counted as malformed."""
        parser = mido.Parser()
        try:
            parser.feed(data)
        except (ValueError, TypeError):
            self.stats.malformed += 1
            return []
        out: list[Event] = []
        for msg in parser:
            out += self.message(msg, t)
        return out

    def close(self) -> None:
        port, self._port = self._port, None
        close_quietly(port)


class MidiLearn:
    """Waits for the next note or control change and makes a mapping of it:
    the controller (a Buchla Lightning, a pad) is moved, Aria learns it."""

    def __init__(self, target: dict[str, Any]):
        self.target = dict(target)
        self.learned: dict[str, Any] | None = None

    def feed(self, event: Event) -> dict[str, Any] | None:
        if self.learned is not None or event.kind not in ("note", "cc"):
            return None
        if event.kind == "note" and event.data.get("value", 0) == 0:
            return None   # learn on the press, not the release
        mapping = {"input": event.kind, "channel": int(event.data["channel"]),
                   "number": int(event.data["number"]), **self.target}
        why = validate_mapping(mapping)
        if why:
            raise ValueError(why)
        self.learned = mapping
        return mapping


def add_mapping_to_profile(path: str | Path, mapping: dict[str, Any]) -> None:
    """Append a learned mapping to a profile, replacing one for the same
    input, and write it atomically. The file is edited, not rewritten: its
    comments, order and layout stay; only the replaced ``[[mapping]]`` table
    goes and the new one is added at the end."""
    import tomllib
    doc = TomlDocument.load(path)
    existing = doc.data.get("mapping", [])
    same = [i for i, m in enumerate(existing)
            if m.get("input") == mapping["input"] and m.get("number") == mapping["number"]
            and m.get("channel") == mapping.get("channel")]
    wanted = [m for i, m in enumerate(existing) if i not in same] + [mapping]
    lines = doc.text.splitlines(keepends=True)
    heads = doc.headers("mapping")
    if len(heads) == len(existing):   # one [[mapping]] header per entry: edit the text
        starts = [i for i, line in enumerate(lines) if _TABLE_HEADER.match(line)]
        drop: set[int] = set()
        for i in same:
            first = heads[i] - 1
            later = [j for j in starts if j > first]
            drop.update(range(first, later[0] if later else len(lines)))
        text = "".join(line for j, line in enumerate(lines) if j not in drop).rstrip("\n")
        text = (text + "\n\n" if text else "") + "[[mapping]]\n" + dumps(mapping)
        try:
            if tomllib.loads(text).get("mapping") == wanted:
                write_atomically(path, text)
                return
        except tomllib.TOMLDecodeError:
            pass
    data = dict(doc.data)   # an inline array of mappings: rewrite from the data
    data["mapping"] = wanted
    write_atomically(path, dumps(data))