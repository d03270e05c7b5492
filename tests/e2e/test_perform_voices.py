"""``aria perform``'s voices through a real player process: the live show
opens a voice port beside the accompaniment's, and what the player gets is
the singer, on the show's clock, ``latency`` after each vowel was due."""

from __future__ import annotations

import time

import numpy as np

from aria.performing.baton import Baton
from aria.performing.live import LiveOptions, LiveShow
from aria.voice.measure import band_envelope, vowel_onset

RATE = 44100


def test_the_live_show_sings_through_its_voice_player(e2e_cache, tmp_path, monkeypatch):
    heard = tmp_path / "voice.f32"
    monkeypatch.setenv("ARIA_VOICE_PLAYER", f"sh -c 'cat > {heard}'")
    monkeypatch.setenv("ARIA_AUDIO_PLAYER", f"sh -c 'cat > {tmp_path / 'piano.f32'}'")
    monkeypatch.setenv("ARIA_SOUNDFONT", str(tmp_path / "none.sf2"))        # the built-in piano: no device needed
    live = LiveShow(None, Baton("score", "score"), LiveOptions(start_bar=7, seed=0), stream=open(tmp_path / "log", "w"))
    try:
        live.start_parts()
        assert live.voice_port is not None
        start = live.clock.now()
        while live.clock.now() - start < 4.0:
            live.production.show.step(live.clock.now())
            time.sleep(1 / 60)
    finally:
        live.close()
    said = (tmp_path / "log").read_text()
    assert "singing: voices through sh" in said
    x = np.fromfile(heard, dtype="<f4").astype(np.float64)
    assert len(x) > 3.0 * RATE
    # sample F of the player's stream is show time F / rate + origin - latency
    port = live.voice_port
    (voice,) = live.voices._voices.values()
    env, times = band_envelope(x, RATE)
    preroll = int(port.preroll * RATE)                    # silence the port writes first
    errors = []
    for p in voice.builder.placed:
        if p.kind != "vowel":
            continue
        at = port.frame_of(p.start) + preroll
        if at / RATE > len(x) / RATE - 0.3:
            break
        got = vowel_onset(env, times, at / RATE)
        if got is not None:
            errors.append(abs(got - at / RATE))
    assert len(errors) >= 4
    # a frame thread that a loaded machine stalls places late, mouths and voice alike:
    # most vowels within a video frame, none more than a few frames off
    assert np.mean(np.array(errors) < 1 / 30) >= 0.8 and max(errors) < 0.1, errors
    assert np.sqrt(np.mean(x[preroll:] ** 2)) > 0.01, "the singer is heard"
