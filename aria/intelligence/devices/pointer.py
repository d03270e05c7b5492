"""The mouse as a baton and a key as a tap: plain functions the window calls.

Dragging with the button held is conducting: each motion is a ``sample``
with the pointer's height on screen as the baton's height (pixels to metres
by ``metres_per_pixel``, screen y grows downwards so it is flipped). The
space bar (or any key in ``tap_keys``) is a ``tap``."""

from __future__ import annotations

from collections.abc import Callable, Iterable

from aria.intelligence.devices.events import Event


class MouseBaton:
    def __init__(self, sink: Callable[[Event], object], metres_per_pixel: float = 0.0005,
                 tap_keys: Iterable[str] = ("space",), source: str = "mouse"):
        self.sink = sink
        self.scale = metres_per_pixel
        self.tap_keys = frozenset(tap_keys)
        self.source = source
        self.dragging = False
        self.samples = 0
        self.taps = 0
        self.last_sample: float | None = None
        self.last_tap: float | None = None
        self.hovered_at: float | None = None     # the last motion without the button: conducts nothing

    def press(self, t: float, x: float, y: float) -> None:
        self.dragging = True
        self.motion(t, x, y)

    def release(self, t: float, x: float, y: float) -> None:
        self.motion(t, x, y)
        self.dragging = False

    def motion(self, t: float, x: float, y: float) -> None:
        if not self.dragging:
            self.hovered_at = t
            return
        self.samples += 1
        self.last_sample = t
        self.sink(Event(t, self.source, "sample", {"pos": [x * self.scale, -y * self.scale, 0.0]}))

    def key(self, t: float, name: str) -> bool:
        """True when the key was a tap."""
        if name.lower() in self.tap_keys:
            self.taps += 1
            self.last_tap = t
            self.sink(Event(t, "keyboard", "tap", {}))
            return True
        return False

    def statuses(self, now: float, recent: float = 2.0) -> list[tuple[str, str, str]]:
        """(name, state, detail) for the mouse and the keyboard once they have
        conducted: "conducting" within ``recent`` seconds, else "idle"."""
        rows = []
        for name, count, last, unit in (("mouse (drag)", self.samples, self.last_sample, "samples"),
                                        ("keyboard (space)", self.taps, self.last_tap, "taps")):
            if count:
                state = "conducting" if last is not None and now - last <= recent else "idle"
                rows.append((name, state, f"{count} {unit}"))
        return rows
