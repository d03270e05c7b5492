"""Actor folders: ``actors/<name>/actor.toml`` (node tree and micro-expressions),
the created expressions and the action file it names. Loading is all or
nothing: a mistake anywhere is reported as ``path:line: message``."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from aria.actions.actionfile import ActionFile, load_action_file
from aria.errors import FileError, Problem
from aria.expressions.created import ExpressionTable
from aria.expressions.library import ChannelSet
from aria.expressions.rig import LIMIT_FIELDS, Limit, MicroExpression, Node, Rig
from aria.expressions.vrm import parse_vrm_table
from aria.paths import PROJECT_ROOT
from aria.tomlfile import TomlDocument, reject_unknown_keys

ACTOR_FILE = "actor.toml"

_TOP_KEYS = {"name", "voice", "expressions", "actions", "model", "animation_default", "extra_channels",
             "node", "micro", "limit", "clips", "singing", "vrm", "humanoid", "clips_from"}
_NODE_KEYS = {"name", "parent", "translation", "rotation", "scale"}
_MICRO_KEYS = {"expression", "object", "translation", "rotation_x", "rotation_y", "rotation_z", "rotation",
               "scale", "morph", "index", "morph_target", "weight"}
_LIMIT_KEYS = {"object", "morph_target", "weight"} | set(LIMIT_FIELDS)


@dataclass(frozen=True)
class ActorDefinition:
    """Everything loaded from one actor folder; immutable."""

    name: str
    folder: Path
    voice: str
    channels: ChannelSet
    rig: Rig
    expressions: ExpressionTable
    actions: ActionFile
    expressions_path: Path
    actions_path: Path
    model_path: Path | None
    animation_default: str | None
    data: dict[str, Any]   # the parsed actor.toml, for later layers (clips, stage)
    singing: Any = None    # the singing voice (aria.voice.types.VoiceType) from [singing] over the voice's preset


def find_actor_folder(actor: str | Path) -> Path:
    """ACTOR is a folder path, or a name under ``./actors`` or the project's ``actors/``."""
    path = Path(actor)
    candidates = [path] if path.is_dir() else []
    if not candidates and len(path.parts) == 1:
        candidates = [p for p in (Path.cwd() / "actors" / str(actor), PROJECT_ROOT / "actors" / str(actor))
                      if p.is_dir()]
    for candidate in candidates:
        if (candidate / ACTOR_FILE).is_file():
            return candidate
    raise FileError.single(path / ACTOR_FILE if path.is_dir() else path, 0,
                           "no such actor (expected a folder with actor.toml, or a name under actors/)")


def _vector(value: Any, size: int, what: str) -> tuple[float, ...]:
    if (not isinstance(value, list) or len(value) != size
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise ValueError(f"{what} must be a list of {size} numbers")
    return tuple(float(v) for v in value)


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{what} must be a number")
    return float(value)


def parse_rig(doc: TomlDocument) -> tuple[ChannelSet, Rig]:
    """The node tree and micro-expressions of an ``actor.toml``."""
    data = doc.data
    problems: list[Problem] = []

    def problem(line: int, message: str) -> None:
        problems.append(Problem(doc.path, line, message))

    problems += [Problem(doc.path, doc.line_of(key), f"unknown field {key!r}") for key in data if key not in _TOP_KEYS]
    extras = data.get("extra_channels", [])
    if not isinstance(extras, list) or not all(isinstance(e, str) and e for e in extras):
        problem(doc.line_of("extra_channels"), "extra_channels must be a list of names")
        extras = []
    channels = ChannelSet(extras)

    nodes: list[Node] = []
    for i, entry in enumerate(data.get("node", [])):
        line = doc.line_of("name", "node", i)
        try:
            reject_unknown_keys(entry, _NODE_KEYS, "node")
            if not isinstance(entry.get("name"), str) or not entry["name"]:
                raise ValueError("node needs a name")
            parent = entry.get("parent") or None
            if parent is not None and not isinstance(parent, str):
                raise ValueError("parent must be a node name")
            nodes.append(Node(entry["name"], parent,
                              _vector(entry.get("translation", [0, 0, 0]), 3, "translation"),
                              _vector(entry.get("rotation", [0, 0, 0, 1]), 4, "rotation (quaternion x y z w)"),
                              _vector(entry.get("scale", [1, 1, 1]), 3, "scale")))
        except ValueError as exc:
            problem(line, str(exc))
    names = {n.name for n in nodes}
    for i, n in enumerate(nodes):
        if n.parent is not None and n.parent not in names:
            problem(doc.line_of("parent", "node", i), f"node {n.name!r}: unknown parent {n.parent!r}")
    if not nodes:
        problem(1, "an actor needs at least one [[node]]")

    micro: list[MicroExpression] = []
    for i, entry in enumerate(data.get("micro", [])):
        line = doc.line_of("expression", "micro", i)
        try:
            reject_unknown_keys(entry, _MICRO_KEYS, "micro-expression")
            expression, obj = entry.get("expression"), entry.get("object")
            if expression not in channels:
                raise ValueError(f"micro-expression for unknown basic expression {expression!r}")
            if obj not in names:
                raise ValueError(f"micro-expression {expression!r}: unknown node {obj!r}")
            morph = entry.get("morph", [])
            if not isinstance(morph, list):
                raise ValueError("morph must be a list of [dx, dy, dz] displacements")
            index = entry.get("index", [])
            if not isinstance(index, list) or not all(isinstance(v, int) and v >= 0 for v in index):
                raise ValueError("index must be a list of vertex numbers")
            if index and len(index) != len(morph):
                raise ValueError(f"{len(morph)} displacements for {len(index)} indices")
            rotation = entry.get("rotation")
            micro.append(MicroExpression(
                expression, obj,
                translation=_vector(entry["translation"], 3, "translation") if "translation" in entry else None,
                rotation_x=_number(entry["rotation_x"], "rotation_x") if "rotation_x" in entry else None,
                rotation_y=_number(entry["rotation_y"], "rotation_y") if "rotation_y" in entry else None,
                rotation_z=_number(entry["rotation_z"], "rotation_z") if "rotation_z" in entry else None,
                axis_rotation=_vector(rotation, 4, "rotation (axis x y z, angle)") if rotation is not None else None,
                scale=_vector(entry["scale"], 3, "scale") if "scale" in entry else None,
                morph=tuple(_vector(d, 3, "each morph displacement") for d in morph),
                index=tuple(index),
                morph_target=entry.get("morph_target"),
                target_weight=_number(entry.get("weight", 1.0), "weight")))
        except ValueError as exc:
            problem(line, str(exc))
    limits = _parse_limits(doc, names, problem)
    layer, vrm_problems = parse_vrm_table(doc, channels, frozenset(names))
    problems += vrm_problems
    if problems:
        raise FileError(problems)
    try:
        return channels, Rig(channels, tuple(nodes), tuple(micro), limits, layer)
    except ValueError as exc:
        raise FileError.single(doc.path, 1, str(exc)) from None


def _parse_limits(doc: TomlDocument, names: set[str], problem) -> tuple[Limit, ...]:
    """``[[limit]]`` tables: ``object`` and one of rotation_x/y/z = [low, high],
    or ``morph_target`` and ``weight`` = [low, high] (docs/actors.md)."""
    limits: list[Limit] = []
    for i, entry in enumerate(doc.data.get("limit", [])):
        line = doc.line_of("object", "limit", i)
        try:
            reject_unknown_keys(entry, _LIMIT_KEYS, "limit")
            obj = entry.get("object")
            if obj not in names:
                raise ValueError(f"limit: unknown node {obj!r}")
            fields = [f for f in LIMIT_FIELDS if f in entry] + (["weight"] if "morph_target" in entry else [])
            if len(fields) != 1:
                raise ValueError("a limit names one of rotation_x, rotation_y, rotation_z, or morph_target and weight")
            low, high = _vector(entry.get(fields[0]), 2, f"{fields[0]} (low, high)")
            if low > high:
                raise ValueError(f"{fields[0]}: low {low} is above high {high}")
            limits.append(Limit(obj, fields[0], low, high, entry.get("morph_target")))
        except ValueError as exc:
            problem(line, str(exc))
    return tuple(limits)


def load_actor(actor: str | Path, actions_path: str | Path | None = None) -> ActorDefinition:
    """Load an actor folder (and optionally another action file in place of its own)."""
    folder = find_actor_folder(actor)
    doc = TomlDocument.load(folder / ACTOR_FILE)
    channels, rig = parse_rig(doc)
    data = doc.data
    name = data.get("name", folder.name)
    expressions_path = folder / data.get("expressions", "expressions.toml")
    expressions = (ExpressionTable.load(expressions_path, channels) if expressions_path.exists()
                   else ExpressionTable(channels))
    actions_file = Path(actions_path) if actions_path is not None else folder / data.get("actions", "actions.txt")
    actions = load_action_file(actions_file, lambda e: expressions.resolve(e) is not None)
    model = data.get("model")
    from aria.voice.types import parse_singing
    singing = parse_singing(data.get("singing"), str(data.get("voice", "")), doc.path,
                            lambda key: doc.line_of(key, "singing") if key != "singing" else doc.line_of(key))
    return ActorDefinition(
        name=str(name), folder=folder, voice=str(data.get("voice", "")), channels=channels, rig=rig,
        expressions=expressions, actions=actions, expressions_path=expressions_path, actions_path=actions_file,
        model_path=folder / model if model else None, animation_default=data.get("animation_default"), data=data,
        singing=singing)


def reload_actions(actor: ActorDefinition) -> ActorDefinition:
    """Read the actor's action file again. Returns a new definition with the new
    actions; on any mistake raises :class:`FileError` and the caller keeps the old
    one (hand it to ``Compositor.replace_actions`` only on success)."""
    actions = load_action_file(actor.actions_path, lambda e: actor.expressions.resolve(e) is not None)
    return replace(actor, actions=actions)


class ActorCache(dict):
    """Actors by the name a file casts them with (a folder name or a path),
    each loaded once however many loaders ask: a performance file, its cast,
    the production that puts them on stage. A dict, so a caller may hand in
    actors it loaded already."""

    def load(self, name: str) -> ActorDefinition:
        """The actor ``name`` (``FileError`` when it cannot be loaded)."""
        definition = self.get(name)
        if definition is None:
            definition = self[name] = load_actor(name)
        return definition
