"""The frame loop's core: commands → composite → pose, once per frame, at one time.

A :class:`Show` owns the compositor and the actors on stage. :meth:`Show.step`
takes the frame's time — read once by whoever drives the loop (a window's
clock, an offscreen renderer's frame counter, a headless server's ticker) —
and returns a :class:`Frame` with every actor's basic-library vector and rig
pose for that time. Drawing reads frames and never decides anything."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from aria.actions.compositor import Compositor
from aria.actor import ActorDefinition
from aria.expressions.rig import RigPose


@dataclass(frozen=True)
class Frame:
    """One frame: the time, each actor's channel vector (its own channel order) and pose."""

    index: int
    time: float
    actors: tuple[str, ...]
    vectors: tuple[np.ndarray, ...]
    poses: tuple[RigPose, ...]

    def vector(self, actor: str) -> np.ndarray:
        return self.vectors[self.actors.index(actor)]

    def pose(self, actor: str) -> RigPose:
        return self.poses[self.actors.index(actor)]


class BodyAnimator(Protocol):
    """Body animations (keyframed clips) of the actors on stage; the stage
    provides the real one (:class:`aria.stage.clips.ClipPlayer`). ``play`` is
    a command: queued, applied at the next step, never touching drawing state
    from the caller's thread. ``advance`` and ``pose`` are called by
    :meth:`Show.step` only, with the frame's one time."""

    def animation_names(self, actor: str) -> tuple[str, ...]: ...

    def play(self, actor: str, name: str, time_scale: float = 1.0, at: float | None = None) -> None:
        """Start clip ``name`` (KeyError when the actor has no such clip);
        time_scale 2.0 plays twice as slowly (Appendix II ``ExecuteAnimation``)."""

    # Optional, each declared below as a protocol of its own: PosingBody (advance,
    # pose: Show.step leaves the rig's poses as they are without them) and
    # ClipCatalogue (clip, playing: the chase and the console read them).


@runtime_checkable
class PosingBody(Protocol):
    """A body animator that moves the skeleton (an animator that only records
    commands, a test double or a remote stage, does not)."""

    def advance(self, t: float) -> None:
        """Apply the queued commands due by ``t``."""

    def pose(self, actor: str, t: float, pose: RigPose) -> RigPose:
        """The face rig's ``pose`` combined with the clips at ``t``."""


@runtime_checkable
class ClipCatalogue(Protocol):
    """A body animator that can say what its clips are and which one plays."""

    def clip(self, actor: str, name: str) -> Any:
        """The clip ``name`` of ``actor`` (KeyError when it has none): ``duration``, ``loop``."""

    def playing(self, actor: str) -> str | None:
        """The clip ``actor`` plays now, if any."""


class NoBodyAnimations:
    """The body animator of a show whose actors have no clips loaded."""

    def animation_names(self, actor: str) -> tuple[str, ...]:
        return ()

    def play(self, actor: str, name: str, time_scale: float = 1.0, at: float | None = None) -> None:
        raise KeyError(name)

    def advance(self, t: float) -> None:
        pass

    def pose(self, actor: str, t: float, pose: RigPose) -> RigPose:
        return pose


def clip_player_for(actors: Iterable[ActorDefinition], start_default: bool = True,
                    loaded: dict[str, dict] | None = None) -> BodyAnimator:
    """A clip player with every actor's clips (model animations and clips
    file); :class:`NoBodyAnimations` when no actor has any. Numpy only: the
    show stays free of OpenGL. ``loaded``: clips already read, by actor name
    (clips are immutable; the ones read here are added to it)."""
    from aria.stage.clips import ClipPlayer, load_actor_clips
    from aria.stage.springs import chains_from
    player = ClipPlayer()
    found = False
    for actor in actors:
        clips = loaded.get(actor.name) if loaded is not None else None
        if clips is None:
            clips = load_actor_clips(actor)
            if loaded is not None:
                loaded[actor.name] = clips
        found = found or bool(clips)
        player.add_actor(actor.name, actor.rig, clips, actor.animation_default if start_default else None,
                         chains_from(actor.data.get("vrm")))
    return player if found else NoBodyAnimations()


class Show:
    """Actors on stage with one compositor; call :meth:`step` once per frame."""

    def __init__(self, actors: Iterable[ActorDefinition], seed: int | None = None,
                 start_defaults: bool = True, body: BodyAnimator | None = None):
        """``body`` defaults to a clip player over the actors' own clips; their
        default clips start with the group defaults (``start_defaults``)."""
        self.compositor = Compositor(seed=seed)
        self.actors: tuple[ActorDefinition, ...] = tuple(actors)
        for actor in self.actors:
            self.compositor.add_actor(actor.name, actor.actions, actor.expressions, start_defaults)
        self.body: BodyAnimator = body if body is not None else clip_player_for(self.actors, start_defaults)
        # milliseconds of the last step's phases, for the HUD and the benchmark
        self.timings: dict[str, float] = {}
        self._frame_index = 0
        self._before_frame: list[Callable[[float], None]] = []
        self._after_frame: list[Callable[[Frame], None]] = []

    def before_frame(self, hook: Callable[[float], None]) -> Callable[[], None]:
        """Run ``hook(t)`` at the start of every step, before compositing (the
        score player and device adapters queue their commands there). Returns
        what removes it again (from any thread: the list is replaced, never
        changed while a step walks it)."""
        self._before_frame = [*self._before_frame, hook]

        def remove() -> None:
            self._before_frame = [h for h in self._before_frame if h is not hook]
        return remove

    def after_frame(self, hook: Callable[[Frame], None]) -> None:
        """Run ``hook(frame)`` at the end of every step (a VMC sender streams the frame)."""
        self._after_frame.append(hook)

    def actor(self, name: str) -> ActorDefinition:
        for actor in self.actors:
            if actor.name == name:
                return actor
        raise KeyError(name)

    def step(self, t: float) -> Frame:
        """Commands, compositing, the face rigs and the body clips, all at ``t``."""
        t0 = time.perf_counter()
        for hook in self._before_frame:
            hook(t)
        values = self.compositor.evaluate(t)
        vectors = tuple(self.compositor.actor_vector(values, a.name) for a in self.actors)
        t1 = time.perf_counter()
        poses = tuple(a.rig.pose(v) for a, v in zip(self.actors, vectors))
        body = self.body
        if isinstance(body, PosingBody):
            body.advance(t)
            poses = tuple(body.pose(a.name, t, p) for a, p in zip(self.actors, poses))
        self.timings = {"compositing": (t1 - t0) * 1e3, "rig": (time.perf_counter() - t1) * 1e3}
        frame = Frame(self._frame_index, t, tuple(a.name for a in self.actors), vectors, poses)
        self._frame_index += 1
        for hook in self._after_frame:
            hook(frame)
        return frame


class RealTimeClock:
    """Seconds since start on the monotonic clock; read once per frame by the loop."""

    def __init__(self) -> None:
        self._origin = time.perf_counter()

    def now(self) -> float:
        return time.perf_counter() - self._origin


def run_headless(show: Show, fps: float, seconds: float | None = None,
                 should_stop: Callable[[], bool] = lambda: False,
                 on_frame: Callable[[Frame], None] | None = None) -> int:
    """Step ``show`` in real time at ``fps`` until ``seconds`` pass or
    ``should_stop()``; returns the number of frames. Late frames are not
    replayed: the next frame simply takes the current time."""
    clock = RealTimeClock()
    period = 1.0 / fps
    frames = 0
    next_due = 0.0
    while not should_stop():
        t = clock.now()
        if seconds is not None and t > seconds:
            break
        frame = show.step(t)
        frames += 1
        if on_frame is not None:
            on_frame(frame)
        next_due = max(next_due + period, t)
        delay = next_due - clock.now()
        if delay > 0:
            time.sleep(delay)
    return frames
