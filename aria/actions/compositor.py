"""The compositor (thesis 3.3, 4.4; SPEC §2): action instances in groups, for
every actor, turned into one basic-library vector per actor per frame.

Commands may come from any thread. They are queued, time-stamped and applied
at the start of the next :meth:`Compositor.evaluate`, in time order together
with the instances' own events (an action entering its fall, ending), so every
channel of every actor changes in the same frame and the result never depends
on when frames happen to be taken.

Evaluation is vectorised across actors: the micro-actions of all running
instances live in flat arrays, and each distinct micro-action definition (all
actors running breathing share one) is evaluated with one call of its curve.
Instances are touched one by one only when they start, stop or end: their
rows stay where they are while they run, and the index arrays over them are
appended to and masked rather than rebuilt (mouth shapes start and end in
most frames).

With few instances running (a stage's two singers) a numpy call costs more in
set-up than its work, so up to ``plain_limit`` instances the frame is
composited in plain Python instead, from the same state and with the same
numbers (a differential test runs both on random action sets)."""

from __future__ import annotations

import heapq
import itertools
import math
import random
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from aria.actions.actionfile import ALL_GROUP, ActionDef, ActionFile, GroupDef, MicroActionDef
from aria.actions.compositing import ADD, BLEND_MODES, OVER, composite_groups
from aria.actions.curves import RISE_KEPT, Constant, Curve, Impulse, Noise, NoiseEdges, RiseTable, RiseWindows
from aria.actions.envelopes import (action_envelope_at, action_envelope_from, envelope_at, envelope_from,
                                    envelope_length, envelope_parts)
from aria.errors import FileError, Problem
from aria.expressions.created import ExpressionTable
from aria.expressions.library import ChannelSet

# Instance ids are unique for the whole process (IFP clients quote them), so
# the counter is shared by every compositor; itertools.count is atomic.
_INSTANCE_IDS = itertools.count(100001)
# A trigger's scan starts just before its action does, so a rise at age 0 counts.
_NOT_SCANNED = -1e-9


class UnknownActor(KeyError):
    pass


class UnknownGroup(KeyError):
    pass


class UnknownAction(KeyError):
    pass


@dataclass(frozen=True)
class ActionEvent:
    """An instance started or ended (``kind`` is "started" or "ended")."""

    kind: str
    instance: int
    actor: str
    group: str
    action: str
    time: float


@dataclass(frozen=True)
class Overrides:
    """Appendix II's optional ExecuteAction parameters."""

    intensity: float = 1.0
    time_start: float = 0.0
    time_in: float | None = None
    time_dur: float | None = None
    time_out: float | None = None

    def __post_init__(self) -> None:
        for name in ("intensity", "time_start", "time_in", "time_dur", "time_out"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise ValueError(f"{name} must be finite")
        for name in ("time_start", "time_in", "time_dur", "time_out"):
            value = getattr(self, name)
            if value is not None and value < 0:
                raise ValueError(f"{name} must not be negative")


@dataclass(frozen=True)
class RunningAction:
    instance: int
    action: str
    level: float          # action envelope at the last frame
    active: bool          # False while it falls after a stop or a switch


@dataclass(frozen=True)
class GroupState:
    name: str
    transparency: float
    mode: str
    default: str | None
    active: str | None
    running: tuple[RunningAction, ...]


@dataclass(eq=False, slots=True)
class _Instance:
    id: int
    actor: "_Actor"
    group: "_Group"
    action: ActionDef
    start: float
    tin: float
    tdur: float
    tout: float
    intensity: float
    seeds: np.ndarray        # (micro-actions, 2): each one's curve seed and trigger seed
    row: int = -1            # -1: no rows in the tables (it started while the plain path ran)
    micro_rows: list[int] = field(default_factory=list)
    entries: tuple[int, int, int, int] = (0, 0, 0, 0)   # its spans in _Entries: entries, then pairs
    stopped_at: float = math.inf
    stop_level: float = 0.0
    level: float = 0.0   # action envelope at the last frame (the plain path's copy)
    version: int = 0     # bumps on stop so stale events are ignored
    ended: bool = False
    plain: "_PlainView | None" = None     # the plain path's view, made on first use

    @property
    def forever(self) -> bool:
        return self.tin == 0 and self.tdur == 0 and self.tout == 0

    def natural_level(self, t: float) -> float:
        return envelope_at(t - self.start, self.tin, self.tdur, self.tout)


@dataclass(eq=False)
class _Group:
    name: str
    actor: "_Actor"
    slot: int
    transparency: float
    mode: str = OVER
    definition: GroupDef | None = None     # None for the All group
    active: _Instance | None = None
    # running instances in the order they started (a dict as an ordered set: sums add up the same way every run)
    instances: dict = field(default_factory=dict)
    orphan: bool = False                   # removed from the file by a reload

    @property
    def default(self) -> str | None:
        return None if self.definition is None or self.orphan else self.definition.default


@dataclass(eq=False)
class _Actor:
    index: int
    name: str
    channels: ChannelSet
    expressions: ExpressionTable
    actions: ActionFile
    groups: dict[str, _Group]
    order: list[_Group]
    columns: np.ndarray          # global channel index of each of the actor's channels

    def action(self, group: _Group, name: str) -> ActionDef | None:
        if group.definition is None:
            return self.actions.find_action(name)
        if group.orphan:
            return None
        return group.definition.action(name)


@dataclass(eq=False, slots=True)
class _PlainRow:
    """One running micro-action as the plain path evaluates it."""

    entries: tuple[tuple[int, float], ...]    # (global channel, weight), weights ≠ 0
    curve: Callable[[float], float]
    trigger: RiseTable | None
    trigger_step: float          # the trigger's grid step (its table is quiet while age / step < clear_to)
    tstart: float
    tin: float
    tdur: float
    tout: float
    total: float                 # tin + tdur + tout, summed as envelope_at sums them
    forever: bool                # all four times 0: 1 from its start on
    trigger_last: float          # these two: the trigger state, while the plain path holds it
    trigger_scanned: float
    constant: float | None = None    # a constant curve's value: its call's answer, without the call


class _PlainStatic(NamedTuple):
    """A micro-action's _PlainRow fields that an actor's instances of its action share."""

    entries: tuple[tuple[int, float], ...]
    trigger_step: float
    tstart: float
    tin: float
    tdur: float
    tout: float
    total: float
    forever: bool


class _PlainStatics(NamedTuple):
    """What the plain views of one actor's instances of one action share (see _plain_static)."""

    channels: tuple[int, ...]
    disjoint: bool
    micro: list[_PlainStatic]
    # the expressions and the action ride along so that their ids (the cache's key) stay theirs
    expressions: ExpressionTable
    action: ActionDef


@dataclass(eq=False, slots=True)
class _PlainView:
    """An instance as the plain path sees it: its micro-actions and the channels they touch."""

    channels: tuple[int, ...]    # global channels, each once
    rows: list[_PlainRow]
    disjoint: bool               # no two rows share a channel: a row's coverage is its envelope


class _Rows:
    """Rows of a flat table: indices handed out and taken back, arrays grown ×2."""

    def __init__(self, columns: dict[str, tuple[tuple[int, ...], np.dtype, object]]):
        self._spec = columns
        self.capacity = 0
        self._free: list[int] = []
        self.arrays: dict[str, np.ndarray] = {}
        self._grow(64)

    def _grow(self, capacity: int) -> None:
        for name, (shape, dtype, fill) in self._spec.items():
            new = np.full((capacity,) + shape, fill, dtype=dtype)
            if name in self.arrays:
                old = self.arrays[name]
                new[: len(old), ...] = old
            self.arrays[name] = new
        self._free.extend(range(capacity - 1, self.capacity - 1, -1))
        self.capacity = capacity

    def take(self) -> int:
        if not self._free:
            self._grow(self.capacity * 2)
        return self._free.pop()

    def give(self, row: int) -> None:
        """Take the row back (whoever takes it next writes every column)."""
        self._free.append(row)

    def widen(self, name: str, width: int, fill: object) -> None:
        """Grow the second axis of a 2-D column (more channels per expression)."""
        old = self.arrays[name]
        if old.shape[1] >= width:
            return
        new = np.full((old.shape[0], width), fill, dtype=old.dtype)
        new[:, : old.shape[1]] = old
        self.arrays[name] = new
        shape, dtype, f = self._spec[name]
        self._spec[name] = ((width,), dtype, f)


class Compositor:
    """Every actor's action groups, composited once per frame.

    ``seed`` makes everything random reproducible: the seeds that noise and
    impulse curves draw per started action, and random action choices.
    Frames with at most ``plain_limit`` running instances take the plain-Python
    path, others the vectorised one (the same numbers either way); once on the
    vectorised path, frames go back only at :attr:`PLAIN_RETURN` of the limit."""

    PLAIN_LIMIT = 200
    # A count that hovers around the limit would switch paths in most frames, and each
    # switch to plain makes every instance's plain view (and its trigger tables) again.
    PLAIN_RETURN = 0.75
    # Ended instances' entries kept in the trash before the entries are made afresh: this many,
    # or a quarter of the live ones if more (each frame's work grows with the trash, and making
    # them afresh costs about what appending them all did).
    ENTRY_SLACK = 256

    def __init__(self, seed: int | None = None, plain_limit: int = PLAIN_LIMIT):
        self.plain_limit = plain_limit
        self._lock = threading.RLock()           # state: held for a whole evaluate
        self._queue_lock = threading.Lock()      # the pending commands only, so senders never wait a frame
        self._pending: list[tuple[float | None, float, int, Callable[[float], None]]] = []
        # started actions a frame has not applied yet: id → (actor, group, action), so a
        # query right after ExecuteAction sees them (under the queue lock)
        self._queued: dict[int, tuple[str, str, str]] = {}
        self._events: list[tuple[float, int, Callable[[float], None]]] = []
        self._order_counter = itertools.count()
        seeds = np.random.SeedSequence(seed)
        curve_seq, choice_seq = seeds.spawn(2)
        self._seed_rng = np.random.default_rng(curve_seq)
        self._seed_pool = np.zeros((0, 2), dtype=np.uint64)
        self._seed_next = 0
        self._choice_rng = random.Random(int(choice_seq.generate_state(1)[0]))
        self._listeners: list[Callable[[ActionEvent], None]] = []
        self._fired: list[ActionEvent] = []
        self.channels = ChannelSet()
        self._actors: list[_Actor] = []
        self._by_name: dict[str, _Actor] = {}
        self._instances: dict[int, _Instance] = {}
        self._slots = 0
        # Per group slot, plus a last "empty" slot (fully transparent) that pads short group orders.
        self._slot_transparency = np.ones(1)
        self._slot_additive = np.zeros(1, dtype=bool)
        self._time = -math.inf
        self._inst = _Rows({
            "start": ((), np.float64, 0.0), "tin": ((), np.float64, 0.0), "tdur": ((), np.float64, 0.0),
            "tout": ((), np.float64, 0.0), "intensity": ((), np.float64, 0.0),
            "stop_age": ((), np.float64, np.inf), "stop_level": ((), np.float64, 0.0),
            "slot": ((), np.int64, 0), "level": ((), np.float64, 0.0),
            # envelopes.envelope_parts of its times
            "total": ((), np.float64, 0.0), "divisor": ((), np.float64, 1.0), "falls": ((), np.float64, 0.0),
            "forever": ((), np.bool_, False),
        })
        self._micro = _Rows({
            "inst": ((), np.int64, 0), "seed": ((), np.uint64, 0), "trigger_seed": ((), np.uint64, 0),
            "trigger_last": ((), np.float64, np.nan), "trigger_scanned": ((), np.float64, _NOT_SCANNED),
            # an impulse curve's value: how far its rises were looked for, and the newest rise's grid sample
            "impulse_scanned": ((), np.float64, np.nan), "impulse_last": ((), np.float64, -np.inf),
            "channel": ((1,), np.int64, 0), "weight": ((1,), np.float64, 0.0),
            # the definition's times, and a constant curve's value (others are overwritten each frame)
            "tstart": ((), np.float64, 0.0), "tin": ((), np.float64, 0.0), "tdur": ((), np.float64, 0.0),
            "tout": ((), np.float64, 0.0), "constant": ((), np.float64, 0.0),
            "total": ((), np.float64, 0.0), "divisor": ((), np.float64, 1.0), "forever": ((), np.bool_, False),
            # the rises found ahead for its trigger and its impulse curve (curves.RiseWindows; empty: none yet)
            **{f"{use}_{name}": (shape, np.float64, fill) for use in ("trigger", "impulse")
               for name, shape, fill in (("lo", (), 0.0), ("hi", (), 0.0), ("k", (RISE_KEPT,), np.inf),
                                         ("edge", (RISE_KEPT,), np.nan))},
        })
        # id of each running micro-action definition → (it, its rows); by id: its hash costs more than the rest
        self._by_definition: dict[int, tuple[MicroActionDef, set[int]]] = {}
        # rebuilt when a micro-action with a trigger or a curve other than a constant starts or ends
        self._curve_layout: _CurveLayout | None = None
        self._entries = _Entries(0, 0)
        self._slot_use: dict[int, int] = {}          # group slot → attached instances running in it
        self._order_matrix: np.ndarray | None = None
        self._weights_cache: dict[tuple[int, str], tuple[np.ndarray, np.ndarray]] = {}
        self._plain_statics: dict[tuple[int, int], _PlainStatics] = {}    # see _plain_static
        self.compositions = 0
        # Where levels and trigger states live: the instances' plain rows (True)
        # or the arrays (False); handed over when the path changes.
        self._plain_state = False
        self._to_attach: list[_Instance] = []      # started in this frame, rows to come
        self._plain_scratch: tuple[list[float], list[float]] = ([], [])
        # (order, its busy columns, and where those are every actor's same run of slots: (first, stride, count))
        self._busy_columns: tuple[object, np.ndarray | None, tuple[int, int, int] | None] = (None, None, None)

    # -- actors -------------------------------------------------------------
    def add_actor(self, name: str, actions: ActionFile, expressions: ExpressionTable,
                  start_defaults: bool = True) -> int:
        """Register an actor; its group defaults start at the next frame. The
        action file's expressions are checked against the actor's."""
        _check_expressions(actions, expressions)
        with self._lock:
            if name in self._by_name:
                raise ValueError(f"actor {name!r} added twice")
            channels = expressions.channels
            new = [c for c in channels if c not in self.channels]
            if new:
                self.channels = ChannelSet(self.channels.extras + tuple(new))
            actor = _Actor(len(self._actors), name, channels, expressions, actions, {}, [],
                           np.array([self.channels.index(c) for c in channels], dtype=np.int64))
            for group in actions.groups:
                self._new_group(actor, group.name, group.alpha, group)
            self._new_group(actor, ALL_GROUP, 0.0, None)
            self._actors.append(actor)
            self._by_name[name] = actor
            self._order_matrix = None
            if start_defaults:
                self._enqueue(None, lambda t, a=actor: self._start_defaults(a, t))
            return actor.index

    def _new_group(self, actor: _Actor, name: str, transparency: float, definition: GroupDef | None) -> _Group:
        group = _Group(name, actor, self._slots, transparency, OVER, definition)
        self._slots += 1
        self._slot_transparency = np.insert(self._slot_transparency, group.slot, transparency)
        self._slot_additive = np.insert(self._slot_additive, group.slot, False)
        actor.groups[name] = group
        if definition is None or not actor.order or actor.order[-1].name != ALL_GROUP:
            actor.order.append(group)
        else:
            actor.order.insert(len(actor.order) - 1, group)
        return group

    @property
    def actor_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self._actors)

    def actor_index(self, name: str) -> int:
        return self._actor(name).index

    def actor_channels(self, actor: int | str) -> ChannelSet:
        return self._actor(actor).channels

    def actor_actions(self, actor: int | str) -> ActionFile:
        return self._actor(actor).actions

    def actor_expressions(self, actor: int | str) -> ExpressionTable:
        return self._actor(actor).expressions

    def _actor(self, actor: int | str) -> _Actor:
        if isinstance(actor, str):
            try:
                return self._by_name[actor]
            except KeyError:
                raise UnknownActor(actor) from None
        if not 0 <= actor < len(self._actors):
            raise UnknownActor(actor)
        return self._actors[actor]

    def _group(self, actor: _Actor, name: str) -> _Group:
        group = actor.groups.get(name)
        if group is None or group.orphan:
            raise UnknownGroup(name)
        return group

    # -- listeners ----------------------------------------------------------
    def add_listener(self, listener: Callable[[ActionEvent], None]) -> None:
        """Called after each frame for every instance that started or ended in it."""
        with self._lock:
            self._listeners.append(listener)

    def remove_listener(self, listener: Callable[[ActionEvent], None]) -> None:
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)

    # -- commands (any thread) -----------------------------------------------
    def _enqueue(self, at: float | None, apply: Callable[[float], None], delay: float = 0.0) -> None:
        """Queue ``apply(time)`` for time ``at`` (None: the next frame) plus ``delay``."""
        with self._queue_lock:
            self._pending.append((at, delay, next(self._order_counter), apply))

    def execute(self, actor: int | str, group: str, action: str, overrides: Overrides = Overrides(),
                at: float | None = None) -> int:
        """Start ``group/action`` at the next frame (or at time ``at``) plus the
        override TimeStart; returns the instance id at once."""
        a = self._actor(actor)
        g = self._group(a, group)
        definition = a.action(g, action)
        if definition is None:
            raise UnknownAction(action)
        instance_id = next(_INSTANCE_IDS)

        def start(t: float) -> None:
            with self._queue_lock:
                self._queued.pop(instance_id, None)
            self._start(a, g, definition, overrides, instance_id, t)
        with self._queue_lock:
            self._queued[instance_id] = (a.name, g.name, definition.name)
        self._enqueue(at, start, delay=overrides.time_start)
        return instance_id

    def execute_random(self, actor: int | str, group: str, overrides: Overrides = Overrides(),
                       at: float | None = None) -> tuple[int, str]:
        """Start a random action of ``group`` (seeded); returns (id, action name)."""
        a = self._actor(actor)
        g = self._group(a, group)
        names = (a.actions.group(g.name).action_names if g.definition is not None
                 else tuple(x.name for x in a.actions.all_actions()))
        if not names:
            raise UnknownAction(f"group {group!r} has no actions")
        with self._queue_lock:
            name = self._choice_rng.choice(names)
        return self.execute(actor, group, name, overrides, at), name

    def stop(self, instance_id: int, at: float | None = None) -> None:
        """Send an instance into its fall (from its current level over its tout)."""
        def apply(t: float) -> None:
            instance = self._instances.get(instance_id)
            if instance is not None:
                self._stop(instance, t, restart_default=True)
        self._enqueue(at, apply)

    def stop_action(self, actor: int | str, group: str, action: str, at: float | None = None) -> None:
        a = self._actor(actor)
        g = self._group(a, group)

        def apply(t: float) -> None:
            for instance in list(g.instances):
                if instance.action.name == action:
                    self._stop(instance, t, restart_default=True)
        self._enqueue(at, apply)

    def stop_group(self, actor: int | str, group: str, at: float | None = None) -> None:
        """Stop every instance of a group; its default does not restart."""
        a = self._actor(actor)
        g = self._group(a, group)

        def apply(t: float) -> None:
            for instance in list(g.instances):
                self._stop(instance, t, restart_default=False)
        self._enqueue(at, apply)

    def stop_all(self, actor: int | str, at: float | None = None) -> None:
        """Stop every action of an actor (no defaults restart)."""
        a = self._actor(actor)

        def apply(t: float) -> None:
            for group in a.order:
                for instance in list(group.instances):
                    self._stop(instance, t, restart_default=False)
        self._enqueue(at, apply)

    def start_defaults(self, actor: int | str, at: float | None = None) -> None:
        a = self._actor(actor)
        self._enqueue(at, lambda t: self._start_defaults(a, t))

    def set_transparency(self, actor: int | str, group: str, transparency: float,
                         at: float | None = None) -> None:
        if not 0.0 <= transparency <= 1.0:
            raise ValueError(f"transparency must be in [0, 1], got {transparency}")
        g = self._group(self._actor(actor), group)

        def apply(t: float) -> None:
            g.transparency = float(transparency)
            self._slot_transparency[g.slot] = g.transparency
        self._enqueue(at, apply)

    def set_mode(self, actor: int | str, group: str, mode: str, at: float | None = None) -> None:
        if mode not in BLEND_MODES:
            raise ValueError(f"blend mode must be one of {', '.join(BLEND_MODES)}, got {mode!r}")
        g = self._group(self._actor(actor), group)

        def apply(t: float) -> None:
            g.mode = mode
            self._slot_additive[g.slot] = mode == ADD
        self._enqueue(at, apply)

    def set_order(self, actor: int | str, names: Iterable[str], at: float | None = None) -> None:
        """Composition order, lowest priority first; it must name every group once."""
        a = self._actor(actor)
        names = list(names)
        current = {g.name for g in a.order if not g.orphan}
        if sorted(names) != sorted(current):
            raise ValueError(f"order must name each group once, the system's {ALL_GROUP!r} included: "
                             f"{' '.join(g.name for g in a.order if not g.orphan)}")

        def apply(t: float) -> None:
            orphans = [g for g in a.order if g.orphan]
            a.order = [a.groups[n] for n in names] + orphans
            self._order_matrix = None
        self._enqueue(at, apply)

    def replace_actions(self, actor: int | str, actions: ActionFile, at: float | None = None) -> None:
        """Swap in a reloaded action file. Running instances keep the definitions
        they started with; groups keep their run-time transparency, mode and place;
        a group the new file lacks stays until its actions end."""
        a = self._actor(actor)
        _check_expressions(actions, a.expressions)

        def apply(t: float) -> None:
            a.actions = actions
            names = {g.name for g in actions.groups}
            for group in list(a.order):
                if group.definition is not None:
                    group.orphan = group.name not in names
            for definition in actions.groups:
                group = a.groups.get(definition.name)
                if group is None:
                    group = self._new_group(a, definition.name, definition.alpha, definition)
                    if definition.default:
                        self._start_default(group, t)
                else:
                    group.definition = definition
                    group.orphan = False
            self._drop_idle_orphans(a)
            self._order_matrix = None
            self._forget_plain_statics(a.expressions, actions)
        self._enqueue(at, apply)

    # -- queries (any thread) --------------------------------------------------
    def groups(self, actor: int | str) -> tuple[GroupState, ...]:
        """Groups in composition order with transparency, mode and running actions."""
        a = self._actor(actor)
        with self._lock:
            level = self._inst.arrays["level"]
            return tuple(GroupState(
                g.name, g.transparency, g.mode, g.default,
                g.active.action.name if g.active else None,
                tuple(RunningAction(i.id, i.action.name, i.level if self._plain_state else float(level[i.row]),
                                    i is g.active)
                      for i in sorted(g.instances, key=lambda i: i.id)))
                for g in a.order if not g.orphan)

    def queued(self, actor: int | str) -> tuple[tuple[str, str, int], ...]:
        """The actor's started actions no frame has applied yet (the next frame
        will, or their TimeStart has not come): (group, action, id), oldest first."""
        name = self._actor(actor).name
        with self._queue_lock:
            return tuple((g, action, i) for i, (who, g, action) in sorted(self._queued.items()) if who == name)

    def running(self) -> tuple[int, ...]:
        with self._lock:
            return tuple(sorted(self._instances))

    @property
    def time(self) -> float:
        return self._time

    # -- the frame ----------------------------------------------------------
    def evaluate(self, t: float) -> np.ndarray:
        """Apply every command due by ``t``, then composite all actors at ``t``.

        Returns an (actors, channels) array over :attr:`channels`; use
        :meth:`actor_vector` for one actor's own channel order."""
        with self._lock:
            if t < self._time:
                raise ValueError(f"time runs forward only: {t} after {self._time}")
            self._advance(t)
            self._time = t
            values = self._composite(t)
            self.compositions += 1
            fired, self._fired = self._fired, []
            listeners = list(self._listeners)
        for event in fired:
            for listener in listeners:
                listener(event)
        return values

    def actor_vector(self, values: np.ndarray, actor: int | str) -> np.ndarray:
        """One actor's row of :meth:`evaluate`'s result, in its own channel order."""
        a = self._actor(actor)
        return values[a.index, a.columns]

    def _schedule(self, when: float, apply: Callable[[float], None]) -> None:
        heapq.heappush(self._events, (when, next(self._order_counter), apply))

    def _advance(self, t: float) -> None:
        with self._queue_lock:
            pending, self._pending = self._pending, []
        for at, delay, order, apply in pending:
            # A late time stamp is applied now rather than rewriting frames already shown.
            when = t if at is None else max(at, self._time)
            heapq.heappush(self._events, (when + delay, order, apply))
        while self._events and self._events[0][0] <= t:
            when, _, apply = heapq.heappop(self._events)
            apply(when)

    # -- instances ----------------------------------------------------------
    def _start_defaults(self, actor: _Actor, t: float) -> None:
        for group in actor.order:
            if group.active is None:
                self._start_default(group, t)

    def _start_default(self, group: _Group, t: float) -> None:
        name = group.default
        if name is None:
            return
        definition = group.actor.action(group, name)
        if definition is not None:
            self._start(group.actor, group, definition, Overrides(), next(_INSTANCE_IDS), t)

    def _start(self, actor: _Actor, group: _Group, action: ActionDef, overrides: Overrides,
               instance_id: int, t: float) -> None:
        if group.orphan:
            return
        if group.active is not None:
            self._stop(group.active, t, restart_default=False)   # a switch is a crossfade
        instance = _Instance(
            instance_id, actor, group, action, t,
            action.tin if overrides.time_in is None else overrides.time_in,
            action.tdur if overrides.time_dur is None else overrides.time_dur,
            action.tout if overrides.time_out is None else overrides.time_out,
            overrides.intensity, self._draw_seeds(len(action.micro)))
        if not self._plain_state:
            self._to_attach.append(instance)
        self._instances[instance_id] = instance
        group.instances[instance] = None
        group.active = instance
        if self._listeners:       # (none can be added before this frame hands its events out)
            self._fired.append(ActionEvent("started", instance_id, actor.name, group.name, action.name, t))
        self._schedule_fall_and_end(instance)

    def _attach(self, instances: list[_Instance]) -> None:
        """Give instances their rows in the tables the vectorised path reads,
        all in one go (a frame at 1000 actors starts a hundred)."""
        instances = [i for i in instances if not i.ended and i.row < 0]
        if not instances:
            return
        rows = [self._inst.take() for _ in instances]
        instance_columns = self._inst.arrays
        for name, values in (("start", [i.start for i in instances]), ("tin", [i.tin for i in instances]),
                             ("tdur", [i.tdur for i in instances]), ("tout", [i.tout for i in instances]),
                             ("intensity", [i.intensity for i in instances]),
                             ("stop_age", [i.stopped_at - i.start for i in instances]),
                             ("stop_level", [i.stop_level for i in instances]),
                             ("slot", [i.group.slot for i in instances]), ("level", [i.level for i in instances])):
            instance_columns[name][rows] = values
        _set_envelope_parts(instance_columns, rows, ("total", "divisor", "falls", "forever"))
        owners, seeds, channels, weights = [], [], [], []
        for instance, row in zip(instances, rows):
            instance.row = row
            self._count_slot(instance.group.slot, 1)
            for micro in instance.action.micro:
                c, w = self._weights(instance.actor, micro.expression)
                owners.append(row)
                channels.append(c)
                weights.append(w)
            seeds.append(instance.seeds)
        if owners:
            self._attach_micro(instances, owners, np.concatenate(seeds), channels, weights)
        if self._entries.shape == (self._slots, len(self.channels)):    # else the next frame makes them afresh
            self._entries.append(instances, self._inst.arrays, self._micro.arrays)

    def _attach_micro(self, instances: list[_Instance], owners: list[int], seeds: np.ndarray,
                      channels: list[np.ndarray], weights: list[np.ndarray]) -> None:
        """Rows in the micro-action table for the instances' micro-actions (``owners``: each one's instance row)."""
        micros = [micro for instance in instances for micro in instance.action.micro]
        if any(map(_moves, micros)):
            self._drop_curve_layout()
        micro_rows = [self._micro.take() for _ in owners]
        lengths = np.array([len(c) for c in channels])
        if lengths.max() > self._micro.arrays["channel"].shape[1]:
            self._micro.widen("channel", int(lengths.max()), 0)
            self._micro.widen("weight", int(lengths.max()), 0.0)
        micro_columns = self._micro.arrays
        micro_columns["inst"][micro_rows] = owners
        micro_columns["seed"][micro_rows] = seeds[:, 0]
        micro_columns["trigger_seed"][micro_rows] = seeds[:, 1]
        micro_columns["trigger_last"][micro_rows] = np.nan
        micro_columns["trigger_scanned"][micro_rows] = _NOT_SCANNED
        micro_columns["impulse_scanned"][micro_rows] = np.nan
        micro_columns["impulse_last"][micro_rows] = -np.inf
        for use in ("trigger", "impulse"):      # an empty window (a reused row's would answer for the old seed)
            micro_columns[f"{use}_lo"][micro_rows] = 0.0
            micro_columns[f"{use}_hi"][micro_rows] = 0.0
        micro_columns["channel"][micro_rows] = 0
        micro_columns["weight"][micro_rows] = 0.0
        place = np.repeat(np.array(micro_rows), lengths)
        column = np.arange(int(lengths.sum())) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        micro_columns["channel"][place, column] = np.concatenate(channels)
        micro_columns["weight"][place, column] = np.concatenate(weights)
        next_rows = iter(micro_rows)
        for instance in instances:
            instance.micro_rows = [next(next_rows) for _ in instance.action.micro]
            for micro, micro_row in zip(instance.action.micro, instance.micro_rows):
                self._by_definition.setdefault(id(micro), (micro, set()))[1].add(micro_row)
        for name in ("tstart", "tin", "tdur", "tout"):
            micro_columns[name][micro_rows] = [getattr(micro, name) for micro in micros]
        _set_envelope_parts(micro_columns, micro_rows, ("total", "divisor", None, "forever"))
        micro_columns["constant"][micro_rows] = [micro.curve.params[0] if isinstance(micro.curve, Constant) else 0.0
                                                 for micro in micros]

    def _count_slot(self, slot: int, change: int) -> None:
        """Count the attached instances in a group slot; the busy columns change when a slot fills or empties."""
        count = self._slot_use.get(slot, 0) + change
        if count:
            self._slot_use[slot] = count
        else:
            del self._slot_use[slot]
        if count == (1 if change > 0 else 0):
            self._busy_columns = (None, None, None)

    def _draw_seeds(self, n: int) -> np.ndarray:
        """The next ``n`` (curve seed, trigger seed) pairs, drawn a thousand at a
        time: every value takes one draw of the generator (the range is a power
        of two), so the sequence is the one drawn pair by pair."""
        if self._seed_next + n > len(self._seed_pool):
            rest = self._seed_pool[self._seed_next:]
            fresh = self._seed_rng.integers(0, 2**63, size=(max(1024, n), 2), dtype=np.uint64)
            self._seed_pool, self._seed_next = np.concatenate([rest, fresh]), 0
        seeds = self._seed_pool[self._seed_next: self._seed_next + n]
        self._seed_next += n
        return seeds

    def _schedule_fall_and_end(self, instance: _Instance) -> None:
        version = instance.version
        if math.isinf(instance.stopped_at):
            if instance.forever:
                return
            fall = instance.start + instance.tin + instance.tdur
            self._schedule(fall, lambda t: version == instance.version and self._released(instance, t))
            end = instance.start + envelope_length(instance.tin, instance.tdur, instance.tout)
        else:
            # no fall to schedule: a stopped instance is no group's active one, so its release does nothing
            natural = (math.inf if instance.forever
                       else instance.start + envelope_length(instance.tin, instance.tdur, instance.tout))
            # Stopped at level 0 (e.g. superseded in the frame it started) it has nothing to fade.
            fade = instance.tout if instance.stop_level > 0 else 0.0
            end = min(natural, instance.stopped_at + fade)
        self._schedule(end, lambda t: version == instance.version and self._end(instance, t))

    def _released(self, instance: _Instance, t: float) -> None:
        """The instance began to fall: its group is idle, so the default returns."""
        group = instance.group
        if group.active is instance:
            group.active = None
            # A default that falls the instant it starts would return in the same instant,
            # forever (the parser refuses such a file; an ActionFile made in code could hold one).
            if not (instance.action.name == group.default and t <= instance.start):
                self._start_default(group, t)

    def _stop(self, instance: _Instance, t: float, restart_default: bool) -> None:
        if instance.ended or not math.isinf(instance.stopped_at):
            return
        level = instance.natural_level(t)
        instance.stopped_at = t
        instance.version += 1
        instance.stop_level = level
        if instance.row >= 0:
            self._inst.arrays["stop_age"][instance.row] = t - instance.start
            self._inst.arrays["stop_level"][instance.row] = level
        group = instance.group
        if group.active is instance:
            group.active = None
            if restart_default and instance.action.name != group.default:
                self._start_default(group, t)
        self._schedule_fall_and_end(instance)

    def _end(self, instance: _Instance, t: float) -> None:
        if instance.ended:
            return
        instance.ended = True
        group = instance.group
        if group.active is instance:
            group.active = None
        group.instances.pop(instance, None)
        del self._instances[instance.id]
        if instance.row >= 0:
            if any(map(_moves, instance.action.micro)):
                self._drop_curve_layout()
            for micro_row in instance.micro_rows:
                self._micro.give(micro_row)
            for micro, micro_row in zip(instance.action.micro, instance.micro_rows):
                found = self._by_definition.get(id(micro))
                if found is not None:
                    found[1].discard(micro_row)
                    if not found[1]:
                        del self._by_definition[id(micro)]
            self._entries.drop(instance)
            self._count_slot(instance.group.slot, -1)
            self._inst.give(instance.row)
        if self._listeners:
            self._fired.append(ActionEvent("ended", instance.id, instance.actor.name, group.name,
                                           instance.action.name, t))
        if group.orphan:
            self._drop_idle_orphans(instance.actor)

    def _drop_curve_layout(self) -> None:
        """Forget the curve layout (rows with moving curves are about to change), its rise windows kept in the table."""
        if self._curve_layout is not None:
            self._curve_layout.store(self._micro.arrays)
            self._curve_layout = None

    def _drop_idle_orphans(self, actor: _Actor) -> None:
        for group in [g for g in actor.order if g.orphan and not g.instances]:
            actor.order.remove(group)
            del actor.groups[group.name]
            self._order_matrix = None

    def _weights(self, actor: _Actor, expression: str) -> tuple[np.ndarray, np.ndarray]:
        key = (id(actor.expressions), expression)
        cached = self._weights_cache.get(key)
        if cached is None:
            created = actor.expressions.resolve(expression)
            items = [(self.channels.index(c), w) for c, w in created.weights.items() if w != 0] if created else []
            cached = (np.array([c for c, _ in items], dtype=np.int64), np.array([w for _, w in items]))
            self._weights_cache[key] = cached
        return cached

    # -- evaluation ---------------------------------------------------------
    def _composite(self, t: float) -> np.ndarray:
        limit = self.plain_limit if self._plain_state else self.plain_limit * self.PLAIN_RETURN
        if len(self._instances) <= limit:
            if not self._plain_state:
                for instance in self._instances.values():
                    self._plain_rows(instance)
                    if instance.row >= 0:
                        instance.level = float(self._inst.arrays["level"][instance.row])
                self._plain_state = True
                self._to_attach = []
            return self._composite_plain(t)
        if self._plain_state:
            self._store_plain_state()
        self._attach(self._to_attach)
        self._to_attach = []
        return self._composite_arrays(t)

    def _plain_rows(self, instance: _Instance) -> _PlainView:
        """The instance's micro-actions for the plain path, their trigger state
        taken from the tables where it has rows there."""
        micro_columns = self._micro.arrays
        channels, disjoint, static = self._plain_static(instance.actor, instance.action)
        seeds = instance.seeds.tolist()     # Python ints: numpy scalars cost more than the rest of a row
        rows = []
        for i, (micro, fixed) in enumerate(zip(instance.action.micro, static)):
            seed, trigger_seed = seeds[i]
            if instance.row >= 0:
                micro_row = instance.micro_rows[i]
                last = float(micro_columns["trigger_last"][micro_row])
                scanned = float(micro_columns["trigger_scanned"][micro_row])
            else:
                last, scanned = math.nan, _NOT_SCANNED
            rows.append(_PlainRow(
                entries=fixed.entries, curve=micro.curve.scalar(seed),
                trigger=None if micro.trigger is None else RiseTable(micro.trigger, trigger_seed),
                trigger_step=fixed.trigger_step, tstart=fixed.tstart, tin=fixed.tin, tdur=fixed.tdur,
                tout=fixed.tout, total=fixed.total, forever=fixed.forever,
                trigger_last=last, trigger_scanned=scanned,
                constant=micro.curve.params[0] if type(micro.curve) is Constant else None))
        instance.plain = _PlainView(channels, rows, disjoint)
        return instance.plain

    def _plain_static(self, actor: _Actor, action: ActionDef) -> tuple[tuple[int, ...], bool, list[_PlainStatic]]:
        """What the plain views of one actor's instances of ``action`` share (made once):
        the channels they touch, whether no two micro-actions share one, and each
        micro-action's _PlainRow fields but its curve, trigger and trigger state."""
        key = (id(actor.expressions), id(action))
        found = self._plain_statics.get(key)
        if found is None:
            touched: dict[int, None] = {}       # global channels in first-use order
            shared = False
            static = []
            for micro in action.micro:
                channels, weights = self._weights(actor, micro.expression)
                entries = tuple(zip(channels.tolist(), weights.tolist()))
                shared = shared or any(c in touched for c, _ in entries)
                touched.update(dict.fromkeys(c for c, _ in entries))
                static.append(_PlainStatic(
                    entries, micro.trigger.edge_curve().grid_step() if micro.trigger is not None else 0.0,
                    micro.tstart, micro.tin, micro.tdur, micro.tout, micro.tin + micro.tdur + micro.tout,
                    micro.tin == 0 and micro.tdur == 0 and micro.tout == 0))
            found = self._plain_statics[key] = _PlainStatics(tuple(touched), not shared, static,
                                                             actor.expressions, action)
        return found.channels, found.disjoint, found.micro

    def _forget_plain_statics(self, expressions: ExpressionTable, kept: ActionFile) -> None:
        """Drop the plain-path cache of the actions that left with a reloaded file (it held
        them, and so the old file, for the rest of the show); one still running makes its again."""
        current = {id(action) for action in kept.all_actions()}
        self._plain_statics = {key: found for key, found in self._plain_statics.items()
                               if found.expressions is not expressions or key[1] in current}

    def _store_plain_state(self) -> None:
        """Hand the plain path's levels and trigger states to the tables, giving
        rows there to instances that started while the plain path ran."""
        self._attach(list(self._instances.values()))
        micro_columns = self._micro.arrays
        for instance in self._instances.values():
            self._inst.arrays["level"][instance.row] = instance.level
            for row, micro_row in zip(instance.plain.rows if instance.plain else (), instance.micro_rows):
                micro_columns["trigger_last"][micro_row] = row.trigger_last
                micro_columns["trigger_scanned"][micro_row] = row.trigger_scanned
        self._plain_state = False

    def _composite_plain(self, t: float) -> np.ndarray:
        """:meth:`_composite_arrays` in plain Python, actor by actor, group by
        group: each group's sum (g) and its coverage gathered in two lists over
        the channels, folded into the actor's vector, and cleared again."""
        nch = len(self.channels)
        g, coverage = self._plain_sums(nch)
        out = []
        for actor in self._actors:
            v = [0.0] * nch
            for group in actor.order:
                instances = group.instances
                if not instances:
                    continue
                if len(instances) == 1 and self._plain_alone(group, t, v):
                    continue
                touched = None if len(instances) == 1 else {}
                for instance in instances:
                    view = instance.plain if instance.plain is not None else self._plain_rows(instance)
                    self._plain_instance(instance, view, t, g, coverage)
                    if touched is None:
                        touched = view.channels
                    else:
                        touched.update(dict.fromkeys(view.channels))
                o = 1.0 - group.transparency
                if group.mode == ADD:
                    for channel in touched:
                        v[channel] += o * g[channel]
                        g[channel] = coverage[channel] = 0.0
                else:
                    for channel in touched:
                        covered = coverage[channel]
                        v[channel] = o * g[channel] + (1.0 - o * (covered if covered < 1.0 else 1.0)) * v[channel]
                        g[channel] = coverage[channel] = 0.0
            out.append(v)
        return np.array(out).reshape(len(self._actors), nch)

    def _plain_sums(self, nch: int) -> tuple[list[float], list[float]]:
        """The plain path's two scratch lists (all zeros between groups), kept across frames."""
        sums = self._plain_scratch
        if len(sums[0]) != nch:
            sums = self._plain_scratch = ([0.0] * nch, [0.0] * nch)
        return sums

    def _plain_alone(self, group: _Group, t: float, v: list[float]) -> bool:
        """Fold a group's only instance straight into ``v`` where no two of its
        micro-actions share a channel (False where they do): its g and coverage on
        a channel are one row's, so the scratch lists would add nothing to them
        (0 + x is x; a channel no row touches this frame keeps v as it is)."""
        (instance,) = group.instances       # the caller checked: exactly one
        view = instance.plain if instance.plain is not None else self._plain_rows(instance)
        if not view.disjoint:
            return False
        ae, live = self._plain_values(instance, view, t)
        o = 1.0 - group.transparency
        if group.mode == ADD:
            for val, _, entries in live:
                for channel, weight in entries:
                    v[channel] += o * (val * weight)
        else:
            for val, e, entries in live:
                keep = 1.0 - o * (e * ae)           # e · ae ≤ 1: the coverage, already clipped
                for channel, weight in entries:
                    v[channel] = o * (val * weight) + keep * v[channel]
        return True

    @staticmethod
    def _plain_instance(instance: _Instance, view: _PlainView, t: float, g: list[float],
                        coverage: list[float]) -> None:
        """Add one instance's contribution at ``t`` to ``g`` and its coverage to ``coverage``."""
        ae, live = Compositor._plain_values(instance, view, t)
        if view.disjoint:
            for val, e, entries in live:
                row_cover = e * ae                  # e ≤ 1: the coverage, already clipped
                for channel, weight in entries:
                    g[channel] += val * weight
                    coverage[channel] += row_cover
            return
        cover: dict[int, float] = {}
        for val, e, entries in live:
            for channel, weight in entries:
                g[channel] += val * weight
                cover[channel] = cover.get(channel, 0.0) + e
        for channel, c in cover.items():
            coverage[channel] += (c if c < 1.0 else 1.0) * ae

    @staticmethod
    def _plain_values(instance: _Instance, view: _PlainView,
                      t: float) -> tuple[float, list[tuple[float, float, tuple[tuple[int, float], ...]]]]:
        """The instance's action envelope at ``t`` (kept as its level) and, for each of its
        micro-actions with influence, (value, envelope, entries): value is envelope × curve × strength."""
        age = t - instance.start
        tin, tdur, tout = instance.tin, instance.tdur, instance.tout
        # At 1 for sure (not stopped; forever, or past its rise and before its fall): the envelope call
        # is skipped, as it costs about what a small instance's rows do
        if instance.stopped_at == math.inf and age >= 0 and (
                (tin == 0 and tdur == 0 and tout == 0)
                or (age >= tin and tin + tdur + tout - age >= tout and tin + tdur + tout - age > 0)):
            ae = 1.0
        else:
            ae = action_envelope_at(age, tin, tdur, tout, instance.stopped_at - instance.start, instance.stop_level)
        instance.level = ae
        strength = ae * instance.intensity
        live = []
        for row in view.rows:
            tau = age
            trigger = row.trigger
            if trigger is not None:
                # The table is quiet (no new rise) while age / step < clear_to: latest's answer, without the call.
                if age / row.trigger_step >= trigger.clear_to:
                    rise = trigger.latest(row.trigger_scanned, age)
                    if rise == rise:                # not NaN: a new rise
                        row.trigger_last = rise
                row.trigger_scanned = age
                tau = age - row.trigger_last
                if tau != tau:                      # no trigger yet: no influence
                    continue
            u = tau - row.tstart
            if row.forever:                         # envelope_at's answer, without the call
                if u < 0:
                    continue
                e = 1.0
            else:
                remaining = row.total - u
                if remaining <= 0.0:                # past its end (envelope_at gives ±0 there)
                    continue
                if u >= row.tin and remaining >= row.tout:
                    e = 1.0                         # holding: both of envelope_at's slopes are ≥ 1
                else:
                    e = envelope_at(u, row.tin, row.tdur, row.tout)
                    if e == 0.0:
                        continue
            constant = row.constant
            live.append((e * (row.curve(u) if constant is None else constant) * strength, e, row.entries))
        return ae, live

    def _composite_arrays(self, t: float) -> np.ndarray:
        nch = len(self.channels)
        nslots = self._slots
        entries = self._current_entries(nslots, nch)
        entries.flush()
        if self._curve_layout is None:
            self._curve_layout = _CurveLayout.build(self._by_definition, self._micro.arrays)
        curves = self._curve_layout
        instance_columns, micro_columns = self._inst.arrays, self._micro.arrays
        # Every row of the tables, free ones too (nothing reads them): cheaper than gathering the live ones.
        age = t - instance_columns["start"]
        ae = action_envelope_from(age, instance_columns["tin"], instance_columns["total"], instance_columns["divisor"],
                                  instance_columns["falls"], instance_columns["forever"],
                                  instance_columns["stop_age"], instance_columns["stop_level"])
        instance_columns["level"][:] = ae
        strength = ae * instance_columns["intensity"]
        owner = micro_columns["inst"]

        # Time since each micro-action (re)started: its action's age, or since its trigger's last rise.
        tau = age[owner]
        for (trigger, rows), windows, seeds in zip(curves.triggers, curves.trigger_windows, curves.trigger_seeds):
            age_rows = tau[rows]
            _, rise = trigger.latest_rise_windowed(micro_columns["trigger_scanned"][rows], age_rows, seeds, windows)
            last = np.where(np.isnan(rise), micro_columns["trigger_last"][rows], rise)    # NaN: no new rise
            micro_columns["trigger_last"][rows] = last
            micro_columns["trigger_scanned"][rows] = age_rows
            tau[rows] = age_rows - last
        armed = ~np.isnan(tau)                           # no trigger yet: no influence
        u = np.where(armed, tau, -1.0) - micro_columns["tstart"]
        env = envelope_from(u, micro_columns["tin"], micro_columns["total"], micro_columns["divisor"],
                            micro_columns["forever"]) * armed
        # One call per distinct curve; the constants are a column.
        val = micro_columns["constant"].copy()
        for (curve, rows), seeds in zip(curves.curves, curves.curve_seeds):
            if isinstance(curve, _Impulses):
                val[rows] = _impulse_values(curve, u[rows], rows, seeds, micro_columns, curves.impulse_windows)
            else:
                val[rows] = curve.value(u[rows], seeds)
        val *= env

        # Scatter the (row, channel, weight) entries into groups' sums (g) and coverage; the
        # entries of ended instances go to the bin past the last, which is cut off.
        size = (nslots + 1) * nch
        g = np.bincount(entries.slot_channel, (val * strength[owner])[entries.row] * entries.weight,
                        minlength=size)[:size].reshape(nslots + 1, nch)
        if entries.single:          # each pair one entry: its coverage is that entry's envelope (≤ 1)
            per_pair = env[entries.pair_row]
        else:
            per_pair = np.minimum(np.bincount(entries.pair, env[entries.row], minlength=len(entries.pair_instance)), 1.0)
        coverage = np.bincount(entries.pair_slot_channel, per_pair * ae[entries.pair_instance],
                               minlength=size)[:size].reshape(nslots + 1, nch)
        coverage = np.minimum(coverage, 1.0, out=coverage if coverage.dtype == np.float64 else None)  # (no entries: ints)
        order, run = self._busy_order(nslots)
        transparency = self._slot_transparency[order]
        additive = self._slot_additive[order]
        if run is None:
            return composite_groups(g[order], coverage[order], transparency, additive)
        first, stride, count = run
        shape = (len(order), stride, nch)
        return composite_groups(g[first: first + len(order) * stride].reshape(shape)[:, :count],
                                coverage[first: first + len(order) * stride].reshape(shape)[:, :count],
                                transparency, additive)

    def _current_entries(self, nslots: int, nch: int) -> "_Entries":
        """The entries, made afresh when the slots or channels changed (their
        bins moved) or when the trash has grown past :attr:`ENTRY_SLACK`."""
        entries = self._entries
        if entries.shape != (nslots, nch) or entries.dead > max(self.ENTRY_SLACK, (len(entries.row) - entries.dead) // 4):
            entries = self._entries = _Entries(nslots, nch)
            entries.append([i for i in self._instances.values() if i.row >= 0], self._inst.arrays,
                           self._micro.arrays)
        return entries

    def _busy_order(self, nslots: int) -> tuple[np.ndarray, tuple[int, int, int] | None]:
        """Each actor's group slots in composition order (the empty slot pads), without the
        columns whose groups run nothing in any actor (they would leave v as it is); and,
        where actor a's are slots first + a·stride + k for k < count (actors added one
        after another, in file order), those three numbers, so that they are a view."""
        if self._order_matrix is None:
            width = max((len(a.order) for a in self._actors), default=0)
            matrix = np.full((len(self._actors), width), nslots, dtype=np.int64)   # nslots: empty slot
            for a in self._actors:
                matrix[a.index, : len(a.order)] = [grp.slot for grp in a.order]
            self._order_matrix = matrix
        order = self._order_matrix
        if self._busy_columns[0] is not order:
            used = np.zeros(nslots + 1, dtype=bool)
            used[list(self._slot_use)] = True
            busy = order[:, used[order].any(axis=0)]
            self._busy_columns = (order, busy, _regular_run(busy, nslots + 1))
        return self._busy_columns[1], self._busy_columns[2]


def _regular_run(order: np.ndarray, slots: int) -> tuple[int, int, int] | None:
    """(first, stride, count) where ``order[a, k]`` is first + a·stride + k for every
    actor a and column k < count, and the runs fit in ``slots`` rows; else None."""
    actors, count = order.shape
    if not actors or not count:
        return None
    first = int(order[0, 0])
    stride = int(order[1, 0]) - first if actors > 1 else count
    if stride < count or first + actors * stride > slots:
        return None
    expected = first + stride * np.arange(actors)[:, None] + np.arange(count)[None, :]
    return (first, stride, count) if np.array_equal(order, expected) else None


def _set_envelope_parts(columns: dict, rows: list[int], names: tuple[str | None, ...]) -> None:
    """Write envelopes.envelope_parts of the rows' times into the columns ``names`` (None: not kept)."""
    parts = envelope_parts(columns["tin"][rows], columns["tdur"][rows], columns["tout"][rows])
    for name, values in zip(names, parts):
        if name is not None:
            columns[name][rows] = values


def _moves(micro: MicroActionDef) -> bool:
    """Whether the micro-action's value needs a curve call (it is not a constant without a trigger)."""
    return micro.trigger is not None or not isinstance(micro.curve, Constant)


@dataclass(frozen=True)
class _CurveLayout:
    """The micro-action rows whose values need a call, grouped by curve: each
    distinct trigger with its rows (all those on noise, impulses' included, as
    one NoiseEdges), and each distinct curve but constants with its rows (every
    impulse of some duration as one _Impulses, every noise as one NoiseEdges)."""

    triggers: tuple[tuple[Curve | NoiseEdges, np.ndarray], ...]
    curves: tuple[tuple[Curve | _Impulses, np.ndarray], ...]
    # the rows' rise windows while the layout lasts (kept in the table's columns between layouts)
    trigger_windows: tuple[RiseWindows, ...] = ()
    impulse_windows: RiseWindows | None = None
    # the rows' seeds, gathered once (a row keeps its seeds while the layout lasts)
    trigger_seeds: tuple[np.ndarray, ...] = ()
    curve_seeds: tuple[np.ndarray, ...] = ()

    def store(self, micro_columns: dict) -> None:
        """Put the rise windows back in the table's columns."""
        for (_, rows), windows in zip(self.triggers, self.trigger_windows):
            _store_windows(micro_columns, "trigger", rows, windows)
        impulse_rows = _impulse_rows(self.curves)
        if impulse_rows is not None:
            _store_windows(micro_columns, "impulse", impulse_rows, self.impulse_windows)

    @classmethod
    def build(cls, by_definition: dict[int, tuple[MicroActionDef, set[int]]], micro_columns: dict) -> "_CurveLayout":
        by_trigger: dict[Curve, list[np.ndarray]] = {}
        by_curve: dict[Curve, list[np.ndarray]] = {}
        for micro, rows in by_definition.values():
            if not _moves(micro):
                continue
            rows = np.fromiter(sorted(rows), np.int64, len(rows))
            if micro.trigger is not None:
                by_trigger.setdefault(micro.trigger, []).append(rows)
            if not isinstance(micro.curve, Constant):
                by_curve.setdefault(micro.curve, []).append(rows)

        def groups(by: dict) -> tuple:
            return tuple((curve, np.concatenate(parts)) for curve, parts in by.items())

        def noises_merged(found: tuple, edged: Callable[[Curve], bool], merge: Callable) -> tuple:
            """The groups whose rising edges are noise's, scanned in one call for all of them."""
            noisy = [(c, rows) for c, rows in found if edged(c)]
            if not noisy:
                return found
            merged = merge([c for c, _ in noisy], [len(rows) for _, rows in noisy])
            return (tuple(x for x in found if not edged(x[0]))
                    + ((merged, np.concatenate([rows for _, rows in noisy])),))
        triggers = noises_merged(groups(by_trigger), lambda c: isinstance(c.edge_curve(), Noise),
                                 lambda cs, counts: NoiseEdges([c.edge_curve() for c in cs], counts))
        curves = noises_merged(groups(by_curve), lambda c: isinstance(c, Impulse) and c.params[3] > 0, _Impulses)
        curves = noises_merged(curves, lambda c: type(c) is Noise, NoiseEdges)
        impulse_rows = _impulse_rows(curves)
        return cls(triggers, curves, tuple(_load_windows(micro_columns, "trigger", rows) for _, rows in triggers),
                   _load_windows(micro_columns, "impulse", impulse_rows) if impulse_rows is not None else None,
                   tuple(micro_columns["trigger_seed"][rows] for _, rows in triggers),
                   tuple(micro_columns["seed"][rows] for _, rows in curves))


def _impulse_rows(curves: tuple[tuple[Curve | _Impulses, np.ndarray], ...]) -> np.ndarray | None:
    """The rows of the layout's one _Impulses (None without impulses of some duration).
    build merges every such impulse into a single _Impulses, so that one
    impulse_windows serves them all; a second one would need windows of its own."""
    found = [rows for curve, rows in curves if isinstance(curve, _Impulses)]
    assert len(found) <= 1, "the curve layout holds one _Impulses at most"
    return found[0] if found else None


def _load_windows(micro_columns: dict, use: str, rows: np.ndarray) -> RiseWindows:
    return RiseWindows(*(micro_columns[f"{use}_{name}"][rows] for name in ("lo", "hi", "k", "edge")))


def _store_windows(micro_columns: dict, use: str, rows: np.ndarray, windows: RiseWindows) -> None:
    for name in ("lo", "hi", "k", "edge"):
        micro_columns[f"{use}_{name}"][rows] = getattr(windows, name)


class _Entries:
    """The non-zero (micro row, channel, weight) entries of the attached
    instances, and the distinct (instance, channel) pairs each instance covers,
    kept from frame to frame: an attached instance's are appended, an ended
    one's are sent to the bin past the last slot (their rows may be handed out
    again, so they must add nowhere), and the whole is made afresh by
    :meth:`Compositor._current_entries` once that trash outgrows the rest.
    Bins are slot · channels + channel, for ``shape`` = (slots, channels)."""

    def __init__(self, slots: int, channels: int):
        self.shape = (slots, channels)
        self.trash = (slots + 1) * channels
        self.row = np.zeros(0, np.int64)
        self.weight = np.zeros(0)
        self.slot_channel = np.zeros(0, np.int64)
        self.pair = np.zeros(0, np.int64)              # each entry's pair
        self.pair_instance = np.zeros(0, np.int64)     # each pair's instance row
        self.pair_slot_channel = np.zeros(0, np.int64)
        self.dead = 0                                  # entries in the trash
        # while every pair has one entry (a pair's coverage is then its entry's envelope): each pair's micro row
        self.single = True
        self.pair_row = np.zeros(0, np.int64)
        self._buffers: dict[str, np.ndarray] = {}      # each column's buffer (the column is its first part)
        self._dropped: list[tuple[int, int, int, int]] = []     # spans of instances ended since the last flush

    def append(self, instances: list[_Instance], instance_columns: dict, micro_columns: dict) -> None:
        if not instances:
            return
        nch = self.shape[1]
        counts = [len(i.micro_rows) for i in instances]
        rows = np.fromiter(itertools.chain.from_iterable(i.micro_rows for i in instances), np.int64, sum(counts))
        owner = np.repeat(np.arange(len(instances)), counts)     # each row's place in ``instances``
        weight = micro_columns["weight"][rows]
        local, column = np.nonzero(weight)
        channel = micro_columns["channel"][rows[local], column]
        entry_owner = owner[local]
        instance_rows = np.fromiter((i.row for i in instances), np.int64, len(instances))
        slot = instance_columns["slot"][instance_rows]
        pairs, entry_pair = _unique_with_inverse(entry_owner * nch + channel, len(instances) * nch)
        pair_owner = pairs // nch
        entry_end = (np.cumsum(np.bincount(entry_owner, minlength=len(instances))) + len(self.row)).tolist()
        pair_end = (np.cumsum(np.bincount(pair_owner, minlength=len(instances)))
                    + len(self.pair_instance)).tolist()
        entry_start, pair_start = [len(self.row)] + entry_end[:-1], [len(self.pair_instance)] + pair_end[:-1]
        for instance, spans in zip(instances, zip(entry_start, entry_end, pair_start, pair_end)):
            instance.entries = spans
        self._extend(("row", rows[local]), ("weight", weight[local, column]),
                     ("slot_channel", slot[entry_owner] * nch + channel), ("pair", entry_pair + len(self.pair_instance)))
        pair_row = np.zeros(len(pairs), np.int64)
        if len(pairs) == len(local):        # one entry a pair (the micro-actions of each instance share no channel)
            pair_row[entry_pair] = rows[local]
        else:
            self.single = False
        self._extend(("pair_instance", instance_rows[pair_owner]), ("pair_slot_channel", slot[pair_owner] * nch + pairs % nch),
                     ("pair_row", pair_row))

    def _extend(self, *columns: tuple[str, np.ndarray]) -> None:
        """Append to columns of one length (the entries' or the pairs'), each held as the
        first part of a buffer that doubles when full (appending in most frames copied them all)."""
        length = len(getattr(self, columns[0][0]))
        end = length + len(columns[0][1])
        for name, values in columns:
            buffer = self._buffers.get(name)
            if buffer is None or len(buffer) < end:
                grown = np.empty(max(64, 2 * end), dtype=values.dtype)
                grown[:length] = getattr(self, name)
                buffer = self._buffers[name] = grown
            buffer[length:end] = values
            setattr(self, name, buffer[:end])

    def drop(self, instance: _Instance) -> None:
        """The ended instance's entries and pairs go to the trash (at the next :meth:`flush`)."""
        if instance.entries[1] > instance.entries[0] or instance.entries[3] > instance.entries[2]:
            self._dropped.append(instance.entries)
            self.dead += instance.entries[1] - instance.entries[0]
        instance.entries = (0, 0, 0, 0)

    def flush(self) -> None:
        """Send the entries and pairs dropped since the last flush to the trash, all in one go
        (a frame at 1000 actors ends a hundred instances)."""
        if not self._dropped:
            return
        spans = np.array(self._dropped, dtype=np.int64).reshape(-1, 2, 2)   # (entries, pairs) × (start, end)
        self._dropped = []
        for column, span in ((self.slot_channel, spans[:, 0]), (self.pair_slot_channel, spans[:, 1])):
            lengths = span[:, 1] - span[:, 0]
            column[np.repeat(span[:, 0] - np.cumsum(lengths) + lengths, lengths) + np.arange(lengths.sum())] = self.trash


def _unique_with_inverse(keys: np.ndarray, bound: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(keys, return_inverse=True)`` for integer keys in [0, bound),
    by marking instead of sorting (entries are appended in most frames with many actors)."""
    present = np.zeros(bound, dtype=bool)
    present[keys] = True
    return np.flatnonzero(present), (np.cumsum(present) - 1)[keys]


class _Impulses:
    """Impulse curves of many rows as one: their noises' edges and their durations, row by row."""

    def __init__(self, curves: list[Impulse], counts: list[int]):
        self.edges = NoiseEdges([c.edge_curve() for c in curves], counts)
        self.duration = np.repeat(np.array([c.params[3] for c in curves], dtype=float), counts)


def _impulse_values(impulses: _Impulses, t: np.ndarray, rows: np.ndarray, seeds: np.ndarray, micro_columns: dict,
                    windows: RiseWindows) -> np.ndarray:
    """``curve.value(t, seed)`` of each row's impulse curve, looking only at the
    grid samples since each row's last look: an impulse is 1 while its newest
    rise is at most its duration old, and the newest rise only changes where
    new samples rise. Where t went back (a trigger restarted the curve) the
    whole window is looked at again."""
    since = t - impulses.duration
    scanned = micro_columns["impulse_scanned"][rows]
    again = ~(t >= scanned)                 # never looked (NaN) or went back
    newest = np.where(again, -np.inf, micro_columns["impulse_last"][rows])
    sample, _ = impulses.edges.latest_rise_windowed(np.where(again, since, np.maximum(scanned, since)), t,
                                                    seeds, windows)
    newest = np.where(np.isnan(sample), newest, sample)
    micro_columns["impulse_scanned"][rows] = t
    micro_columns["impulse_last"][rows] = newest
    return (newest >= np.floor(since / impulses.edges.grid_step()) + 1.0).astype(float)


def _check_expressions(actions: ActionFile, expressions: ExpressionTable) -> None:
    problems = [Problem(actions.path, m.line, f"unknown expression {m.expression!r}")
                for a in actions.all_actions() for m in a.micro if expressions.resolve(m.expression) is None]
    if problems:
        raise FileError(problems)
