"""Kiosk mode (``aria perform --kiosk``): an installation that runs unattended.

States, checked once per frame:

- **waiting** — the performance at its start, waiting for a visitor's
  preparatory gesture (or first beat);
- **performing** — a visitor conducts; the music follows, holds when the
  beats stop (a short device loss is a fermata: the next ictus goes on);
- **attract** — nobody has conducted for ``idle`` seconds: a bundled log
  replays the performance by itself, over and over. Live input is watched
  meanwhile by a conductor of its own; the first beat or preparation starts
  a fresh performance for the visitor (the last seconds of their input are
  handed to it, so it sees the preparation);
- after a performance ends the stage goes **back to the start** (waiting).

Devices reconnect by themselves (:class:`DeviceRunner`) and their threads
are supervised; the kiosk only reports losses and returns."""

from __future__ import annotations

import math

from aria.intelligence.conductor.session import Conductor
from aria.intelligence.devices.log import read_log
from aria.performing.production import DEFAULT_LOG, shifted_to_zero
from aria.show import Frame

END_HOLD = 3.0          # seconds after the last note before going back to the start


class Kiosk:
    def __init__(self, live):
        self.live = live
        log_path = live.options.attract or DEFAULT_LOG
        attract = read_log(log_path)
        self.attract_events = shifted_to_zero(attract.events)
        a = attract.header.get("anticipation")
        self.attract_anticipation = float(a) if isinstance(a, (int, float)) else None
        self.idle = live.options.idle
        self.state = "waiting"
        self.since = live.clock.now()
        self.ended_at: float | None = None
        self.history: list[tuple[float, str]] = []
        self._losses = 0
        self._reconnects = 0
        self._enter("waiting", self.since)

    def _enter(self, state: str, t: float, why: str = "") -> None:
        self.state = state
        self.since = t
        self.ended_at = None
        self.history.append((t, state))
        self.live.say(f"kiosk: {state}" + (f" ({why})" if why else ""))

    # -- transitions ------------------------------------------------------------------
    def back_to_start(self, t: float, why: str) -> None:
        self.live.play(self.live.new_production(conducted=True))
        self._enter("waiting", t, why)

    def attract(self, t: float, why: str) -> None:
        live = self.live
        if self.state != "attract":
            why += f"; the performance had reached beat {live.production.clock.beat_at(t):.1f}"
        production = live.new_production(conducted=True, events=self.attract_events,
                                         anticipation=self.attract_anticipation)
        live.play(production)
        # live input goes to a watcher meanwhile: its first beat means a visitor
        live.router.switch(Conductor(live.production.settings))
        self._enter("attract", t, why)

    def visitor(self, t: float) -> None:
        self.live.play(self.live.new_production(conducted=True), replay_recent=True)
        self._enter("performing", t, "a conductor")

    # -- once per frame ---------------------------------------------------------------------
    def tick(self, frame: Frame) -> None:
        t = frame.time
        live = self.live
        self._devices()
        activity = live.router.last_activity
        active_since_state = activity is not None and activity >= self.since
        production = live.production
        if self.ended_at is None and production.finished(t):
            self.ended_at = t
        ended = self.ended_at is not None and t - self.ended_at >= END_HOLD
        if self.state == "attract":
            if active_since_state:
                self.visitor(t)
            elif ended:
                self.attract(t, "again")
            return
        if self.state == "waiting" and active_since_state:
            self._enter("performing", t, "a conductor")
            return
        if ended:
            self.back_to_start(t, "the performance has ended")
            return
        last = max(activity if activity is not None else -math.inf, self.since)
        if t - last >= self.idle:
            self.attract(t, f"nobody has conducted for {self.idle:g} s")

    def _devices(self) -> None:
        losses = sum(r.adapter.stats.losses for r in self.live.hub.runners)
        reconnects = sum(r.adapter.stats.reconnects for r in self.live.hub.runners)
        if reconnects > self._reconnects:
            self.live.say("kiosk: device back")
        self._losses, self._reconnects = losses, reconnects
