"""Every Appendix II command and the extra ACTOR commands over a real TCP
socket, against a real Show stepping at 100 fps: status codes, body forms,
started/ended notices, and channel values that show the commands applied."""

from __future__ import annotations

import socket
import time

import pytest

from aria.actor import load_actor
from aria.ifp import Client, IFPError, IFPServer
from aria.show import Show

ACTION_GROUPS = ["NaoIntencionais", "Emocoes", "Labial", "Olhos", "Cabeca", "All"]


def raw_exchange(port: int, data: bytes, timeout: float = 3.0) -> bytes:
    """Send bytes, half-close, read everything until the server closes."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        s.sendall(data)
        s.shutdown(socket.SHUT_WR)
        chunks = []
        while chunk := s.recv(65536):
            chunks.append(chunk)
    return b"".join(chunks)


# -- GET ----------------------------------------------------------------------

def test_get_actors_in_the_appendix_form(server):
    assert raw_exchange(server.port, b"GET actors IFP/1.0\r\n\r\n") == (
        b"IFP/1.0 200 OK\r\nNumber of Actors: 2\r\nActor Names: Giggio Valquiria\r\n\r\n")


def test_command_words_are_case_insensitive(client):
    for command in ("gEt AcToRs ifp/1.0", "Get actors IFP/1.0", "GET ACTORS IFP/1.0"):
        r = client.request(command)
        assert (r.code, r.body) == (200, ("Number of Actors: 2", "Actor Names: Giggio Valquiria"))


def test_a_request_may_span_lines_and_lf_alone_ends_lines(server):
    # The appendix' ExecuteAction example puts IFP/1.0 on a line of its own.
    out = raw_exchange(server.port, b"ACTOR Giggio ExecuteAction NaoIntencionais\npisca\nIFP/1.0\n\n")
    assert out.startswith(b"IFP/1.0 200 OK\r\nAction NaoIntencionais pisca ActionId: ")


def test_get_actions_lists_groups_and_actions(client, show):
    r = client.request("GET Actions Giggio IFP/1.0")
    groups = show.actor("Giggio").actions.groups
    expected = [f"Number of ActionGroups: {len(groups)}"]
    for g in groups:
        expected += [f"ActionGroup: {g.name}", f"Number of Actions: {len(g.action_names)}",
                     "Actions: " + " ".join(g.action_names)]
    assert r.code == 200 and list(r.body) == expected
    assert r.body[1:4] == ("ActionGroup: NaoIntencionais", "Number of Actions: 2", "Actions: pisca respirar")
    assert client.actions("Valquiria").keys() == {g.name for g in show.actor("Valquiria").actions.groups}


def test_get_expressions_and_its_expressionfile_alias(client, show):
    r = client.request("GET Expressions Giggio")
    assert r.code == 200
    names = r.get("Expressions").split()
    assert r.get("Number of Expressions") == str(len(names))
    assert names[:2] == ["ahh", "ohh"] and "feliz" in names and len(set(names)) == len(names)
    assert client.request("get expressionfile Giggio").body == r.body


def test_get_animations_from_the_body_animator(client):
    r = client.request("GET Animations Giggio")
    assert r.body == ("Number of Animations: 5", "Animations: Danca Canta Sapateia Pula Ajoelha")
    assert client.animations("Valquiria") == ["Canta"]


def test_get_groups_shows_order_transparency_mode_and_active(client):
    groups = client.groups("Giggio")
    assert [g.name for g in groups] == ACTION_GROUPS
    first = groups[0]
    assert (first.transparency, first.mode, first.default, first.active) == (0.0, "over", "respirar", "respirar")
    assert first.active_id is not None
    r = client.request("GET Groups Giggio")
    assert r.body[:6] == ("Number of ActionGroups: 6", "ActionGroup: NaoIntencionais", "Transparency: 0",
                          "Mode: over", "Default: respirar", f"Active: respirar ActionId: {first.active_id}")


@pytest.mark.parametrize("command, code", [
    ("GET Actions giggio", 402),
    ("GET Expressions Nobody", 402),
    ("GET Animations giggio", 402),
    ("GET Groups GIGGIO", 402),
    ("GET Weather Giggio", 300),
    ("GET", 400),
    ("GET Actions", 400),
    ("GET Actions Giggio Valquiria", 400),
    ("GET Actors Giggio", 400),
])
def test_get_errors(client, command, code):
    r = client.request(command)
    assert r.code == code, r
    assert r.error                       # a one-line reason comes with every error


# -- ACTOR ExecuteAction and the notices ------------------------------------------

def test_execute_action_reports_id_started_and_ended_once(client, stepper):
    r = client.request("ACTOR Giggio ExecuteAction Emocoes feliz Intensity 0.5 TimeIn 0.02 TimeDur 0.05 "
                       "TimeOut 0.02 IFP/1.0")
    assert r.code == 200
    action_id = int(r.body[0].split("ActionId: ")[1])
    assert r.body == (f"Action Emocoes feliz ActionId: {action_id}", f"Action {action_id} started.")
    assert client.wait_ended(action_id, timeout=3)
    stepper.wait_frames(10)
    client.poll(0.05)
    assert [n.ended for n in client.notices] == [action_id]
    assert str(client.notices[0]) == f"Action {action_id} ended."


def test_ids_are_unique_and_other_clients_get_no_notices(server, client):
    with Client("127.0.0.1", server.port) as other:
        ids = [client.execute("Giggio", "Labial", "AI", time_in=0, time_dur=0.03, time_out=0) for _ in range(5)]
        assert len(set(ids)) == 5
        assert client.wait_ended(ids, timeout=3)
        assert other.poll(0.1) == [] and other.actors() == ["Giggio", "Valquiria"]
        assert not other.notices


def test_intensity_half_moves_the_smile_channels(client, stepper):
    assert stepper.channel("Giggio", "smile_left") == 0.0      # breathing does not touch the mouth
    since = stepper.frames[-1].time
    action_id = client.execute("Giggio", "Emocoes", "feliz", intensity=0.5, time_in=0.05, time_dur=0.5, time_out=0.05)
    assert client.wait_ended(action_id, timeout=3)
    stepper.wait_frames(2)      # the notice may overtake the frame's on_frame callback
    smile = stepper.history("Giggio", "smile_left", since)
    assert abs(smile).max() > 0.05
    assert smile[-1] == 0.0                       # and settle back once it ended


def test_constant_action_at_half_intensity_gives_half_its_weight(client, stepper):
    client.execute("Giggio", "Labial", "AI", intensity=0.5, time_in=0, time_dur=30, time_out=0)
    # AI weighs ahh 1.0 and smile 0.2; a constant curve on its plateau.
    assert stepper.wait_for(lambda: stepper.channel("Giggio", "ahh") == pytest.approx(0.5))
    assert stepper.channel("Giggio", "smile_left") == pytest.approx(0.1)
    assert stepper.channel("Valquiria", "ahh") == 0.0


def test_time_start_delays_the_action(client, stepper):
    t0 = time.monotonic()
    action_id = client.execute("Giggio", "Labial", "AI", time_start=0.3, time_in=0, time_dur=0.05, time_out=0)
    stepper.wait_frames(5)
    assert stepper.channel("Giggio", "ahh") == 0.0
    assert client.wait_ended(action_id, timeout=3)
    assert time.monotonic() - t0 >= 0.3


@pytest.mark.parametrize("command, code", [
    ("ACTOR giggio ExecuteAction NaoIntencionais respirar", 402),   # the appendix' own example
    ("ACTOR giggio ExecuteAction respirar", 402),
    ("ACTOR Giggio ExecuteAction naoIntencionais respirar", 403),  # group names are case-sensitive too
    ("ACTOR Giggio ExecuteAction NaoIntencionais Respirar", 404),
    ("ACTOR Giggio ExecuteAction Emocoes", 400),
    ("ACTOR Giggio ExecuteAction Emocoes feliz Intensity", 400),
    ("ACTOR Giggio ExecuteAction Emocoes feliz Intensity high", 400),
    ("ACTOR Giggio ExecuteAction Emocoes feliz TimeDur -1", 400),
    ("ACTOR Giggio ExecuteAction Emocoes feliz 1 2 3 4 5 6", 400),
    ("ACTOR Giggio Dance", 300),
    ("ACTOR Giggio", 400),
    ("ACTOR", 400),
    ("DANCE Giggio", 300),
    ("ACTOR Giggio ExecuteActionFromActionGroup Nada", 403),
    ("ACTOR Giggio ExecuteActionFromActionGroup", 400),
])
def test_actor_errors(client, command, code):
    r = client.request(command)
    assert r.code == code, r
    assert r.error


def test_execute_action_from_action_group_picks_one_of_the_group(client, show):
    r = client.request("ACTOR Giggio ExecuteActionFromActionGroup Olhos TimeDur 0.05 TimeIn 0 TimeOut 0")
    assert r.code == 200
    _, group, name, _, action_id = r.body[0].split()
    assert group == "Olhos" and name in show.actor("Giggio").actions.group("Olhos").action_names
    assert r.body[1] == f"Action {action_id} started."
    assert client.wait_ended(int(action_id), timeout=3)


def test_the_all_group_runs_any_action(client, stepper):
    action_id = client.execute("Valquiria", "All", "AI", time_in=0, time_dur=0.05, time_out=0)
    assert client.wait_ended(action_id, timeout=3)


# -- stopping -------------------------------------------------------------------

def test_stop_action_by_id(client, stepper):
    action_id = client.execute("Giggio", "Labial", "AI", time_in=0, time_dur=60, time_out=0.05)
    stepper.wait_frames(3)
    assert client.request(f"ACTOR Giggio StopAction {action_id}").code == 200
    assert client.wait_ended(action_id, timeout=2)
    assert stepper.wait_for(lambda: stepper.channel("Giggio", "ahh") == 0.0)


def test_stop_action_by_id_right_after_start_and_before_time_start(client):
    # The id is known to the server before its TimeStart has passed.
    action_id = client.execute("Giggio", "Labial", "AI", time_start=0.2, time_in=0, time_dur=0.05, time_out=0)
    assert client.request(f"ACTOR Giggio StopAction {action_id}").code == 200


def test_stop_action_unknown_ids(client):
    assert client.request("ACTOR Giggio StopAction 999999999").code == 404
    action_id = client.execute("Giggio", "Labial", "AI", time_in=0, time_dur=60, time_out=0)
    assert client.request(f"ACTOR Valquiria StopAction {action_id}").code == 404   # not hers
    assert client.request("ACTOR Giggio StopAction x1").code == 400
    assert client.request("ACTOR Giggio StopAction").code == 400
    assert client.request("ACTOR Giggio StopAction a b c").code == 400


def test_stop_action_by_group_and_name(client):
    action_id = client.execute("Giggio", "Cabeca", "inclinar", time_in=0, time_dur=60, time_out=0.02)
    assert client.request("ACTOR Giggio StopAction Cabeca inclinar").code == 200
    assert client.wait_ended(action_id, timeout=2)
    assert client.request("ACTOR Giggio StopAction Cabeca dancar").code == 404
    assert client.request("ACTOR Giggio StopAction Pernas inclinar").code == 403


def test_stop_action_group(client):
    action_id = client.execute("Giggio", "Olhos", "olhar_cima", time_in=0, time_dur=60, time_out=0.02)
    assert client.request("ACTOR Giggio StopActionGroup Olhos").code == 200
    assert client.wait_ended(action_id, timeout=2)
    assert client.request("ACTOR Giggio StopActionGroup Pernas").code == 403
    assert client.request("ACTOR Giggio StopActionGroup").code == 400


def test_stop_all_ends_every_action_and_no_default_restarts(client, stepper):
    ids = [client.execute("Giggio", g, a, time_in=0, time_dur=60, time_out=0.02)
           for g, a in (("Labial", "AI"), ("Olhos", "olhar_cima"), ("Cabeca", "inclinar"))]
    assert client.request("ACTOR Giggio StopAll").code == 200
    assert client.wait_ended(ids, timeout=2)
    stepper.wait_frames(3)
    assert all(g.active is None for g in client.groups("Giggio"))
    assert client.groups("Valquiria")[0].active == "respirar"      # only Giggio stopped
    assert client.request("ACTOR Giggio StopAll now").code == 400


# -- animations ---------------------------------------------------------------------

def test_execute_animation_with_time_scale(client, show, stepper):
    body = show.body
    assert client.request("ACTOR Giggio ExecuteAnimation Danca TimeScale 2 IFP/1.0").code == 200
    assert client.request("ACTOR Giggio ExecuteAnimation Pula 0.5").code == 200
    r = client.request("ACTOR Valquiria ExecuteAnimation Canta")
    assert r.code == 200 and r.body == ("Animation Canta TimeScale: 1",)
    assert stepper.wait_for(lambda: len(body.started) == 3)
    assert [s[:3] for s in body.started] == [("Giggio", "Danca", 2.0), ("Giggio", "Pula", 0.5),
                                             ("Valquiria", "Canta", 1.0)]


@pytest.mark.parametrize("command, code", [
    ("ACTOR Giggio ExecuteAnimation Voa", 405),
    ("ACTOR Valquiria ExecuteAnimation Danca", 405),
    ("ACTOR giggio ExecuteAnimation Danca", 402),
    ("ACTOR Giggio ExecuteAnimation Danca TimeScale 0", 400),
    ("ACTOR Giggio ExecuteAnimation Danca TimeScale -1", 400),
    ("ACTOR Giggio ExecuteAnimation Danca TimeScale", 400),
    ("ACTOR Giggio ExecuteAnimation Danca Speed 2", 400),
    ("ACTOR Giggio ExecuteAnimation", 400),
])
def test_animation_errors(client, command, code):
    assert client.request(command).code == code


# -- remote configuration (the extra ACTOR commands) ----------------------------------

def test_set_transparency_one_removes_a_group_and_back(client, stepper):
    client.execute("Giggio", "Labial", "AI", time_in=0, time_dur=60, time_out=0)
    assert stepper.wait_for(lambda: stepper.channel("Giggio", "ahh") == pytest.approx(1.0))
    assert client.request("ACTOR Giggio SetTransparency Labial 1").code == 200
    assert stepper.wait_for(lambda: stepper.channel("Giggio", "ahh") == 0.0)
    assert client.groups("Giggio")[2].transparency == 1.0
    assert client.request("ACTOR Giggio SetTransparency Labial 0.5").code == 200
    assert stepper.wait_for(lambda: stepper.channel("Giggio", "ahh") == pytest.approx(0.5))


@pytest.mark.parametrize("command, code", [
    ("ACTOR Giggio SetTransparency Labial 1.5", 400),
    ("ACTOR Giggio SetTransparency Labial -0.1", 400),
    ("ACTOR Giggio SetTransparency Labial half", 400),
    ("ACTOR Giggio SetTransparency Labial", 400),
    ("ACTOR Giggio SetTransparency Pernas 0.5", 403),
    ("ACTOR Giggio SetMode Labial multiply", 400),
    ("ACTOR Giggio SetMode Pernas add", 403),
    ("ACTOR Giggio SetMode Labial", 400),
    ("ACTOR Giggio SetOrder Emocoes Labial", 400),
    ("ACTOR Giggio SetOrder Emocoes Emocoes NaoIntencionais Labial Olhos Cabeca", 400),
    ("ACTOR Giggio SetOrder Pernas", 403),
    ("ACTOR valquiria SetOrder All", 402),
    # values are checked before names (docs/ifp.md, status codes)
    ("ACTOR Giggio SetTransparency Pernas 2", 400),
    ("ACTOR Giggio SetMode Pernas multiply", 400),
    ("ACTOR Giggio ExecuteAction Pernas x Intensity loud", 400),
    ("ACTOR Giggio ExecuteAnimation Voa TimeScale 0", 400),
    ("ACTOR nobody ExecuteAction Pernas x Intensity loud", 402),
    ("ACTOR nobody Dance", 300),
])
def test_configuration_errors(client, command, code):
    r = client.request(command)
    assert r.code == code, r
    assert r.error


def test_set_mode_add_sums_instead_of_covering(client, stepper):
    # Labial AI at 0.5 gives ahh 0.5; the All group (on top) runs E, ahh 0.45.
    client.execute("Giggio", "Labial", "AI", intensity=0.5, time_in=0, time_dur=60, time_out=0)
    client.execute("Giggio", "All", "E", time_in=0, time_dur=60, time_out=0)
    assert stepper.wait_for(lambda: stepper.channel("Giggio", "ahh") == pytest.approx(0.45))   # over covers
    assert client.request("ACTOR Giggio SetMode All ADD").code == 200
    assert stepper.wait_for(lambda: stepper.channel("Giggio", "ahh") == pytest.approx(0.95))   # add sums
    assert client.groups("Giggio")[-1].mode == "add"


def test_set_order_changes_priority(client, stepper):
    # Emocoes over Labial by default is file order; put Labial lowest and All first.
    new = ["Labial", "NaoIntencionais", "Emocoes", "Olhos", "Cabeca"]
    assert client.request("ACTOR Giggio SetOrder " + " ".join(new)).code == 200
    assert stepper.wait_for(lambda: [g.name for g in client.groups("Giggio")] == new + ["All"])
    # Now All (holding E) is lowest and Labial AI covers it.
    assert client.request("ACTOR Giggio SetOrder All " + " ".join(new)).code == 200
    client.execute("Giggio", "Labial", "AI", intensity=0.5, time_in=0, time_dur=60, time_out=0)
    client.execute("Giggio", "All", "E", time_in=0, time_dur=60, time_out=0)
    assert stepper.wait_for(lambda: stepper.channel("Giggio", "ahh") == pytest.approx(0.5))


# -- QUIT and pipelining --------------------------------------------------------------

def test_quit_answers_ok_and_closes(server):
    assert raw_exchange(server.port, b"QUIT IFP/1.0\r\n\r\nGET Actors IFP/1.0\r\n\r\n") == b"IFP/1.0 200 OK\r\n\r\n"
    with Client("127.0.0.1", server.port) as c:
        assert c.request("QUIT now").code == 400      # QUIT takes nothing
        c.quit()
        assert c._sock is None


def test_pipelined_requests_are_answered_in_order(server):
    out = raw_exchange(server.port, b"GET Actors IFP/1.0\r\n\r\nFOO IFP/1.0\r\n\r\n\r\n\r\nGET Animations Valquiria"
                                    b" IFP/1.0\r\n\r\n")
    assert [m.split(b"\r\n")[0] for m in out.split(b"\r\n\r\n") if m] == [
        b"IFP/1.0 200 OK", b"IFP/1.0 300 Not Implemented Yet", b"IFP/1.0 200 OK"]


def test_client_library_raises_ifp_error(client):
    with pytest.raises(IFPError) as err:
        client.execute("giggio", "Emocoes", "feliz")
    assert err.value.code == 402 and "giggio" in str(err.value)
    with pytest.raises(ValueError):
        client.execute("Giggio", "Emocoes", "feliz IFP/1.0\r\n\r\nQUIT")


def test_the_stage_clip_player_behind_get_animations_and_execute_animation(make_stepper):
    # The Show's own body animator (aria.stage.clips.ClipPlayer), not a test double.
    from aria.actor import load_actor
    from aria.ifp import IFPServer, ServerThread
    from aria.show import Show

    show = Show([load_actor("giggio")], seed=3)
    names = show.body.animation_names("Giggio")
    assert names
    stepper = make_stepper(show)
    with ServerThread(IFPServer(show, port=0)) as server, Client("127.0.0.1", server.port) as c:
        assert c.animations("Giggio") == list(names)
        clip = names[-1]
        assert c.request(f"ACTOR Giggio ExecuteAnimation {clip} TimeScale 2").code == 200
        assert stepper.wait_for(lambda: show.body.playing("Giggio") == clip)
        assert c.request("ACTOR Giggio ExecuteAnimation Voa").code == 405


def test_sync_client_named_methods(client, show):
    first = client.execute("Giggio", "Labial", "AI", time_in=0, time_dur=60, time_out=0)
    random_id, name = client.execute_random("Giggio", "Olhos")
    assert name in show.actor("Giggio").actions.group("Olhos").action_names
    client.set_transparency("Giggio", "Labial", 0.75)
    client.set_mode("Giggio", "Labial", "ADD")
    client.set_order("Giggio", ["Labial", "NaoIntencionais", "Emocoes", "Olhos", "Cabeca", "All"])
    client.execute_animation("Giggio", "Canta")
    time.sleep(0.05)
    labial = client.groups("Giggio")[0]
    assert (labial.name, labial.transparency, labial.mode, labial.active, labial.active_id) == (
        "Labial", 0.75, "add", "AI", first)
    client.stop("Giggio", first)
    client.stop_action("Giggio", "Olhos", name)
    assert client.wait_ended([first, random_id], timeout=5)
    cabeca = client.execute("Giggio", "Cabeca", "inclinar", time_in=0, time_dur=60, time_out=0)
    client.stop_group("Giggio", "Cabeca")
    other = client.execute("Valquiria", "Cabeca", "inclinar", time_in=0, time_dur=60, time_out=0)
    client.stop_all("Valquiria")
    assert client.wait_ended([cabeca, other], timeout=5)
    assert client.expressions("Valquiria")[:2] == ["ahh", "ohh"]


def test_attach_moves_the_server_to_the_next_show(server, client, make_stepper):
    # a kiosk or a live performance puts the next production on stage: the
    # same server, the same connection, commands now go to the new show
    first = server.server.show
    second = Show([load_actor("giggio"), load_actor("valquiria")], seed=8)
    stepper = make_stepper(second)
    r = client.request("ACTOR Giggio ExecuteAction Emocoes feliz IFP/1.0")
    assert r.code == 200
    old_id = int(r.body[0].split("ActionId: ")[1])
    server.server.attach(second)
    r = client.request("ACTOR Giggio ExecuteAction Emocoes triste IFP/1.0")
    assert r.code == 200
    new_id = int(r.body[0].split("ActionId: ")[1])
    stepper.wait_frames(3)
    assert new_id in second.compositor.running()
    assert old_id in first.compositor.running() and old_id not in second.compositor.running()
    # commands are stamped on the new show's frames
    assert server.server.now() is not None and abs(server.server.now() - second.compositor.time) < 0.3
    # an id from the show that left the stage is not this server's to stop any more
    assert client.request(f"ACTOR Giggio StopAction {old_id}").code != 200


def test_the_show_that_left_the_stage_does_not_stamp_commands_for_the_next():
    # The old show keeps stepping after attach (a kiosk's attract scene): its
    # frames at its own, later, time must not become the new show's stamps,
    # or a command lands seconds in the new show's future.
    first = Show([load_actor("giggio")], seed=1)
    second = Show([load_actor("giggio")], seed=2)
    server = IFPServer(first)
    first.step(0.0)
    first.step(40.0)
    server.attach(second)
    second.step(1.0)
    first.step(41.0)
    now = server.now()
    assert now is not None and 1.0 <= now < 1.3
