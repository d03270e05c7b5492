"""The score player on a real show: lip-sync, breaths and cues on the
musical clock, while the tempo changes, seeks, stops; emotions readable
while singing; the accompaniment from the same score."""

from __future__ import annotations

import math

import pytest

from aria.actions.compositor import Overrides
from aria.clock import MusicalClock
from aria.intelligence.score.lipsync import Syllable
from aria.intelligence.score.performance import SCORES_DIR
from aria.intelligence.score.player import ScorePlayer, prepare
from aria.music.scheduler import Accompaniment, CaptureOutput
from aria.show import Show

from score_fixtures import FRAME, VOWELS

FPS = 60.0


class Body:
    """Records body-animation commands (the stage's clip player is not under test)."""

    def __init__(self):
        self.played: list[tuple[str, str, float, float | None]] = []

    def animation_names(self, actor):
        return ("idle", "bow", "open_arms")

    def play(self, actor, name, time_scale=1.0, at=None):
        self.played.append((actor, name, time_scale, at))


@pytest.fixture(scope="module")
def mattinata(score_cache, actors):
    return prepare(SCORES_DIR / "mattinata" / "performance.toml", actors)


@pytest.fixture(scope="module")
def serment(score_cache, actors):
    return prepare(SCORES_DIR / "le-serment" / "performance.toml", actors)


def make(actors, prepared, clock=None, autonomous=True, cameras=None):
    performance, score, tracks = prepared
    show = Show([actors["giggio"], actors["valquiria"]], seed=7, body=Body())
    player = ScorePlayer(show, performance, score, tracks, clock=clock, fps=FPS, autonomous=autonomous,
                         on_camera=(lambda name, t: cameras.append((name, t))) if cameras is not None else None)
    return show, player.attach()


def started(show, group="Labial"):
    events = []
    show.compositor.add_listener(lambda e: events.append(e) if e.kind == "started" and e.group == group else None)
    return events


def test_vowels_land_on_the_notes_while_the_conductor_changes_tempo(actors, mattinata):
    """Run frame by frame, the conductor 20 % faster mid-phrase, then 20 %
    slower: every vowel starts within a frame of the moment its beat
    actually sounded, and the actor shows it on the next frame."""
    performance, score, tracks = mattinata
    clock = MusicalClock()
    show, player = make(actors, mattinata, clock, autonomous=False)
    labial = started(show)
    assert player.seek(0.0, 6, 1)
    period = 60.0 / 80.0
    clock.start(0.0, period, beat=score.beat_of(6), at=0.5)
    shown: dict[float, str] = {}
    track = tracks["Flute"]
    onsets = {e.beat for e in track.syllables}
    frames = int(20 * FPS)
    for i in range(frames):
        t = i / FPS
        if i == int(4.1 * FPS):
            clock.set_tempo(t, period / 1.2)          # in the middle of "L'aurora di bianco vestita"
        if i == int(9.3 * FPS):
            clock.set_tempo(t, period / 0.8)
        show.step(t)
        for g in show.compositor.groups("Giggio"):
            if g.name == "Labial" and g.active is not None:
                active = [r.action for r in g.running if r.active]
                shown[t] = active[0] if active else ""
    end_beat = clock.beat_at(frames / FPS) - 1.0
    sung = [e for e in track.syllables if score.beat_of(6) <= e.beat <= end_beat]
    assert len(sung) > 30
    starts = [(e.time, e.action) for e in labial if e.actor == "Giggio"]
    for syl in sung:
        onset = clock.time_of(syl.beat)                # history now: when the beat really came
        vowels = [t for t, a in starts if a in VOWELS | {"etc"} and abs(t - onset) <= FRAME]
        assert vowels, (syl.text, onset)
        # the frame after the onset shows a vowel of this syllable
        frame_t = math.ceil(onset * FPS + 1e-9) / FPS
        if frame_t in shown:
            assert shown[frame_t] in syl.vowels, (syl.text, shown[frame_t])
    # consonants precede their vowels
    for syl in sung:
        onset = clock.time_of(syl.beat)
        lead = [t for t, a in starts if a in ("MBP", "FV", "L", "WQ") and onset - 0.2 < t < onset]
        if any(c.shape in ("MBP", "FV", "L", "WQ") for c in syl.lead) and not lead:
            # only a squeezed-out consonant may be missing: check there was no room
            prev = max(t for t, _ in starts if t < onset - 1e-9)
            assert onset - prev < 0.12, syl.text
    assert all(b - a > -1e-9 for a, b in zip([e.time for e in labial], [e.time for e in labial][1:]))
    assert onsets


def test_breath_a_beat_before_each_entry(actors, mattinata):
    performance, score, tracks = mattinata
    show, player = make(actors, mattinata)
    head = started(show, "Cabeca")
    player.start(0.0)
    for i in range(int(30 * FPS)):
        player.frame(i / FPS)
        show.compositor.evaluate(i / FPS)
    breaths = [s for s in player.log if s.kind == "breath"]
    events = tracks["Flute"].events
    entries = [(e.beat, events[k - 1].beat if k else None) for k, e in enumerate(events)
               if isinstance(e, Syllable) and (k == 0 or not isinstance(events[k - 1], Syllable))]
    clock = player.clock
    done = [(b, r) for b, r in entries if clock.time_of(b) < 29.0]
    assert len(breaths) == len(done) >= 3
    for breath, (entry, rest) in zip(breaths, done):
        # two eighths (the performance's "beats = 2" in 6/8) = one quarter-note beat ahead,
        # but not before the rest has closed the mouth for 70 ms
        expected = clock.time_of(entry - 1.0)
        if rest is not None:
            expected = max(expected, clock.time_of(rest) + 0.070)
        assert breath.time == pytest.approx(expected, abs=1e-9)
        assert clock.time_of(entry) - breath.time >= 0.15
    assert any(b.beat == pytest.approx(e - 1.0) for b, (e, _) in zip(breaths, done))
    inhales = [e for e in head if e.action == "curvar" and e.actor == "Giggio"]
    assert [round(e.time, 3) for e in inhales] == [round(b.time, 3) for b in breaths]


def test_cues_fire_on_their_beats_and_the_player_drives_tempo_and_fermata(actors, mattinata):
    performance, score, tracks = mattinata
    cameras: list = []
    show, player = make(actors, mattinata, cameras=cameras)
    player.start(0.0)
    t = 0.0
    while not player.finished and t < 120:
        player.frame(t)
        t += 1.0 / FPS
    assert player.finished
    fired = [s for s in player.log if s.kind in ("action", "animation", "camera", "transparency", "stop")]
    assert len(fired) == len(performance.cues)
    for s, cue in zip(fired, performance.cues):
        assert s.beat == cue.beat and s.name == cue.name
        assert abs(s.time - player.clock.time_of(cue.beat)) <= FRAME
    assert [name for name, _ in cameras] == [c.name for c in performance.cues if c.kind == "camera"]
    body = show.body.played
    assert [(a, n) for a, n, *_ in body] == [("Giggio", "open_arms"), ("Giggio", "open_arms"), ("Giggio", "bow")]
    assert body[0][2] == pytest.approx(1.4)
    # the clock followed the printed tempo (80) and stretched the "ten." fermata of bar 31
    clock = player.clock
    assert clock.bpm_at(clock.time_of(20.0) + 0.01) == pytest.approx(80.0)
    fermata = score.fermatas[0]
    assert clock.bpm_at(clock.time_of(fermata) + 0.05) == pytest.approx(40.0)
    assert clock.bpm_at(clock.time_of(fermata + 1.5) + 0.05) == pytest.approx(80.0)
    # a "beats" length became seconds at the tempo of the moment: feliz for 54 eighths at 80
    feliz = next(c for c in performance.cues if c.name == "feliz")
    assert feliz.length == pytest.approx(27.0)


def test_duet_both_singers_sing_their_own_parts(actors, serment):
    performance, score, tracks = serment
    show, player = make(actors, serment)
    player.start(0.0)
    t = 0.0
    while t < 20.0:
        player.frame(t)
        t += 1.0 / FPS
    shapes = {}
    for s in player.log:
        if s.kind == "vowel":
            shapes.setdefault(s.actor, []).append(s.beat)
    assert set(shapes) == {"Giggio", "Valquiria"}
    sop = {e.beat for e in tracks["Soprano"].syllables}
    ten = {e.beat for e in tracks["Ténor"].syllables}
    assert set(shapes["Valquiria"]) <= sop and set(shapes["Giggio"]) <= ten


def test_seek_to_a_bar_and_stop(actors, mattinata):
    performance, score, tracks = mattinata
    show, player = make(actors, mattinata)
    assert player.seek(0.0, 24)
    assert player.clock.beat_at(0.0) == pytest.approx(score.beat_of(24))
    player.start(0.0)
    for i in range(int(4 * FPS)):
        player.frame(i / FPS)
    first_vowel = next(s for s in player.log if s.kind == "vowel")
    assert first_vowel.beat >= score.beat_of(24)
    fired = [s for s in player.log if s.kind in ("action", "camera", "transparency", "animation")]
    # the cues from bar 24 on fire as it plays; the earlier ones only to chase
    # the stage's state, at the times they would have had, before the start
    played = [s for s in fired if s.time >= 0.0]
    chased = [s for s in fired if s.time < 0.0]
    assert played and min(s.beat for s in played) >= score.beat_of(24)
    assert chased and max(s.beat for s in chased) < score.beat_of(24)
    assert not player.seek(4.0, 1)                     # running: a transport refuses to seek
    player.stop(4.0)
    assert player.seek(4.5, 1)
    assert player.clock.beat_at(4.5) == 0.0
    # start from a bar while running: it jumps there
    player.start(5.0)
    player.start(6.0, bar=28)
    assert player.clock.beat_at(6.0) == pytest.approx(score.beat_of(28))


def _stage_state(show, player, groups):
    comp = show.compositor
    state = {}
    for actor, group in groups:
        g = next(g for g in comp.groups(actor) if g.name == group)
        level = max((r.level for r in g.running if r.active), default=0.0)
        state[(actor, group)] = (g.active, round(level, 2), g.transparency)
    return state, player.camera


@pytest.mark.parametrize("bar", [3, 10, 20, 27])
def test_starting_from_a_bar_shows_the_stage_as_playing_from_the_top_does(actors, mattinata, bar):
    """``--from BAR`` chases the earlier cues: at the start the camera, each
    cued group's action (at the same point of its envelope) and transparency
    are those the performance played from the top has there."""
    performance, score, tracks = mattinata
    target = score.beat_of(bar)
    groups = {(c.actor, c.group) for c in performance.cues if c.kind in ("action", "transparency", "stop")}
    show, player = make(actors, mattinata)
    player.start(0.0)
    t = 0.0
    show.step(t)
    while player.clock.beat_at(t) < target:      # to the first frame at the bar
        t += 1.0 / FPS
        show.step(t)
    from_the_top = _stage_state(show, player, groups)
    show, player = make(actors, mattinata)
    player.start(10.0, bar=bar)
    show.step(10.0)
    from_the_bar = _stage_state(show, player, groups)
    assert from_the_bar[1] == from_the_top[1]
    for key, (active, level, transparency) in from_the_top[0].items():
        chased = from_the_bar[0][key]
        assert chased[0] == active, key
        assert chased[1] == pytest.approx(level, abs=0.05), key
        assert chased[2] == pytest.approx(transparency), key
    # somewhere the chase matters: Valquiria sleeps (dormir: eyes shut, head dropped) until bar 24
    if bar < 24:
        assert from_the_bar[0][("Valquiria", "Cabeca")][0] == "dormir"


def test_a_jump_back_mid_show_restores_the_cued_state_and_its_holds_end_on_time(actors, mattinata):
    """A transport jump from bar 27 back to bar 10: the actions cued since
    stop (defaults return), the standing ones play again, transparency is
    back, and an action held for beats still ends where the score says."""
    performance, score, tracks = mattinata
    groups = {(c.actor, c.group) for c in performance.cues if c.kind in ("action", "transparency", "stop")}
    show, player = make(actors, mattinata)
    player.start(10.0, bar=10)
    show.step(10.0)
    at_bar_10 = _stage_state(show, player, groups)
    show, player = make(actors, mattinata)
    player.start(0.0, bar=26)
    t = 0.0
    while player.clock.beat_at(t) < score.beat_of(27):
        show.step(t)
        t += 1.0 / FPS
    assert _stage_state(show, player, groups)[0][("Valquiria", "Cabeca")][0] != "dormir"    # awake
    t += 1.0 / FPS
    player.start(t, bar=10)
    jumped = t
    for _ in range(3):
        show.step(t)
        t += 1.0 / FPS
    state = _stage_state(show, player, groups)
    assert state[1] == at_bar_10[1]
    for key, (active, _, transparency) in at_bar_10[0].items():
        assert state[0][key][0] == active, key
        assert state[0][key][2] == pytest.approx(transparency), key
    # asleep again, until bar 24 as cued
    assert state[0][("Valquiria", "Cabeca")][0] == "dormir"
    wakes = jumped + player.clock.time_of(score.beat_of(24)) - player.clock.time_of(score.beat_of(10))
    while t < wakes - 0.1:
        show.step(t)
        t += 1.0 / FPS
    assert _stage_state(show, player, groups)[0][("Valquiria", "Cabeca")][0] == "dormir"
    while t < wakes + 2.0:
        show.step(t)
        t += 1.0 / FPS
    assert _stage_state(show, player, groups)[0][("Valquiria", "Cabeca")][0] != "dormir"


def test_a_smiling_singer_keeps_the_smile_while_the_mouth_opens(actors, mattinata):
    """Lip-sync is a layer above the emotions (thesis 4.4.2.1): in ``add``
    mode the mouth shapes add to the smile instead of covering it."""
    show, player = make(actors, mattinata)               # attach() sets Labial to add
    comp = show.compositor
    channels = comp.actor_channels("Giggio")
    smile, ahh = channels.index("smile_left"), channels.index("ahh")
    comp.execute("Giggio", "Emocoes", "feliz", Overrides(time_in=0.1, time_dur=100, time_out=0.1), at=0.0)
    comp.evaluate(0.0)
    before = comp.actor_vector(comp.evaluate(1.0), "Giggio").copy()
    comp.execute("Giggio", "Labial", "AI", Overrides(time_in=0.05, time_dur=100, time_out=0.05), at=1.0)
    singing = comp.actor_vector(comp.evaluate(1.5), "Giggio")
    assert singing[ahh] > before[ahh] + 0.5                 # the mouth opens
    assert singing[smile] >= before[smile] - 1e-9 > 0.5     # and the corners stay up
    # the same in "over" mode would cover the smile with the shape's own corners
    comp.set_mode("Giggio", "Labial", "over")
    covered = comp.actor_vector(comp.evaluate(1.6), "Giggio")
    assert covered[smile] < before[smile] - 0.5
    # a sad singer stays sad: the rest shape (no channels) leaves the emotion alone
    comp.set_mode("Giggio", "Labial", "add")
    comp.execute("Giggio", "Emocoes", "triste", Overrides(time_in=0.1, time_dur=100, time_out=0.1), at=2.0)
    comp.execute("Giggio", "Labial", "rest", Overrides(time_in=0.05, time_dur=100, time_out=0.05), at=2.0)
    sad = comp.actor_vector(comp.evaluate(3.0), "Giggio")
    assert sad[smile] == pytest.approx(-1.0, abs=0.05) and abs(sad[ahh]) < 0.05


def test_accompaniment_follows_the_same_clock(actors, mattinata):
    """The non-vocal parts as notes in beats, played by the music
    scheduler through the player's clock: each note-on when its beat comes."""
    performance, score, tracks = mattinata
    show, player = make(actors, mattinata)
    assert player.accompaniment_notes == score.accompaniment
    now = [0.0]
    out = CaptureOutput(clock=lambda: now[0])
    accompaniment = Accompaniment(player.accompaniment_notes, player.clock, out)
    player.start(0.0)
    for i in range(int(6 * FPS)):
        now[0] = i / FPS
        player.frame(now[0])
        accompaniment.tick(now[0])
    ons = [(t, m) for t, m in out.messages if m.type == "note_on"]
    expected = [n for n in score.accompaniment if player.clock.time_of(n.beat) < 6.0 - FRAME]
    assert len(ons) >= len(expected) > 20
    remaining = sorted((n.beat, n.pitch) for n in expected)
    for t, msg in ons[:len(expected)]:
        match = next(x for x in remaining if x[1] == msg.note
                     and -1e-9 <= t - player.clock.time_of(x[0]) < FRAME + 1e-9)
        remaining.remove(match)
    assert remaining == []


def test_melody_at_the_sung_pitch_and_conductor_settings(actors, mattinata):
    performance, score, tracks = mattinata
    show, player = make(actors, mattinata)
    melody = player.melody_notes()
    written = [n.pitch for n in score.vocal[0].notes]
    assert [n.pitch for n in melody] == [p - 12 for p in written]      # Giggio is a tenor
    assert {n.channel for n in melody} == {15}
    settings = performance.follower_settings()
    assert settings.anticipation == 0.10 and settings.on_stop == "hold"


def test_a_bare_musicxml_gets_a_default_performance(actors, score_cache):
    from score_fixtures import shared
    performance, score, tracks = prepare(shared("mignon"), actors)
    assert [(c.actor, c.part) for c in performance.cast] == [("giggio", "Harfner"), ("valquiria", "Mignon")]
    assert performance.language == "de" and performance.cues == ()
    show, player = make(actors, (performance, score, tracks))
    player.start(0.0)
    for i in range(int(20 * FPS)):
        player.frame(i / FPS)
    assert {s.actor for s in player.log if s.kind == "vowel"} == {"Giggio", "Valquiria"}


@pytest.mark.parametrize("mode", ["replace", "add"])
def test_a_midi_file_replaces_or_adds_to_the_accompaniment(tmp_path, actors, score_cache, mode):
    import shutil

    import mido

    from aria.intelligence.score.performance import load_performance
    shutil.copy(SCORES_DIR / "mattinata" / "mattinata.mxl", tmp_path / "song.mxl")
    midi = mido.MidiFile(ticks_per_beat=480)
    track = mido.MidiTrack()
    midi.tracks.append(track)
    for i in range(4):
        track.append(mido.Message("note_on", note=48 + i, velocity=64, time=0 if i == 0 else 480))
        track.append(mido.Message("note_off", note=48 + i, velocity=0, time=480))
    midi.save(str(tmp_path / "bass.mid"))
    (tmp_path / "performance.toml").write_text(
        f'[score]\nmusic = "song.mxl"\nmidi = "bass.mid"\nmidi_mode = "{mode}"\n\n'
        '[[cast]]\nactor = "giggio"\npart = 1\n', encoding="utf-8")
    performance = load_performance(tmp_path / "performance.toml", actors)
    from aria.intelligence.score.cache import load_score
    score, tracks = load_score(performance.music, 1, performance.language)
    show, player = make(actors, (performance, score, tracks))
    notes = player.accompaniment_notes
    from_midi = [n for n in notes if n.pitch in (48, 49, 50, 51) and n.velocity == 64]
    assert [n.beat for n in from_midi] == [0.0, 2.0, 4.0, 6.0] and all(n.duration == 1.0 for n in from_midi)
    assert len(notes) == (4 if mode == "replace" else 4 + len(score.accompaniment))


def test_the_player_sends_the_accompaniment_and_silences_it_on_stop(actors, mattinata):
    show, player = make(actors, mattinata)
    now = [0.0]
    out = CaptureOutput(clock=lambda: now[0])
    player.play_accompaniment(out, melody=True)
    player.start(0.0)
    for i in range(int(15 * FPS)):
        now[0] = i / FPS
        player.frame(now[0])
    ons = [m for _, m in out.messages if m.type == "note_on"]
    assert any(m.channel == 15 for m in ons) and any(m.channel == 0 for m in ons)   # voice and piano
    player.stop(now[0])
    tail = [m for _, m in out.messages[-20:]]
    assert any(m.type == "control_change" and m.control == 123 for m in tail)      # all notes off
    sent = len(out.messages)
    for i in range(int(15 * FPS), int(16 * FPS)):
        player.frame(i / FPS)
    assert len(out.messages) == sent                                                 # stopped: silence


def test_fermata_hold_waits_for_resume(actors, mattinata):
    from dataclasses import replace
    performance, score, tracks = mattinata
    held = replace(performance, fermata="hold")
    show, player = make(actors, (held, score, tracks))
    fermata = score.fermatas[0]
    end = fermata + max(n.duration for n in score.vocal[0].notes if n.beat == fermata)
    assert player.seek(0.0, 30)
    player.start(0.0)
    t = 0.0
    while t < 12.0:
        player.frame(t)
        t += 1.0 / FPS
    clock = player.clock
    assert not clock.running(t) and clock.beat_at(t) == pytest.approx(end, abs=1e-5)
    vowels = len([s for s in player.log if s.kind == "vowel"])
    for _ in range(60):                     # a second more: nothing moves, the vowel holds
        player.frame(t)
        t += 1.0 / FPS
    assert len([s for s in player.log if s.kind == "vowel"]) == vowels
    player.resume(t)
    for _ in range(int(4 * FPS)):
        player.frame(t)
        t += 1.0 / FPS
    assert clock.running(t) and clock.bpm_at(t) == pytest.approx(80.0)
    assert len([s for s in player.log if s.kind == "vowel"]) > vowels          # "l'a-mor" after the hold


def test_stop_and_transparency_cues_reach_the_compositor(actors, mattinata):
    from dataclasses import replace

    from aria.intelligence.score.performance import Cue
    performance, score, tracks = mattinata
    cues = (Cue("1:1", 0.0, "action", "Valquiria", "feliz", "Emocoes", time_in=0.2, time_dur=30.0, time_out=0.3),
            Cue("1:4", 1.5, "transparency", "Valquiria", "Emocoes", "Emocoes", value=0.5),
            Cue("2:1", 3.0, "stop", "Valquiria", "Emocoes", "Emocoes"))
    show, player = make(actors, (replace(performance, cues=cues), score, tracks))
    player.start(0.0)
    states = {}
    for i in range(int(4 * FPS)):
        t = i / FPS
        show.step(t)
        g = next(g for g in show.compositor.groups("Valquiria") if g.name == "Emocoes")
        states[round(t, 3)] = (g.transparency, g.active)
    assert states[0.5] == (0.0, "feliz")
    assert states[1.5][0] == 0.5                       # beat 1.5 at 80 BPM = 1.125 s
    assert states[2.5][1] is None                      # stopped at beat 3 = 2.25 s
