"""Created expressions (thesis 3.2.2, 4.3.3): named weight vectors over the
basic library, combined by a plain weighted sum."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from aria.errors import FileError, Problem
from aria.expressions.library import ChannelSet
from aria.tomlfile import TomlDocument, dumps, write_atomically


@dataclass(frozen=True)
class CreatedExpression:
    """A weight per basic-library channel; any real weight (extrapolation)."""

    name: str
    weights: Mapping[str, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "weights", MappingProxyType(dict(self.weights)))

    def vector(self, channels: ChannelSet) -> np.ndarray:
        out = np.zeros(len(channels))
        for channel, weight in self.weights.items():
            out[channels.index(channel)] += weight
        return out


def combine(parts: Iterable[tuple[CreatedExpression, float]], channels: ChannelSet) -> np.ndarray:
    """Weighted sum of created expressions as a basic-library vector; being a
    sum, the order of ``parts`` never matters."""
    total = np.zeros(len(channels))
    for expression, intensity in parts:
        total += intensity * expression.vector(channels)
    return total


class ExpressionTable(Mapping[str, CreatedExpression]):
    """An actor's created expressions, immutable once loaded. ``aliases`` give
    another name to an expression (English twins of the thesis' names)."""

    def __init__(self, channels: ChannelSet, expressions: Iterable[CreatedExpression] = (),
                 aliases: Mapping[str, str] | None = None):
        self.channels = channels
        self._items: dict[str, CreatedExpression] = {}
        for expression in expressions:
            unknown = [c for c in expression.weights if c not in channels]
            if unknown:
                raise ValueError(f"expression {expression.name!r}: unknown channel {unknown[0]!r}")
            self._items[expression.name] = expression
        self.aliases: Mapping[str, str] = MappingProxyType(dict(aliases or {}))
        for alias, target in self.aliases.items():
            if target not in self._items:
                raise ValueError(f"alias {alias!r} names unknown expression {target!r}")

    def __getitem__(self, name: str) -> CreatedExpression:
        if name in self._items:
            return self._items[name]
        target = self.aliases[name]
        return CreatedExpression(name, self._items[target].weights)

    def __iter__(self):
        yield from self._items
        yield from (a for a in self.aliases if a not in self._items)

    def __len__(self) -> int:
        return len(self._items) + sum(1 for a in self.aliases if a not in self._items)

    def resolve(self, name: str) -> CreatedExpression | None:
        """A micro-action's expression: a created expression of the actor, else a
        basic-library channel at weight 1, else None."""
        if name in self._items or name in self.aliases:
            return self[name]
        if name in self.channels:
            return CreatedExpression(name, {name: 1.0})
        return None

    def with_expression(self, expression: CreatedExpression) -> "ExpressionTable":
        items = dict(self._items)
        items[expression.name] = expression
        aliases = {a: t for a, t in self.aliases.items() if a != expression.name}
        return ExpressionTable(self.channels, items.values(), aliases)

    # -- files ------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path, channels: ChannelSet) -> "ExpressionTable":
        """Load ``[name]`` tables of ``channel = weight`` and top-level
        ``alias = "name"`` lines; any mistake rejects the file."""
        doc = TomlDocument.load(path)
        problems: list[Problem] = []
        expressions = []
        aliases: dict[str, str] = {}
        for name, table in doc.data.items():
            if isinstance(table, str):
                aliases[name] = table
                continue
            if not isinstance(table, dict):
                problems.append(Problem(doc.path, doc.line_of(name),
                                        f"{name!r} must be a table of channel = weight or the name of another expression"))
                continue
            weights = {}
            for channel, weight in table.items():
                line = doc.line_of(channel, name)
                if channel not in channels:
                    problems.append(Problem(doc.path, line, f"expression {name!r}: unknown channel {channel!r}"))
                elif isinstance(weight, bool) or not isinstance(weight, (int, float)) or not math.isfinite(weight):
                    problems.append(Problem(doc.path, line, f"expression {name!r}: weight of {channel!r} must be a number"))
                else:
                    weights[channel] = float(weight)
            expressions.append(CreatedExpression(name, weights))
        names = {e.name for e in expressions}
        for alias, target in aliases.items():
            if target not in names:
                problems.append(Problem(doc.path, doc.line_of(alias), f"alias {alias!r} names unknown expression {target!r}"))
        if problems:
            raise FileError(problems)
        return cls(channels, expressions, aliases)

    def save(self, path: str | Path) -> None:
        """Write every expression, atomically (temporary file + rename)."""
        data: dict = dict(self.aliases)
        data.update({name: {c: float(w) for c, w in e.weights.items()} for name, e in self._items.items()})
        write_atomically(path, "# Created expressions: name = { basic channel = weight }\n\n" + dumps(data))
