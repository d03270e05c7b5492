"""Every shipped performance and every shared score sings: each cast
singer's first phrase is voiced at the pitch of its first note."""

from __future__ import annotations

import numpy as np
import pytest

from aria.intelligence.score.lipsync import TempoMap
from aria.intelligence.score.player import prepare
from aria.intelligence.score.performance import find_performance
from aria.actor import ActorCache
from aria.voice.line import realized_line, singer_specs
from aria.voice.sing import cast_voices
from aria.voice.synth import RATE, VoiceSynth

from voice_fixtures import REPO, f0_track

SHARED = sorted((REPO / ".." / "shared" / "scores").glob("*.mxl"))
SCORES = ["mattinata", "le-serment"] + [str(p) for p in SHARED]


@pytest.mark.parametrize("score", SCORES, ids=lambda s: s.split("/")[-1][:24])
def test_each_singer_sings_its_first_phrase_in_tune(score, aria_cache):
    path = find_performance(score)
    actors = ActorCache()            # filled by prepare: each cast actor loaded once
    performance, parsed, tracks = prepare(path, actors)
    specs, _ = singer_specs(parsed, tracks, cast_voices(performance, actors))
    assert specs, "a singer is cast"
    clock = TempoMap.of(parsed, performance.tempo)
    for spec in specs:
        line = realized_line(spec, clock, performance.breath, parsed)
        tones = line.tones(clock.time_of)
        first = next(p for p in line.phones if p.kind == "vowel")
        synth = VoiceSynth(spec.voice, seed=0, offset=first.start)
        synth.extend(line.phones, tones, line.breaths)
        x = synth.render(int(0.3 * RATE)).astype(np.float64)
        assert np.sqrt(np.mean(x ** 2)) > 0.02, f"{spec.actor} is heard"
        f0, _ = f0_track(x, RATE)
        tone = max((t for t in tones if t.start <= first.start + 0.05), key=lambda t: t.start)
        want = 440 * 2 ** ((tone.pitch - 69) / 12)
        assert (f0 > 0).mean() > 0.6
        assert abs(1200 * np.log2(np.median(f0[f0 > 0]) / want)) < 50, (spec.actor, tone)
