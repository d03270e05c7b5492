"""Kiosk mode (``aria perform --kiosk``): an installation that runs unattended.

States, checked once per frame:

- **waiting** — the performance at its start, waiting for a visitor's
  preparatory gesture (or first beat);
- **performing** — a visitor conducts; the music follows, holds when the
  beats stop (a short device loss is a fermata: the next ictus goes on).
  The first bar is a count-in: its beats are shown as large numbers;
- **bow** — the visitor has walked away (nobody has conducted for ``idle``
  seconds): the singers bow and the curtain closes, then
- **attract** — a bundled log replays the performance by itself, over and
  over, with the invitation on screen (the baton source named under it) and
  the singers glancing at the audience now and then. Live input is watched
  meanwhile by a conductor of its own; the first beat or preparation starts
  a fresh performance from the top for the visitor (the last seconds of
  their input are handed to it, so it sees the preparation);
- after a performance ends the stage goes **back to the start** (waiting).

The captions' language and text come from the kiosk profile
(:mod:`aria.performing.kiosk_profile`); the window draws them
(:mod:`aria.stage.caption`), :meth:`Kiosk.caption` says what they are.

Devices reconnect by themselves (:class:`DeviceRunner`) and their threads
are supervised; the kiosk only reports losses and returns.

Memory: a production (show, compositor, player, conductor) is a web of
reference cycles (hooks hold bound methods of their owners), so a replaced
one is freed only by the cyclic garbage collector, whose full collections
come rarely in a process holding the actors and scores: left to itself the
kiosk grew about 1.3 MB a performance. The kiosk freezes what it loaded at
start (:func:`gc.freeze`, so collections skip it) and collects after every
change of state.

Frame time: a frame does the same work whatever happens in it. What a change
of state used to do inside its frame (build the next production, collect
the last one, about 15 ms against a frame's 2–3) is done between frames
(:meth:`Kiosk.between_frames`, one piece per gap): the next visitor's and
the next attract loop's productions are built ahead, and a change of state
only swaps one in. In a frame loop that calls it (``LiveShow.run``, the
soak), the collector's automatic runs are replaced by the same collections
between frames (:meth:`Kiosk.schedule_collections`)."""

from __future__ import annotations

import gc
import math
from pathlib import Path

from aria.intelligence.conductor.meter import BeatGrid
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.devices.log import read_log, shifted_to_zero
from aria.performing.kiosk_profile import KioskProfile
from aria.performing.baton import recording_rule
from aria.performing.production import DEFAULT_LOG, Production
from aria.show import Frame

END_HOLD = 3.0          # seconds after the last note before going back to the start
HISTORY = 20            # state changes kept (a season has hundreds of thousands)
BOW = 3.5               # seconds of the bow and the closing curtain
CURTAIN_OPENS = 1.2     # seconds the curtain takes to open on the attract scene
GLANCE_EVERY = 6.0      # seconds between the singers' glances at the audience in the attract loop
GLANCES = (("Cabeca", "sim"), ("Olhos", "olhar_em_volta"))


def caption_for(state: str, seconds: float, beat: float, beats_per_bar: int, profile: KioskProfile,
                source: str) -> tuple[str, float]:
    """What the kiosk shows ``seconds`` into ``state`` (the performance at
    ``beat``): the caption's text and how far the curtain is closed (0..1)."""
    if state in ("attract", "waiting"):
        curtain = max(0.0, 1.0 - seconds / CURTAIN_OPENS) if state == "attract" else 0.0
        return profile.caption("invite") + "\n" + profile.caption("baton", source=source), curtain
    if state == "performing":
        if 0.0 <= beat < beats_per_bar:
            return profile.caption("count_in", count=int(beat) + 1), 0.0
        return "", 0.0
    if state == "bow":
        return profile.caption("bow"), min(1.0, seconds / BOW)
    return "", 0.0


class Kiosk:
    def __init__(self, live, profile: KioskProfile | None = None):
        self.live = live
        self.profile = profile if profile is not None else KioskProfile()
        log_path = live.options.attract or DEFAULT_LOG
        attract = read_log(log_path)
        self.attract_name = f"attract log {Path(log_path).name}"
        self.attract_events = shifted_to_zero(attract.events)
        a = attract.header.get("anticipation")
        self.attract_anticipation = float(a) if isinstance(a, (int, float)) else None
        # the beat the log's conductor beat (its header; "score": the performance's own)
        rule, note = recording_rule(str(log_path), attract.header)
        if note:        # at start-up, as ``aria perform`` says of a log it replays: how this one is followed
            live.say(f"kiosk: {self.attract_name} ({note})")
        self.attract_rule = rule if rule is not None else live.production.performance.beat_rule
        self.idle = live.options.idle
        self.state = "waiting"
        self.since = live.clock.now()
        self.ended_at: float | None = None
        self.history: list[tuple[float, str]] = []
        self._losses = 0
        self._reconnects = 0
        self.visitors = 0           # performances started by a visitor
        self.glances = 0
        self._next_glance = math.inf
        self.on_state: list = []    # hooks(state, t): the state file, the tests
        self.on_error: list = []    # hooks(text): a device lost, a part crashed
        self._crashes = 0
        self._spares: dict[str, Production] = {}    # built between frames: "visitor", "attract"
        self._collect_due = False
        self._collector_was_on: bool | None = None  # schedule_collections: gc's automatic runs were on
        gc.collect()
        gc.freeze()         # the actors, scores and models stay: collections skip them
        self._enter("waiting", self.since)

    def _enter(self, state: str, t: float, why: str = "") -> None:
        if state == "performing":
            self.visitors += 1
        self.state = state
        self.since = t
        self.ended_at = None
        self.history.append((t, state))
        del self.history[:-HISTORY]
        self._collect_due = True    # the production just replaced (its cycles) goes after this frame
        self.live.say(f"kiosk: {state}" + (f" ({why})" if why else ""))
        for hook in self.on_state:
            hook(state, t)

    # -- transitions ------------------------------------------------------------------
    # -- between frames -------------------------------------------------------------------
    def between_frames(self) -> None:
        """One piece of the work that would lengthen a frame, in the gap
        after one: the collection a change of state asked for, else a
        production built ahead; then the young generations' collection when
        one is due (with :meth:`schedule_collections`)."""
        if self._collect_due:
            self._collect_due = False
            gc.collect()
        else:
            for kind in ("visitor", "attract"):
                if kind not in self._spares:
                    self._spares[kind] = self._build(kind)
                    break
        if self._collector_was_on is not None:
            collect_young()

    def schedule_collections(self) -> None:
        """The collector's automatic runs off: :meth:`between_frames` runs the
        same collections (by the same counts) where they cost no frame time."""
        if self._collector_was_on is None:
            self._collector_was_on = gc.isenabled()
            gc.disable()

    def close(self) -> None:
        if self._collector_was_on:
            gc.enable()
        self._collector_was_on = None
        self._spares.clear()

    def drop_spares(self) -> None:
        """Forget the productions built ahead (the actors were reloaded: they
        hold the old ones); the next gaps between frames build them again."""
        self._spares.clear()
        self._collect_due = True

    def _build(self, kind: str) -> Production:
        if kind == "attract":       # the attract log's own anticipation and beat
            return self.live.new_production(conducted=True, anticipation=self.attract_anticipation,
                                            beat_rule=self.attract_rule)
        return self.live.new_production(conducted=True)

    def _production(self, kind: str) -> Production:
        """The production for a change of state: the one built ahead (or, in a
        loop that never calls :meth:`between_frames`, one built now)."""
        production = self._spares.pop(kind, None)
        if production is None:
            production = self._build(kind)
        if kind == "attract":
            self.live.feed(production, self.attract_events, self.attract_name)
        return production

    # -- transitions ------------------------------------------------------------------
    def back_to_start(self, t: float, why: str) -> None:
        self.live.play(self._production("visitor"))
        self._enter("waiting", t, why)

    def attract(self, t: float, why: str) -> None:
        live = self.live
        if self.state == "waiting":
            why += f"; the performance had reached beat {live.production.clock.beat_at(t):.1f}"
        live.play(self._production("attract"))
        # live input goes to a watcher meanwhile: its first beat means a visitor
        live.router.switch(Conductor(live.production.settings))
        self._enter("attract", t, why)
        self._next_glance = t + GLANCE_EVERY / 2

    def bow(self, t: float, why: str) -> None:
        """The visitor has gone: the singers bow (their ``bow`` clip, where
        they have one), the music stops, the curtain closes."""
        production = self.live.production
        production.player.stop(t)
        acc = production.player.accompaniment
        if acc is not None:
            acc.all_notes_off()
        for actor in production.actors:
            try:
                production.show.body.play(actor.name, "bow")
            except KeyError:
                pass
        self._enter("bow", t, why)

    def _glance(self, t: float) -> None:
        """One singer in turn glances at the audience (a nod, a look around)."""
        show = self.live.production.show
        actor = show.actors[self.glances % len(show.actors)].name
        group, action = GLANCES[self.glances % len(GLANCES)]
        try:
            show.compositor.execute(actor, group, action)
        except Exception:        # an actor without that group or action: no glance, no harm
            pass
        self.glances += 1
        self._next_glance = t + GLANCE_EVERY

    def caption(self, t: float) -> tuple[str, float]:
        """The caption's text and the curtain (0 open .. 1 closed) at ``t``."""
        p = self.live.production
        # the count-in counts the beats the conductor gives (Mattinata's 6/8: 1, 2), not quarter notes
        grid = p.settings.grid if p.settings.grid is not None else BeatGrid()
        start = grid.count(p.start_beat)
        placed = grid.place(math.floor(start + 1e-9))
        beats_per_bar = placed[1] if placed is not None else max(1, int(round(p.score.bar_at(p.start_beat).length)))
        return caption_for(self.state, t - self.since, grid.count(p.clock.beat_at(t)) - start, beats_per_bar,
                           self.profile, self.live.baton.spec)

    def visitor(self, t: float) -> None:
        self.live.play(self._production("visitor"), replay_recent=True)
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
            elif t >= self._next_glance:
                self._glance(t)
            return
        if self.state == "bow":
            if t - self.since >= BOW:
                self.attract(t, "after the bow")
            return
        if self.state == "waiting" and active_since_state:
            self._enter("performing", t, "a conductor")
            return
        if ended:
            self.back_to_start(t, "the performance has ended")
            return
        last = max(activity if activity is not None else -math.inf, self.since)
        if t - last >= self.idle:
            why = f"nobody has conducted for {self.idle:g} s"
            if self.state == "performing":
                why += f"; the performance had reached beat {production.clock.beat_at(t):.1f}"
                self.bow(t, why)
            else:
                self.attract(t, why)

    def _devices(self) -> None:
        losses = sum(r.adapter.stats.losses for r in self.live.hub.runners)
        reconnects = sum(r.adapter.stats.reconnects for r in self.live.hub.runners)
        if reconnects > self._reconnects:
            self.live.say("kiosk: device back")
        if losses > self._losses:
            why = "; ".join(f"{r.adapter.name}: {r.adapter.stats.last_error}" for r in self.live.hub.runners
                            if r.adapter.stats.last_error)
            self._error(f"device lost ({why})" if why else "device lost")
        crashes = sum(p.crashes for p in self.live.supervisor.states())
        if crashes > self._crashes:
            last = [p for p in self.live.supervisor.states() if p.last_error]
            self._error(f"{last[-1].name} crashed: {last[-1].last_error}" if last else "a part crashed")
        self._losses, self._reconnects, self._crashes = losses, reconnects, crashes

    def _error(self, text: str) -> None:
        for hook in self.on_error:
            hook(text)


def collect_young() -> int | None:
    """The collection the collector would run by itself now (its counts
    against its thresholds: the young generation, with the middle or the
    old one when their turn has come), or none; returns the generation."""
    counts, thresholds = gc.get_count(), gc.get_threshold()
    if thresholds[0] <= 0 or counts[0] < thresholds[0]:
        return None
    generation = 0
    if counts[1] >= thresholds[1]:
        generation = 2 if counts[2] >= thresholds[2] else 1
    gc.collect(generation)
    return generation
