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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aria.intelligence.conductor.session import Conductor
from aria.intelligence.conductor.status import BatonTrace, ConductingStatus, conducting_status, source_words
from aria.intelligence.devices.base import close_quietly
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.hub import DeviceHub
from aria.performing.baton import Baton
from aria.performing.production import EventFeeder, Production
from aria.show import Frame, RealTimeClock
from aria.supervise import Supervisor

log = logging.getLogger("aria.perform")

END_HOLD = 3.0          # seconds the stage stays after the last note before a recording's run closes
RECENT = 3.0            # seconds of live input kept to hand a new production (it sees the preparation)


@dataclass
class LiveOptions:
    size: tuple[int, int] = (1280, 720)
    fullscreen: bool = False
    frames: int | None = None
    seconds: float | None = None
    seed: int | None = None
    start_bar: int | None = None
    camera: str | None = None          # one camera throughout (else the cues')
    record: Path | None = None
    ifp: bool = False
    ifp_port: int = 2571
    ifp_bind: str = "127.0.0.1"
    users: Path | None = None
    vmc_out: tuple[str, int] | None = None
    vmc_profile: str = "bundled"
    midi_out: str | None = None
    audio: bool = True                 # FluidSynth live audio when there is no --midi-out
    voices: bool = True                # the singers' voices through their own audio player
    soundfont: str | None = None
    console: bool = True
    hud: bool = True
    vsync: bool = True
    kiosk: bool = False
    idle: float = 30.0                 # kiosk: seconds without conducting before the attract loop
    attract: Path | None = None        # kiosk: the log the attract loop replays
    unlock: str = "aria"               # kiosk: typed, shows or hides the console
    kiosk_profile: Any = None          # kiosk: captions, language, state folder (KioskProfile)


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
    """The conductor's status in ``production`` at ``now``: its follower's
    beats, the tempo (the last beat's, else the clock's) and the score's bar:beat."""
    beats = production.conductor.beats
    bpm = beats[-1].bpm if beats else production.clock.bpm_at(now)
    return conducting_status(beats, now, bpm, production.position(production.clock.beat_at(now)), source,
                             device_lost=device_lost, hovering=hovering, autonomous=not production.conducted)


class ConsoleInputs:
    """The console's device list: the device runners, then the mouse and the
    keyboard once they have conducted (a console that says "no devices"
    while the mouse conducts tells the operator nothing)."""

    def __init__(self, live: "LiveShow"):
        self.live = live

    def __iter__(self):
        from aria.console.logic import DeviceStatus
        yield from self.live.hub.runners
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
        self.window: Any = None
        self.overlay: Any = None
        self.ifp: Any = None
        self.vmc: list = []
        self.midi_port: Any = None
        self.audio_port: Any = None
        self.voice_port: Any = None
        self.voices: Any = None
        self.ended_at: float | None = None
        self.on_production: list[Callable[[Production], None]] = []
        self.frame_hooks: list[Callable[[Frame], None]] = []
        self.kiosk: Any = None
        self.caption: Any = None
        self.state_file: Any = None         # kiosk: what `aria kiosk status` reads
        self.watchdog: Any = None           # kiosk: pings the service manager from the frame loop
        self.recording: EventFeeder | None = None
        self._held_since: float | None = None
        self._prepared: tuple | None = None
        self.production = self.new_production(conducted=baton.kind != "score")
        self.router = Router(self.production.conductor)
        header = {"source": baton.spec, "recorded_by": "aria perform",
                  "score": str(self.production.path), "anticipation": self.production.settings.anticipation}
        self.hub = DeviceHub(self.router, clock=self.clock.now, record=options.record, header=header,
                             on_lost=self._device_lost,
                             on_status=lambda line: self.say(line if line.endswith(": connected") else
                                                              f"{line}; the mouse and the space bar conduct "
                                                              "until it is back"))
        self.mouse = None

    # -- productions ------------------------------------------------------------------
    def say(self, text: str) -> None:
        print(f"aria perform: {text}", file=self.stream, flush=True)

    def new_production(self, conducted: bool = True, events: list[Event] | None = None,
                       anticipation: float | None = None) -> Production:
        """A fresh performance from the start (the actors and the parsed score reused)."""
        if anticipation is None:
            anticipation = self.baton.anticipation
        production = Production(self.score, seed=self.options.seed, fps=60.0, conducted=conducted,
                                start_bar=self.options.start_bar, anticipation=anticipation,
                                on_camera=self._camera_cue, prepared=self._prepared)
        self._prepared = production.prepared
        if events is not None:
            offset = self.clock.now() + 0.05
            production.add_feeder(EventFeeder(events, production.conductor.handle, offset=offset))
        return production

    def play(self, production: Production, replay_recent: bool = False) -> None:
        """Put ``production`` on stage now (the window draws it from the next frame)."""
        old = self.production
        now = self.clock.now()
        if old is not production:
            old.player.stop(now)
            if old.player.accompaniment is not None:
                old.player.accompaniment.stop()
        self.production = production
        self.ended_at = None
        self.router.switch(production.conductor, replay_recent)
        if not production.conducted:
            production.start_autonomous(now)
        port = self.midi_port or self.audio_port
        if port is not None:
            production.player.play_accompaniment(port, now=self.clock.now, realtime=True)
        if self.window is not None:
            self.window.show = production.show
        if self.overlay is not None:
            from aria.console.panels import OperatorConsole
            self.overlay.console = OperatorConsole(production.show, production.clock, self.inputs,
                                                   position=production.position)
        if self.ifp is not None:
            self.ifp.server.attach(production.show)
        for hook in self.on_production:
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
        import glfw

        from aria.intelligence.devices.pointer import MouseBaton
        win = self.window.window
        self.mouse = MouseBaton(self.hub.handle)
        mouse = self.mouse
        clock = self.clock
        previous_key = glfw.set_key_callback(win, None)

        def on_key(window, key, scancode, action, mods):
            if action == glfw.PRESS and key == glfw.KEY_SPACE:
                mouse.key(clock.now(), "space")
                return
            if previous_key is not None:
                previous_key(window, key, scancode, action, mods)

        glfw.set_key_callback(win, on_key)

        def on_button(window, button, action, mods):
            if button != glfw.MOUSE_BUTTON_LEFT:
                return
            x, y = glfw.get_cursor_pos(window)
            (mouse.press if action == glfw.PRESS else mouse.release)(clock.now(), x, y)

        def on_cursor(window, x, y):
            mouse.motion(clock.now(), x, y)

        glfw.set_mouse_button_callback(win, on_button)
        glfw.set_cursor_pos_callback(win, on_cursor)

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
                                      visible=visible, position=p.position)
        if self.options.kiosk:
            self.overlay.toggle_key = None      # only the typed sequence shows it
        attach_console(self.window, self.overlay)
        if self.options.kiosk:
            self._unlock_sequence()

    def _unlock_sequence(self) -> None:
        """Kiosk: typing the unlock word shows (and hides) the console."""
        import glfw
        win = self.window.window
        word = self.options.unlock.lower()
        typed: list[str] = []
        previous = glfw.set_char_callback(win, None)

        def on_char(window, codepoint):
            typed.append(chr(codepoint).lower())
            del typed[:-len(word)]
            if "".join(typed) == word:
                typed.clear()
                self.overlay.visible = not self.overlay.visible
                self.say("console " + ("shown" if self.overlay.visible else "hidden"))
            elif previous is not None and self.overlay.visible:
                previous(window, codepoint)

        glfw.set_char_callback(win, on_char)

    def start_parts(self) -> None:
        """Devices, accompaniment output, IFP, VMC: each optional."""
        o = self.options
        if self.baton.kind == "device" and self.baton.adapter is not None:
            runner = self.hub.add(self.baton.adapter)
            self.supervisor.add(f"device {self.baton.adapter.name}", lambda stop: runner.run(until=stop.is_set))
        if self.baton.kind == "recording":
            # a recording plays on the show's clock through the hub (recorded again with --record)
            self.recording = EventFeeder(self.baton.events, self.hub.handle, offset=self.clock.now() + 0.05)
            self.production.add_feeder(self.recording)
        if o.midi_out is not None:
            import mido
            try:
                self.midi_port = mido.open_output(o.midi_out or None)
            except Exception as exc:
                raise RuntimeError(f"cannot open MIDI output {o.midi_out!r}: {exc}") from None
            self.say(f"accompaniment to MIDI port {self.midi_port.name}")
        elif o.audio:
            from aria.performing.audio import open_live_synth
            self.audio_port, why = open_live_synth(o.soundfont)
            self.say(f"accompaniment: {why}")
        if o.audio and o.voices and self.production.performance.singers():
            from aria.voice.live import open_live_voices
            self.voice_port, voices, why = open_live_voices(seed=o.seed or 0)
            self.say(f"singing: {why}")
            if self.voice_port is not None:
                self.voice_port.use_clock(self.clock.now)
                self.on_production.append(voices.attach)
                self.voices = voices
        if o.ifp:
            from aria.ifp.server import IFPServer, ServerThread
            from aria.ifp.auth import Users
            users = Users(o.users) if o.users is not None else None
            server = IFPServer(self.production.show, host=o.ifp_bind, port=o.ifp_port, users=users)
            self.ifp = ServerThread(server)
            self.ifp.start()            # a bind error is reported now, in this thread
            self.say(f"IFP/1.0 on {o.ifp_bind}:{self.ifp.port}")
            self.supervisor.add("ifp", self._keep_ifp)
        if o.vmc_out is not None:
            from aria.broadcast.vmc import VmcSender
            host, port = o.vmc_out
            self.vmc = [VmcSender.for_actor(actor, host, port + i, o.vmc_profile)
                        for i, actor in enumerate(self.production.actors)]
            self.say("VMC out: " + ", ".join(f"{a.name} → {host}:{port + i}"
                                             for i, a in enumerate(self.production.actors)))
        self.play(self.production)
        for warning in self.voices.warnings if self.voices is not None else ():
            self.say(f"warning: {warning}")

    def _keep_ifp(self, stop: threading.Event) -> None:
        """Supervised: if the server's thread dies, this raises and the
        supervisor starts a new one on the same server."""
        from aria.ifp.server import ServerThread
        while not stop.wait(0.5):
            thread = self.ifp._thread
            if thread is not None and not thread.is_alive():
                self.ifp = ServerThread(self.ifp.server)
                self.ifp.start()
                raise RuntimeError("the IFP server stopped; started again")

    # -- the frame loop -----------------------------------------------------------------
    def _on_frame(self, frame: Frame) -> None:
        for i, sender in enumerate(self.vmc):
            if i < len(frame.vectors):
                sender.send(frame.vectors[i], frame.poses[i], frame.time)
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
            self.kiosk.on_state.append(self.state_file.on_state)
            self.kiosk.on_error.append(self.state_file.error)
            self.frame_hooks += [self.kiosk.tick, self.watchdog.frame, self.state_file.tick]
            self.watchdog.ready("kiosk: " + self.kiosk.state)
            if self.caption is not None:
                self.frame_hooks.append(self._show_caption)

    def _show_caption(self, frame: Frame) -> None:
        self.caption.show(*self.kiosk.caption(frame.time))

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
        self.supervisor.stop()
        self.hub.stop()
        for p in (self.production,):
            p.player.stop(self.clock.now())
            if p.player.accompaniment is not None:
                p.player.accompaniment.stop()
        if self.ifp is not None:
            self.ifp.stop()
        for sender in self.vmc:
            sender.close()
        for port in (self.midi_port, self.audio_port, self.voice_port):
            close_quietly(port)
        if self.window is not None:
            self.window.close()
