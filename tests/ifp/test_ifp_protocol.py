"""The IFP/1.0 wire format without sockets: request parsing, the optional
ExecuteAction values, responses and the client's message splitting."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aria.ifp.client import MessageReader, Notice, Response, classify
from aria.ifp.protocol import (STATUS_TEXT, ProtocolError, decode_line, format_request,
                                            format_response, parse_overrides, parse_request)


def test_status_texts_are_the_appendix_ones():
    assert STATUS_TEXT == {200: "OK", 300: "Not Implemented Yet", 400: "Bad Request", 401: "Unauthorized",
                           402: "Actor not found", 403: "ActionGroup not found", 404: "Action not found",
                           405: "Animation not found"}


def test_words_join_across_lines_and_version_is_case_insensitive():
    # Appendix II breaks its ExecuteAction example before IFP/1.0.
    request = parse_request(["ACTOR Giggio ExecuteAction naoIntencionais respirar", "ifp/1.0"])
    assert request.words == ("ACTOR", "Giggio", "ExecuteAction", "naoIntencionais", "respirar")
    assert parse_request(["gEt AcToRs ifp/1.0"]).command == "GET"


@pytest.mark.parametrize("lines, message", [
    (["GET Actors"], "ends with IFP/1.0"),
    (["GET Actors IFP/2.0"], "unsupported protocol version"),
    (["IFP/1.0"], "no command"),
    (["123 IFP/1.0"], "not a command word"),
])
def test_malformed_requests_are_400_with_a_reason(lines, message):
    with pytest.raises(ProtocolError) as err:
        parse_request(lines)
    assert err.value.code == 400 and message in err.value.message


def test_decode_line_refuses_binary_and_control_characters():
    assert decode_line("Ação\tok".encode()) == "Ação\tok"
    for raw in (b"\xff\xfe", b"GET\x00Actors", b"\x1b[2J"):
        with pytest.raises(ProtocolError) as err:
            decode_line(raw)
        assert err.value.code == 400


@pytest.mark.parametrize("tokens, expected", [
    ([], {}),
    (["Intensity", "0.5"], {"intensity": 0.5}),
    (["0.5", "1", "0.2", "3", "0.4"],
     {"intensity": 0.5, "time_start": 1.0, "time_in": 0.2, "time_dur": 3.0, "time_out": 0.4}),
    (["timedur", "2", "TIMEOUT", ".5"], {"time_dur": 2.0, "time_out": 0.5}),
    (["0.5", "TimeDur", "2", "1"], {"intensity": 0.5, "time_dur": 2.0, "time_out": 1.0}),
    (["Intensity", "-1e0"], {"intensity": -1.0}),
])
def test_overrides_by_keyword_or_position(tokens, expected):
    assert parse_overrides(tokens) == expected


@pytest.mark.parametrize("tokens, message", [
    (["Intensity"], "needs a value"),
    (["Intensity", "loud"], "must be a number"),
    (["Intensity", "nan"], "must be a number"),
    (["Intensity", "1e999"], "out of range"),
    (["TimeIn", "-1"], "must not be negative"),
    (["Intensity", "1", "Intensity", "2"], "given twice"),
    (["1", "2", "3", "4", "5", "6"], "too many values"),
    (["Speed", "2"], "unknown parameter"),
])
def test_bad_overrides_are_400(tokens, message):
    with pytest.raises(ProtocolError) as err:
        parse_overrides(tokens)
    assert err.value.code == 400 and message in err.value.message


def test_response_format_ends_with_a_blank_line():
    assert format_response(200, ["Number of Actors: 2", "Actor Names: Giggio Valquiria"]) == (
        b"IFP/1.0 200 OK\r\nNumber of Actors: 2\r\nActor Names: Giggio Valquiria\r\n\r\n")
    assert format_response(402, error="no actor 'x'") == b"IFP/1.0 402 Actor not found\r\nError: no actor 'x'\r\n\r\n"


def test_format_request_adds_the_version_and_refuses_line_breaks():
    assert format_request("GET Actors") == b"GET Actors IFP/1.0\r\n\r\n"
    assert format_request("get actors ifp/1.0") == b"get actors ifp/1.0\r\n\r\n"
    with pytest.raises(ValueError):
        format_request("GET Actors\r\n\r\nQUIT")
    with pytest.raises(ValueError):
        format_request("   ")


def test_message_reader_splits_responses_and_notices_across_chunks():
    reader = MessageReader()
    data = b"IFP/1.0 200 OK\r\nAction Emocoes feliz ActionId: 7\r\n\r\nAction 7 ended.\n\n"
    messages = []
    for i in range(len(data)):                       # one byte at a time
        messages += reader.feed(data[i:i + 1])
    assert [classify(m) for m in messages] == [
        Response(200, "OK", ("Action Emocoes feliz ActionId: 7",)), Notice(("Action 7 ended.",))]
    assert classify(messages[1]).ended == 7
    assert not reader.partial


@settings(max_examples=300, deadline=None)
@given(st.lists(st.text(max_size=40), max_size=6))
def test_any_text_parses_or_is_a_protocol_error(lines):
    try:
        request = parse_request(lines)
    except ProtocolError as exc:
        assert exc.code == 400
    else:
        assert request.words and request.command == request.words[0].upper()


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(st.sampled_from(["Intensity", "TimeStart", "TimeIn", "TimeDur", "TimeOut", "timeout"]),
                          st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=8)),
                max_size=8))
def test_any_override_tokens_parse_or_are_400(tokens):
    try:
        values = parse_overrides(tokens)
    except ProtocolError as exc:
        assert exc.code == 400
    else:
        assert all(v == v and abs(v) != float("inf") for v in values.values())
        assert all(v >= 0 for k, v in values.items() if k != "intensity")
