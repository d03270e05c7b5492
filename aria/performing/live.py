"""``aria perform``: the performance live in a window.

One :class:`LiveShow` owns the window, the devices, the optional IFP server
and VMC senders, and the :class:`~aria.performing.production.Production`
being played. Every device event — from an adapter's thread, the mouse and
space bar, or a recording replayed on the show's clock — goes through one
:class:`~aria.intelligence.devices.hub.DeviceHub` (so ``--record`` writes all
of them in the order they were handled) to a router that hands it to the
conductor of the production playing now.

Kiosk mode (:mod:`aria.performing.kiosk`) swaps productions: waiting at the
start, performing for a live conductor, the attract loop (a bundled log
replayed) when nobody conducts for a while, back to the start after a
performance. Parts that run in threads (device readers, the IFP server) are
kept alive by a :class:`~aria.supervise.Supervisor`."""

from __future__ import annotations

import collections
import logging
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from aria.intelligence.conductor.meter import BeatGrid, BeatRule
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.conductor.status import (BatonTrace, ConductingStatus, conducted_place, conducting_status,
                                                source_words)
from aria.errors import FileError
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.hub import DeviceHub
from aria.performing.baton import Baton
from aria.intelligence.devices.log import EventFeeder
from aria.performing.options import LiveOptions
from aria.performing.parts import IfpService, LivePart, Recording, Voices, first, parts_for
from aria.performing.production import Prepared, Production
from aria.show import Frame, RealTimeClock
from aria.supervise import Supervisor

if TYPE_CHECKING:
    import mido

    from aria.console.panels import ConsoleOverlay
    from aria.ifp.server import ServerThread
    from aria.performing.kiosk import Kiosk
    from aria.performing.watchdog import StateFile, Watchdog
    from aria.stage.caption import Caption
    from aria.stage.window import StageWindow
    from aria.voice.live import LiveVoices

log = logging.getLogger("aria.perform")

END_HOLD = 3.0          # seconds the stage stays after the last note before a recording's run closes
RECENT = 3.0            # seconds of live input kept to hand a new production (it sees the preparation)


class Router:
    """The conductor of the production playing now, behind one lock, with
    the last few seconds of live input kept (a new production replays them,
    so it sees the preparatory gesture that made the kiosk start it)."""

    def __init__(self, target: Conductor):
        self._lock = threading.Lock()
        self.target = target
        self.trace = BatonTrace()                    # the baton's recent path, for the conductor's HUD
        self.recent: collections.deque[Event] = collections.deque()
        self.last_activity: float | None = None      # time of the last beat or preparation
        self.events = 0

    def handle(self, event: Event) -> list:
        with self._lock:
            self.events += 1
            self.trace.add(event)
            self.recent.append(event)
            while self.recent and self.recent[0].t < event.t - RECENT:
                self.recent.popleft()
            follower = self.target.follower
            preparations = len(follower.preparations)
            beats = self.target.handle(event)
            if beats or len(follower.preparations) > preparations:
                self.last_activity = event.t
            return beats

    def switch(self, target: Conductor, replay_recent: bool = False) -> None:
        with self._lock:
            self.target = target
            if replay_recent:
                for event in list(self.recent):
                    target.handle(event)


def production_status(production: Production, now: float, source: str, device_lost: bool = False,
                      hovering: bool = False) -> ConductingStatus:
    """The conductor's status in ``production`` at ``now``, in the beats the
    follower counts (Mattinata's 6/8: dotted quarters, two a bar) from
    before the first beat on: its beats, the tempo (the last beat's, else
    the clock's quarters in those beats) and the bar with its conducted beat."""
    beats = production.conductor.beats
    at = production.clock.beat_at(now)
    # the follower's grid now: a machine's clock (MIDI) swaps the score's beats for quarter notes
    place, unit = conducted_place(production.conductor.follower.grid, at)
    bpm = beats[-1].bpm if beats else production.clock.bpm_at(now) / unit
    bar, in_bar = production.position(at)
    return conducting_status(beats, now, bpm, (bar, in_bar if place is None else place), source,
                             device_lost=device_lost, hovering=hovering, autonomous=not production.conducted,
                             unit=unit)


class ConsoleInputs:
    """The console's device list: the device runners, the recordings being
    replayed (a bundled log, the kiosk's attract loop), then the mouse and the
    keyboard once they have conducted (a console that says "no devices"
    while something conducts tells the operator nothing)."""

    def __init__(self, live: "LiveShow"):
        self.live = live

    def __iter__(self):
        from aria.console.logic import DeviceStatus
        yield from self.live.hub.runners
        for replay in self.live.production.replays:
            total = len(replay.events)
            yield DeviceStatus(replay.name, "replayed" if replay.done else "replaying",
                               f"{replay.position} of {total} events")
        if self.live.mouse is not None:
            for name, state, detail in self.live.mouse.statuses(self.live.clock.now()):
                yield DeviceStatus(name, state, detail)


class LiveShow:
    """The window, the devices and the production on stage."""

    def __init__(self, score: str | Path | None, baton: Baton, options: LiveOptions = LiveOptions(),
                 stream=None, clock: RealTimeClock | None = None):
        self.score = score
        self.baton = baton
        self.options = options
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock if clock is not None else RealTimeClock()
        self.supervisor = Supervisor()
        self.stop_event = threading.Event()
        self.window: "StageWindow | None" = None
        self.overlay: "ConsoleOverlay | None" = None
        self.parts: list[LivePart] = []              # the optional parts, started by start_parts
        self._open_parts: list[LivePart] = []        # … and not closed yet
        self.ended_at: float | None = None
        self.on_production: list[Callable[[Production], None]] = []   # told of each production on stage
        self.frame_outputs: list[Callable[[Frame], None]] = []         # every frame (VMC out)
        self.frame_hooks: list[Callable[[Frame], None]] = []
        self.between_frame_hooks: list[Callable[[], None]] = []     # kiosk: work kept out of frames
        self.kiosk: "Kiosk | None" = None
        self.caption: "Caption | None" = None
        self.state_file: "StateFile | None" = None   # kiosk: what `aria kiosk status` reads
        self.watchdog: "Watchdog | None" = None      # kiosk: pings the service manager from the frame loop
        self._held_since: float | None = None
        self._prepared: Prepared | None = None
        self.production = self.new_production(conducted=baton.kind != "score")
        self.router = Router(self.production.conductor)
        header = {"source": baton.spec, "recorded_by": "aria perform",
                  "score": str(self.production.path), "anticipation": self.production.settings.anticipation,
                  **self.production.beat_rule.header()}     # how its ictuses were counted
        self.hub = DeviceHub(self.router, clock=self.clock.now, record=options.record, header=header,
                             on_lost=self._device_lost,
                             on_status=lambda line: self.say(line if line.endswith(": connected") else
                                                              f"{line}; the mouse and the space bar conduct "
                                                              "until it is back"))
        self.mouse = None

    # -- productions ------------------------------------------------------------------
    def say(self, text: str) -> None:
        print(f"aria perform: {text}", file=self.stream, flush=True)

    def new_production(self, conducted: bool = True, anticipation: float | None = None,
                       beat_rule: BeatRule | None = None) -> Production:
        """A fresh performance from the start (the actors and the parsed score
        reused); ``anticipation`` and ``beat_rule`` default to the baton's."""
        if anticipation is None:
            anticipation = self.baton.anticipation
        production = Production(self.score, seed=self.options.seed, fps=60.0, conducted=conducted,
                                start_bar=self.options.start_bar, anticipation=anticipation,
                                on_camera=self._camera_cue, prepared=self._prepared,
                                beat_rule=beat_rule if beat_rule is not None else self.baton.beat_rule)
        self._prepared = production.prepared
        return production

    def feed(self, production: Production, events: list[Event], name: str) -> None:
        """``production`` conducted by recorded ``events``, played from now
        (a frame's margin later, so its first events are not already past)."""
        offset = self.clock.now() + 0.05
        production.add_feeder(EventFeeder(events, production.conductor.handle, offset=offset, name=name))

    def reload_actors(self) -> list[str]:
        """R: the actors read again from their files, for the show on stage
        (the window's models and clips, and the actions) and for every
        production to come (the kiosk's next visitor and attract loop: the
        ones it built ahead are dropped, and built again between frames).
        A broken file is reported (one line, returned and said) and the old one stays."""
        problems = self.window.reload_actors() if self.window is not None else []
        if self._prepared is None:
            return problems
        self._prepared, reloaded = self._prepared.reloaded()
        by_folder = {a.folder: a for a in self._prepared.actors.values()}
        for actor in self.production.actors:      # the stage's actions (its expressions stay until the next)
            new = by_folder.get(actor.folder)
            if new is not None and new.actions != actor.actions:
                try:
                    self.production.show.compositor.replace_actions(actor.name, new.actions)
                except FileError as exc:     # an expression the stage's actor lacks (a new one)
                    reloaded.append(str(exc))
        for problem in reloaded:
            if problem not in problems:
                problems.append(problem)
                self.say(problem)
        if self.kiosk is not None:
            self.kiosk.drop_spares()
        return problems

    def play(self, production: Production, replay_recent: bool = False) -> None:
        """Put ``production`` on stage now (the window draws it from the next frame)."""
        old = self.production
        now = self.clock.now()
        if old is not production:
            old.stop(now)
        self.production = production
        self.ended_at = None
        self.router.switch(production.conductor, replay_recent)
        if not production.conducted:
            production.start_autonomous(now)
        if self.window is not None:
            self.window.show = production.show
        if self.overlay is not None:
            from aria.console.panels import OperatorConsole
            self.overlay.console = OperatorConsole(production.show, production.clock, self.inputs,
                                                   position=production.position, grid=self.conducted_grid)
        for hook in self.on_production:      # the accompaniment's output, the voices, IFP
            hook(production)

    def _camera_cue(self, name: str, at: float) -> None:
        if self.window is not None and self.options.camera is None and name in self.window.camera_names:
            self.window.camera = name

    def _device_lost(self) -> None:
        beat = self.production.clock.beat_at(self.clock.now())
        self.say(f"device lost at beat {beat:.1f}; reconnecting (the show goes on)")
        acc = self.production.player.accompaniment
        if acc is not None:
            acc.all_notes_off()

    # -- set-up -----------------------------------------------------------------------
    def open_window(self) -> None:
        import warnings

        from aria.stage.window import StageWindow
        p = self.production
        title = f"Aria — {p.performance.title}"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")     # glfw warns before it fails; the reason is reported once
            self.window = StageWindow(p.show, size=self.options.size, fullscreen=self.options.fullscreen,
                                      vsync=self.options.vsync, layout=p.layout(),
                                      camera=self.options.camera or "stage", title=title,
                                      hud=self.options.hud and not self.options.kiosk)
        self.window.clock = self.clock          # one time base: window, devices, conductor, scheduler
        self.window.on_frame = self._on_frame
        self.window.on_reload = self.reload_actors      # R: the next productions' actors too
        if self.options.kiosk:
            from aria.stage.caption import Caption
            self.caption = Caption(self.window.ctx)
            self.window.overlays.insert(0, self.caption)     # under the console
        self._input()
        self._conductor_hud()
        if self.options.console:
            self._console()

    def _conductor_hud(self) -> None:
        """Beat light, baton trace, tempo, bar:beat and the baton's state, with
        the window's other HUD (H hides both; a kiosk shows neither)."""
        from aria.stage.conductor_hud import ConductorHud
        hud = self.window.hud
        self.window.overlays.append(ConductorHud(self.window.ctx, self.conducting_status, self.router.trace,
                                                 self.clock.now, visible=lambda: hud.visible))

    def conducting_status(self, now: float) -> ConductingStatus:
        """What the conductor's HUD says at ``now`` about the production playing."""
        from aria.console.logic import device_status
        default = {"device": getattr(self.baton.adapter, "name", self.baton.spec),
                   "recording": self.baton.spec, "score": "the score's tempo"}.get(self.baton.kind,
                                                                                  "mouse drag or space bar")
        lost = any(device_status(r).state == "reconnecting" for r in self.hub.runners)
        mouse = self.mouse
        hovering = (mouse is not None and not mouse.dragging and mouse.hovered_at is not None
                    and now - mouse.hovered_at < 1.5)
        return production_status(self.production, now, source_words(self.router.trace.source, default),
                                 device_lost=lost, hovering=hovering)

    @property
    def inputs(self) -> "ConsoleInputs":
        return ConsoleInputs(self)

    def _input(self) -> None:
        """The mouse as a baton (drag) and the space bar as a tap, always there."""
        from aria.intelligence.devices.pointer import MouseBaton
        from aria.stage.input import bind_pointer
        self.mouse = MouseBaton(self.hub.handle)
        bind_pointer(self.window.window, self.clock.now, self.mouse.press, self.mouse.release, self.mouse.motion,
                     self.mouse.key)

    def conducted_grid(self) -> BeatGrid:
        """The beats the follower on stage counts now (the console's tempo is in them, as the HUD's)."""
        return self.production.conductor.follower.grid

    def _console(self) -> None:
        try:
            from aria.console.attach import attach_console
            from aria.console.panels import ConsoleOverlay
        except Exception as exc:       # imgui-bundle missing or broken: the stage without a console
            self.say(f"no console ({exc})")
            return
        p = self.production
        visible = False
        self.overlay = ConsoleOverlay(self.window.ctx, p.show, clock=p.clock, devices=self.inputs,
                                      visible=visible, position=p.position, grid=self.conducted_grid)
        if self.options.kiosk:
            self.overlay.toggle_key = None      # only the typed sequence shows it
        attach_console(self.window, self.overlay)
        if self.options.kiosk:
            self._unlock_sequence()

    def _unlock_sequence(self) -> None:
        """Kiosk: typing the unlock word shows (and hides) the console."""
        from aria.stage.input import bind_word
        overlay = self.overlay

        def toggle() -> None:
            overlay.visible = not overlay.visible
            self.say("console " + ("shown" if overlay.visible else "hidden"))
        bind_word(self.window.window, self.options.unlock, toggle, pass_on=lambda: overlay.visible)

    def start_parts(self) -> None:
        """Devices, accompaniment output, voices, IFP, VMC: each optional
        (:mod:`aria.performing.parts`), started in order, closed in reverse."""
        for part in parts_for(self.options, self):
            part.start(self)
            self.parts.append(part)
            self._open_parts.append(part)
        self.play(self.production)
        for warning in self.voices.warnings if self.voices is not None else ():
            self.say(f"warning: {warning}")

    # -- the parts, by what they are ---------------------------------------------------
    @property
    def ifp(self) -> "ServerThread | None":
        service = first(self.parts, IfpService)
        return service.thread if service is not None else None

    @property
    def voices(self) -> "LiveVoices | None":
        part = first(self.parts, Voices)
        return part.voices if part is not None else None

    @property
    def voice_port(self) -> "mido.ports.BaseOutput | None":
        part = first(self.parts, Voices)
        return part.port if part is not None else None

    @property
    def recording(self) -> EventFeeder | None:
        """The recording conducting, when one does."""
        part = first(self.parts, Recording)
        return part.feeder if part is not None else None

    # -- the frame loop -----------------------------------------------------------------
    def _on_frame(self, frame: Frame) -> None:
        for output in self.frame_outputs:
            output(frame)
        for hook in list(self.frame_hooks):
            hook(frame)

    def begin(self) -> None:
        """The frame hooks (and in kiosk mode the kiosk): called once, before the first frame."""
        self.frame_hooks = [self._watch_end]
        if self.options.kiosk:
            from aria.performing.kiosk import Kiosk
            from aria.performing.kiosk_profile import KioskProfile
            from aria.performing.watchdog import StateFile, Watchdog
            profile = self.options.kiosk_profile or KioskProfile()
            self.state_file = StateFile(profile.state_dir)
            self.watchdog = Watchdog()
            self.kiosk = Kiosk(self, profile)
            self.kiosk.on_state.append(self.state_file.changed)     # written between frames
            self.kiosk.on_error.append(self.state_file.error_noted)
            self.kiosk.schedule_collections()
            self.frame_hooks += [self.kiosk.tick, self.watchdog.frame]
            self.between_frame_hooks += [self.kiosk.between_frames, self.state_file.tick]
            self.watchdog.ready("kiosk: " + self.kiosk.state)
            if self.caption is not None:
                self.frame_hooks.append(self._show_caption)

    def _show_caption(self, frame: Frame) -> None:
        self.caption.show(*self.kiosk.caption(frame.time))

    def between_frames(self) -> None:
        """After a frame (drawn, or stepped): the work that must not lengthen one."""
        for hook in self.between_frame_hooks:
            hook()

    def step(self, t: float) -> Frame:
        """One frame at ``t`` without a window (a soak, a test): what the
        window's frame does but drawing."""
        frame = self.production.show.step(t)
        self._on_frame(frame)
        return frame

    def run(self) -> int:
        """Draw until Esc/Q, ``frames``/``seconds``, a signal, or (a recording
        conducting) the end of the performance; returns frames drawn."""
        o = self.options
        self.begin()
        window = self.window
        drawn = 0
        # --seconds counts the show drawn, not the start-up before it (a loaded machine
        # may take longer to open the window and load the actors than the whole run)
        started = self.clock.now()
        try:
            while not window.should_close and not self.stop_event.is_set():
                if o.frames is not None and drawn >= o.frames:
                    break
                if o.seconds is not None and self.clock.now() - started >= o.seconds:
                    break
                window.draw_frame()
                self.between_frames()
                drawn += 1
        except Exception as exc:
            if self.state_file is not None:      # the service manager restarts us; status tells why
                self.state_file.error(f"{type(exc).__name__}: {exc}")
            raise
        finally:
            self.close()
        return drawn

    def _watch_end(self, frame: Frame) -> None:
        p = self.production
        if self.ended_at is None and p.finished(frame.time):
            self.ended_at = frame.time
            if not self.options.kiosk:
                self.say("the performance has ended" + ("" if self.baton.kind == "recording"
                                                         else " (Esc closes the window)"))
        if self.options.kiosk or self.recording is None:
            return
        if self.ended_at is not None and frame.time - self.ended_at > END_HOLD:
            self.stop_event.set()
        # a recording that stops conducting before the end: the music holds; close after a while
        if self.recording.done and not p.clock.running(frame.time):
            if self._held_since is None:
                self._held_since = frame.time
                if self.ended_at is None:
                    self.say(f"the recording has ended at beat {p.clock.beat_at(frame.time):.1f}; the music holds")
            elif frame.time - self._held_since > END_HOLD:
                self.stop_event.set()
        else:
            self._held_since = None

    def close(self) -> None:
        if self.kiosk is not None:
            self.kiosk.close()
        self.supervisor.stop()
        self.hub.stop()
        self.production.stop(self.clock.now())
        while self._open_parts:          # each once, the last started first
            self._open_parts.pop().close()
        if self.window is not None:
            self.window.close()
