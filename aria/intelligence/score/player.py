"""The score player: lip-sync, breaths and cues on the musical clock.

It runs in the show's frame loop (:meth:`aria.show.Show.before_frame`): at
the start of every frame it asks the clock where each upcoming beat falls
*now* and queues, with its exact time (``at``), whatever is due within the
next two frames — mouth shapes, breaths, cues. Nothing is converted to
seconds earlier than that, so when the conductor speeds up or holds, the
vowels still land on the notes. Consonant lengths stay in milliseconds:
only their anchor (the next vowel's beat) moves with the tempo.

Without a conductor (``autonomous=True``: kiosks, renders, tests) the player
drives the clock itself at the score's tempo marks, stretching fermatas as
the performance file says.

Its parts, each alone in a module: the tempo plan
(:class:`~aria.intelligence.score.tempo.TempoPlan`, pure), one track
scheduler per singer (:class:`~aria.intelligence.score.singing.SingerTrack`,
shared with the singing voice) and the cue track
(:class:`~aria.intelligence.score.cues.CueTrack`). The accompaniment's own
thread belongs to :class:`aria.performing.production.Production`; the player
only seeks it, silences it on stop and, offscreen, ticks it in its frames."""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from aria.actions.compositor import Overrides, UnknownAction
from aria.clock import MusicalClock
from aria.intelligence.score.cues import CueTrack, Scheduled
from aria.intelligence.score.lipsync import LipTrack, Placed
from aria.intelligence.score.musicxml import Score
from aria.intelligence.score.performance import Cue, Performance
from aria.intelligence.score.singing import SingerTrack
from aria.intelligence.score.tempo import TempoPlan
from aria.music.notes import Note, read_midi_file
from aria.music.scheduler import Accompaniment

if TYPE_CHECKING:
    import mido

    from aria.show import Show

log = logging.getLogger(__name__)

__all__ = ["ScorePlayer", "Scheduled", "prepare"]

CROSSFADE = 0.035       # s: shape to shape (shorter than the shortest squeezed consonant)
HOLD = 3600.0           # s: a shape holds until the next one supersedes it (a fermata may last)
BREATH_MOUTH = 0.45     # intensity of the parted lips of a breath


class ScorePlayer:
    """Plays a :class:`Performance` on ``show`` through ``clock``."""

    def __init__(self, show: "Show", performance: Performance, score: Score, tracks: dict[str, LipTrack],
                 clock: MusicalClock | None = None, fps: float = 60.0, autonomous: bool = True,
                 on_camera: Callable[[str, float], object] | None = None):
        self.show = show
        self.performance = performance
        self.score = score
        self.clock = clock if clock is not None else MusicalClock()
        self.horizon = 2.0 / fps
        self.autonomous = autonomous
        self.log: list[Scheduled] = []
        self._lock = threading.RLock()
        self.singers: list[SingerTrack] = []
        # told of every mouth shape, breath and stop as it is placed:
        # (actor, "shape" | "breath" | "stop", Placed | (start, onset) | time)
        self.listeners: list[Callable[[str, str, object], object]] = []
        for member in performance.singers():
            name = performance.actor_names[member.actor]
            self.singers.append(SingerTrack(name, tracks[member.part], member.lipsync_group))
        self.tempo = TempoPlan.of(score, performance)
        self._tempo = 0                               # the next change of the plan the player makes
        self.cue_track = CueTrack(show, performance.cues, self.clock, self.tempo, self.log, on_camera)
        self._chase_at: float | None = None          # a seek's beat, chased at the next frame
        self.accompaniment_notes: tuple[Note, ...] = self._accompaniment()
        self.accompaniment: Accompaniment | None = None
        self._accompaniment_in_frames = False
        self._attached = False

    @property
    def cues(self) -> tuple[Cue, ...]:
        return self.cue_track.cues

    @property
    def camera(self) -> str:
        """The camera the cues have chosen by now."""
        return self.cue_track.camera

    def follow(self, accompaniment: Accompaniment, in_frames: bool) -> None:
        """Seek ``accompaniment`` with the player and silence it on stop;
        ``in_frames``: send its notes from the frame hook (no thread of its own)."""
        self.accompaniment = accompaniment
        self._accompaniment_in_frames = in_frames

    def accompaniment_for(self, output: "mido.ports.BaseOutput", melody: bool = False) -> Accompaniment:
        """A scheduler of the accompaniment (and the singers' lines with
        ``melody``) to ``output`` on the player's clock, not yet followed."""
        notes = self.accompaniment_notes + (self.melody_notes() if melody else ())
        return Accompaniment(sorted(notes), self.clock, output)

    def play_accompaniment(self, output: "mido.ports.BaseOutput", melody: bool = False) -> Accompaniment:
        """Send the accompaniment to ``output`` (a mido port, the synthesizer's
        recorder) from the frame hook (offscreen renders, tests); a live show
        runs it in a thread of its own: :meth:`Production.play_accompaniment`."""
        accompaniment = self.accompaniment_for(output, melody)
        self.follow(accompaniment, in_frames=True)
        return accompaniment

    def melody_notes(self, channel: int = 15, velocity: int = 90) -> tuple[Note, ...]:
        """The singers' lines as notes at the pitch each actor's voice sings
        (a tenor's plain treble clef an octave down), for a rehearsal synth
        or a MIDI track beside the accompaniment."""
        notes = []
        for member in self.performance.singers():
            part = self.score.part(member.part)
            try:
                voice = self.show.actor(self.performance.actor_names[member.actor]).voice
            except KeyError:
                voice = None
            shift = part.octave_shift(voice)
            notes.extend(Note(n.beat, n.duration, min(127, max(0, n.pitch + shift)), velocity, channel)
                         for n in part.notes)
        return tuple(sorted(notes))

    # -- set-up ----------------------------------------------------------------
    def attach(self) -> "ScorePlayer":
        """Hook into the show's frame loop and set each singer's lip-sync
        group's blend mode (``add`` by default: the mouth adds to the
        emotion under it, so a smiling singer keeps the smile's corners)."""
        if not self._attached:
            for member in self.performance.singers():
                name = self.performance.actor_names[member.actor]
                self.show.compositor.set_mode(name, member.lipsync_group, member.lipsync_mode)
            self.show.before_frame(self.frame)
            self._attached = True
        return self

    def _accompaniment(self) -> tuple[Note, ...]:
        notes = list(self.score.accompaniment)
        performance = self.performance
        if performance.midi is not None:
            midi = read_midi_file(performance.midi)
            notes = midi if performance.midi_mode == "replace" else sorted(notes + midi)
        return tuple(notes)

    def bpm_at_beat(self, beat: float) -> float:
        """The tempo the player drives at ``beat`` (a fermata's hold aside)."""
        return self.tempo.bpm_at(beat)

    def resume(self, now: float) -> None:
        """Go on after a held fermata (an operator's key, a tap)."""
        with self._lock:
            if self.autonomous and not self.clock.running(now):
                self.clock.start(now, 60.0 / self.bpm_at_beat(self.clock.beat_at(now)),
                                 beat=self.clock.beat_at(now))

    # -- transport ---------------------------------------------------------------
    def start(self, now: float, bar: int | None = None, beat: float = 1.0, at: float | None = None) -> None:
        """Start (autonomous: the player's own clock at the score's tempo) from
        the start or from ``bar:beat``; ``at`` delays the first beat."""
        with self._lock:
            position = self.score.beat_of(bar, beat) if bar is not None else self.clock.beat_at(now)
            if bar is not None:
                if self.clock.running(now):
                    self.stop(now)            # a jump: stop where we are, then locate
                self.seek(now, bar, beat)
            if self.autonomous:
                self.clock.start(now, 60.0 / self.bpm_at_beat(position), beat=position, at=at)

    def stop(self, now: float) -> None:
        with self._lock:
            self.clock.stop(now)
            if self.accompaniment is not None:
                self.accompaniment.all_notes_off()
            for singer in self.singers:
                self.show.compositor.execute(singer.actor, singer.group, "rest",
                                             Overrides(time_in=0.1, time_dur=HOLD, time_out=CROSSFADE), at=now)
                for listener in self.listeners:
                    listener(singer.actor, "stop", now)

    def seek(self, now: float, bar: int, beat: float = 1.0, occurrence: int = 1) -> bool:
        """Go to ``bar:beat`` (only while the clock is stopped, as on a
        transport). The cues before it are chased at the next frame: the
        stage takes the state they would have left there."""
        with self._lock:
            target = self.score.beat_of(bar, beat, occurrence)
            if not self.clock.locate(now, target):
                return False
            self._reposition(target)
            self._chase_at = target
            return True

    def _reposition(self, beat: float) -> None:
        if self.accompaniment is not None:
            self.accompaniment.seek(beat)
        for singer in self.singers:
            singer.seek(beat)
        self.cue_track.seek(beat)
        self._tempo = self.tempo.index_after(beat)

    @property
    def finished(self) -> bool:
        return all(singer.done for singer in self.singers) and self.cue_track.done

    # -- the frame hook ---------------------------------------------------------
    def frame(self, t: float) -> None:
        with self._lock:
            if self._chase_at is not None:
                self.cue_track.chase(t, self._chase_at)
                self._chase_at = None
            if self.autonomous:
                self._drive_tempo(t)
            if not self.clock.started(t + self.horizon):
                return
            limit = t + self.horizon
            for singer in self.singers:
                self._breaths(singer, t, limit)
                self._lipsync(singer, t, limit)
            self.cue_track.fire_due(t, limit)
            if self._accompaniment_in_frames and self.accompaniment is not None:
                self.accompaniment.tick(t)
            self.cue_track.switch_cameras(t)

    def _drive_tempo(self, t: float) -> None:
        events = self.tempo.events
        while self._tempo < len(events):
            beat, bpm = events[self._tempo]
            when = self.clock.time_of(beat)
            if not math.isfinite(when) or when > t + self.horizon:
                return
            self._tempo += 1
            if bpm <= 0.0:
                self.clock.hold(t, beat)
                self.log.append(Scheduled(when, beat, None, "hold", "fermata"))
            elif self.clock.running(max(when, t)) or self.clock.running(t):
                self.clock.set_tempo(max(when, t), 60.0 / bpm)
                self.log.append(Scheduled(when, beat, None, "tempo", f"{bpm:g}"))

    def _lipsync(self, singer: SingerTrack, t: float, limit: float) -> None:
        for placed, beat in singer.due(self.clock.time_of, limit):
            self._shape(singer, placed, t, beat)
            for listener in self.listeners:
                listener(singer.actor, "shape", dataclasses.replace(placed, start=max(placed.start, t)))

    def _shape(self, singer: SingerTrack, placed: Placed, t: float, beat: float) -> None:
        at = max(placed.start, t)
        try:
            self.show.compositor.execute(singer.actor, singer.group, placed.shape,
                                         Overrides(time_in=CROSSFADE, time_dur=HOLD, time_out=CROSSFADE), at=at)
        except UnknownAction:
            log.warning("%s has no mouth shape %s in group %s", singer.actor, placed.shape, singer.group)
            return
        self.log.append(Scheduled(at, beat, singer.actor, placed.kind, placed.shape))

    def _breaths(self, singer: SingerTrack, t: float, limit: float) -> None:
        breath = self.performance.breath
        compositor = self.show.compositor
        for at, onset in singer.breaths_due(self.clock, breath, self.score, t, limit):
            length = onset - at
            try:
                compositor.execute(singer.actor, breath.group, breath.action,
                                   Overrides(intensity=breath.intensity, time_in=length * 0.6,
                                             time_dur=length * 0.4, time_out=0.5), at=at)
            except UnknownAction:
                log.warning("%s has no breath action %s/%s", singer.actor, breath.group, breath.action)
            if breath.mouth:
                # lips part for the inhale; the entry's consonants supersede them
                compositor.execute(singer.actor, singer.group, "etc",
                                   Overrides(intensity=BREATH_MOUTH, time_in=min(0.2, length / 3), time_dur=HOLD,
                                             time_out=CROSSFADE), at=at)
            self.log.append(Scheduled(at, self.clock.beat_at(at), singer.actor, "breath", breath.action))
            for listener in self.listeners:
                listener(singer.actor, "breath", (at, onset))


def prepare(performance_path: "str | Path", actors: dict | None = None,
            use_cache: bool = True) -> tuple[Performance, Score, dict[str, LipTrack]]:
    """(performance, score, tracks) for a performance file or a bare MusicXML
    file (which gets a default performance: its first vocal part sung by
    Giggio, the second by Valquiria)."""
    from aria.intelligence.score.cache import load_score
    from aria.intelligence.score.performance import MUSICXML_SUFFIXES, default_performance, load_performance

    path = Path(performance_path)
    if path.suffix.lower() in MUSICXML_SUFFIXES:
        performance = default_performance(path, actors, use_cache=use_cache)
    else:
        performance = load_performance(path, actors, use_cache)
    # a bare MusicXML without words is still performed (sung on "a", or the
    # accompaniment alone); a performance file's music was checked by its loader
    score, tracks = load_score(performance.music, performance.verse, performance.language, use_cache, strict=False)
    return performance, score, tracks
