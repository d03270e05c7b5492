"""OSC input through python-osc's asyncio UDP server (one datagram after the
other, so order is kept — the threading server runs a thread per packet).

The ``/aria/…`` address space (arguments in brackets, ``?`` optional)::

    /aria/tempo [f bpm]                 /aria/beat [i index?] [f bpm?]
    /aria/tap                           /aria/start [f beat?]   /aria/stop
    /aria/dynamics [f 0..1]
    /aria/action [s actor, s group, s action, f intensity?, f tin?, f tdur?, f tout?]
    /aria/stop_action [s actor, s group, s action]   (also /aria/stop-action)
    /aria/transparency [s actor, s group, f 0..1]
    /aria/order [s actor, s group…]
    /aria/mouth [s actor, s shape, f duration?]      lip-sync from a sound
    /aria/phoneme [s actor, s phoneme, f duration?]  or speech program

and VMC blendshapes: ``/VMC/Ext/Blend/Val [s name, f value]`` collects,
``/VMC/Ext/Blend/Apply`` sends them as one ``channels`` event for the
profile's actor, through its blendshape → channel map (VRM presets and the
ARKit names by default). A message that does not fit is counted as
malformed and dropped; an unparsable datagram too."""

from __future__ import annotations

import asyncio
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

from pythonosc import osc_packet
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import AsyncIOOSCUDPServer

from aria.intelligence.devices.base import Adapter, DeviceLost
from aria.intelligence.devices.events import Event

# Blendshape names → basic-library channels with weights.
DEFAULT_BLEND_MAP: dict[str, dict[str, float]] = {
    # VRM 1.0 presets
    "aa": {"ahh": 1.0}, "oh": {"ohh": 1.0}, "ou": {"ohh": 0.8}, "ih": {"ahh": 0.3, "smile_left": 0.3, "smile_right": 0.3},
    "ee": {"ahh": 0.2, "smile_left": 0.6, "smile_right": 0.6},
    "blink": {"blink_left": 1.0, "blink_right": 1.0}, "blinkLeft": {"blink_left": 1.0},
    "blinkRight": {"blink_right": 1.0}, "happy": {"smile_left": 1.0, "smile_right": 1.0},
    "sad": {"smile_left": -1.0, "smile_right": -1.0},
    "lookUp": {"eyes_vertical": 1.0}, "lookDown": {"eyes_vertical": -1.0},
    "lookLeft": {"eyes_horizontal": 1.0}, "lookRight": {"eyes_horizontal": -1.0},
    # ARKit
    "jawOpen": {"ahh": 1.0}, "mouthFunnel": {"ohh": 1.0}, "mouthPucker": {"ohh": 0.7},
    "mouthSmileLeft": {"smile_left": 1.0}, "mouthSmileRight": {"smile_right": 1.0},
    "eyeBlinkLeft": {"blink_left": 1.0}, "eyeBlinkRight": {"blink_right": 1.0},
    "browOuterUpLeft": {"brow_left": 1.0}, "browOuterUpRight": {"brow_right": 1.0},
}


def _s(v: Any) -> str:
    if not isinstance(v, str) or not v:
        raise ValueError("expected a name")
    return v


def _f(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError("expected a number")
    return float(v)


def osc_to_events(address: str, args: list[Any], t: float, source: str, blend: dict[str, float],
                  blend_map: dict[str, dict[str, float]], vmc_actor: str | None) -> list[Event]:
    """One OSC message → events (pure; raises ValueError for a bad one)."""
    a = list(args)
    ev = lambda k, d=None: [Event(t, source, k, d or {})]   # noqa: E731
    if address == "/aria/tempo":
        bpm = _f(a[0])
        if not 1.0 <= bpm <= 1000.0:
            raise ValueError("tempo out of range")
        return ev("tempo", {"bpm": bpm})
    if address == "/aria/beat":
        d: dict[str, Any] = {}
        if a:
            d["index"] = int(_f(a[0]))
        if len(a) > 1:
            d["bpm"] = _f(a[1])
        return ev("beat", d)
    if address == "/aria/tap":
        return ev("tap")
    if address == "/aria/start":
        return ev("start", {"beat": _f(a[0])} if a else {})
    if address == "/aria/stop":
        return ev("stop")
    if address == "/aria/dynamics":
        return ev("dynamics", {"value": min(1.0, max(0.0, _f(a[0])))})
    if address == "/aria/action":
        d = {"actor": _s(a[0]), "group": _s(a[1]), "action": _s(a[2])}
        for key, value in zip(("intensity", "time_in", "time_dur", "time_out"), a[3:7]):
            d[key] = _f(value)
        return ev("action", d)
    if address in ("/aria/stop_action", "/aria/stop-action"):
        return ev("stop_action", {"actor": _s(a[0]), "group": _s(a[1]), "action": _s(a[2])})
    if address == "/aria/transparency":
        value = _f(a[2])
        if not 0.0 <= value <= 1.0:
            raise ValueError("transparency must be in [0, 1]")
        return ev("transparency", {"actor": _s(a[0]), "group": _s(a[1]), "value": value})
    if address == "/aria/order":
        if len(a) < 2:
            raise ValueError("order needs an actor and groups")
        return ev("order", {"actor": _s(a[0]), "groups": [_s(x) for x in a[1:]]})
    if address in ("/aria/mouth", "/aria/phoneme"):
        kind = address.rsplit("/", 1)[1]
        d = {"actor": _s(a[0]), "shape" if kind == "mouth" else "phoneme": _s(a[1])}
        if len(a) > 2:
            d["duration"] = _f(a[2])
        return ev(kind, d)
    if address == "/VMC/Ext/Blend/Val":
        blend[_s(a[0])] = _f(a[1])
        return []
    if address == "/VMC/Ext/Blend/Apply":
        values: dict[str, float] = {}
        for name, value in blend.items():
            for channel, weight in blend_map.get(name, {}).items():
                values[channel] = values.get(channel, 0.0) + weight * value
        blend.clear()
        if vmc_actor is None or not values:
            return []
        return ev("channels", {"actor": vmc_actor, "values": {k: round(v, 6) for k, v in sorted(values.items())}})
    if address.startswith("/VMC/"):
        return []   # bones, root, time: not ours
    raise ValueError(f"unknown address {address}")


class OscInput(Adapter):
    kind = "osc"

    def __init__(self, port: int, host: str = "127.0.0.1", vmc_actor: str | None = None,
                 blend_map: dict[str, dict[str, float]] | None = None, name: str | None = None,
                 clock: Callable[[], float] = time.monotonic):
        super().__init__(name or f"osc:{port}", clock)
        self.host = host
        self.port = port
        self.vmc_actor = vmc_actor
        self.blend_map = dict(DEFAULT_BLEND_MAP if blend_map is None else blend_map)
        self._queue: queue.Queue[Event] = queue.Queue()
        self._blend: dict[str, float] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._transport = None
        self.bound_port: int | None = None

    def _packet(self, data: bytes) -> None:
        t = self.clock()
        try:
            packet = osc_packet.OscPacket(data)
        except osc_packet.ParseError:
            self.stats.malformed += 1
            return
        except Exception as exc:   # python-osc may raise others on odd bytes
            self.stats.malformed += 1
            self.stats.last_error = f"datagram: {exc}"
            return
        for timed in packet.messages:
            msg = timed.message
            try:
                events = osc_to_events(msg.address, list(msg.params), t, self.name, self._blend,
                                       self.blend_map, self.vmc_actor)
            except (ValueError, IndexError, TypeError) as exc:
                self.stats.malformed += 1
                self.stats.last_error = f"{msg.address}: {exc}"
                continue
            self.stats.records += 1
            for e in events:
                self._queue.put(e)

    def open(self) -> None:
        adapter = self

        class _Dispatch(Dispatcher):
            # all messages through one method: parse errors are counted (the
            # stock dispatcher swallows them) and bundle timetags never sleep
            def call_handlers_for_packet(self, data, client_address):
                adapter._packet(data)
                return []

        ready = threading.Event()
        failure: list[BaseException] = []

        def serve() -> None:
            loop = asyncio.new_event_loop()
            self._loop = loop
            server = AsyncIOOSCUDPServer((self.host, self.port), _Dispatch(strict_timing=False), loop)
            try:
                transport, _ = loop.run_until_complete(server.create_serve_endpoint())
            except OSError as exc:
                failure.append(exc)
                ready.set()
                loop.close()
                return
            self._transport = transport
            self.bound_port = transport.get_extra_info("sockname")[1]
            ready.set()
            try:
                loop.run_forever()
            finally:
                transport.close()
                loop.run_until_complete(asyncio.sleep(0))
                loop.close()

        self._thread = threading.Thread(target=serve, name=f"osc {self.port}", daemon=True)
        self._thread.start()
        ready.wait(5.0)
        if failure or self.bound_port is None:
            raise DeviceLost(f"cannot listen on {self.host}:{self.port}: {failure[0] if failure else 'timeout'}")

    def read(self, timeout: float) -> list[Event]:
        if self._thread is None or not self._thread.is_alive():
            raise DeviceLost("OSC server stopped")
        out: list[Event] = []
        try:
            out.append(self._queue.get(timeout=timeout))
            while True:
                out.append(self._queue.get_nowait())
        except queue.Empty:
            pass
        return out

    def close(self) -> None:
        loop, self._loop = self._loop, None
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(loop.stop)
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None
