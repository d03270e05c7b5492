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

from aria.errors import FileError, Problem
from aria.paths import PROJECT_ROOT
from aria.tomlfile import TomlDocument

if TYPE_CHECKING:
    from aria.intelligence.conductor.follower import FollowerSettings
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

    def singers(self) -> tuple[CastMember, ...]:
        return tuple(c for c in self.cast if c.part is not None)

    def follower_settings(self, **overrides: Any) -> "FollowerSettings":
        """The conductor's settings this performance asks for (anticipation,
        what happens when the beats stop), for
        :class:`aria.intelligence.conductor.session.Conductor`."""
        from aria.intelligence.conductor.follower import FollowerSettings
        settings: dict[str, Any] = {"anticipation": self.anticipation, "on_stop": self.when_beats_stop}
        settings.update(overrides)          # a command line's --anticipation wins over the file
        return FollowerSettings(**settings)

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


class _Reader:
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


def parse_at(text: str) -> tuple[int, float, int]:
    """``"17:1"``, ``"17:2.5"``, ``"23:1@2"`` → (bar, beat, pass)."""
    m = _AT.match(text)
    if not m:
        raise ValueError(f"at must look like \"bar:beat\" (e.g. \"17:1\", \"9:2.5\", \"23:1@2\"), not {text!r}")
    return int(m.group(1)), float(m.group(2)), int(m.group(3) or 1)


def load_performance(path: str | Path, actors: dict | None = None, use_cache: bool = True) -> Performance:
    """Read and validate a performance file against its score and actors.

    ``actors`` maps cast actor names to loaded
    :class:`~aria.actor.ActorDefinition` (loaded here when missing)."""
    from aria.actor import load_actor
    from aria.intelligence.score.cache import load_score

    path = Path(path)
    doc = TomlDocument.load(path)
    problems: list[Problem] = []
    top = _Reader(doc, problems, None, doc.data)
    for key, value in doc.data.items():
        if key in _SECTIONS:
            if not isinstance(value, dict):
                top.problem(key, f"{key} must be a table ([{key}])")
        elif key not in ("cast", "cue"):
            top.problem(key, f"unknown section {key!r} (expected [score], [timing], [breath], [[cast]], [[cue]])")
    sections = {name: _Reader(doc, problems, name, doc.data.get(name) if isinstance(doc.data.get(name), dict)
                              else {}) for name in _SECTIONS}
    for name, reader in sections.items():
        reader.unknown(_SECTIONS[name], f"[{name}]")

    sc, tm, br = sections["score"], sections["timing"], sections["breath"]
    folder = path.resolve().parent
    music_name = sc.text("music")
    music: Path | None = None
    if music_name is None:
        problems.append(Problem(str(path), sc.line() if "score" in doc.data else 1,
                                "[score] needs music = \"FILE.mxl\" (the MusicXML of the piece)"))
    else:
        music = (folder / music_name)
        if not music.is_file():
            sc.problem("music", f"music file {music_name!r} not found beside the performance file")
            music = None
        elif music.suffix.lower() not in MUSICXML_SUFFIXES:
            sc.problem("music", f"music must be MusicXML ({', '.join(MUSICXML_SUFFIXES)}), not {music.suffix!r}")
            music = None
    midi_name = sc.text("midi")
    midi = None
    if midi_name is not None:
        midi = folder / midi_name
        if not midi.is_file():
            sc.problem("midi", f"MIDI file {midi_name!r} not found beside the performance file")
            midi = None
    midi_mode = sc.text("midi_mode", "add", ("add", "replace"))
    sources = sc.text("sources")
    if sources is not None and not (folder / sources).is_file():
        sc.problem("sources", f"sources file {sources!r} not found beside the performance file")
    verse = int(sc.number("verse", 1, 1, 99, integer=True))
    language = sc.text("language")
    anticipation = tm.number("anticipation", 0.1, 0.0, 0.5)
    when_stop = tm.text("when_beats_stop", "hold", ("hold", "continue"))
    fermata = tm.text("fermata", "stretch", ("hold", "stretch", "ignore"))
    stretch = tm.number("fermata_stretch", 1.8, 1.0, 8.0)
    tempo = tm.number("tempo", None, 20.0, 300.0)
    breath = Breath(br.text("group", "Cabeca"), br.text("action", "curvar"), br.number("intensity", -0.25, -5, 5),
                    br.number("beats", 1.0, 0.0, 8.0), br.flag("mouth", True))

    # the score (only when the file names one that exists)
    score = tracks = None
    if language is None and music is not None:
        from aria.intelligence.score.language import musicxml_language
        found = musicxml_language(music)
        language = found.code if found else None
    language = (language or "it").lower()
    if music is not None:
        try:
            score, tracks = load_score(music, verse=verse, language=language, use_cache=use_cache)
        except FileError as exc:
            problems.extend(exc.problems)

    # the cast
    cast_data = doc.data.get("cast", [])
    cast: list[CastMember] = []
    loaded: dict[str, Any] = dict(actors or {})
    names: dict[str, str] = {}
    if not isinstance(cast_data, list) or not cast_data:
        problems.append(Problem(str(path), 1, "a performance needs at least one [[cast]] entry (actor = …)"))
        cast_data = cast_data if isinstance(cast_data, list) else []
    sung_parts: dict[str, int] = {}
    for i, entry in enumerate(cast_data):
        r = _Reader(doc, problems, "cast", entry if isinstance(entry, dict) else {}, i)
        r.unknown(_CAST_KEYS, "[[cast]]")
        actor = r.text("actor")
        if actor is None:
            r.problem(None, "[[cast]] needs actor = \"NAME\"")
            continue
        if actor not in loaded:
            try:
                loaded[actor] = load_actor(actor)
            except FileError as exc:
                r.problem("actor", f"actor {actor!r}: {exc.problems[0].message}")
                continue
        definition = loaded[actor]
        if definition.name in names.values():
            r.problem("actor", f"actor {actor!r} is cast twice")
            continue
        names[actor] = definition.name
        raw_part = entry.get("part")
        part: str | None = None
        if raw_part is not None and raw_part != "none":
            if isinstance(raw_part, bool) or not isinstance(raw_part, (str, int)):
                r.problem("part", f"part must be a vocal part's name, id or number, or \"none\", not {raw_part!r}")
            elif score is not None:
                try:
                    part = score.part(raw_part).name
                except KeyError as exc:
                    r.problem("part", str(exc.args[0]))
                else:
                    if part in sung_parts:
                        r.problem("part", f"part {part!r} is already sung by cast entry {sung_parts[part] + 1}")
                    sung_parts[part] = i
            else:
                part = str(raw_part)
        group = r.text("lipsync_group", "Labial")
        if part is not None and definition.actions.group(group) is None:
            r.problem("lipsync_group", f"actor {definition.name} has no action group {group!r} for lip-sync")
        cast.append(CastMember(actor, part, r.number("x", 0.0, -20, 20), r.number("z", 0.0, -20, 20),
                               r.number("facing", 0.0, -180, 180), group,
                               r.text("lipsync_mode", "add", ("add", "over")), r.line()))

    by_name = {**{k.casefold(): v for k, v in names.items()}, **{v.casefold(): v for v in names.values()}}
    definitions = {names[k]: loaded[k] for k in names}
    if breath.beats and cast:
        for member in cast:
            d = definitions.get(names.get(member.actor, ""))
            if member.part is not None and d is not None:
                g = d.actions.group(breath.group)
                if g is None or g.action(breath.action) is None:
                    br.problem("action" if "breath" in doc.data else None,
                               f"actor {d.name} has no breath action {breath.group}/{breath.action}")

    # the cues
    cue_data = doc.data.get("cue", [])
    cues: list[Cue] = []
    if not isinstance(cue_data, list):
        top.problem("cue", "cues are [[cue]] tables")
        cue_data = []
    clip_names: dict[str, tuple[str, ...] | None] = {}
    for i, entry in enumerate(cue_data):
        r = _Reader(doc, problems, "cue", entry if isinstance(entry, dict) else {}, i)
        cue = _cue(r, score, by_name, definitions, clip_names)
        if cue is not None:
            cues.append(cue)
    if problems:
        raise FileError(sorted(problems, key=lambda p: p.line))
    assert music is not None and score is not None
    cues.sort(key=lambda c: (c.beat, c.line))
    return Performance(str(path), folder, music, sc.text("title") or score.title, language, verse, midi,
                       midi_mode, anticipation, when_stop, fermata, stretch, tempo, breath, tuple(cast),
                       tuple(cues), MappingProxyType(names), sources or "")


def _clips(definition, cache: dict) -> tuple[str, ...] | None:
    """The actor's body clips, None when its model cannot be read here (a
    missing asset is the stage's problem, not the performance file's)."""
    if definition.name not in cache:
        try:
            from aria.stage.clips import load_actor_clips
            cache[definition.name] = tuple(load_actor_clips(definition))
        except Exception:
            cache[definition.name] = None
    return cache[definition.name]


def _cue(r: _Reader, score, by_name: dict, definitions: dict, clip_cache: dict) -> Cue | None:
    r.unknown(_CUE_KEYS, "[[cue]]")
    at = r.text("at")
    if at is None:
        r.problem(None, "[[cue]] needs at = \"bar:beat\"")
        return None
    try:
        bar, beat_in_bar, occurrence = parse_at(at)
    except ValueError as exc:
        r.problem("at", str(exc))
        return None
    beat = 0.0
    if score is not None:
        try:
            beat = score.beat_of(bar, beat_in_bar, occurrence)
        except KeyError as exc:
            r.problem("at", f"at {at!r}: {exc.args[0]}")
            return None
    kinds = [k for k in ("action", "animation", "camera", "transparency", "stop") if k in r.data]
    if len(kinds) != 1:
        r.problem(None, "a [[cue]] does one thing: action, animation, camera, transparency or stop "
                        f"({'none' if not kinds else ' and '.join(kinds)} given)")
        return None
    kind = kinds[0]
    for key in r.data:
        if key in _CUE_KEYS and key not in _CUE_KIND_KEYS[kind]:
            r.problem(key, f"{key} does not apply to a{'n' if kind[0] in 'aeiou' else ''} {kind} cue")
    if kind == "camera":
        name = r.text("camera")
        if not name:
            return None
        cameras = ["stage", "wide", "close"] + [f"face:{n}" for n in sorted(set(by_name.values()))]
        if name not in cameras:
            r.problem("camera", f"no camera {name!r} (cameras: {', '.join(cameras)})")
            return None
        return Cue(at, beat, "camera", None, name, line=r.line("camera"))
    actor_text = r.text("actor")
    if actor_text is None:
        r.problem(None, f"a {kind} cue needs actor = \"NAME\"")
        return None
    actor = by_name.get(actor_text.casefold())
    if actor is None:
        r.problem("actor", f"actor {actor_text!r} is not in the cast ({', '.join(sorted(set(by_name.values()))) or 'empty'})")
        return None
    d = definitions[actor]
    group = r.text("group")
    if kind == "action":
        name = r.text("action")
        if not name:
            return None
        if group is not None:
            g = d.actions.group(group)
            if g is None:
                r.problem("group", f"actor {actor} has no action group {group!r}")
                return None
            if g.action(name) is None:
                r.problem("action", f"group {group} of {actor} has no action {name!r} "
                                    f"(has: {', '.join(g.action_names)})")
                return None
        else:
            owners = [g.name for g in d.actions.groups if g.action(name) is not None]
            if not owners:
                r.problem("action", f"actor {actor} has no action {name!r}")
                return None
            if len(owners) > 1:
                r.problem("action", f"action {name!r} is in groups {' and '.join(owners)} of {actor}: "
                                    f"say which with group = \"…\"")
                return None
            group = owners[0]
        times = {k: r.number(k, None, 0.0, 3600.0) for k in ("time_in", "time_dur", "time_out")}
        beats = r.number("beats", None, 0.0, 1000.0)
        if beats is not None and times["time_dur"] is not None:
            r.problem("beats", "give beats or time_dur, not both")
        length = None
        if beats is not None:
            unit = score.bar(bar, occurrence).beat_unit if score is not None else 1.0
            length = beats * unit
        return Cue(at, beat, "action", actor, name, group, r.number("intensity", 1.0, -5.0, 5.0),
                   times["time_in"], times["time_dur"], times["time_out"], beats, length, line=r.line("action"))
    if kind == "animation":
        name = r.text("animation")
        if not name:
            return None
        known = _clips(d, clip_cache)
        if known is not None and name not in known:
            r.problem("animation", f"actor {actor} has no body animation {name!r} (has: {', '.join(known) or 'none'})")
            return None
        return Cue(at, beat, "animation", actor, name, time_scale=r.number("time_scale", 1.0, 0.05, 20.0),
                   line=r.line("animation"))
    if kind == "transparency":
        value = r.number("transparency", 0.0, 0.0, 1.0)
        if group is None:
            r.problem(None, "a transparency cue needs group = \"…\"")
            return None
        if d.actions.group(group) is None:
            r.problem("group", f"actor {actor} has no action group {group!r}")
            return None
        return Cue(at, beat, "transparency", actor, group, group, value=value, line=r.line("transparency"))
    # stop: a group's running action falls out
    name = r.text("stop")
    if not name:
        return None
    if d.actions.group(name) is None:
        r.problem("stop", f"actor {actor} has no action group {name!r} to stop")
        return None
    return Cue(at, beat, "stop", actor, name, name, line=r.line("stop"))


def default_performance(music: str | Path, actors: dict | None = None, language: str | None = None,
                        use_cache: bool = True) -> Performance:
    """A performance for a bare MusicXML file, no cues: one vocal part is
    Giggio's; of two, the lower (by median pitch) is Giggio's, the tenor, and
    the higher Valquiria's, the soprano; they stand side by side."""
    from aria.actor import load_actor
    from aria.intelligence.score.cache import load_score
    from aria.intelligence.score.language import musicxml_language

    music = Path(music)
    found = musicxml_language(music)
    language = (language or (found.code if found else None) or "it").lower()
    score, _ = load_score(music, 1, language, use_cache, strict=False)
    loaded = dict(actors or {})
    cast, names = [], {}
    parts = list(score.vocal[:2])
    if len(parts) == 2:
        def median(p):
            pitches = sorted(n.pitch for n in p.notes)
            return pitches[len(pitches) // 2]
        parts.sort(key=median)
    for i, actor in enumerate(("giggio", "valquiria")):
        definition = loaded.get(actor) or load_actor(actor)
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
