"""The accompaniment follows the conductor: notes in beats through the
clock to a mido output, all notes off, MIDI files, the built-in synth."""

from __future__ import annotations

import time
import wave

import mido
import numpy as np
import pytest

from aria.clock import MusicalClock
from aria.intelligence.conductor.follower import FollowerSettings
from aria.intelligence.conductor.session import Conductor
from aria.intelligence.conductor.simulate import Conducting, simulate
from aria.intelligence.devices.base import DeviceRunner
from aria.intelligence.devices.events import Event
from aria.intelligence.devices.hid_input import ScriptedHid, WiiRemote, WiiSettings
from aria.music.notes import Note, read_midi_file
from aria.music.scheduler import Accompaniment, CaptureOutput
from aria.music.synth import render, render_note, write_wav, SynthOutput


def conduct_with_accompaniment(c: Conducting, beats: int):
    """Virtual time in 1 ms steps: samples arrive at their time, the
    scheduler ticks every millisecond."""
    perf = simulate(c)
    conductor = Conductor(FollowerSettings(anticipation=c.lead))
    now = [0.0]
    out = CaptureOutput(clock=lambda: now[0])
    acc = Accompaniment([Note(k, 0.5, 60 + k % 12) for k in range(beats)], conductor.clock, out)
    i = 0
    for step in range(int((perf.t[-1] + 1.0) * 1000)):
        now[0] = step / 1000.0
        while i < len(perf.t) and perf.t[i] <= now[0]:
            conductor.handle(Event(float(perf.t[i]), "baton", "sample", {"pos": perf.pos[i].tolist()}))
            i += 1
        acc.tick(now[0])
    ons = [t for t, m in out.messages if m.type == "note_on"]
    return perf, conductor, np.array(ons)


@pytest.mark.parametrize("factor", [1.2, 0.8])
def test_accompaniment_follows_a_tempo_step_within_two_beats(factor):
    step = 12
    c = Conducting(bpm=100, bars=7, rate_hz=100, jitter=0.003, noise=0.001, steps=((step, factor),), seed=8)
    perf, conductor, ons = conduct_with_accompaniment(c, beats=26)
    n = min(len(ons), len(perf.sound_beats))
    err = ons[:n] - perf.sound_beats[:n]
    assert n >= 26
    assert abs(err[0]) <= 0.070      # the first note waits for the downbeat the preparation announced
    assert np.all(np.abs(err[4:step + 1]) <= 0.030), np.round(err * 1000)
    assert np.all(np.abs(err[step + 3:n]) <= 0.030), np.round(err * 1000)


def test_stop_seek_and_device_loss_silence_everything():
    clock = MusicalClock()
    clock.start(0.0, period=0.5)
    out = CaptureOutput(clock=lambda: 0.0)
    acc = Accompaniment([Note(0, 4, 60), Note(0, 4, 64, channel=1), Note(2, 1, 67)], clock, out)
    acc.tick(0.1)
    assert acc.sounding == {(0, 60), (1, 64)}
    acc.seek(3.0)
    offs = [m for _, m in out.messages if m.type == "note_off"]
    assert sorted(m.note for m in offs) == [60, 64]
    assert {m.channel for _, m in out.messages if m.type == "control_change" and m.control == 123} == {0, 1}
    acc.tick(1.6)      # beat 3.2: the note at beat 2 was skipped by the seek, its off too
    assert acc.sounding == set()
    # a device loss on the conductor's tracker silences the accompaniment
    acc2 = Accompaniment([Note(0, 8, 48)], clock, out)
    acc2.tick(0.2)
    wii = WiiRemote(ScriptedHid([OSError("gone")]), WiiSettings(mode="accel"))
    runner = DeviceRunner(wii, lambda e: None, sleep=lambda s: None, on_lost=acc2.all_notes_off)
    runner.step()
    assert acc2.sounding == set()


def test_repeated_note_is_released_before_it_sounds_again():
    clock = MusicalClock()
    clock.start(0.0, period=0.5)
    out = CaptureOutput(clock=lambda: 0.0)
    acc = Accompaniment([Note(0, 1, 60), Note(1, 1, 60)], clock, out)
    acc.tick(0.6)
    assert [m.type for _, m in out.messages] == ["note_on", "note_off", "note_on"]


def test_a_port_that_fails_does_not_stop_the_show():
    class Broken(mido.ports.BaseOutput):
        def _send(self, msg):
            raise OSError("unplugged")
    clock = MusicalClock()
    clock.start(0.0, period=0.5)
    acc = Accompaniment([Note(0, 1, 60)], clock, Broken())
    acc.tick(1.0)
    acc.all_notes_off()
    assert acc.sent == 0 and acc.finished


def test_midi_file_is_read_in_beats_whatever_its_tempo(tmp_path):
    mid = mido.MidiFile(ticks_per_beat=96)
    track = mido.MidiTrack()
    track.append(mido.MetaMessage("set_tempo", tempo=300000))
    track.append(mido.Message("note_on", note=60, velocity=90, time=0))
    track.append(mido.Message("note_on", note=64, velocity=70, time=48))
    track.append(mido.Message("note_off", note=60, time=48))
    track.append(mido.Message("note_on", note=64, velocity=0, time=96))
    mid.tracks.append(track)
    path = tmp_path / "a.mid"
    mid.save(str(path))
    assert read_midi_file(path) == [Note(0.0, 1.0, 60, 90), Note(0.5, 1.5, 64, 70)]
    (tmp_path / "bad.mid").write_bytes(b"MThd nonsense")
    from aria.errors import FileError
    with pytest.raises(FileError):
        read_midi_file(tmp_path / "bad.mid")


def test_scheduler_in_real_time_is_on_the_clock():
    clock = MusicalClock()
    start = time.perf_counter() + 0.05
    clock.start(start - 0.05, period=0.1, beat=0.0, at=start)
    out = CaptureOutput()
    acc = Accompaniment([Note(k * 0.5, 0.25, 60) for k in range(16)], clock, out)
    acc.run()
    late = np.array([t - clock.time_of(k * 0.5) for k, (t, m) in
                     enumerate([x for x in out.messages if x[1].type == "note_on"])])
    assert len(late) == 16
    assert np.all(late >= -1e-6)          # never before its beat
    # usually well under a millisecond (bench/conductor.py); a busy shared
    # machine preempts the process now and then for tens of ms
    assert np.median(late) <= 0.020


def test_synth_pitch_envelope_and_wav(tmp_path):
    rate = 22050
    a4 = render_note(69, 127, 0.5, rate)
    spectrum = np.abs(np.fft.rfft(a4[: rate // 2]))
    assert np.fft.rfftfreq(rate // 2, 1 / rate)[np.argmax(spectrum)] == pytest.approx(440.0, abs=2.5)
    assert abs(a4[0]) < 1e-3 and abs(a4[-1]) < 1e-3          # no click at either end
    out = SynthOutput(clock=iter([0.0, 0.5, 1.0, 1.5, 2.0]).__next__)
    for msg in (mido.Message("note_on", note=60, velocity=100), mido.Message("note_on", note=64, velocity=100),
                mido.Message("note_off", note=60), mido.Message("control_change", control=123, value=0)):
        out.send(msg)
    samples = out.render(rate)
    assert samples.dtype == np.float32 and np.max(np.abs(samples)) <= 1.0
    assert samples.size == pytest.approx((1.5 + 0.5 + 0.12) * rate, abs=2)
    assert np.array_equal(samples, render(out.messages, rate))    # deterministic
    path = tmp_path / "out.wav"
    write_wav(path, samples, rate)
    with wave.open(str(path)) as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate(), w.getnframes()) == (1, 2, rate, samples.size)


def test_a_conducted_log_renders_offline_with_notes_on_the_beats(tmp_path):
    from aria.intelligence.devices.log import read_log, replay
    from aria.music.synth import render_accompaniment
    from pathlib import Path
    log = read_log(Path(__file__).resolve().parents[2] / "devices" / "logs" / "baton-default.jsonl")
    conductor = Conductor(FollowerSettings(anticipation=log.header["anticipation"]))
    replay(log.events, conductor.handle)
    rate = 8000
    notes = [Note(k, 0.25, 72) for k in range(0, 60, 4)]      # one note per bar
    samples = render_accompaniment(notes, conductor.clock, rate)
    write_wav(tmp_path / "acc.wav", samples, rate)
    # onsets: where the 10 ms energy first rises after silence
    frame = rate // 100
    energy = np.add.reduceat(samples.astype(float) ** 2, np.arange(0, samples.size, frame))
    loud = energy > 0.1 * energy.max()
    onsets = np.flatnonzero(loud[1:] & ~loud[:-1]) + 1
    reference = np.array(log.header["reference_beats"])[0:60:4]
    got = onsets[: len(reference)] * frame / rate
    assert len(onsets) == len(reference)
    # the clock under rubato and a conductor's 12 ms jitter, phase errors
    # spread over a beat: measured median ~15 ms, worst ~90 ms
    err = np.abs(got - reference)
    assert np.median(err) < 0.030 and np.max(err) < 0.100


def _notes_messages():
    return [(0.0, mido.Message("note_on", note=69, velocity=110)), (0.5, mido.Message("note_off", note=69)),
            (0.6, mido.Message("control_change", control=123, value=0))]


def test_fluidsynth_renders_when_installed():
    pytest.importorskip("fluidsynth")
    from aria.music.fluid import fluidsynth_available, render_fluidsynth
    if not fluidsynth_available():
        pytest.skip("no soundfont installed")
    rate = 22050
    samples = render_fluidsynth(_notes_messages(), rate=rate)
    assert samples.dtype == np.float32 and samples.size == pytest.approx(0.6 * rate + 0.8 * rate, abs=2)
    note = samples[: rate // 2].astype(float)
    spectrum = np.abs(np.fft.rfft(note * np.hanning(note.size)))
    peak = np.fft.rfftfreq(note.size, 1 / rate)[np.argmax(spectrum)]
    assert min(abs(peak - 440.0 * k) for k in (1, 2, 3)) < 6.0       # A4 or one of its partials
    assert np.sqrt(np.mean(note ** 2)) > 10 * np.sqrt(np.mean(samples[-rate // 4:].astype(float) ** 2) + 1e-12)


def test_render_best_falls_back_to_the_builtin_synth(monkeypatch):
    import aria.music.fluid as fluid
    monkeypatch.setattr(fluid, "fluidsynth_available", lambda soundfont=None: False)
    samples, which = fluid.render_best(_notes_messages(), rate=8000)
    assert which == "builtin"
    assert np.array_equal(samples, render(_notes_messages(), 8000))
    assert fluid.find_soundfont("/no/such/font.sf2") is None


def test_a_realtime_accompaniment_thread_asks_for_priority_and_its_children_do_not_inherit_it():
    import os
    import subprocess
    import sys
    import threading
    import time

    from aria.clock import MusicalClock
    from aria.music.notes import Note
    from aria.music.scheduler import Accompaniment, CaptureOutput
    clock = MusicalClock()
    now = time.perf_counter()
    clock.start(now, period=0.1, at=now + 0.02)
    out = CaptureOutput()
    child_policy = []
    acc = Accompaniment([Note(k, 0.05, 60) for k in range(4)], clock, out,
                        on_send=lambda msg, t, beat: child_policy.append(subprocess.run(
                            [sys.executable, "-c", "import os; print(os.sched_getscheduler(0))"],
                            capture_output=True, text=True).stdout.strip()) if beat == 0 and msg.type == "note_on"
                        else None)
    policies = []
    main_before = os.sched_getscheduler(0)

    def play():
        acc.run(realtime=True)
        policies.append(os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0))

    thread = threading.Thread(target=play)
    thread.start()
    thread.join(10)
    assert not thread.is_alive()
    assert len([m for _, m in out.messages if m.type == "note_on"]) == 4
    # the thread runs at the policy its report names (FIFO where allowed, else the ordinary one)
    assert policies == [os.SCHED_FIFO if acc.priority.startswith("real-time") else os.SCHED_OTHER], acc.priority
    # the calling thread alone was raised, and a program it starts runs at the ordinary policy
    assert os.sched_getscheduler(0) == main_before
    assert child_policy == [str(os.SCHED_OTHER)]
