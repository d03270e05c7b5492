"""The optional parts of a live show, each an object with ``start(live)`` and
``close()``: the baton's device, a recording conducting, the accompaniment's
output (a MIDI port or live sound), the singers' voices, the IFP server and
VMC out. :meth:`LiveOptions.parts` picks them from the options; the live
show starts them in order and closes them in reverse, once. A part that
follows the production on stage registers with ``live.on_production``."""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, TypeVar

from aria.intelligence.devices.base import close_quietly
from aria.intelligence.devices.log import EventFeeder
from aria.performing.options import LiveOptions
from aria.show import Frame

if TYPE_CHECKING:
    from pathlib import Path

    import mido

    from aria.broadcast.vmc import VmcSender
    from aria.ifp.server import ServerThread
    from aria.intelligence.devices.hub import DeviceHub
    from aria.performing.baton import Baton
    from aria.performing.production import Production
    from aria.show import RealTimeClock
    from aria.supervise import Supervisor
    from aria.voice.live import LiveVoices


PartKind = TypeVar("PartKind")


class LiveShow(Protocol):
    """What a part uses of :class:`aria.performing.live.LiveShow`."""

    baton: "Baton"
    hub: "DeviceHub"
    supervisor: "Supervisor"
    clock: "RealTimeClock"
    production: "Production"
    on_production: list[Callable[["Production"], None]]   # told of each production put on stage
    frame_outputs: list[Callable[[Frame], None]]          # given every frame

    def say(self, text: str) -> None: ...


class LivePart(Protocol):
    def start(self, live: LiveShow) -> None: ...

    def close(self) -> None: ...


class BatonDevice:
    """The baton's device, read by the hub under the supervisor."""

    def start(self, live: LiveShow) -> None:
        adapter = live.baton.adapter
        runner = live.hub.add(adapter)
        live.supervisor.add(f"device {adapter.name}", lambda stop: runner.run(until=stop.is_set))

    def close(self) -> None:
        pass               # the hub and the supervisor stop their runners


class Recording:
    """A recording conducting, played on the show's clock through the hub (so
    ``--record`` records it again)."""

    def __init__(self) -> None:
        self.feeder: EventFeeder | None = None

    def start(self, live: LiveShow) -> None:
        self.feeder = EventFeeder(live.baton.events, live.hub.handle, offset=live.clock.now() + 0.05,
                                  name=f"log {Path(live.baton.spec).name}")
        live.production.add_feeder(self.feeder)

    def close(self) -> None:
        pass


class AccompanimentOut:
    """Where the accompaniment goes: a MIDI port (``name``; "" the first),
    else live sound (FluidSynth or the built-in synthesizer)."""

    def __init__(self, midi_out: str | None, soundfont: str | None = None):
        self.midi_out, self.soundfont = midi_out, soundfont
        self.port: "mido.ports.BaseOutput | None" = None

    def start(self, live: LiveShow) -> None:
        if self.midi_out is not None:
            import mido
            try:
                self.port = mido.open_output(self.midi_out or None)
            except Exception as exc:
                raise RuntimeError(f"cannot open MIDI output {self.midi_out!r}: {exc}") from None
            live.say(f"accompaniment to MIDI port {self.port.name}")
        else:
            from aria.music.live import open_live_synth
            self.port, why = open_live_synth(self.soundfont)
            live.say(f"accompaniment: {why}")
        if self.port is not None:
            clock = live.clock.now
            live.on_production.append(lambda production: production.play_accompaniment(
                self.port, now=clock, realtime=True))

    def close(self) -> None:
        close_quietly(self.port)


class Voices:
    """The singers' voices, through an audio player of their own."""

    def __init__(self, seed: int):
        self.seed = seed
        self.port: "mido.ports.BaseOutput | None" = None
        self.voices: "LiveVoices | None" = None

    def start(self, live: LiveShow) -> None:
        from aria.voice.live import open_live_voices
        self.port, voices, why = open_live_voices(seed=self.seed)
        live.say(f"singing: {why}")
        if self.port is not None:
            self.port.use_clock(live.clock.now)
            live.on_production.append(voices.attach)
            self.voices = voices

    def close(self) -> None:
        close_quietly(self.port)


class IfpService:
    """The IFP/1.0 server on its own thread, moved to each production on
    stage and started again by the supervisor if its thread dies."""

    def __init__(self, bind: str, port: int, users: "Path | None") -> None:
        self.bind, self.port, self.users = bind, port, users
        self.thread: "ServerThread | None" = None

    def start(self, live: LiveShow) -> None:
        from aria.ifp.auth import Users
        from aria.ifp.server import IFPServer, ServerThread
        users = Users(self.users) if self.users is not None else None
        self.thread = ServerThread(IFPServer(live.production.show, host=self.bind, port=self.port, users=users))
        self.thread.start()            # a bind error is reported now, in this thread
        live.say(f"IFP/1.0 on {self.bind}:{self.thread.port}")
        live.supervisor.add("ifp", self._keep)
        live.on_production.append(lambda production: self.thread.server.attach(production.show))

    def _keep(self, stop: threading.Event) -> None:
        """Supervised: if the server's thread dies, this raises and the
        supervisor starts a new one on the same server."""
        from aria.ifp.server import ServerThread
        while not stop.wait(0.5):
            if not self.thread.running:
                self.thread = ServerThread(self.thread.server)
                self.thread.start()
                raise RuntimeError("the IFP server stopped; started again")

    def close(self) -> None:
        if self.thread is not None:
            self.thread.stop()


class VmcOut:
    """Each actor's frames to a VMC receiver, one port per actor from ``port``."""

    def __init__(self, host: str, port: int, profile: str = "bundled"):
        self.host, self.port, self.profile = host, port, profile
        self.senders: "list[VmcSender]" = []

    def start(self, live: LiveShow) -> None:
        from aria.broadcast.vmc import VmcSender
        actors = live.production.actors
        self.senders = [VmcSender.for_actor(actor, self.host, self.port + i, self.profile)
                        for i, actor in enumerate(actors)]
        live.say("VMC out: " + ", ".join(f"{a.name} → {self.host}:{self.port + i}" for i, a in enumerate(actors)))
        live.frame_outputs.append(self.send)

    def send(self, frame: Frame) -> None:
        for i, sender in enumerate(self.senders):
            if i < len(frame.vectors):
                sender.send(frame.vectors[i], frame.poses[i], frame.time)

    def close(self) -> None:
        for sender in self.senders:
            sender.close()


def parts_for(options: LiveOptions, live: LiveShow) -> list[LivePart]:
    """The parts ``options`` ask for, in the order they start."""
    parts: list[LivePart] = []
    if live.baton.kind == "device" and live.baton.adapter is not None:
        parts.append(BatonDevice())
    if live.baton.kind == "recording":
        parts.append(Recording())
    if options.midi_out is not None or options.audio:
        parts.append(AccompanimentOut(options.midi_out, options.soundfont))
    if options.audio and options.voices and live.production.performance.singers():
        parts.append(Voices(options.seed or 0))
    if options.ifp:
        parts.append(IfpService(options.ifp_bind, options.ifp_port, options.users))
    if options.vmc_out is not None:
        parts.append(VmcOut(*options.vmc_out, options.vmc_profile))
    return parts


def first(parts: list[LivePart], kind: type[PartKind]) -> PartKind | None:
    """The part of ``kind`` among ``parts``, if any."""
    return next((part for part in parts if isinstance(part, kind)), None)
