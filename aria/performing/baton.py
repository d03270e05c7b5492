"""Where ``aria perform`` gets its conductor: ``--baton SOURCE`` or the first
device a profile in ``devices/`` finds, else the mouse and the space bar.

Recorded sources (``log:``, ``csv:``) are event lists replayed on the show's
clock; ``serial:``, ``midi:`` and ``osc:`` are opened by the same code as
``aria beats`` (:func:`aria.intelligence.devices.sources.open_source`);
``hid:VID:PID`` takes the profile in ``devices/`` for that device;
``mouse`` and ``tap`` are the window's own input; ``score`` is no conductor
at all (the score's own tempo)."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from aria.intelligence.conductor.meter import BeatRule, recorded_rule
from aria.intelligence.devices.base import Adapter
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.profile import Profile, load_profile
from aria.intelligence.devices.sources import FileSource, SourceError, open_source
from aria.intelligence.devices.log import shifted_to_zero
from aria.performing.production import PROFILES

WINDOW_SOURCES = ("mouse", "tap")


@dataclass
class Baton:
    """What conducts: a recording, a live adapter, the window's input, or the score."""

    spec: str
    kind: str                                   # recording, device, window, score
    events: list[Event] = field(default_factory=list)
    header: dict = field(default_factory=dict)
    adapter: Adapter | None = None
    profile: Profile | None = None
    note: str = ""                              # how it was chosen, for the start-up line
    beat_rule: BeatRule | None = None           # a recording's beat (None: the performance's)

    @property
    def anticipation(self) -> float | None:
        if self.profile is not None:
            return self.profile.conductor.anticipation
        value = self.header.get("anticipation")
        return float(value) if isinstance(value, (int, float)) else None


def _hid_profile(vid: int, pid: int, folder: Path = PROFILES) -> Profile | None:
    for path in sorted(folder.glob("*.toml")):
        try:
            p = load_profile(path)
        except Exception:
            continue
        if p.adapter == "hid" and int(p.device.get("vendor_id", -1)) == vid and int(p.device.get("product_id", -1)) == pid:
            return p
    return None


def open_baton(spec: str | None, profile: Profile | None = None,
               clock: Callable[[], float] | None = None) -> Baton:
    """The conductor ``spec`` names (``None``: detect one)."""
    if spec is None:
        return detect_baton(clock)
    if spec in WINDOW_SOURCES:
        return Baton(spec, "window", note="drag with the mouse as a baton, or tap the space bar")
    if spec == "score":
        return Baton(spec, "score", note="no conductor: the score's own tempo")
    scheme, _, rest = spec.partition(":")
    if scheme == "hid":
        try:
            vid, pid = (int(x, 16) for x in rest.split(":"))
        except ValueError:
            raise SourceError(f"hid: needs VID:PID in hexadecimal (hid:057E:0306), got {spec!r}") from None
        p = profile if profile is not None else _hid_profile(vid, pid)
        if p is None:
            raise SourceError(f"no profile in devices/ describes HID {vid:04X}:{pid:04X}; write one "
                              "(docs/devices.md, Profiles) and pass --profile FILE")
        from aria.intelligence.devices.registry import adapter_from_profile
        return Baton(spec, "device", adapter=adapter_from_profile(p, clock=clock), profile=p)
    source = open_source(spec, profile, clock=clock) if clock is not None else open_source(spec, profile)
    if isinstance(source, FileSource):
        rule, note = recording_rule(spec, source.header)
        return Baton(spec, "recording", events=shifted_to_zero(source.events), header=source.header,
                     profile=profile, beat_rule=rule, note=note)
    return Baton(spec, "device", adapter=source, profile=profile)


def recording_rule(spec: str, header: dict) -> tuple[BeatRule | None, str]:
    """The beat a recording's conductor beat (its header's ``beat``) and,
    for a log that does not say, a line saying how it is replayed."""
    try:
        rule = recorded_rule(header)
    except ValueError as exc:
        raise SourceError(f"{spec}: {exc}") from None
    if "aria_log" in header and "beat" not in header and "beats_per_bar" not in header:
        return rule, ("the log's header names no beat: one ictus a quarter note, as logs were "
                      "followed before the score's meter was")
    return rule, ""


def _serial_present(url: str) -> bool:
    if "://" in url:
        return False                 # a network URL may be anything: never guessed
    return os.path.exists(url)


def detect_baton(clock: Callable[[], float] | None = None, folder: Path = PROFILES) -> Baton:
    """The first profile in ``devices/`` whose device is plugged in (serial
    ports that exist, HID devices enumerated, MIDI inputs present), else the
    window's mouse and space bar. OSC is never guessed: it always 'opens'."""
    from aria.intelligence.devices.registry import adapter_from_profile
    hid_found: set[tuple[int, int]] | None = None
    midi_inputs: list[str] | None = None
    for path in sorted(folder.glob("*.toml")):
        try:
            p = load_profile(path)
        except Exception:
            continue
        d = p.device
        present = False
        if p.adapter == "serial":
            present = bool(d.get("url")) and _serial_present(str(d["url"]))
        elif p.adapter == "hid":
            if hid_found is None:
                try:
                    import hid
                    hid_found = {(x.get("vendor_id"), x.get("product_id")) for x in hid.enumerate()}
                except Exception:
                    hid_found = set()
            present = (d.get("vendor_id"), d.get("product_id")) in hid_found
        elif p.adapter == "midi":
            if midi_inputs is None:
                from aria.music.drivers import quiet_stderr
                try:
                    import mido
                    with quiet_stderr():       # rtmidi prints ALSA's complaints where there is no sequencer
                        midi_inputs = list(mido.get_input_names())
                except Exception:
                    midi_inputs = []
            port = d.get("port")
            present = bool(midi_inputs) and (port is None or any(str(port) in name for name in midi_inputs))
        if present:
            kw = {} if clock is None else {"clock": clock}
            return Baton(f"profile:{path.name}", "device", adapter=adapter_from_profile(p, **kw), profile=p,
                         note=f"found {p.name} ({path.name})")
    return Baton("mouse", "window", note="no device found: drag with the mouse as a baton, or tap the space bar")
