#!/usr/bin/env python3
"""The figures the README and docs/perform.md quote about the default
performance, computed from the files themselves (tests/test_docs_figures.py
checks the docs say these):

    .venv/bin/python tools/figures.py [--from BAR] [--json]

- the bundled baton log: bars, meter, tempo, beats (its header, simulated);
- how long ``aria render`` runs without ``--seconds`` (to the last note and
  its tail, or two seconds after the log stops conducting and the music holds);
- when each singer's first vowel shows (with ``--from BAR``, counted from the
  render's start), so an example's ``--seconds`` can be long enough to show
  singing;
- when Valquiria wakes (the cue that makes her sleeping group transparent no
  more)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def figures(start_bar: int | None = None) -> dict:
    from aria.intelligence.conductor.meter import recorded_rule
    from aria.intelligence.score.lipsync import Syllable
    from aria.performing.production import DEFAULT_LOG, Production, conducted_clock
    from aria.performing.render import duration, open_recording

    events, header = open_recording(f"log:{DEFAULT_LOG}")
    conducting = header.get("conducting", {})
    production = Production(None, seed=0, conducted=True, start_bar=start_bar,
                            anticipation=header.get("anticipation"), beat_rule=recorded_rule(header))
    clock = conducted_clock(events, production.settings, production.start_beat)
    # a vowel shows at its syllable's onset on the conducted clock (the frames' own clock)
    first_vowel = {}
    for singer in production.player.singers:
        first = next((e for e in singer.track.events
                      if isinstance(e, Syllable) and e.beat >= production.start_beat - 1e-9), None)
        if first is not None:
            first_vowel[singer.actor] = round(clock.time_of(first.beat), 2)
    seconds = duration(production, clock, events)
    score = production.score
    last_bar = score.bar_at(clock.beat_at(seconds)).number
    # she wakes where her sleeping breath is cued back to full (transparency 0)
    wake = next((c for c in production.performance.cues
                 if c.kind == "transparency" and c.actor == "Valquiria" and c.value == 0), None)
    wakes = clock.time_of(wake.beat) if wake is not None else math.inf
    return {
        "log": {"file": str(DEFAULT_LOG.relative_to(DEFAULT_LOG.parents[2])), "simulated": bool(header.get("simulated")),
                "bars": conducting.get("bars"), "meter": conducting.get("meter"), "bpm": conducting.get("bpm"),
                "beats": len(header.get("reference_beats", []))},
        "start_bar": start_bar,
        "render_seconds": round(seconds, 1),
        "render_ends": "after the last note" if math.isfinite(clock.time_of(production.end_beat)) else "held",
        "render_last_bar": last_bar,
        "first_vowel": first_vowel,
        "valquiria_wakes_at_bar": wake.at if wake is not None else None,
        "valquiria_wakes": round(wakes, 2) if math.isfinite(wakes) else None,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--from", dest="start_bar", type=int, metavar="BAR")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    f = figures(args.start_bar)
    if args.json:
        print(json.dumps(f, indent=2))
        return 0
    log = f["log"]
    print(f"bundled log {log['file']}{' (simulated)' if log['simulated'] else ''}: {log['bars']} bars of "
          f"{log['meter']} at about {log['bpm']} BPM, {log['beats']} beats")
    print(f"aria render{f' --from {args.start_bar}' if args.start_bar else ''} without --seconds: "
          f"{f['render_seconds']:.1f} s")
    print(f"  it ends in bar {f['render_last_bar']}, {f['render_ends']}")
    for actor, t in f["first_vowel"].items():
        print(f"{actor}'s first vowel at {t:.2f} s")
    if f["valquiria_wakes"] is not None:
        print(f"Valquiria wakes at {f['valquiria_wakes']:.2f} s (bar {f['valquiria_wakes_at_bar']})")
    else:
        print(f"Valquiria sleeps through it (she wakes at bar {f['valquiria_wakes_at_bar']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
