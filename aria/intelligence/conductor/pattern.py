"""The meter and the beat pattern a conductor draws in it (SPEC §6).

A conductor beating 2, 3, 4 or 6 does not make equal strokes: the
downbeat falls from the top of the pattern, the beats inside the bar from
a smaller rebound, the last beat of the bar rises to prepare the next
downbeat (:data:`STROKE_SHAPES`, the fall into each beat as a fraction of
the downbeat's). That is what tells a real beat from a rebound that dips
again (a doubling of the tempo) and a small inner beat from noise (a
halving): each place in the bar has its own stroke, so a bottom is judged
against the strokes this conductor made at the same place in earlier bars
(:class:`BarShape`), not against one size for all beats."""

from __future__ import annotations

import statistics
from collections import deque

# The fall into each beat of a bar as a fraction of the downbeat's
# (textbook patterns: the downbeat largest, the beat before it the rebound
# that prepares it).
STROKE_SHAPES: dict[int, tuple[float, ...]] = {
    1: (1.0,),
    2: (1.0, 0.6),
    3: (1.0, 0.55, 0.65),
    4: (1.0, 0.5, 0.55, 0.7),
    6: (1.0, 0.45, 0.45, 0.6, 0.45, 0.55),
}

MOST_BEATS = 12   # beats a bar may show (12/8 beaten in 12)


def meter_beats(meter: str | int) -> int:
    """Beats a conductor shows per bar: ``"2/4"`` → 2, ``"3/4"`` → 3,
    ``"6/8"`` → 6, ``4`` → 4."""
    if isinstance(meter, int) and not isinstance(meter, bool):
        top = meter
    else:
        try:
            top = int(str(meter).split("/")[0])
        except ValueError:
            raise ValueError(f"meter must look like 3/4, got {meter!r}") from None
    if not 1 <= top <= MOST_BEATS:
        raise ValueError(f"meter must look like 3/4 with 1 to {MOST_BEATS} beats, got {meter!r}")
    return top


def stroke_shape(beats: int) -> tuple[float, ...]:
    """The expected falls of a bar of ``beats`` (a meter not in the table:
    the downbeat and equal smaller strokes)."""
    return STROKE_SHAPES.get(beats, (1.0,) + (0.6,) * (beats - 1))


class BarShape:
    """The falls this conductor made at each place of the bar, learned as
    they beat: ``record(index, fall)`` for each beat (``index`` is the
    beat's number on the musical clock, so a missed beat keeps the places
    right), ``expected(index)`` the stroke a beat there usually has."""

    def __init__(self, beats: int, memory: int = 3):
        self.beats = beats
        self._falls = [deque(maxlen=memory) for _ in range(beats)]

    def record(self, index: int, fall: float) -> None:
        self._falls[index % self.beats].append(fall)

    def expected(self, index: int) -> float | None:
        """The median fall of the last beats at ``index``'s place in the bar
        (None until two were seen there)."""
        seen = self._falls[index % self.beats]
        return statistics.median(seen) if len(seen) >= 2 else None


def subdivision(start: float, end: float, set_aside: list[float], beats: int, shortest: float,
                tolerance: float = 0.12) -> int:
    """How many beats the interval from the beat at ``start`` to the one at
    ``end`` really held, judged from the bottoms set aside in between (too
    small to be beats on their own): ``k`` when ``k − 1`` of them lie at
    the ``k`` equal divisions of the interval (each within ``tolerance`` of
    a division), for ``k`` a divisor of the bar's ``beats`` (a conductor who
    was followed only on the downbeats, or on 1 and 3 of a 4), the largest
    such ``k`` whose beat is no shorter than ``shortest`` seconds; else 1.
    A rebound's dip comes early in the beat, never at its middle, so it
    does not pass for a subdivision."""
    span = end - start
    for k in sorted((d for d in range(2, beats + 1) if beats % d == 0), reverse=True):
        step = span / k
        if step < shortest:
            continue
        if all(any(abs(b - (start + j * step)) <= tolerance * step for b in set_aside) for j in range(1, k)):
            return k
    return 1
