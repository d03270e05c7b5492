"""``aria serve``, ``aria ifp`` and their messages."""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from aria import cli
from aria.commands import serve
from aria.ifp import Client, set_password

PROJECT = Path(__file__).resolve().parents[2]


@pytest.fixture
def served(tmp_path):
    """``aria serve --headless --port 0 --users FILE`` in a subprocess."""
    users = tmp_path / "users"
    set_password(users, "maestro", "baton-2571", n=2 ** 10)
    process = subprocess.Popen([sys.executable, "-m", "aria", "serve", "--headless", "--port", "0", "--fps", "100",
                                "--users", str(users), "--seconds", "60"],
                               cwd=PROJECT, stderr=subprocess.PIPE, text=True)
    line = process.stderr.readline()
    match = re.search(r"IFP/1\.0 on 127\.0\.0\.1:(\d+), auth on \(1 users\); actors Giggio Valquiria", line)
    assert match, line
    yield process, int(match.group(1))
    if process.poll() is None:
        process.kill()
    process.wait(5)


def test_serve_runs_the_show_and_stops_cleanly_on_sigterm(served, capsys, monkeypatch):
    process, port = served
    with Client("127.0.0.1", port) as c:
        assert c.request("GET Actors").code == 401
        c.auth("maestro", "baton-2571")
        action_id = c.execute("Valquiria", "Emocoes", "feliz", time_in=0, time_dur=0.1, time_out=0)
        assert c.wait_ended(action_id, timeout=5)              # the frame loop really runs
    monkeypatch.setenv("ARIA_IFP_PASSWORD", "baton-2571")
    assert cli.main(["ifp", "--port", str(port), "--user", "maestro", "GET", "Actors"]) == 0
    assert capsys.readouterr().out == "IFP/1.0 200 OK\nNumber of Actors: 2\nActor Names: Giggio Valquiria\n\n"
    monkeypatch.setenv("ARIA_IFP_PASSWORD", "wrong")
    assert cli.main(["ifp", "--port", str(port), "--user", "maestro", "GET", "Actors"]) == 1
    assert "AUTH failed: 401 Unauthorized" in capsys.readouterr().err
    process.send_signal(signal.SIGTERM)
    assert process.wait(10) == 0
    assert "stopped" in process.stderr.read()


def test_ifp_one_request_exit_codes_and_wait(server, capsys):
    port = str(server.port)
    assert cli.main(["ifp", "--port", port, "GET", "Actions", "giggio"]) == 1
    assert capsys.readouterr().out.startswith("IFP/1.0 402 Actor not found\nError: no actor 'giggio'")
    assert cli.main(["ifp", "--port", port, "--wait", "ACTOR", "Giggio", "ExecuteAction", "Labial", "AI",
                     "TimeIn", "0", "TimeDur", "0.05", "TimeOut", "0", "IFP/1.0"]) == 0
    out = capsys.readouterr().out
    action_id = re.search(r"ActionId: (\d+)", out).group(1)
    assert out.endswith(f"Action {action_id} started.\n\nAction {action_id} ended.\n\n")


def test_ifp_interactive_prompt(server, capsys, monkeypatch):
    monkeypatch.setattr("sys.stdin", io.StringIO("GET Animations Valquiria\n\nget actors\nQUIT\nGET Actors\n"))
    assert cli.main(["ifp", "--port", str(server.port)]) == 0
    out = capsys.readouterr().out
    assert out.count("IFP/1.0 200 OK") == 3 and "Animations: Canta" in out and "Actor Names: Giggio Valquiria" in out


def test_ifp_interactive_prints_notices_as_they_arrive(server, capfd, monkeypatch):
    read_end, write_end = os.pipe()
    monkeypatch.setattr("sys.stdin", os.fdopen(read_end, "r"))

    def typist():
        with os.fdopen(write_end, "w") as keys:
            keys.write("ACTOR Giggio ExecuteAction Labial AI TimeIn 0 TimeDur 0.05 TimeOut 0\n")
            keys.flush()
            time.sleep(0.6)                  # the user reads; the action ends meanwhile
            keys.write("QUIT now\nQUIT\n")

    thread = threading.Thread(target=typist)
    thread.start()
    assert cli.main(["ifp", "--port", str(server.port)]) == 0
    thread.join()
    out = capfd.readouterr().out
    action_id = re.search(r"ActionId: (\d+)", out).group(1)
    assert out.index(f"Action {action_id} ended.") < out.index("IFP/1.0 400 Bad Request")
    assert out.rstrip().endswith("IFP/1.0 200 OK")


def test_ifp_cannot_connect_is_one_line(capsys):
    with _free_port() as port:
        assert cli.main(["ifp", "--port", str(port), "GET", "Actors"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"aria ifp: cannot connect to 127.0.0.1:{port}") and err.count("\n") == 1


class _free_port:
    """A port nobody listens on (bound, then released)."""

    def __enter__(self) -> int:
        import socket
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        self.port = s.getsockname()[1]
        s.close()
        return self.port

    def __exit__(self, *exc: object) -> None:
        pass


def test_serve_without_a_window_says_why_and_runs_headless(monkeypatch, capsys):
    monkeypatch.setattr(serve, "_open_window", lambda show: (None, "cannot start glfw (no display)"))
    t0 = time.monotonic()
    assert cli.main(["serve", "--port", "0", "--seconds", "0.3", "--actor", "valquiria"]) == 0
    err = capsys.readouterr().err
    assert "actors Valquiria" in err and "no window: cannot start glfw (no display); running headless" in err
    assert time.monotonic() - t0 < 5


def test_serve_in_a_window_steps_through_the_stage(monkeypatch, capsys):
    class FakeWindow:
        """Stands in for StageWindow (no display here): same loop interface."""

        def __init__(self, show):
            from aria.show import RealTimeClock
            self.show, self.clock, self.frames, self.should_close = show, RealTimeClock(), 0, False

        def draw_frame(self):
            self.show.step(self.clock.now())
            self.frames += 1
            time.sleep(0.01)

        def run(self, frames=None, seconds=None, should_stop=None):
            while not (should_stop and should_stop()) and not (seconds and self.clock.now() >= seconds):
                self.draw_frame()
            return self.frames

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            windows.append(self)

    windows = []
    monkeypatch.setattr(serve, "_open_window", lambda show: (FakeWindow(show), ""))
    assert cli.main(["serve", "--port", "0", "--seconds", "0.2"]) == 0
    assert windows and windows[0].frames > 5 and "no window" not in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["--fps", "0"], "--fps must be between 1 and 1000"),
    (["--port", "70000"], "--port must be between 0 and 65535"),
    (["--bind", "0.0.0.0"], "refusing to listen on 0.0.0.0 without --users FILE"),
    ([str(PROJECT / "aria")], "neither an actor nor a performance"),
    (["nobody"], "neither an actor nor a performance"),
    (["giggio", "--actor", "giggio"], "named twice"),
])
def test_serve_bad_arguments_are_one_line_errors(args, message, capsys):
    # usage errors exit 2; no such actor or performance is a missing file: 1
    code = 1 if "neither" in message else 2
    assert cli.main(["serve", "--headless", "--seconds", "0.1", *args]) == code
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_serve_a_performance_puts_its_cast_on_stage(capsys):
    assert cli.main(["serve", "--headless", "--seconds", "0.1", "--port", "0", "mattinata", "giggio"]) == 0
    assert "actors Giggio Valquiria;" in capsys.readouterr().err


def test_serve_bad_actor_file_and_missing_users_file_are_path_errors(tmp_path, capsys):
    (tmp_path / "actor.toml").write_text('name = "Broken"\n')
    assert cli.main(["serve", "--headless", "--seconds", "0.1", "--actor", str(tmp_path)]) == 1
    assert str(tmp_path / "actor.toml") in capsys.readouterr().err
    assert cli.main(["serve", "--headless", "--seconds", "0.1", "--users", str(tmp_path / "none")]) == 1
    assert "cannot read users file" in capsys.readouterr().err


def test_serve_port_in_use_is_one_line(server, capsys):
    assert cli.main(["serve", "--headless", "--seconds", "0.1", "--port", str(server.port)]) == 1
    err = capsys.readouterr().err
    assert f"cannot listen on 127.0.0.1:{server.port}" in err and err.count("\n") == 1


def test_serve_records_and_replays_a_session(tmp_path, capsys):
    log = tmp_path / "session.jsonl"
    done = threading.Event()

    def drive() -> None:
        # Wait for the server, send two commands, and let serve's --seconds end it.
        deadline = time.monotonic() + 5
        port = None
        while port is None and time.monotonic() < deadline:
            match = re.search(r"127\.0\.0\.1:(\d+)", capsys.readouterr().err)
            port = int(match.group(1)) if match else None
            time.sleep(0.02)
        with Client("127.0.0.1", port) as c:
            c.execute("Giggio", "Emocoes", "feliz", time_dur=0.1)
            c.set_transparency("Giggio", "Emocoes", 0.5)
        done.set()

    thread = threading.Thread(target=drive)
    thread.start()
    assert cli.main(["serve", "--headless", "--port", "0", "--seconds", "1", "--seed", "5",
                     "--record", str(log)]) == 0
    thread.join()
    assert done.is_set()
    assert "recorded 2 commands" in capsys.readouterr().err
    assert cli.main(["serve", "--headless", "--port", "0", "--seconds", "0.2", "--seed", "5",
                     "--replay", str(log)]) == 0
    err = capsys.readouterr().err
    assert "replaying 2 commands" in err and "warning" not in err
    assert cli.main(["serve", "--headless", "--port", "0", "--seconds", "0.1", "--replay", str(log)]) == 0
    assert "was recorded with actors ['Giggio', 'Valquiria'] and seed 5" in capsys.readouterr().err
