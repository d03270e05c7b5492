"""``aria sing``: a part sung alone, its pitch measured against the written
notes in the singer's octave, and the bad input a singer meets."""

from __future__ import annotations

import numpy as np
import pytest

from aria.intelligence.score.lipsync import TempoMap
from aria.voice.measure import loudness, peak_dbfs

from voice_fixtures import aria, f0_track, pitch_errors, read_wav

TEMPO = 80.0           # the printed tempo (at twice it, the consonants before a short note's
                       # successor take more than half of its 187 ms: not a held note)


@pytest.fixture(scope="module")
def mattinata_sung(tmp_path_factory, aria_cache):
    out = tmp_path_factory.mktemp("sing") / "giggio.wav"
    done = aria("sing", "mattinata", "--tempo", str(TEMPO), "-o", str(out))
    assert done.returncode == 0, done.stderr
    return out, done.stderr


def test_the_tenor_sings_the_written_notes_an_octave_down(mattinata_sung):
    from aria.intelligence.score.cache import load_score
    from aria.intelligence.score.performance import find_performance, load_performance

    path, stderr = mattinata_sung
    assert "Giggio (tenor) sings 'Flute'" in stderr
    x, rate = read_wav(path)
    performance = load_performance(find_performance("mattinata"))
    score, _ = load_score(performance.music)
    clock = TempoMap.of(score, TEMPO)
    part = score.part("Flute")
    assert part.plain_treble                       # written in a treble clef, sung an octave lower
    notes = part.notes
    # a note sounds from its onset to the next note's (a legato line) or its own end
    spans = [(clock.time_of(n.beat), clock.time_of(min(n.end, notes[i + 1].beat) if i + 1 < len(notes) else n.end),
              n.pitch - 12) for i, n in enumerate(notes)]
    f0, times = f0_track(x, rate)
    errors, voiced = pitch_errors(f0, times, spans)
    assert len(errors) >= 80
    assert np.median(errors) <= 25.0
    assert np.percentile(errors, 95) <= 50.0
    assert np.mean(voiced) >= 0.95
    # loudness-normalised with a BS.1770 meter, peaks under the ceiling
    assert loudness(x, rate) == pytest.approx(-16.0, abs=0.5)
    assert peak_dbfs(x) <= -2.0 + 0.01           # the ceiling, with a dB for a codec's overshoot


def test_same_input_same_samples(mattinata_sung, tmp_path):
    path, _ = mattinata_sung
    again = tmp_path / "again.wav"
    assert aria("sing", "mattinata", "--tempo", str(TEMPO), "-o", str(again)).returncode == 0
    assert again.read_bytes() == path.read_bytes()
