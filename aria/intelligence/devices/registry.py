"""Adapters are plug-ins chosen by a profile's ``device.adapter``: one
factory per name. A new device kind is one adapter class plus one line here."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from aria.intelligence.devices.base import Adapter
from aria.intelligence.devices.profile import Profile


def _serial(p: Profile, clock: Callable[[], float], **kw: Any) -> Adapter:
    from aria.intelligence.devices.serial_tracker import SerialTracker
    return SerialTracker.from_profile(p, clock=clock, url=kw.get("url"))


def _hid(p: Profile, clock: Callable[[], float], **kw: Any) -> Adapter:
    from aria.intelligence.devices.hid_input import GenericHid, WiiRemote, WiiSettings
    d = p.device
    transport = kw.get("transport")
    if d.get("kind", "generic") == "wiimote":
        fields = {k: d[k] for k in ("mode", "metres_per_pixel", "tap_threshold_g", "tap_refractory", "zero", "one_g")
                  if k in d}
        if "buttons" in d:
            fields["buttons"] = tuple((str(k), str(v)) for k, v in d["buttons"].items())
        return WiiRemote(transport, WiiSettings(**fields), name=p.name, clock=clock)
    return GenericHid.from_profile(d, transport=transport, clock=clock)


def _midi(p: Profile, clock: Callable[[], float], **kw: Any) -> Adapter:
    from aria.intelligence.devices.midi_input import MidiInput
    return MidiInput(kw.get("port", p.device.get("port")), p.mappings, opener=kw.get("opener"),
                     name=p.name, clock=clock, api=p.device.get("api"))


def _osc(p: Profile, clock: Callable[[], float], **kw: Any) -> Adapter:
    from aria.intelligence.devices.osc_input import OscInput
    d = p.device
    return OscInput(int(kw.get("port", d.get("port", 9000))), host=str(d.get("host", "127.0.0.1")),
                    vmc_actor=d.get("vmc_actor"), blend_map=d.get("blend_map"), name=p.name, clock=clock)


def _camera(p: Profile, clock: Callable[[], float], **kw: Any) -> Adapter:
    from aria.intelligence.devices.camera import CameraBaton, TrackerSettings
    return CameraBaton(kw.get("index", p.device.get("index", 0)), TrackerSettings.from_device(p.device), name=p.name,
                       clock=clock, opener=kw.get("opener"))


FACTORIES: dict[str, Callable[..., Adapter]] = {"serial": _serial, "hid": _hid, "midi": _midi, "osc": _osc,
                                                "camera": _camera}


def adapter_from_profile(profile: Profile, clock: Callable[[], float] = time.monotonic, **overrides: Any) -> Adapter:
    """The adapter a profile names; ``overrides`` replace its port/URL or
    inject a transport (tests)."""
    return FACTORIES[profile.adapter](profile, clock, **overrides)
