"""The basic library of expressions (thesis Tabela 3.1, SPEC §1)."""

from __future__ import annotations

from collections.abc import Iterable

# Seed numbering 1..17; the order is part of every CSV and vector we write.
BASIC_CHANNELS: tuple[str, ...] = (
    "ahh", "ohh",
    "doubt_left", "doubt_right",
    "smile_left", "smile_right",
    "blink_left", "blink_right",
    "brow_left", "brow_right",
    "lid_left", "lid_right",
    "eyes_vertical", "eyes_horizontal",
    "head_x", "head_y", "head_z",
)


class ChannelSet:
    """An ordered, immutable list of channel names: the 17 canonical ones first,
    then the basic expressions an actor adds (a tongue, cheeks)."""

    __slots__ = ("names", "_index")

    def __init__(self, extras: Iterable[str] = ()):
        names = list(BASIC_CHANNELS)
        for name in extras:
            if name not in names:
                names.append(name)
        self.names: tuple[str, ...] = tuple(names)
        self._index = {n: i for i, n in enumerate(self.names)}

    @property
    def extras(self) -> tuple[str, ...]:
        return self.names[len(BASIC_CHANNELS):]

    def index(self, name: str) -> int:
        return self._index[name]

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return len(self.names)

    def __iter__(self):
        return iter(self.names)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ChannelSet) and other.names == self.names

    def __hash__(self) -> int:
        return hash(self.names)

    def __repr__(self) -> str:
        return f"ChannelSet(extras={self.extras!r})"
