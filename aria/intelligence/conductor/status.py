"""What the conductor should be told, frame by frame: is anyone being
followed, at what tempo, where in the score, by which baton — and the
baton's recent path with its ictuses, for the window's HUD.

Pure data and functions: :class:`BatonTrace` keeps the last seconds of
baton heights, :func:`conducting_status` reads a follower's beats and the
clock at one time. The window draws them (:mod:`aria.stage.conductor_hud`)."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from aria.intelligence.conductor.follower import Beat
from aria.intelligence.conductor.meter import BeatGrid, note_value_of
from aria.intelligence.devices.events import Event

TRACE_SECONDS = 2.5      # how much of the baton's path the HUD shows
LOST_PERIODS = 2.5       # no beat for this many beat periods: the conductor is lost (the music holds)
FLASH_SECONDS = 0.18     # a beat's flash fades over this long
HINT_WAITING = "waiting for the conductor - drag the mouse or tap the space bar"
HINT_HOVER = "hold the left button down and drag to conduct"
BATON_KINDS = frozenset({"sample", "tap", "beat", "clock", "tempo", "start"})
# a conducted beat's note value as the HUD writes it (its pixel font draws these), by quarter notes
BEAT_SIGNS = {4.0: "\U0001D15D", 3.0: "\U0001D15E.", 2.0: "\U0001D15E", 1.5: "\u2669.", 1.0: "\u2669",
              0.75: "\u266A.", 0.5: "\u266A", 0.25: "\U0001D161"}


class BatonTrace:
    """The last :data:`TRACE_SECONDS` of baton heights (metres), in time
    order, and which source moved last. Fed every device event; keeps samples."""

    def __init__(self, seconds: float = TRACE_SECONDS):
        self.seconds = seconds
        self.points: deque[tuple[float, float]] = deque()
        self.source: str | None = None       # the source of the last conducting event
        self.last_input: float | None = None

    def add(self, event: Event) -> None:
        if event.kind not in BATON_KINDS:
            return
        self.source = event.source
        self.last_input = event.t
        if event.kind == "sample":
            pos = event.data.get("pos")
            if isinstance(pos, (list, tuple)) and len(pos) >= 2 and isinstance(pos[1], (int, float)):
                self.points.append((event.t, float(pos[1])))
        while self.points and self.points[0][0] < event.t - self.seconds:
            self.points.popleft()

    def window(self, now: float) -> list[tuple[float, float]]:
        """The points of the last ``seconds`` before ``now``."""
        return [p for p in self.points if now - self.seconds <= p[0] <= now]


@dataclass(frozen=True)
class ConductingStatus:
    state: str               # waiting | following | lost
    bpm: float
    bar: int
    beat: int                # the beat of the bar (1-based)
    source: str              # the baton being followed, in words
    flash: float             # 1 at a beat's sound time, fading to 0
    hint: str = ""           # what to do, when nobody is being followed
    ictuses: tuple[float, ...] = ()   # ictus times of the recent beats (for the trace's marks)
    unit: float = 1.0        # one conducted beat in quarter notes: ``bpm`` counts these, ``beat`` too

    def lines(self) -> list[str]:
        lines = [f"{self.state}  {self.source}", f"{tempo_mark(self.bpm, self.unit)}   bar {self.bar}:{self.beat}"]
        if self.hint:
            lines.append(self.hint)
        return lines


def tempo_mark(bpm: float, unit: float, words: bool = False) -> str:
    """``bpm`` beats of ``unit`` quarter notes a minute as a metronome mark
    (``♩. = 53.3``; ``words``: ``dotted quarter = 53.3``, for a font without
    the note signs); a beat no note value is (5 in a 4/4 bar): ``53.3 bpm``."""
    tempo = f"{bpm:5.1f}" if bpm > 0 else "  ---"
    if words:
        name = note_value_of(unit)
        sign = None if name is None else name.replace("-", " ")
    else:
        sign = next((s for q, s in BEAT_SIGNS.items() if abs(q - unit) < 1e-6), None)
    return f"{sign} = {tempo.strip()}" if sign is not None else f"{tempo} bpm"


def source_words(source: str | None, default: str) -> str:
    """A baton source as the conductor knows it."""
    if source is None:
        return default
    return {"mouse": "mouse drag", "keyboard": "space bar"}.get(source, source)


def conducted_place(grid: BeatGrid, position: float) -> tuple[int | None, float]:
    """At clock ``position`` (quarter notes): the conducted beat of the bar
    it is in (1-based; None for an empty grid, which has no bars) and how
    many quarter notes that beat lasts (what a quarter-note tempo is
    divided by to be the conductor's)."""
    index = math.floor(grid.count(position) + 1e-9)
    placed = grid.place(index)
    return (None if placed is None else placed[0] + 1), grid.step(index)


def conducting_status(beats: Sequence[Beat], now: float, bpm: float, position: tuple[int, int],
                      source: str, device_lost: bool = False, hovering: bool = False,
                      autonomous: bool = False, unit: float = 1.0) -> ConductingStatus:
    """The status at ``now``: ``beats`` the follower's beats so far,
    ``bpm`` (conducted beats of ``unit`` quarter notes a minute) and
    ``position`` (bar, conducted beat of the bar) read off the clock and
    score by the caller, ``source`` the baton in words, ``device_lost`` when
    its device is reconnecting, ``hovering`` when the mouse moves without a
    button held (which conducts nothing), ``autonomous`` when the score's own
    tempo plays (nobody to wait for)."""
    # only the last few beats matter: scan back from the end (a long show has thousands)
    known = len(beats)
    while known and beats[known - 1].detected_at > now:
        known -= 1
    first = known
    while first and now - beats[first - 1].ictus <= TRACE_SECONDS:
        first -= 1
    heard = beats[first:known] if first < known else beats[max(0, known - 1):known]
    if autonomous and not heard:
        return ConductingStatus("following", bpm, position[0], position[1], source, 0.0, unit=unit)
    if device_lost:
        state = "lost"
    elif not heard:
        state = "waiting"
    else:
        last = heard[-1]
        period = 60.0 / last.bpm if last.bpm > 0 else 1.0
        state = "lost" if now - last.time > LOST_PERIODS * period else "following"
    flash = 0.0
    if heard:
        since = now - heard[-1].time
        flash = math.exp(-since / FLASH_SECONDS * 2.0) if 0.0 <= since <= FLASH_SECONDS * 3 else 0.0
    hint = ""
    if state != "following":
        hint = HINT_HOVER if hovering else HINT_WAITING
    bar, beat = position
    recent = tuple(b.ictus for b in heard if now - b.ictus <= TRACE_SECONDS)
    return ConductingStatus(state, bpm, bar, beat, source, round(flash, 4), hint, recent, unit)
