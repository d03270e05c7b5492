"""IFP sessions recorded and replayed (SPEC §3: every source's input can be
recorded to a time-stamped log and replayed with identical results).

The server time-stamps every command with the show time it arrived at, and
the compositor starts it exactly there; so a log of those time stamps and
commands, applied to a show of the same actors and seed, gives the same
channels at every time — live, or as fast as the frames can be stepped.

The log is JSON lines: a header ``{"aria_ifp_log": 1, "actors": [...],
"seed": …}``, then one object per command that changed the show::

    {"t": 12.345678, "conn": 3, "request": "ACTOR Giggio ExecuteAction Emocoes feliz Intensity 0.5",
     "id": 100042, "action": "feliz"}

``t`` is show time in seconds (null: before the first frame), ``conn`` the
connection's number, ``id``/``action`` what an ExecuteAction started. Only
requests that altered the show are logged (:attr:`Result.changed`: ACTOR
commands answered 200); queries, AUTH (so no secret) and errors are not.
Replay runs the logged words through :class:`aria.ifp.commands.Commands`,
the same layer the server answers with, with no server and no socket."""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aria.errors import FileError, Problem
from aria.jsonlines import JsonLinesWriter
from aria.ifp.commands import Commands, Result, ShowLike
from aria.ifp.protocol import BAD_REQUEST, VERSION, ProtocolError, parse_request

LOG_VERSION = 1
_STOP_BY_ID = re.compile(r"(ACTOR\s+\S+\s+StopAction\s+)([0-9]+)\s*\Z", re.IGNORECASE)


class SessionRecorder(JsonLinesWriter):
    """Appends recorded commands to a file; each line flushed as written, so
    a crash loses at most the line in progress. Pass it as ``recorder=``."""

    def __init__(self, path: str | Path, header: dict[str, Any] | None = None):
        super().__init__(path, {"aria_ifp_log": LOG_VERSION, **(header or {})})

    def __call__(self, record: dict[str, Any]) -> None:
        self.write_line(json.dumps(record, separators=(",", ":")))


def log_record(at: float | None, conn: int, words: Sequence[str], result: Result) -> dict[str, Any]:
    """The log line of one request that altered the show."""
    record: dict[str, Any] = {"t": at, "conn": conn, "request": " ".join(words)}
    if result.started is not None:
        record["id"], record["action"] = result.started.instance, result.started.action
    return record


def apply_request(commands: Commands, text: str, at: float | None) -> Result:
    """Apply one recorded ACTOR request (its text, without ``IFP/1.0``) at
    show time ``at``; the result is what a client would have been answered."""
    try:
        request = parse_request([text, VERSION])
    except ProtocolError as exc:
        return Result(exc.code, error=exc.message)
    if request.command != "ACTOR":
        return Result(BAD_REQUEST, error="only ACTOR commands are replayed")
    return commands.run(request.words, at)


@dataclass(frozen=True)
class Command:
    t: float | None
    request: str
    conn: int = 0
    id: int | None = None
    action: str | None = None
    line: int = 0


@dataclass
class Session:
    header: dict[str, Any]
    commands: list[Command]
    cut_line: int = 0        # a last line cut short by a crash while recording (left out), else 0


def read_session(path: str | Path) -> Session:
    """Parse a session log; any bad line rejects it (``path:line: message``)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FileError.single(path, 0, f"cannot read IFP session log: {exc}") from None
    lines = text.splitlines()
    cut_line = 0
    if lines and not text.endswith("\n") and len(lines) > 1:
        # The recorder writes whole lines and flushes each: a last line with
        # no line break that is not JSON was cut by a crash. Replay the rest.
        try:
            json.loads(lines[-1])
        except json.JSONDecodeError:
            cut_line = len(lines)
            lines = lines[:-1]
    problems: list[Problem] = []
    header: dict[str, Any] = {}
    commands: list[Command] = []
    for number, text in enumerate(lines, 1):
        if not text.strip():
            continue
        try:
            record = json.loads(text)
        except json.JSONDecodeError as exc:
            problems.append(Problem(str(path), number, f"not JSON: {exc.msg}"))
            continue
        if number == 1:
            if not isinstance(record, dict) or record.get("aria_ifp_log") != LOG_VERSION:
                problems.append(Problem(str(path), 1, f'expected the header {{"aria_ifp_log": {LOG_VERSION}, …}}'))
            else:
                header = record
            continue
        try:
            commands.append(_command(record, number))
        except ValueError as exc:
            problems.append(Problem(str(path), number, str(exc)))
    if not lines:
        problems.append(Problem(str(path), 0, "empty IFP session log"))
    if problems:
        raise FileError(problems)
    return Session(header, commands, cut_line)


def _command(record: Any, line: int) -> Command:
    if not isinstance(record, dict):
        raise ValueError("a command must be a JSON object")
    t = record.get("t")
    if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float)) or t != t or abs(t) == float("inf")):
        raise ValueError("t must be a finite number or null")
    request = record.get("request")
    if not isinstance(request, str) or not request.split() or request.split()[0].upper() != "ACTOR":
        raise ValueError("request must be an ACTOR command")
    ident = record.get("id")
    if ident is not None and (isinstance(ident, bool) or not isinstance(ident, int)):
        raise ValueError("id must be an integer")
    action = record.get("action")
    conn = record.get("conn", 0)
    return Command(None if t is None else float(t), request, conn if isinstance(conn, int) else 0, ident,
                   action if isinstance(action, str) else None, line)


@dataclass
class ReplayResult:
    applied: int = 0
    failed: list[tuple[Command, int, str]] = field(default_factory=list)   # command, code, why
    differed: list[tuple[Command, str]] = field(default_factory=list)      # random pick not as recorded
    ids: dict[int, int] = field(default_factory=dict)                       # recorded id → replayed id


def replay_session(show: ShowLike, commands: Iterable[Command]) -> ReplayResult:
    """Queue every command of a session into ``show`` at its time stamp.

    Queue them before stepping the show (whatever its clock: real time, or a
    virtual one stepped as fast as possible); each applies when the show's
    time reaches its stamp, exactly as it did live. ActionIds in StopAction
    are mapped to the ids the replay gave the same actions."""
    layer = Commands(show)
    result = ReplayResult()
    for command in commands:
        text = command.request
        match = _STOP_BY_ID.match(text)
        if match and int(match.group(2)) in result.ids:
            text = match.group(1) + str(result.ids[int(match.group(2))])
        answer = apply_request(layer, text, command.t)
        if answer.code != 200:
            result.failed.append((command, answer.code, answer.error))
            continue
        result.applied += 1
        started = answer.started
        if started is not None and command.id is not None:
            result.ids[command.id] = started.instance
            if command.action is not None and started.action != command.action:
                result.differed.append((command, started.action))
    return result
