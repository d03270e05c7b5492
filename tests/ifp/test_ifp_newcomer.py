"""What a newcomer at the IFP prompt meets: queued actions in GET Groups,
the valid names with an unknown one, ``help`` answered by the prompt."""

from __future__ import annotations

import io

from aria import cli
from aria.commands.ifp import PROMPT_HELP
from aria.ifp import Client, Commands


def test_get_groups_right_after_execute_action_shows_it_queued(make_server, show):
    # no frames step here: the action stays queued, as between a request and the next frame
    server = make_server()
    with Client("127.0.0.1", server.port, timeout=5.0) as client:
        started = client.request("ACTOR Giggio ExecuteAction Emocoes feliz TimeStart 0.5")
        action_id = int(started.body[0].split("ActionId: ")[1])
        body = client.request("GET Groups Giggio").body
        emotions = body.index("ActionGroup: Emocoes")
        assert body[emotions + 4:emotions + 6] == ("Active:", f"Queued: feliz ActionId: {action_id}")
        assert body.count("Queued:") == 5, "every other group: an empty Queued line"
        show.step(0.1)
        show.step(0.7)              # TimeStart passed: active, no longer queued
        body = client.request("GET Groups Giggio").body
        assert body[emotions + 4:emotions + 6] == (f"Active: feliz ActionId: {action_id}", "Queued:")


def test_an_unknown_action_or_group_lists_the_valid_ones(client):
    r = client.request("ACTOR Giggio ExecuteAction Emocoes alegre")
    assert r.code == 404 and r.error.endswith("actions in Emocoes: Espirro triste feliz MedoBarata assobio"), r
    r = client.request("ACTOR Giggio ExecuteAction Emotions feliz")
    assert r.code == 403 and "groups: NaoIntencionais Emocoes Labial Olhos Cabeca All" in r.error, r
    r = client.request("ACTOR Giggio StopAction Olhos fechar")
    assert r.code == 404 and "actions in Olhos: olhar_esquerda" in r.error, r


def test_help_at_the_prompt_is_answered_there_and_names_every_request(server, capsys, monkeypatch):
    monkeypatch.setattr("sys.stdin", io.StringIO("help\nGET Actors\n?\n"))
    assert cli.main(["ifp", "--port", str(server.port)]) == 0
    out = capsys.readouterr().out
    assert out.count(PROMPT_HELP) == 2 and "Not Implemented" not in out
    assert out.count("IFP/1.0 200 OK") == 1, "only GET Actors went to the server"
    words = {w.lower() for w in PROMPT_HELP.split()}
    assert set(Commands.ACTOR) <= words and set(Commands.GET) <= words
    assert {c.lower() for c in Commands.REQUESTS} | {"auth"} <= words
