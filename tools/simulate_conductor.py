#!/usr/bin/env python3
"""Write the bundled device logs in ``devices/logs/`` — SIMULATED, and their
headers say so — from the gesture simulator, deterministically from a seed.

    .venv/bin/python tools/simulate_conductor.py [--seed N] [--out devices/logs]

- ``baton-default.jsonl``: a trained conductor (lead 120 ms) beating 4/4 at
  about 92 BPM with rubato for 26 bars (long enough for Mattinata), a Fastrak-like tracker at 100 Hz with
  noise and dropouts; the header lists the reference sound beats.
- ``midi-clock.jsonl``: a sequencer's MIDI clock at 120 then 132 BPM with
  arrival jitter, stop, Song Position, continue.
- ``osc-session.jsonl``: an OSC client setting tempo, beating, starting an
  emotion, changing a transparency, sending mouth shapes and VMC blendshapes."""

from __future__ import annotations

import argparse
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aria.intelligence.conductor.simulate import Conducting, simulate  # noqa: E402
from aria.intelligence.devices.events import Event  # noqa: E402
from aria.intelligence.devices.log import LogWriter  # noqa: E402

SIMULATED = "SIMULATED by tools/simulate_conductor.py: not a recording of a real device"


def baton_log(path: Path, seed: int) -> None:
    c = Conducting(bpm=92, meter="4/4", bars=26, rate_hz=100, lead=0.12, jitter=0.012, rubato=0.08,
                   noise=0.0015, dropout=0.02, burst=0.08, seed=seed)
    perf = simulate(c)
    # it beats quarter notes (one ictus a quarter, whatever the score's meter): the
    # header says so and a show replays it so (Mattinata's 6/8 in 3, at 92 a quarter)
    header = {"simulated": True, "note": SIMULATED, "device": "baton tracker (Fastrak-like, metres, y up)",
              "conducting": c.as_dict(), "anticipation": c.lead, "beat": "quarter",
              "reference_beats": [round(float(b), 6) for b in perf.sound_beats]}
    with LogWriter(path, header) as w:
        for t, pos in zip(perf.t, perf.pos):
            w.write(Event(round(float(t), 6), "baton", "sample", {"pos": [round(float(v), 5) for v in pos]}))


def midi_clock_log(path: Path, seed: int) -> None:
    rng = random.Random(seed)
    events: list[Event] = []
    src = "midi:sequencer"
    t = 0.5
    events.append(Event(t, src, "start"))
    def clocks(t0: float, bpm: float, beats: int) -> float:
        tick = 60.0 / bpm / 24
        for i in range(beats * 24):
            events.append(Event(round(t0 + i * tick + abs(rng.gauss(0, 0.0015)), 6), src, "clock"))
        return t0 + beats * 24 * tick
    t = clocks(t + 0.01, 120.0, 16)
    t = clocks(t, 132.0, 16)
    events.append(Event(round(t + 0.005, 6), src, "stop"))
    events.append(Event(round(t + 1.0, 6), src, "position", {"sixteenths": 128}))   # bar 9 of 4/4
    events.append(Event(round(t + 1.5, 6), src, "continue"))
    clocks(t + 1.51, 132.0, 8)
    events.sort(key=lambda e: e.t)
    header = {"simulated": True, "note": SIMULATED, "device": "MIDI clock (24 per quarter) from a sequencer",
              "tempo": [[0.51, 120.0], [8.51, 132.0]], "seed": seed}
    with LogWriter(path, header) as w:
        for e in events:
            w.write(e)


def osc_session_log(path: Path, seed: int) -> None:
    rng = random.Random(seed)
    src = "osc:9000"
    events = [Event(0.2, src, "tempo", {"bpm": 80.0}), Event(0.25, src, "start", {})]
    for k in range(16):
        events.append(Event(round(1.0 + 0.75 * k + rng.gauss(0, 0.004), 6), src, "beat", {"index": k, "bpm": 80.0}))
    events += [
        Event(2.0, src, "action", {"actor": "Giggio", "group": "emocoes", "action": "feliz", "intensity": 0.8}),
        Event(3.0, src, "transparency", {"actor": "Giggio", "group": "emocoes", "value": 0.3}),
        Event(4.0, src, "mouth", {"actor": "Valquiria", "shape": "AI", "duration": 0.3}),
        Event(4.3, src, "mouth", {"actor": "Valquiria", "shape": "MBP", "duration": 0.1}),
        Event(4.4, src, "phoneme", {"actor": "Valquiria", "phoneme": "o", "duration": 0.4}),
        Event(5.0, src, "channels", {"actor": "Giggio", "values": {"ahh": 0.4, "blink_left": 1.0}}),
        Event(6.0, src, "stop_action", {"actor": "Giggio", "group": "emocoes", "action": "feliz"}),
        Event(13.5, src, "stop", {}),
    ]
    events.sort(key=lambda e: e.t)
    header = {"simulated": True, "note": SIMULATED, "device": "OSC client on UDP 9000 (/aria/… and VMC)", "seed": seed}
    with LogWriter(path, header) as w:
        for e in events:
            w.write(e)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=1999)
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "devices" / "logs"))
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    baton_log(out / "baton-default.jsonl", args.seed)
    midi_clock_log(out / "midi-clock.jsonl", args.seed)
    osc_session_log(out / "osc-session.jsonl", args.seed)
    print(f"wrote simulated logs to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
