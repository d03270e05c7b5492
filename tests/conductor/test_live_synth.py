"""The built-in synthesizer, live: block rendering matches the offline
renderer, notes start on their own frame whatever the block size, and the
live port writes to a real player process with every note exactly
``latency`` after its due time, however late the scheduler woke."""

from __future__ import annotations

import os
import sys
import time

import mido
import numpy as np
import pytest

from aria.clock import MusicalClock
from aria.music import synth
from aria.music.notes import Note
from aria.music.scheduler import Accompaniment
from aria.music.stream import LiveSynthPort, PlayerSink, StreamingSynth, player_command

RATE = 44100


def _timed():
    # times on whole frames (10 ms = 441 frames), so both renderers see the same onsets
    on = lambda p, v=100: mido.Message("note_on", note=p, velocity=v)
    off = lambda p: mido.Message("note_off", note=p)
    return [(0.0, on(60)), (0.1, on(64, 80)), (0.3, off(60)), (0.35, on(60, 60)), (0.5, off(64)),
            (0.6, mido.Message("control_change", control=123, value=0)), (0.62, on(67)), (0.8, off(67))]


def _stream(timed, block: int, frames: int) -> np.ndarray:
    s = StreamingSynth(RATE)
    for t, msg in timed:
        s.schedule(int(round(t * RATE)), msg)
    return np.concatenate([s.render(block) for _ in range(frames // block + 1)])[:frames]


def test_block_rendering_matches_the_offline_renderer():
    timed = _timed()
    offline = synth.render(timed, RATE, start=0.0)
    live = _stream(timed, 256, offline.size)
    assert np.max(np.abs(offline)) > 0.1
    assert np.max(np.abs(live - offline)) < 1e-5


def test_notes_start_on_their_frame_whatever_the_block_size():
    timed = _timed()
    a = _stream(timed, 64, RATE)
    b = _stream(timed, 1000, RATE)
    assert np.array_equal(a, b)
    # a note due at 0.1 s is silent through frame 4410 and sounds right after it
    x = _stream([(0.1, mido.Message("note_on", note=72))], 128, 4500)
    assert np.all(x[:4411] == 0.0) and np.abs(x[4411:4420]).max() > 0.0


def test_a_message_after_its_frame_was_rendered_plays_at_once_and_is_counted():
    s = StreamingSynth(RATE)
    s.render(1000)
    s.schedule(10, mido.Message("note_on", note=60))
    block = s.render(100)
    assert s.late == 1
    assert np.abs(block[1:]).max() > 0      # sounding from the first frame of the next block


def _onsets(samples: np.ndarray, quiet: int = 2000) -> list[int]:
    """First audible frame of each note that follows silence."""
    loud = np.flatnonzero(np.abs(samples) > 1e-7)
    if loud.size == 0:
        return []
    # a note starts at the first loud sample and wherever a silence of more than ``quiet`` ends
    starts = np.concatenate(([loud[0]], loud[1:][np.diff(loud) > quiet]))
    return [int(i) for i in starts]


@pytest.mark.parametrize("offset", [0.0, -12345.0])
def test_the_live_port_writes_each_note_exactly_latency_after_its_due_time(tmp_path, offset):
    # offset: the scheduler runs on another time base (a show's time from 0),
    # which the port takes from it
    show_time = lambda: time.perf_counter() + offset   # noqa: E731
    path = tmp_path / "out.f32"
    sink = PlayerSink(["sh", "-c", f"cat > '{path}'"])
    latency = 0.15    # wide: a loaded shared machine can pause a thread for tens of ms
    port = LiveSynthPort(sink, rate=RATE, latency=latency, preroll=0.0)
    clock = MusicalClock()
    start = show_time() + 0.1
    clock.start(start - 0.1, period=0.25, at=start)      # 240 BPM
    notes = [Note(k, 0.05, 60 + k) for k in range(6)]     # short notes, silence between
    late_sleep = {"n": 0}

    def sleep(s):
        time.sleep(s)
        if late_sleep["n"] < 3 and s > 0:
            late_sleep["n"] += 1
            time.sleep(0.02)    # wake late on purpose: the sound must not move

    acc = Accompaniment(notes, clock, port)
    acc.run(now=show_time, sleep=sleep)
    time.sleep(latency + 0.3)
    port.close()
    samples = np.fromfile(path, dtype="<f4")
    onsets = _onsets(samples)
    expected = [port.frame_of(clock.time_of(k)) for k in range(6)]
    assert len(onsets) == 6
    # the first audible sample is one frame after the onset (the attack starts at 0)
    assert np.max(np.abs(np.array(onsets) - np.array(expected) - 1)) <= 1
    assert port.synth.late == 0
    assert port.silent_since is None


def test_a_player_that_dies_makes_the_port_silent_not_the_show():
    port = LiveSynthPort(PlayerSink([sys.executable, "-c", "pass"]), rate=RATE, latency=0.01)
    deadline = time.time() + 5
    while port.silent_since is None and time.time() < deadline:
        port.send(mido.Message("note_on", note=60))
        time.sleep(0.02)
    assert port.silent_since is not None
    port.send(mido.Message("note_off", note=60))   # still accepts messages
    port.close()


def test_player_command_picks_the_sound_system_present():
    where = {"pw-cat": "/usr/bin/pw-cat", "aplay": "/usr/bin/aplay"}
    assert player_command(48000, ["pipewire", "alsa"], where.get)[:2] == ["/usr/bin/pw-cat", "--playback"]
    cmd = player_command(44100, ["pulseaudio", "alsa"], where.get)      # no pacat: aplay
    assert cmd[0] == "/usr/bin/aplay" and "FLOAT_LE" in cmd and "44100" in cmd
    assert player_command(44100, [], where.get) is None


def test_live_audio_without_fluidsynth_plays_the_builtin_synth_through_the_player(tmp_path, monkeypatch):
    from aria.music.live import open_live_synth
    path = tmp_path / "live.f32"
    monkeypatch.setenv("ARIA_AUDIO_PLAYER", f"sh -c 'cat > {path}'")
    port, what = open_live_synth()
    assert port is not None, what
    assert what.startswith("built-in synthesizer through sh")
    port.send(mido.Message("note_on", note=69, velocity=100))
    time.sleep(0.3)
    port.send(mido.Message("note_off", note=69))
    time.sleep(0.3)
    port.close()
    samples = np.fromfile(path, dtype="<f4")
    assert samples.size > 0.4 * RATE
    # an A: the spectrum's peak is at 440 Hz
    spectrum = np.abs(np.fft.rfft(samples))
    assert abs(np.argmax(spectrum) * RATE / samples.size - 440.0) < 5.0


def test_a_player_command_that_cannot_run_is_a_one_line_reason(monkeypatch):
    from aria.music.live import open_live_synth
    monkeypatch.setenv("ARIA_AUDIO_PLAYER", "sh -c 'cat > x")          # unbalanced quote
    port, why = open_live_synth()
    assert port is None and "ARIA_AUDIO_PLAYER is not a command line" in why and "\n" not in why
    monkeypatch.setenv("ARIA_AUDIO_PLAYER", "/nonexistent/player --raw")
    port, why = open_live_synth()
    assert port is None and why.startswith("silent: cannot start /nonexistent/player")


# A sound card whose clock runs at ``speed`` times the system's: it takes
# 1024-sample chunks, each when the one before has played, and keeps what it
# played; the first line of the file is the time it started playing.
CARD = """
import sys, time
out, rate = open(sys.argv[1], "wb"), float(sys.argv[2]) * float(sys.argv[3])
start, played = None, 0
while True:
    data = sys.stdin.buffer.read(4096)
    if not data:
        break
    if start is None:
        start = time.monotonic()
        open(sys.argv[1] + ".start", "w").write(repr(start))
    out.write(data)
    played += len(data) // 4
    time.sleep(max(0.0, start + played / rate - time.monotonic()))
"""


@pytest.mark.parametrize("speed", [0.98, 1.02])
def test_the_live_port_follows_a_sound_card_whose_clock_drifts(tmp_path, speed):
    """A card 2 % slow (or fast) against the system clock: unfollowed, the
    notes would come 100 ms later (earlier) in five seconds. The port keeps
    its cushion in the pipe, so each note sounds a fixed time after its due
    time on the card's own clock."""
    from aria.music.stream import FOLLOW_DEADBAND
    path = tmp_path / "card.f32"
    port = LiveSynthPort(PlayerSink([sys.executable, "-c", CARD, str(path), str(RATE), str(speed)]), rate=RATE,
                         latency=0.1, preroll=0.04, clock=time.monotonic)
    due = []
    first = time.monotonic() + 2.0        # the player has started and the follower has its windows
    for k in range(11):
        when = first + 0.5 * k
        time.sleep(max(0.0, when - time.monotonic()))
        if k == 0:
            settled = port.followed           # the player's start-up backlog taken out by now
        port.send_at(mido.Message("note_on", note=69, velocity=100), when)
        port.send_at(mido.Message("note_off", note=69), when + 0.1)
        due.append(when)
    time.sleep(0.4)
    port.close()
    samples = np.fromfile(path, dtype="<f4")
    start = float((tmp_path / "card.f32.start").read_text())
    heard = start + np.array(_onsets(samples, quiet=4000)) / (RATE * speed)    # on the card's clock
    assert len(heard) == 11
    lag = heard - np.array(due)
    # no trend where unfollowed it would be 20 ms a second (a slope of 0.02;
    # the median of the pairwise slopes: a note that a paused machine made
    # late does not tilt it), and within the follower's dead band and the
    # card's 23 ms chunks where 100 ms would drift
    t = np.array(due) - due[0]
    slope = np.median([(lag[j] - lag[i]) / (t[j] - t[i]) for i in range(len(t)) for j in range(i + 1, len(t))])
    assert abs(slope) < 0.004, (slope, lag)
    assert np.sum(np.abs(lag - np.median(lag)) < FOLLOW_DEADBAND + 0.012) >= 9, lag
    followed = port.followed - settled        # over the five seconds of notes
    assert np.sign(followed) == (1 if speed < 1 else -1)
    assert abs(followed) == pytest.approx(0.02 * 5.0, abs=0.03)


def test_the_follower_moves_by_the_fill_error_outside_its_dead_band():
    from aria.music.stream import fill_correction
    assert fill_correction(1764 + 441, 1764, 44100) == pytest.approx(0.01)      # 10 ms piled up: write later
    assert fill_correction(1764 - 441, 1764, 44100) == pytest.approx(-0.01)     # eating the cushion
    assert fill_correction(1764 + 44, 1764, 44100) == 0.0                       # 1 ms: the dead band
    assert fill_correction(0, 1764, 44100) == 0.0        # a reader that takes everything says nothing
    assert fill_correction(None, 1764, 44100) == 0.0


def test_closing_does_not_hang_on_a_player_that_stopped_reading():
    # a player that never reads: the pipe fills and the render thread's write blocks
    port = LiveSynthPort(PlayerSink([sys.executable, "-c", "import time; time.sleep(60)"]), rate=RATE,
                         latency=0.01, preroll=1.0)
    time.sleep(0.5)
    started = time.monotonic()
    port.close()
    assert time.monotonic() - started < 8
    assert port.sink.process.poll() is not None


def test_aria_beats_plays_the_accompaniment_live_as_it_is_conducted(tmp_path):
    """``aria beats --accompany MIDI --play`` over a simulated 120 BPM
    conductor (a CSV trajectory, replayed at live speed): every note is
    heard, a beat apart, through the player program."""
    import json
    import subprocess
    from pathlib import Path

    from aria.intelligence.conductor.simulate import Conducting, simulate
    perf = simulate(Conducting(bpm=120, meter="4/4", bars=2, rate_hz=100, lead=0.1, jitter=0.002, rest=0.5,
                               seed=4))
    trajectory = tmp_path / "baton.csv"
    trajectory.write_text("".join(f"{t:.4f},{p[0]:.5f},{p[1]:.5f},{p[2]:.5f}\n" for t, p in zip(perf.t, perf.pos)))
    song = mido.MidiFile(ticks_per_beat=480)
    track = mido.MidiTrack()
    song.tracks.append(track)
    for k in range(8):
        track.append(mido.Message("note_on", note=72, velocity=100, time=0 if k == 0 else 360))
        track.append(mido.Message("note_off", note=72, time=120))    # a sixteenth: silence between the notes
    midi = tmp_path / "song.mid"
    song.save(str(midi))
    audio = tmp_path / "heard.f32"
    done = subprocess.run([sys.executable, "-m", "aria", "beats", "--baton", f"csv:{trajectory}", "--accompany",
                           str(midi), "--play", "--json"], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[2],
                          # CI=1 makes pyfluidsynth print on import; stdout must stay pure JSON
                          env={**os.environ, "CI": "1", "ARIA_AUDIO_PLAYER": f"sh -c 'cat > {audio}'"})
    assert done.returncode == 0, done.stderr
    assert "8 notes to built-in synthesizer through sh" in done.stderr
    beats = json.loads(done.stdout)["beats"]
    assert len(beats) == 8
    onsets = np.array(_onsets(np.fromfile(audio, dtype="<f4"), quiet=4000)) / RATE
    assert len(onsets) == 8
    # the music went at the conductor's tempo: a beat (0.5 s) apart, as the beats were
    assert np.median(np.diff(onsets)) == pytest.approx(np.median(np.diff(beats)), abs=0.02)
    assert np.median(np.diff(onsets)) == pytest.approx(0.5, abs=0.03)


def _energy_onsets(samples: np.ndarray, window: int = 128, hop: int = 8) -> list[float]:
    """Seconds at which the energy of the next ``window`` samples jumps over
    that of the window before (a piano's tail never falls silent), to ``hop``."""
    power = np.concatenate(([0.0], np.cumsum(samples.astype(float) ** 2)))
    out: list[float] = []
    for i in range(window, samples.size - window, hop):
        after, before = power[i + window] - power[i], power[i] - power[i - window] + 1e-12
        if after / window > 1e-6 and after / before > 4 and (not out or i / RATE - out[-1] > 0.1):
            out.append(i / RATE)
    return out


def test_live_fluidsynth_places_notes_at_their_due_time_on_its_own_sample_clock(tmp_path):
    pytest.importorskip("fluidsynth")   # setup.sh installs it
    from aria.music.fluid import find_soundfont
    from aria.music.fluid_port import FluidSynthPort
    soundfont = find_soundfont()
    assert soundfont is not None, "scripts/setup.sh installs timgm6mb-soundfont"
    path = tmp_path / "live.raw"
    # FluidSynth's file driver renders at real-time pace, as for a sound card;
    # 100 ms of latency: a shared machine's pauses of the scheduling thread
    # (seen up to 90 ms here) are absorbed, as the 15 ms late wake-ups below are
    port = FluidSynthPort(soundfont, "file", file=str(path), latency=0.1)
    scheduled: list[tuple[int, str]] = []
    schedule = port._schedule
    port._schedule = lambda msg, tick: (scheduled.append((tick, msg.type)), schedule(msg, tick))
    clock = MusicalClock()
    start = time.perf_counter() + 0.3
    clock.start(start - 0.3, period=0.3, at=start)     # 200 BPM
    late = {"n": 0}

    def sleep(s):
        time.sleep(s)
        if late["n"] < 3 and s > 0:
            late["n"] += 1
            time.sleep(0.015)    # wake late on purpose

    acc = Accompaniment([Note(k, 0.1, 60) for k in range(5)], clock, port)   # one key: one attack shape
    acc.run(sleep=sleep)
    # until the synthesizer has rendered past the last note (a loaded machine may hold its thread back)
    deadline = time.monotonic() + 20
    while port._seq.get_tick() < max(tick for tick, _ in scheduled) + 400 and time.monotonic() < deadline:
        time.sleep(0.02)
    port.close()
    ons = np.array([tick for tick, kind in scheduled if kind == "note_on"]) / 1000.0
    assert len(ons) == 5
    # placed a beat (0.3 s) apart on the synthesizer's clock, the late wake-ups not heard
    assert np.max(np.abs(np.diff(ons) - 0.3)) < 0.002, np.diff(ons)
    # and heard where they were placed: the file's samples are the sequencer's
    # clock (tick 0 is where the sequencer joined the running synthesizer),
    # to FluidSynth's 64-sample blocks and the onset finder's 8-sample hop
    samples = np.fromfile(path, dtype="<f4").reshape(-1, 2).mean(axis=1)
    assert np.isfinite(samples).all()       # nothing but sound reaches the device, from the first block
    heard = np.array(_energy_onsets(samples))
    assert len(heard) == 5, heard
    lag = heard - ons
    # (the file driver renders on a timer thread: a shared machine's pause of
    # that thread can move one note of the file, never the ticks above)
    assert np.sum(np.abs(lag - np.median(lag)) < 0.0015) >= 4, lag
