"""The cue track: a performance's cues fired on their beats, and chased
(the state the earlier cues left) after a seek. One table says what each
kind of cue does when it fires, one what it takes for it to still stand
after a jump; adding a kind of cue is an entry in each."""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from aria.actions.compositor import Overrides
from aria.clock import MusicalClock
from aria.intelligence.score.chase import EPS, standing_cues
from aria.intelligence.score.performance import Cue
from aria.intelligence.score.tempo import TempoPlan

from aria.show import ClipCatalogue

if TYPE_CHECKING:
    from aria.show import Show

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Scheduled:
    """What the player sent, for tests, the HUD and logs."""

    time: float
    beat: float
    actor: str | None
    kind: str            # vowel, consonant, rest, breath, action, animation, camera, transparency, stop, tempo
    name: str


class CueTrack:
    """The cues of one performance on ``show``, timed by ``clock`` (the
    score's ``tempo`` where a length in beats is needed and the clock has no
    rate yet). What fires is appended to ``log``; a camera cue is told to
    ``on_camera`` once the show's time reaches it."""

    def __init__(self, show: "Show", cues: tuple[Cue, ...], clock: MusicalClock, tempo: TempoPlan,
                 log: list[Scheduled], on_camera: Callable[[str, float], object] | None = None):
        self.show, self.cues, self.clock, self.tempo, self.log = show, cues, clock, tempo, log
        self.on_camera = on_camera
        self.camera = "stage"
        self.position = 0                                     # the next cue
        self._instances: dict[tuple[str, str], int] = {}     # (actor, group) → the cue's running instance
        self._pending_cameras: list[tuple[float, str]] = []

    @property
    def done(self) -> bool:
        return self.position >= len(self.cues)

    def seek(self, beat: float) -> None:
        self.position = next((i for i, c in enumerate(self.cues) if c.beat >= beat - EPS), len(self.cues))

    def fire_due(self, t: float, limit: float) -> None:
        """Fire the cues whose beats fall by ``limit``, each at its time (never before ``t``)."""
        while self.position < len(self.cues):
            cue = self.cues[self.position]
            when = self.clock.time_of(cue.beat)
            if not math.isfinite(when) or when > limit:
                return
            self.position += 1
            self.fire(cue, max(when, t))

    def switch_cameras(self, t: float) -> None:
        """The camera cues whose time has come by the frame at ``t``."""
        while self._pending_cameras and self._pending_cameras[0][0] <= t:
            when, name = self._pending_cameras.pop(0)
            self.camera = name
            if self.on_camera is not None:
                self.on_camera(name, when)

    def fire(self, cue: Cue, at: float, overrides: Overrides | None = None) -> None:
        """Fire ``cue`` at ``at``; ``overrides``: an action's, worked out by a chase."""
        action = self._FIRE.get(cue.kind)
        if action is not None:
            action(self, cue, at, overrides)
        self.log.append(Scheduled(at, cue.beat, cue.actor, cue.kind, cue.name))

    # -- what each kind does when it fires -------------------------------------------
    def _fire_action(self, cue: Cue, at: float, overrides: Overrides | None) -> None:
        if overrides is None:
            held = None
            if cue.length is not None:
                # a length in beats becomes seconds at the tempo of this moment
                rate = self.clock.rate_at(at) or self.tempo.bpm_at(cue.beat) / 60.0
                held = cue.length / rate
            overrides = self._action_overrides(cue, held) or Overrides(cue.intensity, 0.0, cue.time_in,
                                                                         cue.time_dur, cue.time_out)
        self._instances[(cue.actor, cue.group)] = self.show.compositor.execute(cue.actor, cue.group, cue.name,
                                                                               overrides, at=at)

    def _fire_animation(self, cue: Cue, at: float, overrides: Overrides | None) -> None:
        try:
            self.show.body.play(cue.actor, cue.name, cue.time_scale, at)
        except KeyError:
            log.warning("%s has no body animation %r loaded", cue.actor, cue.name)

    def _fire_camera(self, cue: Cue, at: float, overrides: Overrides | None) -> None:
        self._pending_cameras.append((at, cue.name))
        self._pending_cameras.sort()

    def _fire_transparency(self, cue: Cue, at: float, overrides: Overrides | None) -> None:
        self.show.compositor.set_transparency(cue.actor, cue.group, cue.value, at=at)

    def _fire_stop(self, cue: Cue, at: float, overrides: Overrides | None) -> None:
        self.show.compositor.stop_group(cue.actor, cue.group, at=at)
        self._instances.pop((cue.actor, cue.group), None)

    _FIRE: dict[str, Callable[["CueTrack", Cue, float, Overrides | None], None]] = {
        "action": _fire_action, "animation": _fire_animation, "camera": _fire_camera,
        "transparency": _fire_transparency, "stop": _fire_stop,
    }

    # -- chasing the cues before a start point -------------------------------------
    def chase(self, now: float, beat: float) -> None:
        """Put the stage where the cues before ``beat`` left it, ``beat``
        being at ``now``. Each standing cue fires at the time it would have
        had on the score's tempo plan: before the first frame the compositor
        and the clip player take those times as they are (an action is at
        the right point of its envelope, a clip at the right frame); after
        it (a jump mid-show) they take them as now."""
        compositor = self.show.compositor
        standing = standing_cues(self.cues, beat)
        groups = {(c.actor, c.group) for c in standing if c.kind in ("action", "stop")}
        for key in [key for key in self._instances if key not in groups]:
            # a cue from elsewhere in the score: its default returns
            compositor.stop(self._instances.pop(key), at=now)
        cued = {(c.actor, c.group) for c in self.cues if c.kind == "transparency"}
        for actor, group in sorted(cued - {(c.actor, c.group) for c in standing if c.kind == "transparency"}):
            compositor.set_transparency(actor, group, self._initial_transparency(actor, group), at=now)
        if not any(c.kind == "camera" for c in standing) and self.camera != "stage":
            self._pending_cameras.append((now, "stage"))
        for cue in standing:
            at = now - self.tempo.seconds(cue.beat, beat)
            self._CHASE[cue.kind](self, cue, at, now)

    # -- what it takes for each kind to stand at ``now`` -------------------------------
    def _chase_action(self, cue: Cue, at: float, now: float) -> None:
        overrides = self._standing_action(cue, at, now)
        if overrides is not None:
            self.fire(cue, max(at, self.show.compositor.time), overrides)

    def _chase_clip(self, cue: Cue, at: float, now: float) -> None:
        if self._clip_stands(cue, at, now):
            self.fire(cue, at)

    def _chase_last(self, cue: Cue, at: float, now: float) -> None:
        self.fire(cue, at)          # the last camera, transparency or stop stands as it is

    _CHASE: dict[str, Callable[["CueTrack", Cue, float, float], None]] = {
        "action": _chase_action, "animation": _chase_clip, "camera": _chase_last,
        "transparency": _chase_last, "stop": _chase_last,
    }

    def _standing_action(self, cue: Cue, at: float, now: float) -> Overrides | None:
        """The overrides that play the rest of the action ``cue`` (due at
        ``at``) from where it would be at ``now``; None when it has ended.
        Mid-show the compositor starts it no earlier than its last frame:
        its hold is shortened by as much, so it still ends on time."""
        held = None
        if cue.length is not None:
            held = self.tempo.seconds(cue.beat, cue.beat + cue.length)
        overrides = self._action_overrides(cue, held)
        if overrides is None:
            return None
        if overrides.time_in == 0 and overrides.time_dur == 0 and overrides.time_out == 0:
            return overrides                          # an action that never ends (Tabela I.3)
        if at + overrides.time_in + overrides.time_dur + overrides.time_out <= now:
            return None
        late = max(0.0, self.show.compositor.time - at)
        return dataclasses.replace(overrides, time_dur=max(0.0, overrides.time_dur - late))

    def _action_overrides(self, cue: Cue, held: float | None) -> Overrides | None:
        """The action cue's intensity and times, the action's own where the
        cue sets none; ``held``: seconds from its start to the end of its hold
        (a length in beats). None for an action the actor lacks."""
        try:
            actions = self.show.compositor.actor_actions(cue.actor)     # as reloaded, if it was
        except KeyError:
            return None
        group = actions.group(cue.group) if cue.group else None
        definition = group.action(cue.name) if group is not None else actions.find_action(cue.name)
        if definition is None:
            return None
        time_in = definition.tin if cue.time_in is None else cue.time_in
        time_dur = definition.tdur if cue.time_dur is None else cue.time_dur
        time_out = definition.tout if cue.time_out is None else cue.time_out
        if held is not None:
            time_dur = max(0.0, held - time_in)
        return Overrides(cue.intensity, 0.0, time_in, time_dur, time_out)

    def _clip_stands(self, cue: Cue, at: float, now: float) -> bool:
        """Whether the body clip of ``cue`` fired at ``at`` still plays at ``now``."""
        body = self.show.body
        if not isinstance(body, ClipCatalogue):
            return False
        try:
            clip = body.clip(cue.actor, cue.name)
        except KeyError:
            return False
        return clip.loop or (now - at) / cue.time_scale < clip.duration

    def _initial_transparency(self, actor: str, group: str) -> float:
        try:
            definition = self.show.compositor.actor_actions(actor).group(group)
        except KeyError:
            return 1.0
        return definition.alpha if definition is not None else 1.0
