"""Requests a hostile but fair client may send (issue 15): each is answered,
and the show keeps stepping afterwards, on the stage's real clip player."""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest

from aria import cli
from aria.actor import load_actor
from aria.errors import FileError
from aria.ifp import Client, IFPServer, Limits, ServerThread, Throttle, set_password
from aria.ifp.protocol import ProtocolError, parse_id, parse_number, parse_overrides
from aria.ifp.record import read_session
from aria.limits import INTENSITY_LIMIT, MAX_ACTION_SECONDS, MAX_CLIENTS_PER_ADDRESS, TIME_SCALE_RANGE
from aria.show import Show
from aria.stage.clips import Track



@pytest.fixture
def clip_stage(make_stepper):
    """A show with the actors' own clips (the ClipPlayer ``aria serve`` uses),
    stepping at 100 fps, and an IFP server on it."""
    show = Show([load_actor("giggio")], seed=3)
    stepper = make_stepper(show)
    server = ServerThread(IFPServer(show, port=0)).start()
    yield stepper, server
    server.stop()


@pytest.mark.parametrize("animation", ["dance", "idle"])
@pytest.mark.parametrize("scale", ["1e-308", "0.0000001", "1e308", "1000"])
def test_extreme_time_scale_is_refused_and_the_show_goes_on(clip_stage, animation, scale):
    stepper, server = clip_stage
    with Client("127.0.0.1", server.port, timeout=5.0) as client:
        reply = client.request(f"ACTOR Giggio ExecuteAnimation {animation} TimeScale {scale}")
        low, high = TIME_SCALE_RANGE
        assert reply.code == 400 and f"between {low:g} and {high:g}" in reply.error
        # the extremes that are allowed play, and frames keep coming
        for edge in (low, high):
            assert client.request(f"ACTOR Giggio ExecuteAnimation {animation} TimeScale {edge:g}").code == 200
    stepper.wait_frames(20)
    assert stepper.show.body.playing("Giggio") == animation


def test_a_track_sampled_at_nan_holds_its_first_key():
    track = Track("n", "translation", "LINEAR", [0.0, 1.0], [[0, 0, 0], [2, 0, 0]])
    assert track.sample(float("nan")).tolist() == [0.0, 0.0, 0.0]
    assert track.sample(float("inf")).tolist() == [2.0, 0.0, 0.0]


def test_arabic_indic_digits_are_not_numbers():
    """``\\d`` matched '١' and float() took it: only ASCII digits are numbers."""
    with pytest.raises(ProtocolError):
        parse_overrides(["Intensity", "١"])
    with pytest.raises(ProtocolError):
        parse_number("٣.٥", "TimeDur")
    assert parse_id("١٢") is None and parse_id("12") == 12


@pytest.mark.parametrize("words, message", [
    (["Intensity", "1e308"], f"Intensity must be at most {INTENSITY_LIMIT:g}"),
    (["-1e308"], "Intensity must be at most"),
    (["TimeDur", "1e308"], f"TimeDur must be at most {MAX_ACTION_SECONDS:g} s"),
    (["1", "TimeStart", "86401"], "TimeStart must be at most"),
])
def test_override_values_past_their_range_are_refused(words, message):
    with pytest.raises(ProtocolError) as caught:
        parse_overrides(words)
    assert caught.value.code == 400 and message in caught.value.message
    assert parse_overrides([str(INTENSITY_LIMIT), "TimeDur", str(MAX_ACTION_SECONDS)]) == {
        "intensity": INTENSITY_LIMIT, "time_dur": MAX_ACTION_SECONDS}


def test_guesses_at_one_login_do_not_lock_out_another(make_server, stepper, tmp_path):
    """Four wrong AUTHs for one login wait out their throttle; the rightful
    user of another login from the same address gets in at once."""
    users = tmp_path / "users"
    set_password(users, "maestro", "s3cret-Baton", n=2 ** 10)
    set_password(users, "kiosk", "another-one", n=2 ** 10)
    server = make_server(users=users, throttle=Throttle(base=2.0, ceiling=8.0))
    codes: list[int] = []

    def guess(i: int) -> None:
        with Client("127.0.0.1", server.port, timeout=30) as c:
            codes.append(c.request(f"AUTH maestro wrong{i}").code)

    guessers = [threading.Thread(target=guess, args=(i,)) for i in range(4)]
    for thread in guessers:
        thread.start()
    time.sleep(0.3)                       # the guesses queue up behind the first one's throttle
    with Client("127.0.0.1", server.port, timeout=10) as rightful:
        start = time.monotonic()
        assert rightful.request("AUTH kiosk another-one").code == 200
        assert time.monotonic() - start < 1.5
        assert rightful.request("GET Actors").code == 200
    for thread in guessers:
        thread.join(30)
    assert codes == [401] * 4


def test_one_address_cannot_hold_every_slot(make_server, stepper):
    server = make_server(limits=Limits(max_clients=16, max_per_address=4, loopback_exempt=False))
    held = [socket.create_connection(("127.0.0.1", server.port)) for _ in range(4)]
    try:
        time.sleep(0.2)
        with socket.create_connection(("127.0.0.1", server.port), timeout=5) as fifth:
            answer = fifth.recv(4096)
        assert b"400" in answer.split(b"\r\n")[0] and b"too many connections from 127.0.0.1 (4)" in answer
        held.pop().close()                # a slot frees: the address may connect again
        time.sleep(0.2)
        with Client("127.0.0.1", server.port, timeout=5) as again:
            assert again.request("GET Actors").code == 200
    finally:
        for s in held:
            s.close()
    assert Limits().max_per_address == MAX_CLIENTS_PER_ADDRESS and Limits().loopback_exempt


def _log(path, commands: int, cut: bool) -> None:
    lines = ['{"aria_ifp_log": 1, "actors": ["Giggio", "Valquiria"], "seed": null}']
    lines += [json.dumps({"t": 0.1 * i, "conn": 1, "request": "ACTOR Giggio ExecuteAction Emocoes feliz"})
              for i in range(commands)]
    text = "\n".join(lines) + "\n"
    if cut:
        text += '{"t": 9.9, "conn": 1, "requ'          # the recorder was killed mid-line
    path.write_text(text, encoding="utf-8")


def test_a_crash_cut_last_line_replays_the_complete_ones(tmp_path, capsys):
    log = tmp_path / "session.jsonl"
    _log(log, 3, cut=True)
    session = read_session(log)
    assert len(session.commands) == 3 and session.cut_line == 5
    assert cli.main(["serve", "--headless", "--port", "0", "--seconds", "0.2", "--replay", str(log)]) == 0
    err = capsys.readouterr().err
    assert "replaying 3 commands" in err and f"{log}:5: last line cut short" in err
    # a bad line in the middle is still a mistake in the file, not a cut
    log.write_text(log.read_text().replace('"conn": 1, "request"', '"conn": 1 "request"', 1), encoding="utf-8")
    with pytest.raises(FileError):
        read_session(log)


def test_recording_onto_the_replayed_log_is_refused(tmp_path, capsys):
    log = tmp_path / "session.jsonl"
    _log(log, 2, cut=False)
    before = log.read_bytes()
    assert cli.main(["serve", "--headless", "--port", "0", "--seconds", "0.2", "--replay", str(log),
                     "--record", str(tmp_path / "." / "session.jsonl")]) == 2
    assert "is the --replay log" in capsys.readouterr().err and log.read_bytes() == before
