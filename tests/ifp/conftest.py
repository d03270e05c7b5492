"""Fixtures for the IFP tests: a real Show of Giggio and Valquiria stepping in
real time in a background thread, an IFP server on an ephemeral loopback port,
and a small real body animator (the stage's clips are built elsewhere)."""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from aria.actor import load_actor
from aria.ifp import Client, IFPServer, Limits, ServerThread, Throttle
from aria.show import Frame, Show, run_headless


class ClipBody:
    """A BodyAnimator with named clips of fixed lengths. ``play`` queues the
    clip; the show's before-frame hook starts it, like the stage will."""

    def __init__(self, clips: dict[str, dict[str, float]]):
        self.clips = clips
        self._lock = threading.Lock()
        self._queue: list[tuple[str, str, float]] = []
        self.started: list[tuple[str, str, float, float]] = []   # actor, clip, scale, frame time
        self.playing: dict[str, tuple[str, float]] = {}          # actor → (clip, end time)

    def animation_names(self, actor: str) -> tuple[str, ...]:
        return tuple(self.clips.get(actor, {}))

    def play(self, actor: str, name: str, time_scale: float = 1.0, at: float | None = None) -> None:
        if name not in self.clips.get(actor, {}):
            raise KeyError(name)
        with self._lock:
            self._queue.append((actor, name, time_scale))

    def apply(self, t: float) -> None:
        with self._lock:
            queue, self._queue = self._queue, []
        for actor, name, scale in queue:
            self.started.append((actor, name, scale, t))
            self.playing[actor] = (name, t + self.clips[actor][name] * scale)


class Stepper:
    """Runs ``run_headless(show)`` in a thread and keeps the recent frames."""

    def __init__(self, show: Show, fps: float = 100.0):
        self.show = show
        self.frames: deque[Frame] = deque(maxlen=2000)
        self.count = 0
        self._stop = threading.Event()
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=run_headless, args=(show, fps),
                                        kwargs={"should_stop": self._stop.is_set, "on_frame": self._frame},
                                        daemon=True, name="show-frames")

    def _frame(self, frame: Frame) -> None:
        with self._cond:
            self.frames.append(frame)
            self.count += 1
            self._cond.notify_all()

    def start(self) -> "Stepper":
        self._thread.start()
        self.wait_frames(1)
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)

    def wait_frames(self, n: int, timeout: float = 5.0) -> None:
        with self._cond:
            target = self.count + n
            if not self._cond.wait_for(lambda: self.count >= target, timeout):
                raise TimeoutError(f"{n} frames did not come in {timeout} s")

    def channel(self, actor: str, name: str) -> float:
        """The channel's value in the latest frame."""
        frame = self.frames[-1]
        index = self.show.actor(actor).channels.index(name)
        return float(frame.vector(actor)[index])

    def wait_for(self, predicate: Callable[[], bool], timeout: float = 3.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.wait_frames(1)
            if predicate():
                return True
        return False

    def history(self, actor: str, name: str, since: float = -np.inf) -> np.ndarray:
        index = self.show.actor(actor).channels.index(name)
        with self._cond:
            frames = list(self.frames)
        return np.array([f.vector(actor)[index] for f in frames if f.time >= since])


CLIPS = {"Giggio": {"Danca": 2.0, "Canta": 1.0, "Sapateia": 1.5, "Pula": 0.5, "Ajoelha": 3.0},
         "Valquiria": {"Canta": 1.0}}


@pytest.fixture
def show() -> Show:
    show = Show([load_actor("giggio"), load_actor("valquiria")], seed=7)
    body = ClipBody(CLIPS)
    show.body = body
    show.before_frame(body.apply)
    return show


@pytest.fixture
def make_stepper():
    """``make_stepper(show)`` → a started Stepper, stopped after the test."""
    steppers: list[Stepper] = []

    def make(show: Show) -> Stepper:
        steppers.append(Stepper(show).start())
        return steppers[-1]

    yield make
    for stepper in steppers:
        stepper.stop()


@pytest.fixture
def stepper(show: Show) -> Iterator[Stepper]:
    stepper = Stepper(show).start()
    yield stepper
    stepper.stop()


def start_server(show: Show, **kwargs) -> ServerThread:
    kwargs.setdefault("port", 0)
    kwargs.setdefault("throttle", Throttle(base=0.2, ceiling=0.8))
    return ServerThread(IFPServer(show, **kwargs)).start()


@pytest.fixture
def make_server(show: Show):
    """``make_server(limits=..., users=...)`` → a started ServerThread, stopped after the test."""
    servers: list[ServerThread] = []

    def make(**kwargs) -> ServerThread:
        server = start_server(show, **kwargs)
        servers.append(server)
        return server

    yield make
    for server in servers:
        server.stop()


@pytest.fixture
def server(stepper: Stepper, make_server) -> ServerThread:
    return make_server(limits=Limits(request_timeout=2.0, idle_timeout=30.0))


@pytest.fixture
def client(server: ServerThread) -> Iterator[Client]:
    with Client("127.0.0.1", server.port, timeout=5.0) as c:
        yield c
