"""Keeping a show running: a part that crashes (a device thread, the IFP
server) is logged and started again with backoff instead of ending the show.

A :class:`Supervisor` runs each part's ``run(stop_event)`` in its own thread.
When ``run`` returns while the show goes on, or raises, the part is restarted
after a delay that doubles up to a ceiling and resets once the part has stayed
up for a while. ``stop()`` sets the event and joins every thread."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

log = logging.getLogger("aria.supervise")


@dataclass
class PartState:
    name: str
    starts: int = 0
    crashes: int = 0
    last_error: str | None = None
    running: bool = False


@dataclass
class _Part:
    name: str
    run: Callable[[threading.Event], None]
    state: PartState
    thread: threading.Thread | None = None


@dataclass
class Supervisor:
    initial_delay: float = 0.5
    max_delay: float = 10.0
    healthy_after: float = 30.0        # seconds up before the delay resets
    sleep: Callable[[float], object] | None = None     # how to wait between restarts (tests)

    def __post_init__(self) -> None:
        self._stop = threading.Event()
        self._parts: list[_Part] = []

    @property
    def stopping(self) -> threading.Event:
        return self._stop

    def add(self, name: str, run: Callable[[threading.Event], None]) -> PartState:
        """Start supervising ``run(stop_event)``; it should return when the event is set."""
        part = _Part(name, run, PartState(name))
        part.thread = threading.Thread(target=self._keep, args=(part,), name=f"aria-{name}", daemon=True)
        self._parts.append(part)
        part.thread.start()
        return part.state

    def states(self) -> tuple[PartState, ...]:
        return tuple(p.state for p in self._parts)

    def _keep(self, part: _Part) -> None:
        delay = self.initial_delay
        while not self._stop.is_set():
            part.state.starts += 1
            part.state.running = True
            began = time.monotonic()
            try:
                part.run(self._stop)
                if self._stop.is_set():
                    break
                log.warning("%s stopped by itself; starting it again", part.name)
            except Exception as exc:  # noqa: BLE001 — a part's failure must never end the show
                part.state.crashes += 1
                part.state.last_error = f"{type(exc).__name__}: {exc}"
                log.error("%s crashed (%s); starting it again in %.1f s", part.name, part.state.last_error,
                          delay, exc_info=log.isEnabledFor(logging.DEBUG))
            finally:
                part.state.running = False
            if time.monotonic() - began > self.healthy_after:
                delay = self.initial_delay
            (self.sleep or self._stop.wait)(delay)
            delay = min(self.max_delay, delay * 2)

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        for part in self._parts:
            if part.thread is not None:
                part.thread.join(timeout)
