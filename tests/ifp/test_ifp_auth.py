"""Real authentication: the users file, AUTH over sockets, throttling, and
the refusal to listen beyond loopback without users."""

from __future__ import annotations

import io
import os
import socket
import stat
import threading
import time

import pytest

from aria import cli
from aria.errors import FileError
from aria.ifp import Client, IFPServer, Throttle, Users, is_loopback, read_users, set_password
from aria.ifp.auth import PasswordHash, delete_user

FAST = 2 ** 10     # scrypt cost for test users: the same code path, quicker


@pytest.fixture
def users_file(tmp_path):
    path = tmp_path / "ifp-users"
    set_password(path, "maestro", "s3cret-Baton", n=FAST)
    set_password(path, "kiosk", "another-one", n=FAST)
    return path


def test_users_file_holds_salted_hashes_only(users_file):
    text = users_file.read_text()
    assert "s3cret-Baton" not in text and "another-one" not in text
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    assert [line.split(":")[0] for line in lines] == ["kiosk", "maestro"]
    assert all(line.split(":")[1] == "scrypt" for line in lines)
    assert stat.S_IMODE(users_file.stat().st_mode) == 0o600
    # Two users with the same password still get different salts and hashes.
    set_password(users_file, "twin", "another-one", n=FAST)
    hashes = read_users(users_file)
    assert hashes["twin"].salt != hashes["kiosk"].salt and hashes["twin"].digest != hashes["kiosk"].digest


def test_password_check_and_change(users_file):
    users = Users(users_file)
    assert users.check("maestro", "s3cret-Baton")
    assert not users.check("maestro", "s3cret-baton")
    assert not users.check("nobody", "s3cret-Baton")
    assert not set_password(users_file, "maestro", "new-pass", n=FAST)   # changed, not new
    os.utime(users_file, ns=(time.time_ns() + 10**9, time.time_ns() + 10**9))   # a later mtime for sure
    assert users.check("maestro", "new-pass")                               # re-read without restart
    assert delete_user(users_file, "kiosk") and not delete_user(users_file, "kiosk")
    assert users.names() == ("maestro",)


def test_bad_users_files_report_path_and_line(tmp_path):
    path = tmp_path / "users"
    good = PasswordHash.create("x", n=FAST).encode()
    path.write_text(f"# users\nalice:{good}\nbob:plain-password\nalice:{good}\nno colon here\n")
    with pytest.raises(FileError) as err:
        read_users(path)
    assert [(p.line, p.message.split(":")[0]) for p in err.value.problems] == [
        (3, "user 'bob'"), (4, "user 'alice' listed twice"), (5, "expected user")]
    with pytest.raises(FileError):
        Users(tmp_path / "missing")
    with pytest.raises(ValueError):
        set_password(path, "bad name", "x")
    with pytest.raises(ValueError):
        set_password(tmp_path / "other", "carol", "two words")


def test_every_request_is_401_until_authenticated(make_server, users_file, stepper):
    server = make_server(users=users_file)
    with Client("127.0.0.1", server.port) as c:
        for command in ("GET Actors", "ACTOR Giggio ExecuteAction Emocoes feliz", "FOO", "GET Actors IFP/9.9"):
            assert c.request(command).code == 401
        c.send_raw(b"no version at all\r\n\r\n")
        r = c.response()
        assert (r.code, r.body) == (401, ())            # always the same answer
        assert c.request("AUTH maestro wrong").code == 401
        assert c.request("AUTH maestro").code == 400     # malformed AUTH says so
        assert c.request("AUTH maestro s3cret-Baton IFP/1.0").code == 200
        assert c.actors() == ["Giggio", "Valquiria"]
        action_id = c.execute("Giggio", "Labial", "AI", time_in=0, time_dur=0.05, time_out=0)
        assert c.wait_ended(action_id, timeout=3)
    with Client("127.0.0.1", server.port) as c:          # authentication is per connection
        assert c.request("GET Actors").code == 401
        assert c.request("QUIT").code == 200


def test_failed_attempts_are_throttled_per_address(make_server, users_file):
    server = make_server(users=users_file, throttle=Throttle(base=0.3, ceiling=1.0))
    with Client("127.0.0.1", server.port) as a, Client("127.0.0.1", server.port) as b:
        t0 = time.monotonic()
        assert a.request("AUTH maestro guess1").code == 401
        first = time.monotonic() - t0
        t0 = time.monotonic()
        assert b.request("AUTH maestro guess2").code == 401     # another connection, same address
        second = time.monotonic() - t0
        t0 = time.monotonic()
        assert a.request("AUTH maestro guess3").code == 401
        third = time.monotonic() - t0
        assert first < 0.3 and second >= 0.29 and third >= 0.59
        t0 = time.monotonic()
        assert b.request("AUTH maestro s3cret-Baton").code == 200     # waits, then succeeds
        assert time.monotonic() - t0 >= 0.99
        t0 = time.monotonic()
        assert a.request("AUTH maestro guess4").code == 401            # success cleared the address
        assert time.monotonic() - t0 < 0.3


def test_parallel_guesses_are_serialised(make_server, users_file):
    server = make_server(users=users_file, throttle=Throttle(base=0.2, ceiling=0.2))
    codes = []

    def guess(i):
        with Client("127.0.0.1", server.port) as c:
            codes.append(c.request(f"AUTH maestro wrong{i}").code)

    t0 = time.monotonic()
    threads = [threading.Thread(target=guess, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # One check at a time per address, each after the previous failure's wait.
    assert codes == [401] * 4 and time.monotonic() - t0 >= 3 * 0.2 - 0.02


def test_throttle_doubles_up_to_the_ceiling():
    now = [0.0]
    throttle = Throttle(base=0.5, ceiling=4.0, clock=lambda: now[0])
    assert throttle.delay("10.0.0.1") == 0.0
    waits = []
    for _ in range(6):
        throttle.failed("10.0.0.1")
        waits.append(throttle.delay("10.0.0.1"))
    assert waits == [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]
    assert throttle.delay("10.0.0.2") == 0.0
    now[0] = 10.0
    assert throttle.delay("10.0.0.1") == 0.0
    throttle.succeeded("10.0.0.1")
    assert throttle.failures("10.0.0.1") == 0


def test_auth_off_on_loopback_answers_auth_ok(client):
    assert client.request("AUTH anyone anything").code == 200


def test_refuses_to_listen_beyond_loopback_without_users(show, users_file):
    for host in ("0.0.0.0", "::", ""):
        with pytest.raises(ValueError, match="without a users file"):
            IFPServer(show, host=host, port=0)
    IFPServer(show, host="localhost", port=0)          # loopback: auth may be off
    assert IFPServer(show, host="0.0.0.0", port=0, users=users_file).auth_required
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.0.2.1") and not is_loopback("no.such.host.invalid")


def test_wildcard_bind_with_users_requires_auth(make_server, users_file):
    server = make_server(host="0.0.0.0", users=users_file)
    with socket.create_connection(("127.0.0.1", server.port), timeout=3) as s:
        s.sendall(b"GET Actors IFP/1.0\r\n\r\n")
        assert s.recv(100) == b"IFP/1.0 401 Unauthorized\r\n\r\n"


def test_serve_command_refuses_wildcard_without_users(capsys):
    assert cli.main(["serve", "--headless", "--bind", "0.0.0.0", "--port", "0"]) == 2
    assert "refusing to listen on 0.0.0.0 without --users" in capsys.readouterr().err


def test_passwd_command_reads_stdin_when_not_a_tty(tmp_path, monkeypatch, capsys):
    path = tmp_path / "users"
    monkeypatch.setattr("sys.stdin", io.StringIO("hunter2-pass\n"))
    assert cli.main(["passwd", "maestro", "--users", str(path)]) == 0
    assert "added maestro" in capsys.readouterr().err
    assert "hunter2" not in path.read_text()
    assert Users(path).check("maestro", "hunter2-pass")
    monkeypatch.setattr("sys.stdin", io.StringIO("\n"))
    assert cli.main(["passwd", "maestro", "--users", str(path)]) == 1
    assert "must not be empty" in capsys.readouterr().err
    assert cli.main(["passwd", "maestro", "--users", str(path), "--delete"]) == 0
    assert cli.main(["passwd", "bad:name", "--users", str(path)]) == 2


def test_passwd_command_on_a_terminal_asks_twice(tmp_path, monkeypatch, capsys):
    path = tmp_path / "users"
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr("sys.stdin", Terminal())
    answers = iter(["one-pass", "two-pass"])
    monkeypatch.setattr("getpass.getpass", lambda prompt="": next(answers))
    assert cli.main(["passwd", "maestro", "--users", str(path)]) == 1
    assert "differ" in capsys.readouterr().err and not path.exists()
    answers = iter(["same-pass", "same-pass"])
    assert cli.main(["passwd", "maestro", "--users", str(path)]) == 0
    assert Users(path).check("maestro", "same-pass")


def test_unknown_login_costs_as_much_as_a_wrong_secret(users_file):
    # Same scrypt work either way, so timing does not tell which logins exist.
    users = Users(users_file)
    users.check("nobody", "x")                      # the dummy hash is made once

    def best(login: str) -> float:
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            users.check(login, "wrong-secret")
            times.append(time.perf_counter() - t0)
        return min(times)

    known, unknown = best("maestro"), best("nobody")
    assert 0.5 < unknown / known < 2.0
