"""IFP/1.0 wire format (thesis Appendix II; SPEC §3): status codes, request
parsing and response formatting. No I/O here, so the server, the clients and
the tests share one definition of the protocol.

A request is one or more lines ended by a blank line; its words are joined
across lines (the appendix' own ExecuteAction example breaks before
``IFP/1.0``) and split on whitespace. The last word is always ``IFP/1.0``.
Command words and keywords are case-insensitive; actor, group, action and
animation names are not."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from aria.limits import INTENSITY_LIMIT, MAX_ACTION_SECONDS

VERSION = "IFP/1.0"
DEFAULT_PORT = 2571
EOL = "\r\n"

OK = 200
NOT_IMPLEMENTED = 300
BAD_REQUEST = 400
UNAUTHORIZED = 401
ACTOR_NOT_FOUND = 402
GROUP_NOT_FOUND = 403
ACTION_NOT_FOUND = 404
ANIMATION_NOT_FOUND = 405

STATUS_TEXT: dict[int, str] = {
    OK: "OK",
    NOT_IMPLEMENTED: "Not Implemented Yet",
    BAD_REQUEST: "Bad Request",
    UNAUTHORIZED: "Unauthorized",
    ACTOR_NOT_FOUND: "Actor not found",
    GROUP_NOT_FOUND: "ActionGroup not found",
    ACTION_NOT_FOUND: "Action not found",
    ANIMATION_NOT_FOUND: "Animation not found",
}

# ExecuteAction's optional values, in the appendix' order: each may be given
# bare (by position) or after its keyword.
OVERRIDE_KEYWORDS: tuple[str, ...] = ("intensity", "timestart", "timein", "timedur", "timeout")
OVERRIDE_FIELDS: dict[str, str] = {
    "intensity": "intensity", "timestart": "time_start", "timein": "time_in",
    "timedur": "time_dur", "timeout": "time_out",
}

# A decimal number as people type it; float() alone would also accept
# "nan", "inf", "1_0" and surrounding blanks.
# ASCII digits only: \d also matches Arabic-Indic and other digits, which float() accepts.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
_ID = re.compile(r"[0-9]{1,18}\Z")
_WORD = re.compile(r"[A-Za-z][A-Za-z0-9_-]*\Z")
# Control characters other than tab have no place in a text protocol line.
_CONTROL = re.compile(r"[\x00-\x08\x0a-\x1f\x7f]")


class ProtocolError(Exception):
    """A request answered with ``code``; ``message`` becomes its ``Error:`` line."""

    def __init__(self, code: int, message: str = ""):
        super().__init__(message or STATUS_TEXT.get(code, ""))
        self.code = code
        self.message = message


def bad(message: str) -> ProtocolError:
    return ProtocolError(BAD_REQUEST, message)


@dataclass(frozen=True)
class Request:
    """A parsed request: ``words`` without the trailing ``IFP/1.0``."""

    words: tuple[str, ...]

    @property
    def command(self) -> str:
        """The command class, folded to upper case ("GET", "ACTOR", …)."""
        return self.words[0].upper()


def decode_line(raw: bytes) -> str:
    """One received line (without its line break) as text, or a 400."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise bad("request is not UTF-8 text") from None
    if _CONTROL.search(text):
        raise bad("request holds control characters")
    return text


def parse_request(lines: Sequence[str]) -> Request:
    """Turn the lines of one request (blank terminator excluded) into words.

    Raises :class:`ProtocolError` 400 when the request does not end with
    ``IFP/1.0`` or starts with something that is not a command word."""
    words = " ".join(lines).split()
    if not words:
        raise bad("empty request")
    if words[-1].upper() != VERSION:
        if words[-1].upper().startswith("IFP/"):
            raise bad(f"unsupported protocol version {words[-1]!r}; this server speaks {VERSION}")
        raise bad(f"a request ends with {VERSION}")
    words = words[:-1]
    if not words:
        raise bad("no command before IFP/1.0")
    if not _WORD.match(words[0]):
        raise bad(f"{words[0]!r} is not a command word")
    return Request(tuple(words))


def parse_number(token: str, what: str) -> float:
    """A finite decimal number, or a 400 naming ``what``."""
    if not _NUMBER.match(token):
        raise bad(f"{what} must be a number, got {shorten(token)!r}")
    value = float(token)
    if not math.isfinite(value):
        raise bad(f"{what} is out of range: {shorten(token)!r}")
    return value


def parse_id(token: str) -> int | None:
    """An action id, or None when ``token`` is not one."""
    return int(token) if _ID.match(token) else None


def parse_overrides(tokens: Sequence[str]) -> dict[str, float]:
    """ExecuteAction's optional values → keyword arguments of ``Overrides``.

    Appendix II writes them ``[Intensity] <value> [TimeStart] <value> …``: the
    values come in that order and each keyword is optional. So a keyword moves
    to its slot, a bare number fills the current slot, and the next value goes
    to the slot after it: ``0.5 TimeDur 2 1`` is intensity 0.5, duration 2,
    fade-out 1."""
    values: dict[str, float] = {}
    slot = 0
    i = 0
    while i < len(tokens):
        token = tokens[i]
        key = token.lower()
        if key in OVERRIDE_FIELDS:
            slot = OVERRIDE_KEYWORDS.index(key)
            i += 1
            if i == len(tokens):
                raise bad(f"{token} needs a value")
            token = tokens[i]
        elif not _NUMBER.match(token):
            raise bad(f"unknown parameter {shorten(token)!r} (expected Intensity, TimeStart, TimeIn, "
                      f"TimeDur, TimeOut or a number)")
        if slot >= len(OVERRIDE_KEYWORDS):
            raise bad(f"too many values: {shorten(token)!r} after TimeOut")
        name = OVERRIDE_KEYWORDS[slot]
        field = OVERRIDE_FIELDS[name]
        if field in values:
            raise bad(f"{_display(name)} given twice")
        value = parse_number(token, _display(name))
        if name != "intensity" and value < 0:
            raise bad(f"{_display(name)} must not be negative")
        limit = INTENSITY_LIMIT if name == "intensity" else MAX_ACTION_SECONDS
        if abs(value) > limit:
            raise bad(f"{_display(name)} must be at most {limit:g}" + (" in size" if name == "intensity" else " s"))
        values[field] = value
        slot += 1
        i += 1
    return values


def _display(keyword: str) -> str:
    return {"intensity": "Intensity", "timestart": "TimeStart", "timein": "TimeIn",
            "timedur": "TimeDur", "timeout": "TimeOut"}[keyword]


def shorten(text: str, limit: int = 40) -> str:
    """Echo at most ``limit`` characters of client input in error messages."""
    return text if len(text) <= limit else text[: limit - 1] + "…"


def format_response(code: int, body: Iterable[str] = (), error: str = "") -> bytes:
    """``IFP/1.0 <code> <text>``, the body lines, an ``Error:`` line when
    given, and the blank line that ends every response."""
    lines = [f"{VERSION} {code} {STATUS_TEXT[code]}", *(line.rstrip() for line in body)]
    if error:
        lines.append(f"Error: {error}")
    return (EOL.join(lines) + EOL + EOL).encode("utf-8")


def format_notice(lines: Iterable[str]) -> bytes:
    """A message the server sends on its own (``Action <id> ended.``)."""
    return (EOL.join(lines) + EOL + EOL).encode("utf-8")


def format_number(value: float) -> str:
    """Numbers in bodies: integers without ``.0``, others as Python prints them."""
    return str(int(value)) if float(value).is_integer() else repr(float(value))


def format_request(command: str) -> bytes:
    """A client's request: ``command`` (one line, ``IFP/1.0`` added when
    missing) and the blank line. Line breaks inside ``command`` are refused so
    one call cannot smuggle a second request."""
    if "\n" in command or "\r" in command:
        raise ValueError("a request is one line; it must not contain line breaks")
    words = command.split()
    if not words:
        raise ValueError("empty request")
    if words[-1].upper() != VERSION:
        words.append(VERSION)
    return (" ".join(words) + EOL + EOL).encode("utf-8")
