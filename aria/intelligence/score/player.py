"""The score player: lip-sync, cues and the accompaniment on the musical clock.

It runs in the show's frame loop (:meth:`aria.show.Show.before_frame`): at
the start of every frame it asks the clock where each upcoming beat falls
*now* and queues, with its exact time (``at``), whatever is due within the
next two frames — mouth shapes, breaths, cues. Nothing is converted to
seconds earlier than that, so when the conductor speeds up or holds, the
vowels still land on the notes. Consonant lengths stay in milliseconds:
only their anchor (the next vowel's beat) moves with the tempo.

Without a conductor (``autonomous=True``: kiosks, renders, tests) the player
drives the clock itself at the score's tempo marks, stretching fermatas as
the performance file says."""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from aria.actions.compositor import Overrides, UnknownAction
from aria.clock import MusicalClock
from aria.intelligence.score.chase import seconds_between, standing_cues
from aria.intelligence.score.lipsync import MIN_SHAPE, LipTrack, MouthPlacer, Placed, Silence, Syllable
from aria.intelligence.score.musicxml import Score
from aria.intelligence.score.performance import Breath, Cue, Performance
from aria.music.notes import Note, read_midi_file
from aria.music.scheduler import Accompaniment

if TYPE_CHECKING:
    import mido

if TYPE_CHECKING:
    from aria.show import Show

log = logging.getLogger(__name__)

CROSSFADE = 0.035       # s: shape to shape (shorter than the shortest squeezed consonant)
HOLD = 3600.0           # s: a shape holds until the next one supersedes it (a fermata may last)
BREATH_MOUTH = 0.45     # intensity of the parted lips of a breath


@dataclass(frozen=True)
class Scheduled:
    """What the player sent, for tests, the HUD and logs."""

    time: float
    beat: float
    actor: str | None
    kind: str            # vowel, consonant, rest, breath, action, animation, camera, transparency, stop, tempo
    name: str


class Singer:
    """One actor's lip-sync track and where the player is in it. What is
    due is worked out here, from the clock as it is when asked; the player
    hands it to the compositor (mouth shapes) and to its listeners (the
    singing voice), so both follow one placement."""

    def __init__(self, actor: str, track: LipTrack, group: str):
        self.actor, self.track, self.group = actor, track, group
        self.placer = MouthPlacer(track)
        self.k = 0
        self.phase = "lead"
        # entries: syllables after a silence (or the first) — breathe a beat
        # before, but never before the rest begins (the last note is sung out)
        self.entries = [e.beat for i, e in enumerate(track.events)
                        if isinstance(e, Syllable) and (i == 0 or isinstance(track.events[i - 1], Silence))]
        self.rest_starts = {e.beat: (track.events[i - 1].beat if i > 0 else -math.inf)
                            for i, e in enumerate(track.events)
                            if isinstance(e, Syllable) and (i == 0 or isinstance(track.events[i - 1], Silence))}
        self.next_entry = 0

    def seek(self, beat: float) -> None:
        self.placer = MouthPlacer(self.track)
        events = self.track.events
        self.k = next((i for i, e in enumerate(events) if e.beat >= beat - 1e-9), len(events))
        self.phase = "lead"
        self.next_entry = next((i for i, b in enumerate(self.entries) if b >= beat - 1e-9), len(self.entries))

    def due(self, time_of: Callable[[float], float], limit: float) -> list[tuple[Placed, float]]:
        """The shapes (with their phonemes) that start by ``limit``, placed
        now, each with the beat it belongs to."""
        events = self.track.events
        out: list[tuple[Placed, float]] = []
        while self.k < len(events):
            k = self.k
            if self.phase == "lead":
                placed = self.placer.lead(k, time_of, commit=False)
                due = placed[0].start if placed else time_of(events[k].beat)
                if not math.isfinite(due) or due > limit:
                    break
                out.extend((p, events[p.event].beat if p.event >= 0 else events[k].beat)
                           for p in self.placer.lead(k, time_of))
                self.phase = "body"
            else:
                due = time_of(events[k].beat)
                if not math.isfinite(due) or due > limit:
                    break
                out.extend((p, events[k].beat) for p in self.placer.body(k, time_of))
                self.k += 1
                self.phase = "lead"
        return out

    def breaths_due(self, clock: MusicalClock, breath: "Breath", score: Score, t: float,
                    limit: float) -> list[tuple[float, float]]:
        """(start, onset) of the breaths before entries that start by
        ``limit``: ``breath.beats`` counted beats before the entry, never
        before its rest begins, and only with 150 ms or more to breathe."""
        out: list[tuple[float, float]] = []
        if not breath.beats:
            return out
        while self.next_entry < len(self.entries):
            entry = self.entries[self.next_entry]
            ahead = breath.beats * score.bar_at(entry).beat_unit     # counted beats → quarter notes
            when = clock.time_of(max(0.0, entry - ahead))
            rest = self.rest_starts.get(entry, -math.inf)
            if math.isfinite(rest):
                when = max(when, clock.time_of(rest) + MIN_SHAPE)
            if not math.isfinite(when) or when > limit:
                break
            self.next_entry += 1
            onset = clock.time_of(entry)
            if not math.isfinite(onset) or onset - max(when, t) < 0.15:
                continue          # no time left to breathe (a seek, a late start)
            out.append((max(when, t), onset))
        return out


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
        self.on_camera = on_camera
        self.camera = "stage"
        self.log: list[Scheduled] = []
        self._lock = threading.RLock()
        self._pending_cameras: list[tuple[float, str]] = []
        self.singers: list[Singer] = []
        # told of every mouth shape, breath and stop as it is placed:
        # (actor, "shape" | "breath" | "stop", Placed | (start, onset) | time)
        self.listeners: list[Callable[[str, str, object], object]] = []
        for member in performance.singers():
            name = performance.actor_names[member.actor]
            self.singers.append(Singer(name, tracks[member.part], member.lipsync_group))
        self.cues: tuple[Cue, ...] = performance.cues
        self._cue = 0
        self._chase_at: float | None = None          # a seek's beat, chased at the next frame
        self._cue_instances: dict[tuple[str, str], int] = {}    # (actor, group) → the cue's running instance
        self._tempo_events = self._tempo_plan()
        self._tempo = 0
        self.accompaniment_notes: tuple[Note, ...] = self._accompaniment()
        self.accompaniment: Accompaniment | None = None
        self._accompaniment_in_frames = False
        self._accompaniment_thread: threading.Thread | None = None
        self._attached = False

    def play_accompaniment(self, output: "mido.ports.BaseOutput", now: Callable[[], float] | None = None,
                           melody: bool = False, realtime: bool = False) -> Accompaniment:
        """Send the accompaniment (and the singers' lines with ``melody``) to
        ``output`` (a mido port, the synthesizer's recorder) through the
        player's clock. With ``now`` (the show's time source) it runs in its
        own thread with the scheduler's fine timing; without, it is sent from
        the frame hook (offscreen renders, tests). ``realtime`` asks for
        real-time scheduling of that thread (live performances)."""
        notes = self.accompaniment_notes + (self.melody_notes() if melody else ())
        self.accompaniment = Accompaniment(sorted(notes), self.clock, output)
        if now is None:
            self._accompaniment_in_frames = True
        else:
            self._accompaniment_thread = threading.Thread(
                target=self.accompaniment.run, kwargs={"now": now, "realtime": realtime}, name="score-accompaniment",
                daemon=True)
            self._accompaniment_thread.start()
        return self.accompaniment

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
        p = self.performance
        if p.midi is not None:
            midi = read_midi_file(p.midi)
            notes = midi if p.midi_mode == "replace" else sorted(notes + midi)
        return tuple(notes)

    def _tempo_plan(self) -> list[tuple[float, float]]:
        """(beat, bpm) changes the player makes when it drives the clock:
        the score's marks (scaled to the performance's tempo), and each
        fermata note slowed by the stretch factor."""
        marks = list(self.score.tempos)
        if self.performance.tempo:
            ratio = self.performance.tempo / marks[0][1]
            marks = [(b, bpm * ratio) for b, bpm in marks]
        events = list(marks)
        lengths = {}
        for p in self.score.vocal:
            for n in p.notes:
                if n.fermata:
                    lengths[n.beat] = max(lengths.get(n.beat, 0.0), n.duration)
        for beat in self.score.fermatas:
            length = lengths.get(beat, 1.0)
            if self.performance.fermata == "stretch" and self.performance.fermata_stretch > 1.0:
                base = self._bpm(marks, beat)
                events.append((beat, base / self.performance.fermata_stretch))
                events.append((beat + length, self._bpm(marks, beat + length)))
            elif self.performance.fermata == "hold":
                # bpm 0: the clock stops at the end of the held note until resume()
                events.append((beat + length - 1e-6, 0.0))
        events.sort()
        return events

    @staticmethod
    def _bpm(marks: list[tuple[float, float]], beat: float) -> float:
        bpm = marks[0][1]
        for b, v in marks:
            if b <= beat + 1e-9:
                bpm = v
        return bpm

    def bpm_at_beat(self, beat: float) -> float:
        """The tempo the player drives at ``beat`` (a fermata's hold aside)."""
        bpm = self._tempo_events[0][1] if self._tempo_events else 100.0
        for b, v in self._tempo_events:
            if b <= beat + 1e-9 and v > 0:
                bpm = v
        return bpm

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
        self._cue = next((i for i, c in enumerate(self.cues) if c.beat >= beat - 1e-9), len(self.cues))
        self._tempo = next((i for i, (b, _) in enumerate(self._tempo_events) if b > beat + 1e-9),
                           len(self._tempo_events))

    @property
    def finished(self) -> bool:
        return (all(s.k >= len(s.track.events) for s in self.singers) and self._cue >= len(self.cues))

    # -- the frame hook ---------------------------------------------------------
    def frame(self, t: float) -> None:
        with self._lock:
            if self._chase_at is not None:
                self._chase(t, self._chase_at)
                self._chase_at = None
            if self.autonomous:
                self._drive_tempo(t)
            if not self.clock.started(t + self.horizon):
                return
            limit = t + self.horizon
            for singer in self.singers:
                self._breaths(singer, t, limit)
                self._lipsync(singer, t, limit)
            self._cues(t, limit)
            if self._accompaniment_in_frames and self.accompaniment is not None:
                self.accompaniment.tick(t)
            while self._pending_cameras and self._pending_cameras[0][0] <= t:
                when, name = self._pending_cameras.pop(0)
                self.camera = name
                if self.on_camera is not None:
                    self.on_camera(name, when)

    def _drive_tempo(self, t: float) -> None:
        while self._tempo < len(self._tempo_events):
            beat, bpm = self._tempo_events[self._tempo]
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

    def _lipsync(self, singer: Singer, t: float, limit: float) -> None:
        for p, beat in singer.due(self.clock.time_of, limit):
            self._shape(singer, p, t, beat)
            for listener in self.listeners:
                listener(singer.actor, "shape", dataclasses.replace(p, start=max(p.start, t)))

    def _shape(self, singer: Singer, p: Placed, t: float, beat: float) -> None:
        at = max(p.start, t)
        try:
            self.show.compositor.execute(singer.actor, singer.group, p.shape,
                                         Overrides(time_in=CROSSFADE, time_dur=HOLD, time_out=CROSSFADE), at=at)
        except UnknownAction:
            log.warning("%s has no mouth shape %s in group %s", singer.actor, p.shape, singer.group)
            return
        self.log.append(Scheduled(at, beat, singer.actor, p.kind, p.shape))

    def _breaths(self, singer: Singer, t: float, limit: float) -> None:
        b = self.performance.breath
        for at, onset in singer.breaths_due(self.clock, b, self.score, t, limit):
            length = onset - at
            comp = self.show.compositor
            try:
                comp.execute(singer.actor, b.group, b.action,
                             Overrides(intensity=b.intensity, time_in=length * 0.6, time_dur=length * 0.4,
                                       time_out=0.5), at=at)
            except UnknownAction:
                log.warning("%s has no breath action %s/%s", singer.actor, b.group, b.action)
            if b.mouth:
                # lips part for the inhale; the entry's consonants supersede them
                comp.execute(singer.actor, singer.group, "etc",
                             Overrides(intensity=BREATH_MOUTH, time_in=min(0.2, length / 3), time_dur=HOLD,
                                       time_out=CROSSFADE), at=at)
            self.log.append(Scheduled(at, self.clock.beat_at(at), singer.actor, "breath", b.action))
            for listener in self.listeners:
                listener(singer.actor, "breath", (at, onset))

    def _cues(self, t: float, limit: float) -> None:
        while self._cue < len(self.cues):
            cue = self.cues[self._cue]
            when = self.clock.time_of(cue.beat)
            if not math.isfinite(when) or when > limit:
                return
            self._cue += 1
            self._fire(cue, max(when, t))

    def _fire(self, cue: Cue, at: float, overrides: Overrides | None = None) -> None:
        """Fire ``cue`` at ``at``; ``overrides``: an action's, worked out by a chase."""
        comp = self.show.compositor
        if cue.kind == "action":
            if overrides is None:
                held = None
                if cue.length is not None:
                    # a length in beats becomes seconds at the tempo of this moment
                    rate = self.clock.rate_at(at) or self.bpm_at_beat(cue.beat) / 60.0
                    held = cue.length / rate
                overrides = self._action_overrides(cue, held) or Overrides(cue.intensity, 0.0, cue.time_in,
                                                                             cue.time_dur, cue.time_out)
            self._cue_instances[(cue.actor, cue.group)] = comp.execute(cue.actor, cue.group, cue.name, overrides,
                                                                       at=at)
        elif cue.kind == "animation":
            try:
                self.show.body.play(cue.actor, cue.name, cue.time_scale, at)
            except KeyError:
                log.warning("%s has no body animation %r loaded", cue.actor, cue.name)
        elif cue.kind == "camera":
            self._pending_cameras.append((at, cue.name))
            self._pending_cameras.sort()
        elif cue.kind == "transparency":
            comp.set_transparency(cue.actor, cue.group, cue.value, at=at)
        elif cue.kind == "stop":
            comp.stop_group(cue.actor, cue.group, at=at)
            self._cue_instances.pop((cue.actor, cue.group), None)
        self.log.append(Scheduled(at, cue.beat, cue.actor, cue.kind, cue.name))

    # -- chasing the cues before a start point -------------------------------------
    def _chase(self, now: float, beat: float) -> None:
        """Put the stage where the cues before ``beat`` left it, ``beat``
        being at ``now``. Each standing cue fires at the time it would have
        had on the score's tempo plan: before the first frame the compositor
        and the clip player take those times as they are (an action is at
        the right point of its envelope, a clip at the right frame); after
        it (a jump mid-show) they take them as now."""
        comp = self.show.compositor
        standing = standing_cues(self.cues, beat)
        groups = {(c.actor, c.group) for c in standing if c.kind in ("action", "stop")}
        for key in [k for k in self._cue_instances if k not in groups]:
            comp.stop(self._cue_instances.pop(key), at=now)     # a cue from elsewhere in the score: its default returns
        cued = {(c.actor, c.group) for c in self.cues if c.kind == "transparency"}
        for actor, group in sorted(cued - {(c.actor, c.group) for c in standing if c.kind == "transparency"}):
            comp.set_transparency(actor, group, self._initial_transparency(actor, group), at=now)
        if not any(c.kind == "camera" for c in standing) and self.camera != "stage":
            self._pending_cameras.append((now, "stage"))
        for cue in standing:
            at = now - seconds_between(self._tempo_events, cue.beat, beat, self.bpm_at_beat(cue.beat))
            if cue.kind == "action":
                overrides = self._standing_action(cue, at, now)
                if overrides is not None:
                    self._fire(cue, max(at, comp.time), overrides)
            elif cue.kind != "animation" or self._clip_stands(cue, at, now):
                self._fire(cue, at)

    def _standing_action(self, cue: Cue, at: float, now: float) -> Overrides | None:
        """The overrides that play the rest of the action ``cue`` (due at
        ``at``) from where it would be at ``now``; None when it has ended.
        Mid-show the compositor starts it no earlier than its last frame:
        its hold is shortened by as much, so it still ends on time."""
        held = None
        if cue.length is not None:
            held = seconds_between(self._tempo_events, cue.beat, cue.beat + cue.length, self.bpm_at_beat(cue.beat))
        o = self._action_overrides(cue, held)
        if o is None:
            return None
        if o.time_in == 0 and o.time_dur == 0 and o.time_out == 0:
            return o                                  # an action that never ends (Tabela I.3)
        if at + o.time_in + o.time_dur + o.time_out <= now:
            return None
        late = max(0.0, self.show.compositor.time - at)
        return dataclasses.replace(o, time_dur=max(0.0, o.time_dur - late))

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
        tin = definition.tin if cue.time_in is None else cue.time_in
        tdur = definition.tdur if cue.time_dur is None else cue.time_dur
        tout = definition.tout if cue.time_out is None else cue.time_out
        if held is not None:
            tdur = max(0.0, held - tin)
        return Overrides(cue.intensity, 0.0, tin, tdur, tout)

    def _clip_stands(self, cue: Cue, at: float, now: float) -> bool:
        """Whether the body clip of ``cue`` fired at ``at`` still plays at ``now``."""
        clip_of = getattr(self.show.body, "clip", None)
        if clip_of is None:
            return False
        try:
            clip = clip_of(cue.actor, cue.name)
        except KeyError:
            return False
        return clip.loop or (now - at) / cue.time_scale < clip.duration

    def _initial_transparency(self, actor: str, group: str) -> float:
        try:
            definition = self.show.compositor.actor_actions(actor).group(group)
        except KeyError:
            return 1.0
        return definition.alpha if definition is not None else 1.0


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
