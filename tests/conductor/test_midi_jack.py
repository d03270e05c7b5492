"""MIDI input on real ports: a JACK server with the dummy driver (no sound
hardware) carries MIDI between rtmidi clients, so these tests send MIDI
clock, notes and controllers through a real MIDI system into the adapter
and into ``aria beats``, and pull a port out from under it and put it back.
``scripts/setup.sh`` installs jackd2; without it they are skipped."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import mido
import numpy as np
import pytest

from aria.intelligence.devices.base import DeviceRunner
from aria.intelligence.devices.midi_input import MidiInput, midi_backend
from aria.intelligence.devices.profile import load_profile
from aria.intelligence.devices.registry import adapter_from_profile

ROOT = Path(__file__).resolve().parents[2]


def _die_with_parent() -> None:
    """In the child before exec: a killed test run takes its JACK server with it."""
    import ctypes
    import signal
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG


@pytest.fixture(scope="module")
def jack():
    """A private JACK server (dummy audio driver) for this module's clients."""
    if shutil.which("jackd") is None:
        pytest.skip("jackd is not installed (scripts/setup.sh installs jackd2)")
    name = f"aria-test-{os.getpid()}"
    saved = {k: os.environ.get(k) for k in ("JACK_DEFAULT_SERVER", "JACK_NO_START_SERVER",
                                           "JACK_NO_AUDIO_RESERVATION")}
    os.environ.update(JACK_DEFAULT_SERVER=name, JACK_NO_START_SERVER="1", JACK_NO_AUDIO_RESERVATION="1")
    # 1024-frame periods (21 ms): on a loaded machine without real-time
    # scheduling, shorter ones overrun and JACK drops the MIDI of those cycles
    server = subprocess.Popen(["jackd", "--no-realtime", "-n", name, "-d", "dummy", "-r", "48000", "-p", "1024"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, preexec_fn=_die_with_parent)
    backend = midi_backend("jack")
    deadline = time.monotonic() + 10
    while True:
        try:
            probe = backend.open_output("aria-probe", virtual=True)
            probe.close()
            break
        except Exception:
            if time.monotonic() > deadline or server.poll() is not None:
                server.kill()
                pytest.fail("the JACK server did not start")
            time.sleep(0.1)
    yield backend
    server.terminate()
    try:
        server.wait(5)
    except subprocess.TimeoutExpired:
        server.kill()
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def _sender(backend, name: str):
    out = backend.open_output(name, virtual=True)
    deadline = time.monotonic() + 5
    while not any(name in n for n in backend.get_input_names()):
        assert time.monotonic() < deadline, "the virtual port never appeared"
        time.sleep(0.05)
    return out, next(n for n in backend.get_input_names() if name in n)


def _wait_connected(port: str, timeout: float = 10.0) -> None:
    """Until JACK lists a connection on ``port`` (a reader opened it): what
    is sent before that is lost."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        lines = subprocess.run(["jack_lsp", "-c"], capture_output=True, text=True).stdout.splitlines()
        for i, line in enumerate(lines[:-1]):
            if line == port and lines[i + 1].startswith((" ", "\t")):
                return
        time.sleep(0.05)
    raise AssertionError(f"no reader connected to {port!r}")


@contextlib.contextmanager
def _child(args: list[str], out):
    """A child process (its output piped) and the port that sends to it,
    both ended however the test leaves."""
    child = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        yield child
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
        out.close()


def _step_until(runner: DeviceRunner, done, timeout: float) -> None:
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        runner.step()


def _sleep_until(t: float) -> None:
    while (left := t - time.monotonic()) > 0:
        time.sleep(left)


def test_clock_notes_and_controllers_through_a_real_jack_port(jack):
    out, port_name = _sender(jack, "aria-keys")
    mappings = [{"input": "note", "number": 60, "event": "action", "actor": "Giggio", "action": "sorriso"},
                {"input": "cc", "number": 7, "event": "transparency", "actor": "Giggio", "group": "All"}]
    adapter = MidiInput(port_name, mappings, api="jack")
    events: list = []
    runner = DeviceRunner(adapter, events.append, read_timeout=0.005)
    runner.start()          # reading while the clock is sent: events are stamped on arrival
    try:
        _wait_connected(port_name)
        out.send(mido.Message("start"))
        sent = []
        first = time.monotonic()
        for i in range(48):                      # two beats at 120 BPM, on deadlines so sleeps do not add up
            _sleep_until(first + i * 0.5 / 24)
            sent.append(time.monotonic())
            out.send(mido.Message("clock"))
        out.send(mido.Message("note_on", note=60, velocity=127))
        out.send(mido.Message("control_change", control=7, value=64))
        out.send(mido.Message("note_off", note=60))
        time.sleep(0.3)
    finally:
        runner.stop()
        adapter.close()
        out.close()
    kinds = [e.kind for e in events]
    assert kinds[0] == "start" and kinds.count("clock") == 48
    clocks = [e.t for e in events if e.kind == "clock"]
    # stamped on arrival through a real MIDI system: the sender's times plus
    # JACK's 21 ms cycle (and what a loaded shared machine adds now and then)
    lag = np.array(clocks) - np.array(sent)
    assert np.all(lag > 0) and np.median(lag) < 0.03 and np.percentile(lag, 75) < 0.045, np.round(lag, 3)
    # the tempo from a least-squares line through the clocks, as the MIDI-clock source computes it
    slope = np.polyfit(np.arange(48), clocks, 1)[0]
    # (the clock math itself is tested to the millisecond with synthetic jitter
    # in test_conductor_midi_osc.py; here a shared machine's pauses of up to
    # 100 ms now and then move a few clocks)
    assert 60.0 / (24 * slope) == pytest.approx(120.0, rel=0.08)
    actions = [e for e in events if e.kind == "action"]
    assert len(actions) == 1 and actions[0].data["intensity"] == pytest.approx(1.0)
    assert [e.kind for e in events if e.kind in ("action", "stop_action", "transparency")] == [
        "action", "transparency", "stop_action"]
    transparency = next(e for e in events if e.kind == "transparency")
    assert transparency.data["value"] == pytest.approx(64 / 127, abs=1e-6)


def test_a_jack_port_that_vanishes_is_reopened_when_it_returns(jack):
    out, port_name = _sender(jack, "aria-vanish")
    adapter = MidiInput(port_name, api="jack", check_every=0.1)
    events, lost = [], []
    runner = DeviceRunner(adapter, events.append, first=0.02, longest=0.1, on_lost=lambda: lost.append(1))
    try:
        runner.step()
        _wait_connected(port_name)
        out.send(mido.Message("start"))
        _step_until(runner, lambda: events, 3)
        assert [e.kind for e in events] == ["start"]
        out.close()                                    # the sending program quits
        _step_until(runner, lambda: lost, 3)
        assert lost and adapter.stats.losses == 1
        for _ in range(3):
            runner.step()                              # refused while it is away
        assert not runner.is_open
        out, _ = _sender(jack, "aria-vanish")         # and comes back under the same name
        _step_until(runner, lambda: runner.is_open, 5)
        assert runner.is_open and adapter.stats.reconnects == 1
        _wait_connected(port_name)
        out.send(mido.Message("stop"))
        _step_until(runner, lambda: len(events) >= 2, 3)
        assert [e.kind for e in events] == ["start", "stop"]
    finally:
        adapter.close()
        out.close()


def test_aria_beats_follows_midi_clock_from_a_jack_port(jack, tmp_path):
    out, port_name = _sender(jack, "aria-sequencer")
    profile = tmp_path / "jack-clock.toml"
    profile.write_text('[device]\nname = "sequencer over JACK"\nadapter = "midi"\nport = "default"\napi = "jack"\n'
                       '\n[conductor]\nanticipation = 0.0\n')
    ready = tmp_path / "ready"
    # the child opens the port, then the test sends; `aria beats` stops after --seconds
    with _child(
        [sys.executable, "-c",
         "import sys, pathlib; from aria.cli import main; "
         "import aria.intelligence.devices.midi_input as m; "
         "opened = m.MidiInput.open\n"
         "def open_and_say(self):\n"
         "    opened(self); pathlib.Path(sys.argv[1]).write_text('open')\n"
         "m.MidiInput.open = open_and_say\n"
         "sys.exit(main(['beats', '--baton', 'midi:' + sys.argv[2], '--profile', sys.argv[3], '--json', "
         "'--seconds', '4']))",
         str(ready), port_name, str(profile)], out) as child:
        deadline = time.monotonic() + 20
        while not ready.exists():
            assert time.monotonic() < deadline and child.poll() is None, child.stderr.read() if child.poll() is not None else ""
            time.sleep(0.05)
        _wait_connected(port_name)
        out.send(mido.Message("start"))
        first = time.monotonic()
        for i in range(24 * 5 + 1):                   # five beats at 100 BPM
            _sleep_until(first + i * 0.6 / 24)
            out.send(mido.Message("clock"))
        stdout, stderr = child.communicate(timeout=30)
    assert child.returncode == 0, stderr
    result = json.loads(stdout)
    beats = result["beats"]
    assert len(beats) >= 4
    gaps = [b - a for a, b in zip(beats, beats[1:])]
    # the beats' spacing is the sender's to within JACK's 21 ms cycle (a
    # loaded shared machine may hold one back now and then); on average, exact
    assert np.median(gaps) == pytest.approx(0.6, abs=0.025), result
    assert (beats[-1] - beats[1]) / (len(beats) - 2) == pytest.approx(0.6, abs=0.03), result
    assert result["tempo"][-1] == pytest.approx(100.0, rel=0.08)


def test_a_profile_names_the_midi_api_and_a_wrong_one_is_a_file_line_error(tmp_path):
    from aria.errors import FileError
    good = tmp_path / "jack.toml"
    good.write_text('[device]\nadapter = "midi"\nport = "x"\napi = "jack"\n')
    assert adapter_from_profile(load_profile(good)).api == "jack"
    bad = tmp_path / "bad.toml"
    bad.write_text('[device]\nadapter = "midi"\nport = "x"\napi = "jak"\n')
    with pytest.raises(FileError) as err:
        load_profile(bad)
    assert f"{bad}:4:" in str(err.value) and "api must be one of" in str(err.value)
    # any profile's api is checked: a midi: source takes it whatever the adapter
    other = tmp_path / "other.toml"
    other.write_text('[device]\nadapter = "serial"\napi = "jak"\n')
    with pytest.raises(FileError) as err:
        load_profile(other)
    assert f"{other}:3:" in str(err.value) and "api must be one of" in str(err.value)


def test_aria_devices_lists_jack_ports_and_learns_a_controller_through_one(jack, tmp_path):
    out, port_name = _sender(jack, "aria-lightning")
    listed = subprocess.run([sys.executable, "-m", "aria", "devices", "--api", "jack", "--json"],
                            capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert listed.returncode == 0, listed.stderr
    assert port_name in json.loads(listed.stdout)["midi"]["inputs"]
    profile = tmp_path / "lightning.toml"
    profile.write_text('# a Buchla Lightning over JACK\n[device]\nadapter = "midi"\nport = "default"\napi = "jack"\n')
    with _child([sys.executable, "-m", "aria", "devices", "--learn", str(profile), "--api", "jack", "--port",
                 port_name, "--map", "event=transparency", "actor=Giggio", "group=All", "--timeout", "20"],
                out) as learner:
        _wait_connected(port_name, timeout=20)
        out.send(mido.Message("control_change", channel=2, control=21, value=90))
        stdout, stderr = learner.communicate(timeout=30)
    assert learner.returncode == 0, stderr
    learned = json.loads(stdout)
    assert learned == {"input": "cc", "channel": 3, "number": 21, "event": "transparency", "actor": "Giggio",
                       "group": "All"}
    saved = load_profile(profile)
    assert saved.mappings == (learned,)
    assert profile.read_text().startswith("# a Buchla Lightning over JACK\n")    # the rest of the file kept
    bad = subprocess.run([sys.executable, "-m", "aria", "devices", "--api", "jak"], capture_output=True, text=True,
                         cwd=ROOT, timeout=60)
    assert bad.returncode == 2 and "--api must be one of" in bad.stderr
