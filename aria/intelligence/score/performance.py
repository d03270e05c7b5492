"""Performance files: ``scores/<name>/performance.toml``.

A performance casts the vocal parts of a MusicXML score to actors, places
them on stage, picks the verse and language, sets the conductor's
anticipation and what happens when the beats stop, and lists cues at
``bar:beat`` — emotion, head and eye actions, body animations, camera
changes, group transparency. Every mistake is reported as
``path:line: message``, all of them at once. The format is documented in
``docs/scores.md``."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from aria.actor import ActorCache
from aria.errors import FileError, Problem
from aria.intelligence.conductor.meter import NOTE_VALUES, BeatGrid, BeatRule, beat_grid
from aria.intelligence.conductor.pattern import MOST_BEATS
from aria.paths import PROJECT_ROOT
from aria.tomlfile import TomlDocument

if TYPE_CHECKING:
    from aria.intelligence.conductor.follower import FollowerSettings
    from aria.intelligence.score.musicxml import Score
    from aria.stage.scene import StageLayout

PERFORMANCE_FILE = "performance.toml"
SCORES_DIR = PROJECT_ROOT / "scores"
DEFAULT_SCORE = "mattinata"
MUSICXML_SUFFIXES = (".mxl", ".musicxml", ".xml")

_AT = re.compile(r"^\s*(-?[0-9]+)\s*:\s*([0-9]+(?:\.[0-9]+)?)\s*(?:@\s*([0-9]+))?\s*$")
CUE_KINDS = ("action", "animation", "camera", "transparency", "stop")
_CUE_KIND_KEYS = {
    "action": {"at", "actor", "action", "group", "intensity", "time_in", "time_dur", "time_out", "beats", "note"},
    "animation": {"at", "actor", "animation", "time_scale", "note"},
    "camera": {"at", "camera", "note"},
    "transparency": {"at", "actor", "group", "transparency", "note"},
    "stop": {"at", "actor", "stop", "note"},
}
_SECTIONS = {
    "score": {"music", "title", "language", "verse", "midi", "midi_mode", "sources"},
    "timing": {"anticipation", "when_beats_stop", "fermata", "fermata_stretch", "tempo"},
    "breath": {"group", "action", "intensity", "beats", "mouth"},
    "conductor": {"beat", "beats_per_bar"},
}
_CAST_KEYS = {"actor", "part", "x", "z", "facing", "lipsync_group", "lipsync_mode"}
_CUE_KEYS = {"at", "actor", "action", "group", "intensity", "time_in", "time_dur", "time_out", "beats",
             "animation", "time_scale", "camera", "transparency", "stop", "note"}


@dataclass(frozen=True)
class CastMember:
    actor: str                 # as written: an actor folder name or path
    part: str | None           # vocal part sung (None: a listener)
    x: float = 0.0
    z: float = 0.0
    facing: float = 0.0        # degrees, turned about the vertical (positive: towards stage left)
    lipsync_group: str = "Labial"
    lipsync_mode: str = "add"  # the lip-sync layer adds to the emotions under it (see docs/scores.md)
    line: int = 0


@dataclass(frozen=True)
class Cue:
    """One cue at ``beat`` (resolved from ``at``)."""

    at: str
    beat: float
    kind: str                         # action, animation, camera, transparency, stop
    actor: str | None                 # the actor's name (as loaded), None for a camera
    name: str = ""                    # action, clip, camera or group name
    group: str | None = None
    intensity: float = 1.0
    time_in: float | None = None
    time_dur: float | None = None
    time_out: float | None = None
    beats: float | None = None        # hold for this many counted beats (as written)
    length: float | None = None       # the same in quarter notes (time_dur from the tempo then)
    time_scale: float = 1.0
    value: float = 0.0                # transparency
    line: int = 0


@dataclass(frozen=True)
class Breath:
    group: str = "Cabeca"
    action: str = "curvar"
    intensity: float = -0.25          # "curvar" bows the head; negative lifts it, as an inhale does
    beats: float = 1.0                # counted beats (the meter's unit) before each entry
    mouth: bool = True                # the lips part a little as the singer breathes in


@dataclass(frozen=True)
class Performance:
    path: str
    folder: Path
    music: Path
    title: str
    language: str
    verse: int
    midi: Path | None
    midi_mode: str                    # add or replace
    anticipation: float
    when_beats_stop: str              # hold or continue
    fermata: str                      # hold, stretch or ignore (without a conductor)
    fermata_stretch: float
    tempo: float | None
    breath: Breath
    cast: tuple[CastMember, ...]
    cues: tuple[Cue, ...]
    # cast actor → loaded name, read-only like the rest of the parsed file
    actor_names: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    sources: str = ""
    beat_rule: BeatRule = BeatRule()      # [conductor]: how the beats are conducted (the meter's rule by default)

    def singers(self) -> tuple[CastMember, ...]:
        return tuple(c for c in self.cast if c.part is not None)

    def follower_settings(self, score: "Score | None" = None, rule: BeatRule | None = None,
                          **overrides: Any) -> "FollowerSettings":
        """The conductor's settings this performance asks for (anticipation,
        what happens when the beats stop), for
        :class:`aria.intelligence.conductor.session.Conductor`; with the
        ``score``, its beats too: each ictus a conducted beat of the score's
        meter (:mod:`aria.intelligence.conductor.meter`, under ``rule``, by
        default the file's ``[conductor]``), the score's tempo in those beats
        the follower's prior."""
        from aria.intelligence.conductor.follower import FollowerSettings
        settings: dict[str, Any] = {"anticipation": self.anticipation, "on_stop": self.when_beats_stop}
        if score is not None and score.bars:
            grid = self.beat_grid(score, self.beat_rule if rule is None else rule)
            first = score.tempos[0][1] * self._tempo_ratio(score) if score.tempos else None
            settings["grid"] = grid
            if first is not None:
                settings["expected_bpm"] = min(1000.0, max(1.0, first / grid.step(0)))
        settings.update(overrides)          # a command line's --anticipation wins over the file
        return FollowerSettings(**settings)

    def _tempo_ratio(self, score: "Score") -> float:
        """The performance's tempo over the score's first mark (1: as marked)."""
        return self.tempo / score.tempos[0][1] if self.tempo and score.tempos else 1.0

    def beat_grid(self, score: "Score", rule: BeatRule | None = None) -> BeatGrid:
        """The score's bars in conducted beats, each bar's meter at the
        tempo it starts at (the marks, at this performance's tempo)."""
        ratio = self._tempo_ratio(score)
        bars = [(b.beat, b.length, b.numerator, b.denominator,
                 score.bpm_at(b.beat) * ratio if score.tempos else None) for b in score.bars]
        return beat_grid(bars, self.beat_rule if rule is None else rule)

    def layout(self) -> "StageLayout":
        """The stage: each cast member on its mark, the default cameras
        (stage, wide, close, face:<actor>) over them."""
        from aria.stage.scene import Placement, StageLayout, default_cameras
        placements = {self.actor_names.get(c.actor, c.actor): Placement(c.x, c.z, math.radians(c.facing))
                      for c in self.cast}
        return StageLayout(placements, default_cameras(placements))


def find_performance(name: str | Path | None) -> Path:
    """A score by name (``mattinata``), folder, performance file or MusicXML
    file; the default performance when None."""
    if name is None:
        name = DEFAULT_SCORE
    path = Path(name)
    if path.is_file():
        return path
    if path.is_dir() and (path / PERFORMANCE_FILE).is_file():
        return path / PERFORMANCE_FILE
    if len(path.parts) == 1:
        for root in (Path.cwd() / "scores", SCORES_DIR):
            if (root / str(name) / PERFORMANCE_FILE).is_file():
                return root / str(name) / PERFORMANCE_FILE
    raise FileError.single(path, 0, "no such score (a name under scores/, a folder with performance.toml, "
                                    "a performance.toml or a MusicXML file)")


def _type_name(value: Any) -> str:
    return {bool: "true/false", int: "a number", float: "a number", str: "text", list: "a list",
            dict: "a table"}.get(type(value), type(value).__name__)


class _TableReader:
    """Typed access to a TOML table that records every problem with its line."""

    def __init__(self, doc: TomlDocument, problems: list[Problem], table: str | None, data: dict,
                 occurrence: int = 0):
        self.doc, self.problems, self.table, self.data, self.occurrence = doc, problems, table, data, occurrence

    def line(self, key: str | None = None) -> int:
        if key is None:
            heads = self.doc.headers(self.table) if self.table else []
            return heads[self.occurrence] if self.occurrence < len(heads) else 1
        if self.table is None and self.doc.headers(key):
            return self.doc.headers(key)[0]          # a [section] of its own
        return self.doc.line_of(key, self.table, self.occurrence)

    def problem(self, key: str | None, message: str) -> None:
        self.problems.append(Problem(self.doc.path, self.line(key), message))

    def unknown(self, allowed: set[str], what: str) -> None:
        for key in self.data:
            if key not in allowed:
                self.problem(key, f"unknown key {key!r} in {what} (expected one of: {', '.join(sorted(allowed))})")

    def text(self, key: str, default: str | None = None, choices: tuple[str, ...] | None = None) -> str | None:
        value = self.data.get(key, default)
        if value is None:
            return None
        if not isinstance(value, str):
            self.problem(key, f"{key} must be text, not {_type_name(value)}")
            return default
        if choices and value not in choices:
            self.problem(key, f"{key} must be one of {', '.join(choices)}, not {value!r}")
            return default
        return value

    def number(self, key: str, default: float | None = None, lo: float = -math.inf, hi: float = math.inf,
               integer: bool = False) -> float | None:
        value = self.data.get(key, default)
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
            self.problem(key, f"{key} must be {'a whole number' if integer else 'a number'}, not {value!r}")
            return default
        if not (lo <= value <= hi) or not math.isfinite(value):
            self.problem(key, f"{key} must be between {lo:g} and {hi:g}, not {value}")
            return default
        return float(value) if not integer else int(value)

    def flag(self, key: str, default: bool) -> bool:
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            self.problem(key, f"{key} must be true or false, not {value!r}")
            return default
        return value

    def entries(self, table: str) -> list["_TableReader"]:
        """A reader for each ``[[table]]`` entry of the document."""
        data = self.doc.data.get(table, [])
        return [_TableReader(self.doc, self.problems, table, entry if isinstance(entry, dict) else {}, i)
                for i, entry in enumerate(data if isinstance(data, list) else [])]


def parse_at(text: str) -> tuple[int, float, int]:
    """``"17:1"``, ``"17:2.5"``, ``"23:1@2"`` → (bar, beat, pass)."""
    m = _AT.match(text)
    if not m:
        raise ValueError(f"at must look like \"bar:beat\" (e.g. \"17:1\", \"9:2.5\", \"23:1@2\"), not {text!r}")
    return int(m.group(1)), float(m.group(2)), int(m.group(3) or 1)


# -- loading: parse the sections, resolve the files, the score and the actors, validate the cues --

@dataclass(frozen=True)
class _Settings:
    """[score], [timing] and [breath] as read (files checked, score not loaded yet)."""

    folder: Path
    music: Path | None
    midi: Path | None
    midi_mode: str
    sources: str | None
    title: str | None
    verse: int
    language: str | None
    anticipation: float
    when_beats_stop: str
    fermata: str
    fermata_stretch: float
    tempo: float | None
    breath: Breath
    beat_rule: BeatRule


def _sections(doc: TomlDocument, problems: list[Problem]) -> dict[str, _TableReader]:
    """A reader per known section; unknown sections and keys are problems."""
    top = _TableReader(doc, problems, None, doc.data)
    for key, value in doc.data.items():
        if key in _SECTIONS:
            if not isinstance(value, dict):
                top.problem(key, f"{key} must be a table ([{key}])")
        elif key not in ("cast", "cue"):
            top.problem(key, f"unknown section {key!r} (expected [score], [timing], [breath], [conductor], [[cast]], [[cue]])")
    readers = {None: top}
    for name in _SECTIONS:
        data = doc.data.get(name)
        readers[name] = _TableReader(doc, problems, name, data if isinstance(data, dict) else {})
        readers[name].unknown(_SECTIONS[name], f"[{name}]")
    return readers


def _beside(section: _TableReader, key: str, what: str, folder: Path) -> Path | None:
    """The file ``key`` names beside the performance file, or a problem."""
    name = section.text(key)
    if name is None:
        return None
    path = folder / name
    if not path.is_file():
        section.problem(key, f"{what} {name!r} not found beside the performance file")
        return None
    return path


def _settings(doc: TomlDocument, path: Path, sections: dict[str, _TableReader]) -> _Settings:
    score, timing, breath = sections["score"], sections["timing"], sections["breath"]
    folder = path.resolve().parent
    music = None
    if score.text("music") is None:
        score.problems.append(Problem(str(path), score.line() if "score" in doc.data else 1,
                                      "[score] needs music = \"FILE.mxl\" (the MusicXML of the piece)"))
    else:
        music = _beside(score, "music", "music file", folder)
        if music is not None and music.suffix.lower() not in MUSICXML_SUFFIXES:
            score.problem("music", f"music must be MusicXML ({', '.join(MUSICXML_SUFFIXES)}), not {music.suffix!r}")
            music = None
    midi = _beside(score, "midi", "MIDI file", folder)
    midi_mode = score.text("midi_mode", "add", ("add", "replace"))
    sources = score.text("sources")
    if sources is not None:
        _beside(score, "sources", "sources file", folder)
    return _Settings(
        folder, music, midi, midi_mode, sources, score.text("title"),
        int(score.number("verse", 1, 1, 99, integer=True)), score.text("language"),
        timing.number("anticipation", 0.1, 0.0, 0.5), timing.text("when_beats_stop", "hold", ("hold", "continue")),
        timing.text("fermata", "stretch", ("hold", "stretch", "ignore")),
        timing.number("fermata_stretch", 1.8, 1.0, 8.0), timing.number("tempo", None, 20.0, 300.0),
        Breath(breath.text("group", "Cabeca"), breath.text("action", "curvar"),
               breath.number("intensity", -0.25, -5, 5), breath.number("beats", 1.0, 0.0, 8.0),
               breath.flag("mouth", True)), _beat_rule(sections["conductor"]))


def _beat_rule(conductor: _TableReader) -> BeatRule:
    """[conductor]: ``beat = "eighth"`` or ``beats_per_bar = 6`` (one of them)."""
    beat = conductor.text("beat", None, tuple(NOTE_VALUES))
    per_bar = conductor.number("beats_per_bar", None, 1, MOST_BEATS, integer=True)
    if beat is not None and per_bar is not None:
        conductor.problem("beats_per_bar", "give beat or beats_per_bar in [conductor], not both")
        return BeatRule(beat=beat)
    return BeatRule(beat=beat, beats_per_bar=per_bar)


def _language(settings: _Settings) -> str:
    """The file's language, else the MusicXML's, else Italian."""
    language = settings.language
    if language is None and settings.music is not None:
        from aria.intelligence.score.language import musicxml_language
        found = musicxml_language(settings.music)
        language = found.code if found else None
    return (language or "it").lower()


def _music(settings: _Settings, language: str, use_cache: bool, problems: list[Problem]) -> "Score | None":
    """The score, when the file names one that exists and it loads."""
    from aria.intelligence.score.cache import load_score
    if settings.music is None:
        return None
    try:
        score, _ = load_score(settings.music, verse=settings.verse, language=language, use_cache=use_cache)
    except FileError as exc:
        problems.extend(exc.problems)
        return None
    return score


@dataclass
class _Cast:
    """The cast as read: its members, the name each cast actor loaded as, and the definitions."""

    members: list[CastMember] = field(default_factory=list)
    names: dict[str, str] = field(default_factory=dict)          # as written → as loaded
    definitions: dict[str, Any] = field(default_factory=dict)    # as loaded → ActorDefinition

    def by_name(self) -> dict[str, str]:
        """Casefolded as written, or as loaded → as loaded (what a cue may say)."""
        return {**{k.casefold(): v for k, v in self.names.items()}, **{v.casefold(): v for v in self.names.values()}}


def _cast(doc: TomlDocument, problems: list[Problem], score: "Score | None", actors: ActorCache) -> _Cast:
    cast = _Cast()
    if not isinstance(doc.data.get("cast", []), list) or not doc.data.get("cast"):
        problems.append(Problem(str(doc.path), 1, "a performance needs at least one [[cast]] entry (actor = …)"))
    sung_parts: dict[str, int] = {}
    for index, reader in enumerate(_TableReader(doc, problems, None, doc.data).entries("cast")):
        reader.unknown(_CAST_KEYS, "[[cast]]")
        actor = reader.text("actor")
        if actor is None:
            reader.problem(None, "[[cast]] needs actor = \"NAME\"")
            continue
        try:
            definition = actors.load(actor)
        except FileError as exc:
            reader.problem("actor", f"actor {actor!r}: {exc.problems[0].message}")
            continue
        if definition.name in cast.names.values():
            reader.problem("actor", f"actor {actor!r} is cast twice")
            continue
        cast.names[actor] = definition.name
        cast.definitions[definition.name] = definition
        part = _part(reader, score, sung_parts, index)
        group = reader.text("lipsync_group", "Labial")
        if part is not None and definition.actions.group(group) is None:
            reader.problem("lipsync_group", f"actor {definition.name} has no action group {group!r} for lip-sync")
        cast.members.append(CastMember(actor, part, reader.number("x", 0.0, -20, 20), reader.number("z", 0.0, -20, 20),
                                       reader.number("facing", 0.0, -180, 180), group,
                                       reader.text("lipsync_mode", "add", ("add", "over")), reader.line()))
    return cast


def _part(reader: _TableReader, score: "Score | None", sung_parts: dict[str, int], index: int) -> str | None:
    """The vocal part a cast entry sings (its name in the score), None for a listener."""
    raw = reader.data.get("part")
    if raw is None or raw == "none":
        return None
    if isinstance(raw, bool) or not isinstance(raw, (str, int)):
        reader.problem("part", f"part must be a vocal part's name, id or number, or \"none\", not {raw!r}")
        return None
    if score is None:
        return str(raw)
    try:
        part = score.part(raw).name
    except KeyError as exc:
        reader.problem("part", str(exc.args[0]))
        return None
    if part in sung_parts:
        reader.problem("part", f"part {part!r} is already sung by cast entry {sung_parts[part] + 1}")
    sung_parts[part] = index
    return part


def _check_breath(doc: TomlDocument, breath_section: _TableReader, breath: Breath, cast: _Cast) -> None:
    """Every singer must have the breath action (when breaths are on)."""
    if not breath.beats:
        return
    for member in cast.members:
        definition = cast.definitions.get(cast.names.get(member.actor, ""))
        if member.part is not None and definition is not None:
            group = definition.actions.group(breath.group)
            if group is None or group.action(breath.action) is None:
                breath_section.problem("action" if "breath" in doc.data else None,
                                       f"actor {definition.name} has no breath action {breath.group}/{breath.action}")


def load_performance(path: str | Path, actors: Mapping | None = None, use_cache: bool = True) -> Performance:
    """Read and validate a performance file against its score and actors.

    ``actors`` maps cast actor names to loaded
    :class:`~aria.actor.ActorDefinition`; an :class:`~aria.actor.ActorCache`
    is filled in place (each actor loaded once for everyone who asks)."""
    path = Path(path)
    cache = actors if isinstance(actors, ActorCache) else ActorCache(actors or {})
    doc = TomlDocument.load(path)
    problems: list[Problem] = []
    sections = _sections(doc, problems)
    settings = _settings(doc, path, sections)
    language = _language(settings)
    score = _music(settings, language, use_cache, problems)
    cast = _cast(doc, problems, score, cache)
    _check_breath(doc, sections["breath"], settings.breath, cast)
    if not isinstance(doc.data.get("cue", []), list):
        sections[None].problem("cue", "cues are [[cue]] tables")
    cues = _CueReader(score, cast).read(sections[None].entries("cue"))
    if problems:
        raise FileError(sorted(problems, key=lambda p: p.line))
    assert settings.music is not None and score is not None
    return Performance(str(path), settings.folder, settings.music, settings.title or score.title, language,
                       settings.verse, settings.midi, settings.midi_mode, settings.anticipation,
                       settings.when_beats_stop, settings.fermata, settings.fermata_stretch, settings.tempo,
                       settings.breath, tuple(cast.members), cues, MappingProxyType(dict(cast.names)),
                       settings.sources or "", settings.beat_rule)


class _CueReader:
    """The [[cue]] entries, each checked against the score and the cast; one
    reader per kind of cue (``_KINDS``)."""

    def __init__(self, score: "Score | None", cast: _Cast):
        self.score, self.cast = score, cast
        self.by_name = cast.by_name()
        self._clips: dict[str, tuple[str, ...] | None] = {}

    def read(self, entries: list[_TableReader]) -> tuple[Cue, ...]:
        cues = [cue for cue in map(self.cue, entries) if cue is not None]
        return tuple(sorted(cues, key=lambda c: (c.beat, c.line)))

    def cue(self, reader: _TableReader) -> Cue | None:
        reader.unknown(_CUE_KEYS, "[[cue]]")
        where = self._where(reader)
        if where is None:
            return None
        kinds = [kind for kind in CUE_KINDS if kind in reader.data]
        if len(kinds) != 1:
            reader.problem(None, "a [[cue]] does one thing: action, animation, camera, transparency or stop "
                                 f"({'none' if not kinds else ' and '.join(kinds)} given)")
            return None
        kind = kinds[0]
        for key in reader.data:
            if key in _CUE_KEYS and key not in _CUE_KIND_KEYS[kind]:
                reader.problem(key, f"{key} does not apply to a{'n' if kind[0] in 'aeiou' else ''} {kind} cue")
        if kind == "camera":
            return self._camera(reader, where)
        actor = self._actor(reader, kind)
        if actor is None:
            return None
        group = reader.text("group")
        return self._KINDS[kind](self, reader, where, actor, self.cast.definitions[actor], group)

    def _where(self, reader: _TableReader) -> tuple[str, float, int, int] | None:
        """(at as written, beat, bar, pass) of a cue, or None (a problem)."""
        at = reader.text("at")
        if at is None:
            reader.problem(None, "[[cue]] needs at = \"bar:beat\"")
            return None
        try:
            bar, beat_in_bar, occurrence = parse_at(at)
        except ValueError as exc:
            reader.problem("at", str(exc))
            return None
        beat = 0.0
        if self.score is not None:
            try:
                beat = self.score.beat_of(bar, beat_in_bar, occurrence)
            except KeyError as exc:
                reader.problem("at", f"at {at!r}: {exc.args[0]}")
                return None
        return at, beat, bar, occurrence

    def _actor(self, reader: _TableReader, kind: str) -> str | None:
        written = reader.text("actor")
        if written is None:
            reader.problem(None, f"a {kind} cue needs actor = \"NAME\"")
            return None
        actor = self.by_name.get(written.casefold())
        if actor is None:
            reader.problem("actor", f"actor {written!r} is not in the cast "
                                    f"({', '.join(sorted(set(self.by_name.values()))) or 'empty'})")
        return actor

    @staticmethod
    def _has_group(reader: _TableReader, key: str, group: str, actor: str, definition: Any, why: str = "") -> bool:
        if definition.actions.group(group) is None:
            reader.problem(key, f"actor {actor} has no action group {group!r}{why}")
            return False
        return True

    def _camera(self, reader: _TableReader, where: tuple) -> Cue | None:
        name = reader.text("camera")
        if not name:
            return None
        cameras = ["stage", "wide", "close"] + [f"face:{n}" for n in sorted(set(self.by_name.values()))]
        if name.startswith("face:") and name[5:].casefold() in self.by_name:
            name = f"face:{self.by_name[name[5:].casefold()]}"   # the close-up of whoever plays that role
        if name not in cameras:
            reader.problem("camera", f"no camera {name!r} (cameras: {', '.join(cameras)})")
            return None
        return Cue(where[0], where[1], "camera", None, name, line=reader.line("camera"))

    def _action(self, reader: _TableReader, where: tuple, actor: str, definition: Any,
                group: str | None) -> Cue | None:
        name = reader.text("action")
        if not name:
            return None
        if group is not None:
            if not self._has_group(reader, "group", group, actor, definition):
                return None
            found = definition.actions.group(group)
            if found.action(name) is None:
                reader.problem("action", f"group {group} of {actor} has no action {name!r} "
                                         f"(has: {', '.join(found.action_names)})")
                return None
        else:
            owners = [g.name for g in definition.actions.groups if g.action(name) is not None]
            if len(owners) != 1:
                reader.problem("action", f"actor {actor} has no action {name!r}" if not owners else
                               f"action {name!r} is in groups {' and '.join(owners)} of {actor}: "
                               "say which with group = \"…\"")
                return None
            group = owners[0]
        times = {key: reader.number(key, None, 0.0, 3600.0) for key in ("time_in", "time_dur", "time_out")}
        beats = reader.number("beats", None, 0.0, 1000.0)
        if beats is not None and times["time_dur"] is not None:
            reader.problem("beats", "give beats or time_dur, not both")
        length = None
        if beats is not None:
            unit = self.score.bar(where[2], where[3]).beat_unit if self.score is not None else 1.0
            length = beats * unit
        return Cue(where[0], where[1], "action", actor, name, group, reader.number("intensity", 1.0, -5.0, 5.0),
                   times["time_in"], times["time_dur"], times["time_out"], beats, length, line=reader.line("action"))

    def _animation(self, reader: _TableReader, where: tuple, actor: str, definition: Any,
                   group: str | None) -> Cue | None:
        name = reader.text("animation")
        if not name:
            return None
        known = self._clip_names(definition)
        if known is not None and name not in known:
            reader.problem("animation", f"actor {actor} has no body animation {name!r} "
                                        f"(has: {', '.join(known) or 'none'})")
            return None
        return Cue(where[0], where[1], "animation", actor, name,
                   time_scale=reader.number("time_scale", 1.0, 0.05, 20.0), line=reader.line("animation"))

    def _transparency(self, reader: _TableReader, where: tuple, actor: str, definition: Any,
                      group: str | None) -> Cue | None:
        value = reader.number("transparency", 0.0, 0.0, 1.0)
        if group is None:
            reader.problem(None, "a transparency cue needs group = \"…\"")
            return None
        if not self._has_group(reader, "group", group, actor, definition):
            return None
        return Cue(where[0], where[1], "transparency", actor, group, group, value=value,
                   line=reader.line("transparency"))

    def _stop(self, reader: _TableReader, where: tuple, actor: str, definition: Any,
              group: str | None) -> Cue | None:
        # a group's running action falls out
        name = reader.text("stop")
        if not name or not self._has_group(reader, "stop", name, actor, definition, " to stop"):
            return None
        return Cue(where[0], where[1], "stop", actor, name, name, line=reader.line("stop"))

    _KINDS = {"action": _action, "animation": _animation, "transparency": _transparency, "stop": _stop}

    def _clip_names(self, definition: Any) -> tuple[str, ...] | None:
        """The actor's body clips, None when its model cannot be read here (a
        missing asset is the stage's problem, not the performance file's)."""
        if definition.name not in self._clips:
            try:
                from aria.stage.clips import load_actor_clips
                self._clips[definition.name] = tuple(load_actor_clips(definition))
            except Exception:
                self._clips[definition.name] = None
        return self._clips[definition.name]


def default_performance(music: str | Path, actors: Mapping | None = None, language: str | None = None,
                        use_cache: bool = True) -> Performance:
    """A performance for a bare MusicXML file, no cues: one vocal part is
    Giggio's; of two, the lower (by median pitch) is Giggio's, the tenor, and
    the higher Valquiria's, the soprano; they stand side by side."""
    from aria.intelligence.score.cache import load_score
    from aria.intelligence.score.language import musicxml_language

    music = Path(music)
    found = musicxml_language(music)
    language = (language or (found.code if found else None) or "it").lower()
    score, _ = load_score(music, 1, language, use_cache, strict=False)
    loaded = actors if isinstance(actors, ActorCache) else ActorCache(actors or {})
    cast, names = [], {}
    parts = list(score.vocal[:2])
    if len(parts) == 2:
        def median(p):
            pitches = sorted(n.pitch for n in p.notes)
            return pitches[len(pitches) // 2]
        parts.sort(key=median)
    for i, actor in enumerate(("giggio", "valquiria")):
        definition = loaded.load(actor)
        names[actor] = definition.name
        part = parts[i].name if i < len(parts) else None
        cast.append(CastMember(actor, part, x=(-0.65 if i == 0 else 0.65), facing=(15 if i == 0 else -15)))
    return Performance(str(music), music.resolve().parent, music, score.title, language, 1, None, "add", 0.1,
                       "hold", "stretch", 1.8, None, Breath(), tuple(cast), (), MappingProxyType(names))


def check_performance_file(path: Path, actor: str | None = None) -> None:
    """``aria check`` on a performance file, or on a MusicXML file (it must
    have something to sing); the actor option does not apply."""
    if path.suffix.lower() in MUSICXML_SUFFIXES:
        from aria.intelligence.score.musicxml import load_musicxml
        load_musicxml(path)
        return
    load_performance(path)
