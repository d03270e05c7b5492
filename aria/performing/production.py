"""One performance assembled from a performance file: the show (the cast on
stage), the score player, the musical clock and the conductor that steers it
(with the dispatcher for device events that choose actions).

Both ``aria render`` and ``aria perform`` build a :class:`Production`; they
differ only in where time and the conductor's events come from (a frame
counter and a recorded log; a window's clock and live devices). Everything
runs on one time base, the show's: device events carry show times, the
conductor steers the clock at those times, the score player reads the clock
in the frame hook, so a replayed log gives the same frames as the live run it
recorded."""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from aria.actor import ActorCache, ActorDefinition, find_actor_folder, load_actor
from aria.errors import FileError
from aria.clock import MusicalClock
from aria.intelligence.conductor.meter import BeatRule
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.devices.dispatch import Dispatcher
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.log import EventFeeder
from aria.intelligence.score.lipsync import LipTrack
from aria.intelligence.score.musicxml import Score
from aria.intelligence.score.performance import Performance, find_performance
from aria.intelligence.score.player import ScorePlayer, prepare
from aria.paths import PROJECT_ROOT
from aria.music.scheduler import Accompaniment
from aria.show import Show, clip_player_for

LOGS = PROJECT_ROOT / "devices" / "logs"
DEFAULT_LOG = LOGS / "baton-default.jsonl"
PROFILES = PROJECT_ROOT / "devices"


@dataclass(frozen=True)
class Prepared:
    """What a production loaded, for the next production of the same score
    (a kiosk's next visitor) to reuse: the performance, its parsed score and
    lip-sync tracks, its actors (each loaded once) and their body clips."""

    path: Path
    actors: ActorCache
    performance: Performance
    score: Score
    tracks: dict[str, LipTrack]
    clips: dict = dataclasses.field(default_factory=dict)

    @classmethod
    def load(cls, score: str | Path | None, recast: Mapping[str, str] | None = None) -> "Prepared":
        """``recast``: role (a cast entry's ``actor`` as the file writes it)
        → the actor (a name or folder) to put in that role instead; an
        unknown role or actor is a ``KeyError`` (a usage mistake)."""
        path = find_performance(score)
        actors = ActorCache({role: _actor_for(role, actor) for role, actor in (recast or {}).items()})
        performance, parsed, tracks = prepare(path, actors)
        roles = list(performance.actor_names)
        for role in recast or {}:
            if role not in roles:
                raise KeyError(f"--cast {role}=…: {path.name} has no cast member {role!r} (cast: {', '.join(roles)})")
        return cls(path, actors, performance, parsed, tracks)

    def reloaded(self) -> tuple["Prepared", list[str]]:
        """The same score with every actor read again from its files (actor,
        expressions, actions, clips): what R asks for, for the productions to
        come. An actor whose files are broken keeps its old definition and
        clips; its problem is returned (one line each)."""
        from aria.stage.clips import load_actor_clips
        actors = ActorCache()
        clips = {}
        problems = []
        for key, old in self.actors.items():
            try:
                new = load_actor(old.folder, old.actions_path)
                new_clips = load_actor_clips(new)
            except FileError as exc:
                problems.append(str(exc))
                actors[key] = old
                if old.name in self.clips:
                    clips[old.name] = self.clips[old.name]
                continue
            actors[key], clips[new.name] = new, new_clips
        return dataclasses.replace(self, actors=actors, clips=clips), problems


def _actor_for(role: str, actor: str) -> ActorDefinition:
    """The actor to play ``role``; one that is not there is a KeyError, one
    that is there but broken a FileError (``path:line: message``)."""
    try:
        find_actor_folder(actor)
    except FileError as exc:
        raise KeyError(f"--cast {role}={actor}: {exc.problems[0].message}") from None
    return load_actor(actor)


class Production:
    """The show, the score player and the conductor of one performance.

    ``conducted``: the conductor owns the clock (events from a baton, a log,
    MIDI clock, taps); otherwise the player drives it at the score's tempo.
    ``start_bar`` starts the performance at that bar (a rehearsal, a render
    of one passage). ``anticipation`` overrides the performance file's (a
    recorded log says how far its conductor leads), ``beat_rule`` its
    ``[conductor]`` beat (a recording says what its conductor beat:
    :func:`aria.intelligence.conductor.meter.recorded_rule`)."""

    def __init__(self, score: str | Path | None = None, seed: int | None = 0, fps: float = 30.0,
                 conducted: bool = True, start_bar: int | None = None, anticipation: float | None = None,
                 on_camera: Callable[[str, float], object] | None = None, prepared: Prepared | None = None,
                 recast: Mapping[str, str] | None = None, beat_rule: BeatRule | None = None):
        """``prepared``: another production's :attr:`prepared` (the same
        score): its actors and parsed score are reused, so a kiosk starts a
        fresh performance in milliseconds. ``recast``: see :meth:`Prepared.load`."""
        self.prepared = prepared if prepared is not None else Prepared.load(score, recast)
        self.path, self.performance = self.prepared.path, self.prepared.performance
        self.score, self.tracks, clips = self.prepared.score, self.prepared.tracks, self.prepared.clips
        p = self.performance
        cast = [self.prepared.actors.load(c.actor) for c in p.cast]
        self.actors: tuple[ActorDefinition, ...] = tuple(cast)
        self.seed = seed
        self.fps = fps
        self.conducted = conducted
        self.start_bar = start_bar
        timing = {} if anticipation is None else {"anticipation": float(anticipation)}
        self.beat_rule = p.beat_rule if beat_rule is None else beat_rule
        self.settings = p.follower_settings(self.score, self.beat_rule, **timing)
        self.show = Show(cast, seed=seed, body=clip_player_for(cast, loaded=clips))
        # device events are at show times: commands start exactly at the event's time
        self.dispatcher = Dispatcher(self.show.compositor, time_map=lambda t: t)
        self.conductor = Conductor(self.settings, forward=self.dispatcher)
        self.clock: MusicalClock = self.conductor.clock
        self.player = ScorePlayer(self.show, p, self.score, self.tracks, clock=self.clock, fps=fps,
                                  autonomous=not conducted, on_camera=on_camera)
        self._feeders: list[Callable[[float], None]] = []
        # feeders first: the conductor's events due by a frame steer the clock
        # before the player reads it in the same frame
        self.show.before_frame(self._feed)
        self.player.attach()
        self.start_beat = self.score.beat_of(start_bar) if start_bar is not None else 0.0
        if start_bar is not None and conducted:
            self.player.seek(0.0, start_bar)
        notes = list(self.score.accompaniment) + [n for part in self.score.vocal for n in part.notes]
        self.end_beat = max((n.beat + n.duration for n in notes), default=0.0)
        self.accompaniment: Accompaniment | None = None
        self._accompaniment_thread: threading.Thread | None = None

    # -- the accompaniment and the end ---------------------------------------------
    def play_accompaniment(self, output, now: Callable[[], float], melody: bool = False,
                           realtime: bool = False) -> Accompaniment:
        """Send the accompaniment (and the singers' lines with ``melody``) to
        ``output`` (a mido port) in a thread of its own, with the scheduler's
        fine timing on ``now`` (the show's time source); the player seeks it
        and silences it on stop. ``realtime`` asks for real-time scheduling
        of that thread (live performances)."""
        accompaniment = self.player.accompaniment_for(output, melody)
        self.player.follow(accompaniment, in_frames=False)
        self.accompaniment = accompaniment
        self._accompaniment_thread = threading.Thread(
            target=accompaniment.run, kwargs={"now": now, "realtime": realtime}, name="score-accompaniment",
            daemon=True)
        self._accompaniment_thread.start()
        return accompaniment

    def stop(self, now: float) -> None:
        """Leave the stage: the player stops (the singers rest, all notes off)
        and the accompaniment's thread ends."""
        self.player.stop(now)
        if self.accompaniment is not None:
            self.accompaniment.stop()

    # -- the conductor's input --------------------------------------------------
    def add_feeder(self, feeder: Callable[[float], None]) -> None:
        """``feeder(t)`` runs at the start of every frame, before the score
        player: it hands the conductor the events due by ``t``."""
        self._feeders.append(feeder)

    @property
    def replays(self) -> list[EventFeeder]:
        """The named recordings feeding this production (the console lists them beside the devices)."""
        return [f for f in self._feeders if isinstance(f, EventFeeder) and f.name]

    def _feed(self, t: float) -> None:
        for feeder in self._feeders:
            feeder(t)

    def start_autonomous(self, now: float) -> None:
        """Without a conductor: the player sets off at the score's tempo."""
        self.player.start(now, bar=self.start_bar)

    # -- reading ------------------------------------------------------------------
    @property
    def camera(self) -> str:
        """The camera the performance's cues have chosen by now."""
        return self.player.camera

    def finished(self, t: float) -> bool:
        return self.clock.beat_at(t) >= self.end_beat - 1e-9

    def position(self, beat: float) -> tuple[int, int]:
        """The score's bar and beat of the bar at a clock position."""
        bar, in_bar, _ = self.score.bar_beat(max(0.0, beat))
        return bar, int(in_bar)

    def layout(self):
        return self.performance.layout()

    def melody_notes(self):
        return self.player.melody_notes()


def conducted_clock(events: Iterable[Event], settings, start_beat: float = 0.0) -> MusicalClock:
    """The clock a list of events conducts, all of it at once: the same
    history the frame-by-frame run builds (the conductor writes the clock only
    at its events' times, and reading never changes it), so the audio rendered
    on it lands exactly where the frames put the notes."""
    conductor = Conductor(settings)
    if start_beat:
        conductor.clock.locate(0.0, start_beat)
    for event in events:
        conductor.handle(event)
    return conductor.clock


def time_of_end(clock: MusicalClock, end_beat: float) -> float:
    t = clock.time_of(end_beat)
    return t if math.isfinite(t) else math.inf
