"""Device events that choose actions become Compositor commands here, so the
adapters never touch the compositor.

``action`` → :meth:`Compositor.execute`, ``stop_action`` →
:meth:`~Compositor.stop_action`, ``transparency`` → :meth:`~Compositor.set_transparency`,
``order`` → :meth:`~Compositor.set_order`. ``mouth`` runs the action named
after the shape in the profile's mouth group (``mouth_group``, with the
duration as its TimeDur) when one is configured, else goes to
``lip_handler``; ``phoneme`` and ``channels`` (VMC puppetry) go to their
handlers (the lip-sync and the live-face code). A command naming an actor,
group or action that does not exist is counted and dropped, like any other
malformed input: the show goes on."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from aria.actions.compositor import Compositor, Overrides, UnknownAction, UnknownActor, UnknownGroup
from aria.intelligence.devices.events import Event

Handler = Callable[[Event], object]


class Dispatcher:
    def __init__(self, compositor: Compositor, mouth_group: str | None = None,
                 lip_handler: Handler | None = None, channels_handler: Handler | None = None,
                 time_map: Callable[[float], float] | None = None):
        self.compositor = compositor
        self.mouth_group = mouth_group
        self.lip_handler = lip_handler
        self.channels_handler = channels_handler
        self.time_map = time_map           # device time → show time (None: at the next frame)
        self.applied = Counter()
        self.rejected = Counter()
        self.unhandled = Counter()
        self.instances: list[int] = []

    def __call__(self, event: Event) -> None:
        self.dispatch(event)

    def dispatch(self, e: Event) -> bool:
        """True when the event became a command (or was handed on)."""
        try:
            done = self._dispatch(e)
        except (UnknownActor, UnknownGroup, UnknownAction, KeyError, TypeError, ValueError):
            self.rejected[e.kind] += 1
            return False
        (self.applied if done else self.unhandled)[e.kind] += 1
        return done

    def _dispatch(self, e: Event) -> bool:
        c = self.compositor
        d = e.data
        at = None if self.time_map is None else self.time_map(e.t)
        if e.kind == "action":
            overrides = Overrides(intensity=float(d.get("intensity", 1.0)),
                                  time_in=_opt(d, "time_in"), time_dur=_opt(d, "time_dur"),
                                  time_out=_opt(d, "time_out"))
            self.instances.append(c.execute(d["actor"], d["group"], d["action"], overrides, at=at))
            return True
        if e.kind == "stop_action":
            c.stop_action(d["actor"], d["group"], d["action"], at=at)
            return True
        if e.kind == "transparency":
            c.set_transparency(d["actor"], d["group"], float(d["value"]), at=at)
            return True
        if e.kind == "order":
            c.set_order(d["actor"], list(d["groups"]), at=at)
            return True
        if e.kind == "mouth" and self.mouth_group is not None:
            shape = d["shape"]
            if shape == "rest":
                c.stop_group(d["actor"], self.mouth_group, at=at)
                return True
            self.instances.append(c.execute(d["actor"], self.mouth_group, shape,
                                            Overrides(time_dur=_opt(d, "duration")), at=at))
            return True
        if e.kind in ("mouth", "phoneme") and self.lip_handler is not None:
            self.lip_handler(e)
            return True
        if e.kind == "channels" and self.channels_handler is not None:
            self.channels_handler(e)
            return True
        return False


def _opt(d: dict, key: str) -> float | None:
    return None if d.get(key) is None else float(d[key])
