"""What the operator console's controls do, as plain functions.

Every control of the console ends in one of these: each turns a click into
one of the compositor's queued commands (or the body animator's), so the
console never touches the frame's state and never races it (SPEC §3, issue
7 item 4). They are tested alone, without any ImGui."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from aria.actions.compositor import Compositor, GroupState, Overrides
from aria.intelligence.conductor.meter import BeatGrid
from aria.intelligence.conductor.status import conducted_place, tempo_mark


# -- groups and actions -------------------------------------------------------
def start_action(compositor: Compositor, actor: str, group: str, action: str,
                 intensity: float = 1.0) -> int:
    """The action menu: start ``action`` in ``group`` at the next frame."""
    return compositor.execute(actor, group, action, Overrides(intensity=intensity))


def start_random(compositor: Compositor, actor: str, group: str) -> tuple[int, str]:
    return compositor.execute_random(actor, group)


def stop_group(compositor: Compositor, actor: str, group: str) -> None:
    """The group's Stop: every running action falls over its tout; the default does not restart."""
    compositor.stop_group(actor, group)


def stop_instance(compositor: Compositor, instance: int) -> None:
    compositor.stop(instance)


def set_transparency(compositor: Compositor, actor: str, group: str, value: float) -> float:
    """The transparency slider; the value is clamped to [0, 1] (typed values may overshoot)."""
    value = min(1.0, max(0.0, float(value))) if math.isfinite(value) else 0.0
    compositor.set_transparency(actor, group, value)
    return value


def set_mode(compositor: Compositor, actor: str, group: str, mode: str) -> None:
    compositor.set_mode(actor, group, mode)


def moved(order: Sequence[str], name: str, to_index: int) -> list[str]:
    """``order`` with ``name`` taken out and put back at ``to_index`` (clamped)."""
    names = list(order)
    names.remove(name)
    names.insert(max(0, min(len(names), to_index)), name)
    return names


def move_group(compositor: Compositor, actor: str, group: str, delta: int) -> list[str]:
    """Up/down buttons: move ``group`` ``delta`` places in the composition
    order (lowest priority first; a higher index is composited later, on top)."""
    order = [g.name for g in compositor.groups(actor)]
    new = moved(order, group, order.index(group) + delta)
    if new != order:
        compositor.set_order(actor, new)
    return new


def drop_group(compositor: Compositor, actor: str, dragged: str, onto: str) -> list[str]:
    """Drag and drop: ``dragged`` takes the place of ``onto`` (the groups between shift by one)."""
    order = [g.name for g in compositor.groups(actor)]
    if dragged == onto or dragged not in order or onto not in order:
        return order
    new = moved(order, dragged, order.index(onto))
    compositor.set_order(actor, new)
    return new


def group_actions(compositor: Compositor, actor: str, group: str) -> tuple[str, ...]:
    """The names in a group's action menu (the automatic last group holds every action)."""
    actions = compositor.actor_actions(actor)
    definition = actions.group(group)
    if definition is not None:
        return definition.action_names
    return tuple(a.name for a in actions.all_actions())


def stop_all(compositor: Compositor, actor: str) -> None:
    compositor.stop_all(actor)


def play_animation(body: Any, actor: str, clip: str, time_scale: float) -> float:
    """Body animations: ``time_scale`` 2 plays twice as slowly (Appendix II); it must be positive."""
    if not math.isfinite(time_scale) or time_scale <= 0:
        raise ValueError("time scale must be a positive number")
    body.play(actor, clip, time_scale)
    return time_scale


@dataclass(frozen=True)
class Bar:
    """One live bar: a running action and its envelope level at the last frame."""

    instance: int
    label: str
    level: float
    active: bool        # False while it falls (stopped, or superseded)


def live_bars(group: GroupState) -> list[Bar]:
    return [Bar(r.instance, r.action, float(min(1.0, max(0.0, r.level))), r.active) for r in group.running]


# -- tempo, devices, performance ----------------------------------------------
class Clock(Protocol):
    def bpm_at(self, t: float) -> float: ...
    def beat_at(self, t: float) -> float: ...


@dataclass(frozen=True)
class Tempo:
    bpm: float           # conducted beats a minute (``unit`` quarter notes each)
    beat: float          # the clock's position, quarter notes since the start
    bar: int             # 1-based
    beat_in_bar: int     # 1-based, in conducted beats (Mattinata's 6/8: 1 or 2)
    phase: float         # 0..1 within the conducted beat: the pulse the console shows
    unit: float = 1.0    # one conducted beat in quarter notes (1.5: a dotted quarter)

    def text(self) -> str:
        # the conductor's HUD's metronome mark, in words: ImGui's font has no note signs
        return f"{tempo_mark(self.bpm, self.unit, words=True)}   bar {self.bar}:{self.beat_in_bar}"


def tempo_readout(clock: Clock, t: float, beats_per_bar: int | None = None,
                  position: Callable[[float], tuple[int, int]] | None = None,
                  grid: BeatGrid | None = None) -> Tempo:
    """Tempo and position from a musical clock at time ``t``, in the beats
    of ``grid`` (the follower's conducted beats, as the conductor's HUD
    counts them; None: quarter notes): the bar is ``position``'s (beat →
    the score's bar and beat of the bar) when given, else the grid's bars
    (a bar of one meter throughout), else bars of the clock's meter
    (``beats_per_bar``, else 4)."""
    beat = float(clock.beat_at(t))
    grid = grid if grid is not None else BeatGrid()
    count = grid.count(beat)
    whole = math.floor(count + 1e-9)
    place, unit = conducted_place(grid, beat)
    placed = grid.place(whole)
    per_bar = placed[1] if placed is not None else int(beats_per_bar or getattr(clock, "beats_per_bar", 4) or 4)
    bar, in_bar = position(beat) if position is not None else (whole // per_bar + 1, whole % per_bar + 1)
    return Tempo(float(clock.bpm_at(t)) / unit, beat, bar, in_bar if place is None else place, count - whole, unit)


@dataclass(frozen=True)
class DeviceStatus:
    name: str
    state: str           # connected | reconnecting | waiting | anything an object reports
    detail: str = ""     # records, malformed records, last error

    @property
    def ok(self) -> bool:
        return self.state in ("connected", "conducting", "replaying", "replayed")


def device_status(device: Any) -> DeviceStatus:
    """A device's line in the console. Understands the device runners of
    :mod:`aria.intelligence.devices` (``DeviceRunner``: its adapter's name
    and stats, whether it is open) and any object with ``name`` and ``state``."""
    adapter = getattr(device, "adapter", None)
    if adapter is not None and hasattr(device, "is_open"):
        stats = adapter.stats
        if device.is_open:
            state = "connected"
        elif stats.losses or stats.last_error:
            state = "reconnecting"
        else:
            state = "waiting"
        parts = [f"{stats.records} records"]
        if stats.malformed:
            parts.append(f"{stats.malformed} malformed")
        if stats.reconnects:
            parts.append(f"{stats.reconnects} reconnects")
        if stats.last_error and not device.is_open:
            parts.append(stats.last_error)
        return DeviceStatus(str(adapter.name), state, ", ".join(parts))
    name = getattr(device, "name", None) or str(device)
    state = getattr(device, "state", "unknown")
    detail = getattr(device, "detail", "")
    return DeviceStatus(str(name), str(state), str(detail))


def device_statuses(devices: Iterable[Any] | None) -> list[DeviceStatus]:
    if devices is None:
        return []
    runners = getattr(devices, "runners", None)     # a DeviceHub
    return [device_status(d) for d in (runners if runners is not None else devices)]


class PerformanceMeter:
    """Frames per second, compositions per second and the recent frame times
    (milliseconds between drawn frames) for the console's graph."""

    def __init__(self, history: int = 120, window: float = 1.0):
        self.window = window
        self.frame_ms: deque[float] = deque(maxlen=history)
        self._stamps: deque[tuple[float, int]] = deque()
        self._last: float | None = None

    def tick(self, now: float, compositions: int) -> None:
        if self._last is not None:
            self.frame_ms.append((now - self._last) * 1e3)
        self._last = now
        self._stamps.append((now, compositions))
        while len(self._stamps) > 2 and self._stamps[0][0] < now - self.window:
            self._stamps.popleft()

    def _rate(self, index: int | None) -> float:
        if len(self._stamps) < 2:
            return 0.0
        (t0, c0), (t1, c1) = self._stamps[0], self._stamps[-1]
        if t1 <= t0:
            return 0.0
        count = (len(self._stamps) - 1) if index is None else (c1 - c0)
        return count / (t1 - t0)

    @property
    def last(self) -> float | None:
        """When the last frame was counted."""
        return self._last

    @property
    def fps(self) -> float:
        return self._rate(None)

    @property
    def compositions_per_second(self) -> float:
        return self._rate(1)

    def graph(self) -> np.ndarray:
        return np.asarray(self.frame_ms, dtype=np.float32) if self.frame_ms else np.zeros(1, np.float32)
