"""Notes in musical time, and reading them from a standard MIDI file.

A conductor sets the tempo, so a MIDI file's own tempo map is ignored:
ticks become beats through the file's ticks per quarter note, and the
musical clock decides when each beat sounds."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mido

from aria.errors import FileError


@dataclass(frozen=True, order=True)
class Note:
    beat: float            # onset, quarter notes from the start
    duration: float        # in beats
    pitch: int             # MIDI note number
    velocity: int = 80
    channel: int = 0       # 0-based, as mido counts

    def __post_init__(self) -> None:
        if not 0 <= self.pitch <= 127 or not 0 <= self.velocity <= 127 or not 0 <= self.channel <= 15:
            raise ValueError(f"note out of MIDI range: {self}")
        if self.duration < 0:
            raise ValueError("duration must not be negative")


def notes_from_midi(midi: mido.MidiFile) -> list[Note]:
    per_beat = midi.ticks_per_beat
    if per_beat <= 0:
        raise ValueError(f"its header gives {per_beat} ticks per beat")
    notes: list[Note] = []
    for track in midi.tracks:
        tick = 0
        sounding: dict[tuple[int, int], list[tuple[int, int]]] = {}
        for msg in track:
            tick += msg.time
            if msg.type == "note_on" and msg.velocity > 0:
                sounding.setdefault((msg.channel, msg.note), []).append((tick, msg.velocity))
            elif msg.type in ("note_off", "note_on"):
                starts = sounding.get((msg.channel, msg.note))
                if starts:
                    start, velocity = starts.pop(0)
                    notes.append(Note(start / per_beat, (tick - start) / per_beat, msg.note, velocity, msg.channel))
    return sorted(notes)


def read_midi_file(path: str | Path) -> list[Note]:
    try:
        return notes_from_midi(mido.MidiFile(str(path)))
    except OSError as exc:
        raise FileError.single(path, 0, f"cannot read MIDI file: {exc}") from None
    except (EOFError, ValueError, KeyError, IndexError) as exc:
        raise FileError.single(path, 0, f"not a valid MIDI file: {exc}") from None
