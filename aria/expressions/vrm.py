"""VRM expressions between the basic library and the morph targets.

An imported VRM avatar has no micro-expressions of its own: its faces are
*expressions* (``aa``, ``blink``, ``happy``, …), each a set of morph-target
binds, with rules the linear rig cannot express — an expression may be
binary (on or off), and one may block or damp the blink, lookAt or mouth
expressions while it shows (``overrideBlink`` etc., VRM 1.0). So an actor's
``[vrm]`` table drives expressions from channels, one side of a channel at a
time (a smile up is ``happy``, down is ``sad``), and this layer turns the
channel vector into morph weights: drive → clamp to [0, 1] → binary →
overrides → binds. Vectorised over leading axes like :meth:`Rig.pose`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aria.expressions.library import ChannelSet

OVERRIDES = ("none", "block", "blend")
BLINKS = ("blink", "blinkLeft", "blinkRight")
LOOKS = ("lookUp", "lookDown", "lookLeft", "lookRight")
MOUTHS = ("aa", "ih", "ou", "ee", "oh")
SIDES = ("positive", "negative", "both")


@dataclass(frozen=True)
class Expression:
    """One VRM expression: morph binds (node, target, weight 0–1) and its rules."""

    name: str
    binds: tuple[tuple[str, str, float], ...]
    binary: bool = False
    override_blink: str = "none"
    override_look_at: str = "none"
    override_mouth: str = "none"


@dataclass(frozen=True)
class Drive:
    """``channel`` at intensity w shows ``expression`` at ``weight`` × w (one side of w)."""

    channel: str
    expression: str
    weight: float = 1.0
    side: str = "positive"


class ExpressionLayer:
    """Channels → VRM expression weights → morph weights (compiled once)."""

    def __init__(self, channels: ChannelSet, expressions: tuple[Expression, ...], drives: tuple[Drive, ...]):
        self.expressions = expressions
        self.names = tuple(e.name for e in expressions)
        index = {n: i for i, n in enumerate(self.names)}
        shape = (len(channels), len(expressions))
        self._positive, self._negative = np.zeros(shape), np.zeros(shape)
        for drive in drives:
            if drive.channel not in channels:
                raise ValueError(f"vrm drive for unknown channel {drive.channel!r}")
            if drive.expression not in index:
                raise ValueError(f"vrm drive for unknown expression {drive.expression!r}")
            if drive.side not in SIDES:
                raise ValueError(f"vrm drive side must be one of {', '.join(SIDES)}")
            c, e = channels.index(drive.channel), index[drive.expression]
            if drive.side in ("positive", "both"):
                self._positive[c, e] += drive.weight
            if drive.side in ("negative", "both"):
                self._negative[c, e] += drive.weight if drive.side == "negative" else -drive.weight
        targets: list[tuple[str, str]] = []
        for e in expressions:
            for node, target, _ in e.binds:
                if (node, target) not in targets:
                    targets.append((node, target))
        self.morph_targets = tuple(targets)
        self._binds = np.zeros((len(expressions), len(targets)))
        for i, e in enumerate(expressions):
            for node, target, weight in e.binds:
                self._binds[i, targets.index((node, target))] += weight
        self._binary = np.array([e.binary for e in expressions], dtype=bool)
        self._groups = [(np.array([n in group for n in self.names], dtype=bool),
                         [e.__getattribute__(rule) for e in expressions])
                        for group, rule in ((BLINKS, "override_blink"), (LOOKS, "override_look_at"),
                                            (MOUTHS, "override_mouth"))]

    def expression_weights(self, vector: np.ndarray) -> np.ndarray:
        """(..., expressions) weights in [0, 1] after the binary and override rules."""
        v = np.asarray(vector, dtype=float)
        weights = np.clip(np.maximum(v, 0.0) @ self._positive + np.maximum(-v, 0.0) @ self._negative, 0.0, 1.0)
        weights = np.where(self._binary, (weights > 0.5).astype(float), weights)
        for members, rules in self._groups:
            factor = np.ones(weights.shape[:-1])
            for i, rule in enumerate(rules):
                if rule == "block":
                    factor = factor * (weights[..., i] <= 0.0)
                elif rule == "blend":
                    factor = factor * (1.0 - weights[..., i])
            weights = np.where(members, weights * factor[..., None], weights)
        return weights

    def morph_weights(self, vector: np.ndarray) -> np.ndarray:
        """(..., morph_targets) weights for the channel vector."""
        return self.expression_weights(vector) @ self._binds


_EXPRESSION_KEYS = {"name", "binds", "binary", "override_blink", "override_look_at", "override_mouth"}
_DRIVE_KEYS = {"channel", "expression", "weight", "side"}
VRM_KEYS = {"version", "look_at", "expression", "drive", "spring"}


def _expression(entry: dict) -> Expression:
    from aria.tomlfile import reject_unknown_keys
    reject_unknown_keys(entry, _EXPRESSION_KEYS, "vrm expression")
    name = entry.get("name")
    if not isinstance(name, str) or not name:
        raise ValueError("a vrm expression needs a name")
    binds = entry.get("binds", [])
    if not isinstance(binds, list) or not all(
            isinstance(b, list) and len(b) == 3 and isinstance(b[0], str) and isinstance(b[1], str)
            and isinstance(b[2], (int, float)) and not isinstance(b[2], bool) and 0 <= b[2] <= 1 for b in binds):
        raise ValueError(f"vrm expression {name!r}: binds must be [node, morph target, weight 0–1] lists")
    rules = {}
    for key in ("override_blink", "override_look_at", "override_mouth"):
        rules[key] = entry.get(key, "none")
        if rules[key] not in OVERRIDES:
            raise ValueError(f"vrm expression {name!r}: {key} must be one of {', '.join(OVERRIDES)}")
    return Expression(name, tuple((b[0], b[1], float(b[2])) for b in binds), bool(entry.get("binary", False)),
                      **rules)


def _drive(entry: dict) -> Drive:
    from aria.tomlfile import reject_unknown_keys
    reject_unknown_keys(entry, _DRIVE_KEYS, "vrm drive")
    weight = entry.get("weight", 1.0)
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not -10 <= weight <= 10:
        raise ValueError("vrm drive weight must be a number from -10 to 10")
    return Drive(str(entry.get("channel")), str(entry.get("expression")), float(weight),
                 str(entry.get("side", "positive")))


def _spring(entry: dict, nodes: frozenset[str]) -> None:
    from aria.tomlfile import reject_unknown_keys
    reject_unknown_keys(entry, {"joints", "stiffness", "gravity", "drag"}, "vrm spring")
    joints = entry.get("joints")
    if not isinstance(joints, list) or len(joints) < 2 or not all(isinstance(j, str) for j in joints):
        raise ValueError("a vrm spring needs joints = [node, …], two or more, root first")
    unknown = [j for j in joints if j not in nodes]
    if unknown:
        raise ValueError(f"vrm spring: unknown node {unknown[0]!r}")
    for key, high in (("stiffness", 100.0), ("gravity", 100.0), ("drag", 1.0)):
        value = entry.get(key, 0.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= high:
            raise ValueError(f"vrm spring {key} must be a number from 0 to {high:g}")


def parse_vrm_table(doc, channels: ChannelSet, nodes: frozenset[str] = frozenset()
                    ) -> tuple[ExpressionLayer | None, list]:
    """The ``[vrm]`` table of an actor.toml (a TomlDocument): its layer, and
    the problems found (``aria.errors.Problem``), all at once (``nodes``: the
    rig's node names, which the spring chains must use)."""
    from aria.errors import Problem
    table = doc.data.get("vrm")
    if table is None:
        return None, []
    if not isinstance(table, dict):
        return None, [Problem(doc.path, doc.line_of("vrm"), "vrm must be a table")]
    problems = [Problem(doc.path, doc.line_of(key, "vrm"), f"unknown field {key!r} in [vrm]")
                for key in table if key not in VRM_KEYS]
    expressions, drives = [], []
    for kind, parse, out in (("expression", _expression, expressions), ("drive", _drive, drives)):
        for i, entry in enumerate(table.get(kind, [])):
            try:
                out.append(parse(entry))
            except ValueError as exc:
                problems.append(Problem(doc.path, doc.line_of("name" if kind == "expression" else "channel",
                                                              f"vrm.{kind}", i), str(exc)))
    for i, entry in enumerate(table.get("spring", [])):
        try:
            _spring(entry, nodes)
        except ValueError as exc:
            problems.append(Problem(doc.path, doc.line_of("joints", "vrm.spring", i), str(exc)))
    if problems:
        return None, problems
    try:
        return ExpressionLayer(channels, tuple(expressions), tuple(drives)), []
    except ValueError as exc:
        return None, [Problem(doc.path, doc.line_of("vrm"), str(exc))]
