"""Mappings from raw controller input (MIDI notes and control changes) to
Aria events, as written in a profile's ``[[mapping]]`` tables::

    [[mapping]]
    input = "note"          # note | cc
    channel = 1             # 1–16; omitted: any channel
    number = 60             # note or controller number
    event = "action"        # action | stop_action | transparency | tap | start | stop
                            # | tempo | dynamics | mouth
    actor = "Giggio"
    group = "emocoes"
    action = "feliz"
    release = "stop"        # notes: a note-off stops the action ("none" keeps it)

A note-on starts the action with intensity velocity/127 (``intensity`` fixes
it); a control change sets transparency (or dynamics, or tempo between
``low`` and ``high`` BPM) from value/127; taps, start and stop fire on
note-on or on a control change crossing 64 upwards."""

from __future__ import annotations

from typing import Any

from aria.intelligence.devices.events import Event

EVENTS = ("action", "stop_action", "transparency", "tap", "start", "stop", "tempo", "dynamics", "mouth")
_NEEDS = {
    "action": ("actor", "group", "action"),
    "stop_action": ("actor", "group", "action"),
    "transparency": ("actor", "group"),
    "mouth": ("actor", "shape"),
}


def validate_mapping(m: Any) -> str | None:
    """Why a mapping table is wrong, or None."""
    if not isinstance(m, dict):
        return "each mapping must be a table"
    if m.get("input") not in ("note", "cc"):
        return f"input must be 'note' or 'cc', got {m.get('input')!r}"
    number = m.get("number")
    if isinstance(number, bool) or not isinstance(number, int) or not 0 <= number <= 127:
        return f"number must be an integer 0..127, got {number!r}"
    channel = m.get("channel")
    if channel is not None and (isinstance(channel, bool) or not isinstance(channel, int) or not 1 <= channel <= 16):
        return f"channel must be 1..16, got {channel!r}"
    event = m.get("event")
    if event not in EVENTS:
        return f"event must be one of {', '.join(EVENTS)}, got {event!r}"
    for key in _NEEDS.get(event, ()):
        if not isinstance(m.get(key), str) or not m[key]:
            return f"event {event!r} needs {key!r}"
    if m.get("release", "stop") not in ("stop", "none"):
        return "release must be 'stop' or 'none'"
    return None


def matches(m: dict[str, Any], kind: str, channel: int, number: int) -> bool:
    """``channel`` is 1-based, as people count MIDI channels."""
    return (m["input"] == kind and m["number"] == number
            and (m.get("channel") is None or m["channel"] == channel))


def apply_mapping(m: dict[str, Any], kind: str, value: int, on: bool, t: float, source: str,
                  previous: int | None = None) -> list[Event]:
    """Events for one matched input. ``value`` is velocity or controller
    value; ``on`` is False for a note-off; ``previous`` the controller's last
    value (for threshold crossings)."""
    event = m["event"]
    fraction = max(0.0, min(1.0, value / 127.0))
    crossed = (kind == "note" and on) or (kind == "cc" and value >= 64 and (previous is None or previous < 64))
    target = {k: m[k] for k in ("actor", "group", "action") if k in m}
    if event == "action":
        if kind == "note" and not on:
            if m.get("release", "stop") == "stop":
                return [Event(t, source, "stop_action", target)]
            return []
        if kind == "cc" and not crossed:
            return []
        intensity = float(m.get("intensity", fraction if kind == "note" else 1.0))
        return [Event(t, source, "action", {**target, "intensity": intensity})]
    if event == "stop_action":
        return [Event(t, source, "stop_action", target)] if crossed else []
    if event == "transparency":
        if kind == "note":
            return [Event(t, source, "transparency", {**target, "value": 0.0 if on else 1.0})]
        return [Event(t, source, "transparency", {**target, "value": fraction})]
    if event == "dynamics":
        return [Event(t, source, "dynamics", {"value": fraction})]
    if event == "tempo":
        low, high = float(m.get("low", 40.0)), float(m.get("high", 180.0))
        return [Event(t, source, "tempo", {"bpm": low + (high - low) * fraction})]
    if event == "mouth":
        if kind == "note" and not on:
            return [Event(t, source, "mouth", {"actor": m["actor"], "shape": "rest"})]
        return [Event(t, source, "mouth", {"actor": m["actor"], "shape": m["shape"]})] if crossed else []
    # tap, start, stop
    return [Event(t, source, event, {})] if crossed else []
