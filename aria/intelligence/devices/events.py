"""What every device turns its input into: one small time-stamped event.

Kinds (``data`` fields in brackets):

- ``sample`` baton position [pos: x, y, z in metres, y up; station]
- ``tap`` a beat marked by hand; ``beat`` a beat from a source that knows it
  [index?, bpm?]; ``tempo`` [bpm]; ``dynamics`` [value 0..1]
- ``start``, ``stop``, ``continue`` transport; ``position`` [beat] a seek;
  ``clock`` one MIDI timing clock (24 per quarter note)
- ``action`` [actor, group, action, intensity?, time_in?, time_dur?, time_out?];
  ``stop_action`` [actor, group, action]; ``transparency`` [actor, group, value];
  ``order`` [actor, groups]
- ``mouth`` [actor, shape, duration?]; ``phoneme`` [actor, phoneme, duration?]
- ``channels`` [actor, values: {channel: value}] live puppetry (VMC)
- ``note``/``cc`` raw MIDI input kept for MIDI-learn [channel, number, value]

Events are plain data so that logs replay them exactly."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

KINDS = frozenset({
    "sample", "tap", "beat", "tempo", "dynamics", "start", "stop", "continue", "position", "clock",
    "action", "stop_action", "transparency", "order", "mouth", "phoneme", "channels", "note", "cc",
})


class BadEvent(ValueError):
    pass


@dataclass(frozen=True)
class Event:
    t: float
    source: str
    kind: str
    data: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise BadEvent(f"unknown event kind {self.kind!r}")
        if not isinstance(self.t, (int, float)) or not math.isfinite(self.t):
            raise BadEvent("event time must be a finite number")

    def to_json(self) -> str:
        record = {"t": round(float(self.t), 9), "src": self.source, "kind": self.kind}
        record.update(self.data)
        return json.dumps(record, separators=(",", ":"), sort_keys=False)

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> "Event":
        if not isinstance(record, dict):
            raise BadEvent("a record must be a JSON object")
        try:
            t = record["t"]
            kind = record["kind"]
        except KeyError as exc:
            raise BadEvent(f"missing field {exc.args[0]!r}") from None
        if isinstance(t, bool) or not isinstance(t, (int, float)):
            raise BadEvent("t must be a number")
        data = {k: v for k, v in record.items() if k not in ("t", "src", "kind")}
        return cls(float(t), str(record.get("src", "")), str(kind), data)
