"""``aria perform`` in a real window (Xvfb, GLX on llvmpipe), conducted by
the bundled baton log, with IFP, VMC out and the device log recorded."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time


from aria.intelligence.devices.log import read_log
from aria.performing.production import DEFAULT_LOG

from e2e_fixtures import Lines, VmcReceiver, aria, aria_process

LOG = f"log:{DEFAULT_LOG}"




def test_200_frames_of_the_default_performance_and_a_clean_exit(display, e2e_cache, tmp_path):
    record = tmp_path / "perform.jsonl"
    done = aria("perform", "--baton", LOG, "--frames", "200", "--size", "320x180", "--no-audio",
                "--record", str(record), env={"DISPLAY": display}, timeout=120)
    assert "stopped after 200 frames" in done.stderr and "Traceback" not in done.stderr
    log = read_log(record)
    assert log.header["recorded_by"] == "aria perform" and log.malformed == 0
    assert log.events and all(e.kind == "sample" for e in log.events)
    times = [e.t for e in log.events]
    assert times == sorted(times), "recorded in the order handled, on the show's clock"


def test_ifp_and_vmc_out_while_the_baton_conducts(display, e2e_cache, tmp_path):
    from aria.ifp.client import Client
    receiver = VmcReceiver()
    proc = aria_process("perform", "--baton", LOG, "--seconds", "7", "--size", "320x180", "--no-audio",
                        "--ifp", "--port", "0", "--vmc-out", f"127.0.0.1:{receiver.port}",
                        env={"DISPLAY": display})
    lines = Lines(proc.stderr)
    try:
        port = int(re.search(r"IFP/1.0 on 127.0.0.1:(\d+)", lines.wait_for("IFP/1.0 on")).group(1))
        with Client("127.0.0.1", port) as client:
            assert client.actors() == ["Giggio", "Valquiria"]
            client.execute("Valquiria", "Emocoes", "feliz")        # an IFP client drives a singer meanwhile
        assert proc.wait(60) == 0, lines.text()
    finally:
        if proc.poll() is None:
            proc.kill()
        receiver.close()
    frames = int(re.search(r"stopped after (\d+) frames at beat ([\d.]+)", lines.text()).group(1))
    beat = float(re.search(r"at beat ([\d.]+)", lines.text()).group(1))
    assert beat > 4, "the log conducted the clock"
    for actor in (0, 1):
        messages = receiver.messages[actor]
        applies = sum(1 for address, _ in messages if address == "/VMC/Ext/Blend/Apply")
        assert applies >= 0.95 * frames, (applies, frames)        # one per frame (UDP on loopback)
        names = {params[0] for address, params in messages if address == "/VMC/Ext/Blend/Val"}
        assert {"jawOpen", "eyeBlinkLeft", "aa", "blink"} <= names
        assert any(address == "/VMC/Ext/Bone/Pos" and params[0] == "Head" for address, params in messages)


def test_esc_quits(display, e2e_cache):
    proc = aria_process("perform", "--baton", LOG, "--seconds", "60", "--size", "320x180", "--no-audio",
                        env={"DISPLAY": display})
    lines = Lines(proc.stderr)
    started = time.monotonic()
    try:
        lines.wait_for("Esc or Q quits")
        # On a loaded machine the window may not be mapped or focusable yet: try a few times,
        # until the show says it stopped (xdotool may report an error for a window that
        # closed under it: the key did arrive). No --sync on windowfocus: without a window
        # manager the new window may have the focus already, and xdotool would wait forever.
        for attempt in range(5):
            time.sleep(0.5 + attempt)
            try:
                subprocess.run(["xdotool", "search", "--sync", "--name", "Aria — Mattinata", "windowfocus", "%1",
                                "key", "Escape"], env={**os.environ, "DISPLAY": display}, timeout=10,
                               capture_output=True)
            except subprocess.TimeoutExpired:
                pass
            deadline = time.monotonic() + 3
            while "stopped after" not in lines.text() and time.monotonic() < deadline:
                time.sleep(0.05)
            if "stopped after" in lines.text():
                break
        assert "stopped after" in lines.text(), "Escape did not close the window"
        assert proc.wait(20) == 0
        assert time.monotonic() - started < 45, "closed by --seconds, not by Escape:\n" + lines.text()
    finally:
        if proc.poll() is None:
            proc.kill()


def test_without_a_display_one_line_points_to_render(e2e_cache):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run([os.sys.executable, "-m", "aria", "perform"], capture_output=True, text=True, env=env,
                          timeout=60)
    assert done.returncode != 0
    assert done.stderr.strip().count("\n") == 0 and "aria render" in done.stderr
    done = aria("perform", env={"DISPLAY": ":9999"}, check=False)      # a display that is not there
    assert done.returncode != 0 and "aria render" in done.stderr and "Traceback" not in done.stderr


def test_a_recording_that_stops_conducting_closes_the_window_after_the_hold(display, e2e_cache, tmp_path):
    short = tmp_path / "short.jsonl"
    short.write_text("".join(DEFAULT_LOG.read_text().splitlines(keepends=True)[:400]))   # 4 s of it
    done = aria("perform", "--baton", f"log:{short}", "--size", "320x180", "--no-audio",
                env={"DISPLAY": display}, timeout=60)
    assert "the recording has ended at beat" in done.stderr and "the music holds" in done.stderr
    beat = float(re.search(r"stopped after \d+ frames at beat ([\d.]+)", done.stderr).group(1))
    assert 2 <= beat < 10, "it held where the recording stopped conducting"


def test_kiosk_console_only_after_the_unlock_word(display, e2e_cache):
    proc = aria_process("perform", "--kiosk", "--baton", "mouse", "--seconds", "60", "--no-audio",
                        env={"DISPLAY": display})
    lines = Lines(proc.stderr)
    env = {**os.environ, "DISPLAY": display}

    def keys(*args: str) -> None:
        subprocess.run(["xdotool", "search", "--sync", "--name", "Aria — Mattinata", "windowfocus", "--sync",
                        *args], env=env, check=True, timeout=20, capture_output=True)
    try:
        lines.wait_for("kiosk: waiting")
        time.sleep(0.5)
        keys("key", "grave")                      # the console's usual key does nothing in a kiosk
        keys("type", "--delay", "60", "aria")
        lines.wait_for("console shown")
        keys("type", "--delay", "60", "aria")
        lines.wait_for("console hidden")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert lines.text().count("console ") == 2, lines.text()


def test_the_mouse_and_the_space_bar_conduct_and_are_recorded(display, e2e_cache, tmp_path):
    record = tmp_path / "mouse.jsonl"
    proc = aria_process("perform", "--baton", "mouse", "--seconds", "60", "--size", "320x180", "--no-audio",
                        "--record", str(record), env={"DISPLAY": display})
    lines = Lines(proc.stderr)
    env = {**os.environ, "DISPLAY": display}

    def xdo(*args: str) -> None:
        subprocess.run(["xdotool", *args], env=env, check=True, timeout=20, capture_output=True)
    try:
        lines.wait_for("Esc or Q quits")
        time.sleep(0.5)
        xdo("search", "--sync", "--name", "Aria — Mattinata", "windowfocus", "--sync")
        for _ in range(4):
            xdo("key", "space")
            time.sleep(0.45)
        xdo("search", "--name", "Aria — Mattinata", "mousemove", "--window", "%1", "160", "40")
        xdo("mousedown", "1")
        for y in (60, 90, 120, 150, 120, 90):
            xdo("search", "--name", "Aria — Mattinata", "mousemove", "--window", "%1", "160", str(y))
            time.sleep(0.05)
        xdo("mouseup", "1")
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    log = read_log(record)
    taps = [e for e in log.events if e.kind == "tap"]
    samples = [e for e in log.events if e.kind == "sample" and e.source == "mouse"]
    assert len(taps) == 4 and len(samples) >= 4, log.events
    heights = [e.data["pos"][1] for e in samples]
    assert max(heights) - min(heights) > 0.02, "the pointer's height is the baton's"
    beats = int(re.search(r"(\d+) beats conducted", lines.text()).group(1))
    assert beats >= 3, "the taps are followed as beats"


def test_live_sound_from_the_builtin_synthesizer_through_a_player(display, e2e_cache, tmp_path):
    # no FluidSynth audio device here: the built-in synthesizer plays the
    # accompaniment live, into the player program named in $ARIA_AUDIO_PLAYER
    import numpy as np
    heard = tmp_path / "heard.f32"
    done = aria("perform", "--baton", LOG, "--seconds", "6", "--size", "320x180",
                env={"DISPLAY": display, "ARIA_AUDIO_PLAYER": f"sh -c 'cat > {heard}'"}, timeout=120)
    assert "accompaniment: built-in synthesizer through sh" in done.stderr, done.stderr[-2000:]
    samples = np.fromfile(heard, dtype="<f4")
    rate = 44100
    assert samples.size > 3 * rate                          # rendered on the clock for the whole run
    assert np.abs(samples[: rate]).max() == 0.0            # silence before the conductor's first beat
    assert np.abs(samples[2 * rate:]).max() > 0.05          # and the accompaniment after it
