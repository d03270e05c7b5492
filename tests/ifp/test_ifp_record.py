"""IFP sessions recorded live and replayed on a virtual clock: the same
channels at the same times, exactly."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from aria.actor import load_actor
from aria.errors import FileError
from aria.ifp import Client, IFPServer, ServerThread
from aria.ifp.record import SessionRecorder, read_session, replay_session
from aria.show import Show


def _session(client: Client) -> None:
    """A little of everything that changes the show, at irregular moments."""
    a = client.execute("Giggio", "Emocoes", "feliz", intensity=0.5, time_in=0.05, time_dur=0.2, time_out=0.05)
    time.sleep(0.013)
    client.execute("Giggio", "Labial", "AI", intensity=0.7, time_in=0.02, time_dur=0.3, time_out=0.04)
    client.request("ACTOR Valquiria ExecuteActionFromActionGroup Olhos TimeDur 0.2")
    time.sleep(0.021)
    client.set_transparency("Giggio", "Labial", 0.4)
    client.request("GET Groups Giggio")                                   # a query: not recorded
    client.request("ACTOR Giggio ExecuteAction Emocoes nada")             # an error: not recorded
    time.sleep(0.017)
    client.set_mode("Giggio", "Labial", "add")
    client.execute("Valquiria", "Cabeca", "inclinar", time_start=0.05, time_in=0.05, time_dur=1, time_out=0.1)
    time.sleep(0.03)
    client.stop("Giggio", a)
    client.set_order("Giggio", ["Labial", "NaoIntencionais", "Emocoes", "Olhos", "Cabeca"])
    time.sleep(0.011)
    client.stop_all("Valquiria")


def test_a_recorded_session_replays_identically_on_a_virtual_clock(tmp_path, make_stepper):
    log = tmp_path / "session.ifp.jsonl"
    live = Show([load_actor("giggio"), load_actor("valquiria")], seed=11)
    stepper = make_stepper(live)
    with SessionRecorder(log, {"actors": ["Giggio", "Valquiria"], "seed": 11}) as recorder, \
            ServerThread(IFPServer(live, port=0, recorder=recorder)) as server, \
            Client("127.0.0.1", server.port) as client:
        _session(client)
        stepper.wait_frames(40)
    stepper.stop()
    frames = list(stepper.frames)
    assert frames[0].index == 0

    session = read_session(log)
    assert session.header == {"aria_ifp_log": 1, "actors": ["Giggio", "Valquiria"], "seed": 11}
    assert len(session.commands) == 9                        # no query, no error
    assert all(c.t is not None for c in session.commands)
    assert "AUTH" not in log.read_text()

    replay = Show([load_actor("giggio"), load_actor("valquiria")], seed=11)
    result = replay_session(replay, session.commands)
    assert (result.applied, result.failed, result.differed) == (9, [], [])
    for frame in frames:                                     # the same frame times, no sleeping
        again = replay.step(frame.time)
        for actor in ("Giggio", "Valquiria"):
            np.testing.assert_array_equal(again.vector(actor), frame.vector(actor))
    assert any(np.any(f.vector("Giggio") != frames[0].vector("Giggio")) for f in frames)


def test_commands_start_at_the_time_they_arrived(stepper, show):
    # Time-stamped: the action starts at its arrival time, between two frames,
    # and every later frame shows its envelope at (frame time - arrival).
    from aria.actions.envelopes import envelope

    records = []
    stepper.wait_frames(2)
    with ServerThread(IFPServer(show, port=0, recorder=records.append)) as server, \
            Client("127.0.0.1", server.port) as c:
        stepper.wait_frames(2)
        c.execute("Giggio", "Labial", "AI", time_in=1.0, time_dur=60, time_out=0)
        stepper.wait_frames(5)
    at = records[0]["t"]
    later = [f for f in stepper.frames if f.time > at]
    assert at not in [f.time for f in stepper.frames]
    ahh = show.actor("Giggio").channels.index("ahh")
    assert later[0].vector("Giggio")[ahh] > 0                      # already rising at its first frame
    for frame in later:
        assert frame.vector("Giggio")[ahh] == pytest.approx(float(envelope(frame.time - at, 1.0, 60, 0)))


def test_bad_session_logs_are_path_line_errors(tmp_path):
    path = tmp_path / "bad.jsonl"
    path.write_text('{"aria_ifp_log": 1}\n{"t": 1, "request": "GET Actors"}\nnot json\n'
                    '{"t": "soon", "request": "ACTOR Giggio StopAll"}\n')
    with pytest.raises(FileError) as err:
        read_session(path)
    assert [p.line for p in err.value.problems] == [2, 3, 4]
    path.write_text(json.dumps({"something": "else"}) + "\n")
    with pytest.raises(FileError, match="header"):
        read_session(path)


def test_replay_reports_what_failed(show):
    from aria.ifp.record import Command
    result = replay_session(show, [Command(0.5, "ACTOR Giggio ExecuteAction Emocoes nada"),
                                   Command(0.6, "ACTOR Nobody StopAll"),
                                   Command(0.7, "ACTOR Giggio StopAll")])
    assert result.applied == 1
    assert [(code, why.split(":")[0]) for _, code, why in result.failed] == [(404, "Giggio"), (402, "no actor 'Nobody'; actors")]


def test_only_requests_that_alter_the_show_are_recorded(show):
    # Over a real socket: every query, a QUIT and an error leave the log empty;
    # the one request that changes the show is its only line.
    records: list[dict] = []
    with ServerThread(IFPServer(show, port=0, recorder=records.append)) as server, \
            Client("127.0.0.1", server.port) as c:
        for query in ("GET Actors", "GET Actions Giggio", "GET ActionFile Giggio", "GET Expressions Giggio",
                      "GET Animations Giggio", "GET Groups Giggio", "ACTOR Giggio SetMode Labial multiply"):
            assert c.request(query).code in (200, 400), query
        assert records == []
        assert c.request("ACTOR Giggio SetTransparency Labial 0.25").code == 200
    assert [r["request"] for r in records] == ["ACTOR Giggio SetTransparency Labial 0.25"]


def test_the_command_layer_answers_without_a_server(show):
    # Words and a time in, a result out: what started, and whether it changed the show.
    from aria.ifp import Commands
    commands = Commands(show)
    query = commands.run(["GET", "Groups", "Giggio"], 0.5)
    assert (query.code, query.changed, query.started) == (200, False, None) and "ActionGroup: Labial" in query.body
    started = commands.run(["ACTOR", "Giggio", "ExecuteAction", "Emocoes", "feliz", "TimeStart", "2"], 0.5)
    assert started.code == 200 and started.changed and started.started.action == "feliz"
    assert started.body == (f"Action Emocoes feliz ActionId: {started.started.instance}",
                            f"Action {started.started.instance} started.")
    # still waiting for its TimeStart, so not running: stoppable because this layer handed it out
    stop = commands.run(["ACTOR", "Giggio", "StopAction", str(started.started.instance)], 0.6)
    assert (stop.code, stop.changed) == (200, True)
    refused = commands.run(["ACTOR", "Giggio", "SetMode", "Labial", "multiply"], 0.7)
    assert refused.code == 400 and not refused.changed and "blend mode" in refused.error
    assert refused.lines == [f"Error: {refused.error}"]
    assert commands.run(["QUIT"], None).quit
