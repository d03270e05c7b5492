"""``aria devices``: list serial ports, HID devices, MIDI ports, cameras and
the device profiles in ``devices/``; ``--learn`` maps the next MIDI note or
control change onto an event in a profile (MIDI-learn)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from aria.commands.arguments import TIMEOUT
from aria.errors import FileError
from aria.paths import DEVICES_DIR

NAME = "devices"
HELP = "list serial ports, HID devices, MIDI ports, cameras and device profiles; MIDI-learn a control"

PROFILES = DEVICES_DIR


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--profiles", default=str(PROFILES), metavar="DIR", help="where device profiles are")
    parser.add_argument("--learn", metavar="PROFILE",
                        help="wait for a MIDI note or control change and add a mapping for it to PROFILE")
    parser.add_argument("--port", metavar="NAME", help="MIDI input port for --learn (default: the first)")
    parser.add_argument("--api", metavar="NAME", default=None,
                        help="MIDI system: default, alsa, jack, coremidi, windows (default: $MIDO_BACKEND or rtmidi's first)")
    parser.add_argument("--map", metavar="KEY=VALUE", nargs="+", default=[],
                        help="what the learned control does, e.g. event=action actor=Giggio group=emocoes action=feliz")
    parser.add_argument("--timeout", type=TIMEOUT, default=30.0, help="seconds to wait when learning")


def serial_ports() -> list[dict]:
    from serial.tools import list_ports
    return [{"device": p.device, "description": p.description, "hwid": p.hwid} for p in list_ports.comports()]


def hid_devices() -> list[dict]:
    try:
        import hid
        found = hid.enumerate()
    except (ImportError, OSError) as exc:
        return [{"error": str(exc)}]
    return [{"vendor_id": f"{d.get('vendor_id', 0):04X}", "product_id": f"{d.get('product_id', 0):04X}",
             "product": d.get("product_string") or "", "manufacturer": d.get("manufacturer_string") or "",
             "path": (d.get("path") or b"").decode("utf-8", "replace")} for d in found]


def midi_ports(api: str | None = None) -> dict:
    """The MIDI ports; what the MIDI system's C library printed meanwhile is
    kept under "library_messages" (in --json), not sprayed on the terminal."""
    from aria.intelligence.devices.midi_input import midi_backend
    from aria.intelligence.devices.native_stderr import native_stderr_held
    out: dict = {}
    with native_stderr_held() as noise:
        for kind, get in (("inputs", "get_input_names"), ("outputs", "get_output_names")):
            try:
                out[kind] = list(getattr(midi_backend(api), get)())
            except Exception as exc:   # rtmidi raises SystemError without an ALSA sequencer
                out[kind] = []
                out["error"] = f"{type(exc).__name__}: {exc}".strip()
    if noise:
        out["library_messages"] = list(dict.fromkeys(noise))
    return out


def profiles(folder: str | Path) -> list[dict]:
    from aria.intelligence.devices.profile import load_profile
    out = []
    for path in sorted(Path(folder).glob("*.toml")):
        try:
            p = load_profile(path)
            where = (f"camera:{p.device.get('index', 0)} ({p.device.get('tracker', 'bright')})" if p.adapter == "camera"
                     else p.device.get("url") or p.device.get("port") or p.device.get("path") or "")
            out.append({"file": str(path), "name": p.name, "adapter": p.adapter, "where": where})
        except FileError as exc:
            out.append({"file": str(path), "error": str(exc)})
    return out


def _learn(args: argparse.Namespace) -> int:
    from aria.intelligence.devices.midi_input import MidiInput, MidiLearn, add_mapping_to_profile
    from aria.intelligence.devices.base import DeviceLost
    target = {}
    for item in args.map:
        key, sep, value = item.partition("=")
        if not sep:
            print(f"aria devices: --map wants KEY=VALUE, got {item!r}", file=sys.stderr)
            return 2
        target[key] = int(value) if value.isdigit() else value
    learn = MidiLearn(target)
    midi = MidiInput(args.port, api=args.api)
    try:
        midi.open()
    except DeviceLost as exc:
        print(f"aria devices: {exc}", file=sys.stderr)
        return 1
    print("move the control to learn …", file=sys.stderr)
    end = time.monotonic() + args.timeout
    try:
        while time.monotonic() < end:
            for event in midi.read(0.05):
                mapping = learn.feed(event)
                if mapping:
                    add_mapping_to_profile(args.learn, mapping)
                    print(json.dumps(mapping))
                    return 0
    except ValueError as exc:
        print(f"aria devices: {exc}", file=sys.stderr)
        return 2
    finally:
        midi.close()
    print("aria devices: nothing learned before the timeout", file=sys.stderr)
    return 1


def run(args: argparse.Namespace) -> int:
    from aria.intelligence.devices.midi_input import midi_api_problem
    problem = midi_api_problem(args.api)
    if problem is not None:
        print(f"aria devices: --{problem}", file=sys.stderr)
        return 2
    if args.learn:
        return _learn(args)
    from aria.intelligence.devices.camera import list_cameras
    report = {"serial": serial_ports(), "hid": hid_devices(), "midi": midi_ports(args.api),
              "cameras": list_cameras(), "profiles": profiles(args.profiles)}
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print("Serial ports:")
    for p in report["serial"] or [{"device": "(none)", "description": ""}]:
        print(f"  {p['device']:<20} {p.get('description', '')}")
    print("HID devices:")
    for d in report["hid"] or [{"vendor_id": "(none)"}]:
        if "error" in d:
            print(f"  (hidapi: {d['error']})")
        elif d["vendor_id"] == "(none)":
            print("  (none)")
        else:
            print(f"  {d['vendor_id']}:{d['product_id']}  {d['manufacturer']} {d['product']}  {d['path']}")
    midi = report["midi"]
    print("MIDI inputs:  " + (", ".join(midi["inputs"]) or "(none)"))
    print("MIDI outputs: " + (", ".join(midi["outputs"]) or "(none)"))
    if midi.get("error"):
        print(f"  ({midi['error']})")
    print("Cameras:")
    for c in report["cameras"] or [{"device": "(none)", "baton": "", "name": ""}]:
        print(f"  {c['device']:<20} {c['baton']:<10} {c['name']}".rstrip())
    print("Device profiles:")
    for p in report["profiles"] or [{"file": "(none)"}]:
        if "error" in p:
            print(f"  {p['file']}: {p['error']}")
        elif "name" in p:
            print(f"  {Path(p['file']).name:<24} {p['adapter']:<7} {p['name']}  {p['where']}")
        else:
            print("  (none)")
    return 0
