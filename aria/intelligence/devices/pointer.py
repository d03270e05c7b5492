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

    def press(self, t: float, x: float, y: float) -> None:
        self.dragging = True
        self.motion(t, x, y)

    def release(self, t: float, x: float, y: float) -> None:
        self.motion(t, x, y)
        self.dragging = False

    def motion(self, t: float, x: float, y: float) -> None:
        if not self.dragging:
            return
        self.samples += 1
        self.sink(Event(t, self.source, "sample", {"pos": [x * self.scale, -y * self.scale, 0.0]}))

    def key(self, t: float, name: str) -> bool:
        """True when the key was a tap."""
        if name.lower() in self.tap_keys:
            self.sink(Event(t, "keyboard", "tap", {}))
            return True
        return False
