"""Never crash, never hang: oversized input, binary junk, half-sent and slow
requests, idle and silent clients, too many clients — and hypothesis- and
random-byte fuzzing over real sockets while another client keeps getting
correct answers."""

from __future__ import annotations

import random
import re
import socket
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aria.ifp import Client, Limits
from aria.ifp.protocol import STATUS_TEXT

LIMITS = Limits(max_line=256, max_request=1024, request_timeout=0.5, idle_timeout=30.0, max_clients=64,
                write_timeout=1.0, max_output=64 * 1024)
_STATUS = re.compile(rb"IFP/1\.0 (\d{3}) ([^\r\n]*)\Z")


@pytest.fixture
def guarded(stepper, make_server):
    return make_server(limits=LIMITS)


def exchange(port: int, data: bytes, timeout: float = 5.0, half_close: bool = True) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        try:
            s.sendall(data)
            if half_close:
                s.shutdown(socket.SHUT_WR)
        except OSError:
            pass    # the server already answered 400 and closed (EPIPE, ECONNRESET, ENOTCONN)
        chunks = []
        if not half_close:
            s.settimeout(1.0)      # junk may leave a request open: take what came
        try:
            while chunk := s.recv(65536):
                chunks.append(chunk)
        except (ConnectionResetError, TimeoutError):
            pass
    return b"".join(chunks)


def responses(data: bytes) -> list[tuple[int, str]]:
    """Split a byte stream into (code, text) of its responses, checking each
    is well formed: a status line with a known code, ended by a blank line."""
    assert data == b"" or data.endswith(b"\r\n\r\n"), data[-80:]
    out = []
    for message in data.split(b"\r\n\r\n")[:-1]:
        status = message.split(b"\r\n")[0]
        match = _STATUS.match(status)
        assert match, message
        code = int(match.group(1))
        assert STATUS_TEXT[code] == match.group(2).decode()
        out.append((code, match.group(2).decode()))
    return out


def still_serving(port: int) -> None:
    with Client("127.0.0.1", port, timeout=5) as c:
        assert c.actors() == ["Giggio", "Valquiria"]


def test_a_line_too_long_is_400_and_closes(guarded):
    out = exchange(guarded.port, b"GET " + b"A" * 300 + b" IFP/1.0\r\n\r\nGET Actors IFP/1.0\r\n\r\n")
    assert responses(out) == [(400, "Bad Request")] and b"line longer than 256 bytes" in out
    still_serving(guarded.port)


def test_a_request_too_long_is_400_and_closes(guarded):
    out = exchange(guarded.port, b"GET\r\n" + b"Actors\r\n" * 200 + b"IFP/1.0\r\n\r\n")
    assert responses(out) == [(400, "Bad Request")] and b"request longer than 1024 bytes" in out
    still_serving(guarded.port)


def test_binary_junk_is_400_and_the_connection_goes_on(guarded):
    with Client("127.0.0.1", guarded.port) as c:
        c.send_raw(b"\xff\xfe\x00\x01 IFP/1.0\r\n\r\n")
        r = c.response()
        assert r.code == 400 and r.error == "request is not UTF-8 text"
        c.send_raw(b"GET\x00Actors IFP/1.0\r\n\r\n")
        assert c.response().error == "request holds control characters"
        assert c.actors() == ["Giggio", "Valquiria"]


def test_half_sent_requests_are_answered_at_end_of_stream(guarded):
    assert responses(exchange(guarded.port, b"GET Act")) == [(400, "Bad Request")]
    # A complete request whose blank line never comes (printf … | nc) still works.
    out = exchange(guarded.port, b"GET Actors IFP/1.0\n")
    assert out == b"IFP/1.0 200 OK\r\nNumber of Actors: 2\r\nActor Names: Giggio Valquiria\r\n\r\n"
    assert exchange(guarded.port, b"") == b""
    assert exchange(guarded.port, b"\r\n\r\n\r\n") == b""       # blank lines alone are no request


def test_a_request_that_never_finishes_times_out_with_400(guarded):
    with socket.create_connection(("127.0.0.1", guarded.port), timeout=5) as s:
        t0 = time.monotonic()
        s.sendall(b"GET Actors IFP/1.0\r\n")            # no blank line, and the socket stays open
        data = s.recv(1000)
        assert time.monotonic() - t0 >= 0.45
        assert data.startswith(b"IFP/1.0 400 Bad Request\r\nError: incomplete request")
        assert s.recv(1000) == b""


def test_slow_client_byte_by_byte_is_served(guarded):
    with socket.create_connection(("127.0.0.1", guarded.port), timeout=5) as s:
        for byte in b"GET Actors IFP/1.0\r\n\r\n":
            s.sendall(bytes([byte]))
            time.sleep(0.005)
        assert s.recv(1000).startswith(b"IFP/1.0 200 OK")


def test_idle_connections_are_closed(stepper, make_server):
    server = make_server(limits=Limits(idle_timeout=0.3))
    with socket.create_connection(("127.0.0.1", server.port), timeout=5) as s:
        t0 = time.monotonic()
        assert s.recv(100) == b""
        assert 0.25 <= time.monotonic() - t0 < 3


def test_a_client_waiting_for_its_actions_is_not_idle(stepper, make_server):
    server = make_server(limits=Limits(idle_timeout=0.3))
    with Client("127.0.0.1", server.port, timeout=5) as c:
        t0 = time.monotonic()
        action_id = c.execute("Giggio", "Labial", "AI", time_in=0, time_dur=0.9, time_out=0)
        assert c.wait_ended(action_id, timeout=5)
        assert time.monotonic() - t0 >= 0.85
        with pytest.raises(ConnectionError):       # then idle again: closed after 0.3 s
            c.wait_ended(0, timeout=3)


def test_max_clients(stepper, make_server):
    server = make_server(limits=Limits(max_clients=3))
    clients = [Client("127.0.0.1", server.port) for _ in range(3)]
    try:
        for c in clients:
            assert c.actors()
        out = exchange(server.port, b"GET Actors IFP/1.0\r\n\r\n")
        assert responses(out) == [(400, "Bad Request")] and b"too many clients (3)" in out
        clients.pop().close()
        deadline = time.monotonic() + 3
        while server.server.client_count >= 3 and time.monotonic() < deadline:
            time.sleep(0.01)
        still_serving(server.port)
    finally:
        for c in clients:
            c.close()


def test_a_client_that_never_reads_is_dropped_and_others_are_served(guarded):
    # Pipelined requests whose responses (~1.3 MB) exceed what the kernel
    # buffers plus max_output hold; the client never reads.
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)      # before connect: an honest small window
    s.settimeout(5)
    s.connect(("127.0.0.1", guarded.port))
    try:
        s.sendall(b"GET Expressions Giggio IFP/1.0\r\n\r\n" * 2000)
        still_serving(guarded.port)
        deadline = time.monotonic() + 8
        while guarded.server.client_count and time.monotonic() < deadline:
            time.sleep(0.05)
        assert guarded.server.client_count == 0          # dropped after write_timeout
        still_serving(guarded.port)
    finally:
        s.close()


# -- fuzzing ------------------------------------------------------------------------

WORDS = ["GET", "get", "ACTOR", "AUTH", "QUIT", "Actors", "Actions", "Expressions", "ExpressionFile",
         "Animations", "Groups", "Giggio", "giggio", "Valquiria", "ExecuteAction", "StopAction",
         "StopActionGroup", "ExecuteActionFromActionGroup", "ExecuteAnimation", "SetTransparency", "SetMode",
         "SetOrder", "StopAll", "Emocoes", "feliz", "Labial", "AI", "All", "Danca", "Intensity", "TimeStart",
         "TimeIn", "TimeDur", "TimeOut", "TimeScale", "over", "add", "0.5", "-1", "1e308", "nan", "100001",
         "IFP/1.0", "ifp/1.0", "IFP/2.0"]
request_words = st.lists(st.one_of(st.sampled_from(WORDS), st.text(min_size=1, max_size=12)), max_size=10)
junk = st.one_of(
    st.binary(max_size=600),
    request_words.map(lambda ws: (" ".join(ws) + " IFP/1.0\r\n\r\n").encode("utf-8", "surrogatepass")),
    st.lists(st.sampled_from([b"\r\n", b"\n", b"\r", b" ", b"\x00", b"IFP/1.0", b"GET Actors", b"\xc3", b"\xff",
                              b"A" * 300, b"\t"]), max_size=30).map(b"".join),
)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=junk)
def test_fuzz_every_input_gets_well_formed_answers(guarded, data):
    out = exchange(guarded.port, data + b"\r\n\r\n")
    answers = responses(out)
    has_content = any(line.rstrip(b"\r").strip(b" \t") for line in data.split(b"\n"))
    assert (len(answers) >= 1) == has_content, (data, out)
    still_serving(guarded.port)          # and another client is still answered correctly


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(words=request_words)
def test_fuzz_requests_get_protocol_codes(guarded, words):
    line = " ".join(words)
    with Client("127.0.0.1", guarded.port, timeout=5) as c:
        try:
            r = c.request(line or "x")
        except ValueError:         # the client refuses line breaks itself
            return
        except ConnectionError:    # a line past max_line: answered 400, then closed
            assert len(line.encode("utf-8", "surrogatepass")) > LIMITS.max_line - 12
            return
        assert r.code in STATUS_TEXT
        if r.code != 200:
            assert r.error
        elif r.body == () and line.split()[0].upper() == "QUIT":
            return                 # QUIT closed the connection
        assert c.actors() == ["Giggio", "Valquiria"]


def test_random_bytes_many_clients_while_a_good_client_keeps_working(guarded):
    rng = random.Random(2571)
    with Client("127.0.0.1", guarded.port, timeout=5) as good:
        for i in range(60):
            size = rng.choice([1, 10, 100, 1000, 5000])
            data = bytes(rng.getrandbits(8) for _ in range(size))
            if i % 3 == 0:
                data = data.replace(b"\n", b"") + b"\r\n\r\n"       # one long junk line
            if i % 2:
                # A client that vanishes mid-request, without reading anything.
                with socket.create_connection(("127.0.0.1", guarded.port), timeout=5) as s:
                    s.sendall(data)
            else:
                responses(exchange(guarded.port, data, timeout=5))
            assert good.actors() == ["Giggio", "Valquiria"]
        action_id = good.execute("Giggio", "Labial", "AI", time_in=0, time_dur=0.05, time_out=0)
        assert good.wait_ended(action_id, timeout=3)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=junk)
def test_fuzz_with_authentication_on_nothing_gets_past_401(stepper, make_server, tmp_path_factory, data):
    server = _auth_server(make_server, tmp_path_factory)
    out = exchange(server.port, data + b"\r\n\r\n")
    for code, _ in responses(out):
        # 200 only for QUIT (and a right AUTH, which junk does not guess); 400 only for the limits.
        assert code in (200, 400, 401)
    assert b"Number of Actors" not in out and b"ActionId" not in out


_AUTH_SERVERS: dict[int, object] = {}


def _auth_server(make_server, tmp_path_factory):
    # One server for all examples of the test (make_server is per test function).
    key = id(make_server)
    if key not in _AUTH_SERVERS:
        from aria.ifp import Throttle, set_password
        users = tmp_path_factory.mktemp("users") / "users"
        set_password(users, "maestro", "s3cret", n=2 ** 10)
        _AUTH_SERVERS.clear()
        _AUTH_SERVERS[key] = make_server(users=users, limits=LIMITS, throttle=Throttle(base=0.001, ceiling=0.004))
    return _AUTH_SERVERS[key]
