"""IFP/1.0 clients: :class:`Client` (blocking sockets) and :class:`AsyncClient`
(asyncio), with the same methods.

``request("GET Actors")`` sends any request (``IFP/1.0`` is added when
missing) and returns the :class:`Response`, whatever its code. The named
methods (``actors()``, ``execute(...)``, …) build the request, raise
:class:`IFPError` unless the answer is 200, and return plain values.

The server also sends messages of its own (``Action <id> ended.``); they
may arrive before any response, are never mistaken for one, and collect in
``notices`` and ``ended``. ``wait_ended(ids)`` reads until those actions
have ended."""

from __future__ import annotations

import asyncio
import re
import socket
import time
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from aria.ifp.protocol import (DEFAULT_PORT, OK, STATUS_TEXT, VERSION, format_number,
                                            format_request)

_STATUS = re.compile(r"IFP/1\.0 ([0-9]{3})(?: (.*))?\Z")
_ENDED = re.compile(r"Action ([0-9]+) ended\.\Z")
_ACTION_ID = re.compile(r"Action (\S+) (\S+) ActionId: ([0-9]+)\Z")


@dataclass(frozen=True)
class Response:
    """A status line and its body lines."""

    code: int
    text: str
    body: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return self.code == OK

    def get(self, key: str) -> str | None:
        """The value of the first ``key: value`` line, or None."""
        values = self.values(key)
        return values[0] if values else None

    def values(self, key: str) -> list[str]:
        prefix = key + ":"
        return [line[len(prefix):].strip() for line in self.body if line.startswith(prefix)]

    @property
    def error(self) -> str:
        return self.get("Error") or ""

    def __str__(self) -> str:
        return "\n".join([f"{VERSION} {self.code} {self.text}", *self.body])


@dataclass(frozen=True)
class Notice:
    """A message the server sent on its own; ``ended`` is the action id of an
    ``Action <id> ended.`` notice."""

    lines: tuple[str, ...]

    @property
    def ended(self) -> int | None:
        match = _ENDED.match(self.lines[0]) if self.lines else None
        return int(match.group(1)) if match else None

    def __str__(self) -> str:
        return "\n".join(self.lines)


class IFPError(Exception):
    """The server answered something other than 200."""

    def __init__(self, response: Response, request: str = ""):
        detail = f": {response.error}" if response.error else ""
        super().__init__(f"{request!r} → {response.code} {response.text}{detail}" if request
                         else f"{response.code} {response.text}{detail}")
        self.response = response
        self.code = response.code


class ProtocolViolation(ConnectionError):
    """The server sent something that is not IFP/1.0 (or closed mid-message)."""


@dataclass(frozen=True)
class GroupInfo:
    """One group of ``GET Groups``, in composition order."""

    name: str
    transparency: float
    mode: str
    default: str | None
    active: str | None
    active_id: int | None


class MessageReader:
    """Bytes in, complete messages (lists of lines) out; no I/O."""

    def __init__(self, max_message: int = 1 << 22):
        self._buffer = bytearray()
        self._lines: list[str] = []
        self._size = 0
        self.max_message = max_message

    def feed(self, data: bytes) -> list[tuple[str, ...]]:
        self._buffer += data
        messages = []
        while True:
            end = self._buffer.find(b"\n")
            if end < 0:
                if len(self._buffer) > self.max_message:
                    raise ProtocolViolation("server sent a line that never ends")
                return messages
            raw = bytes(self._buffer[:end]).rstrip(b"\r")
            del self._buffer[: end + 1]
            line = raw.decode("utf-8", errors="replace")
            if line.strip():
                self._lines.append(line)
                self._size += len(raw)
                if self._size > self.max_message:
                    raise ProtocolViolation("server sent a message that never ends")
            elif self._lines:
                messages.append(tuple(self._lines))
                self._lines = []
                self._size = 0

    @property
    def partial(self) -> bool:
        return bool(self._lines or self._buffer)


def classify(lines: tuple[str, ...]) -> Response | Notice:
    match = _STATUS.match(lines[0])
    if match is None:
        return Notice(lines)
    code = int(match.group(1))
    return Response(code, match.group(2) or STATUS_TEXT.get(code, ""), lines[1:])


# -- requests and their answers, shared by both clients ------------------------

def _overrides(intensity: float | None, time_start: float | None, time_in: float | None,
               time_dur: float | None, time_out: float | None) -> str:
    parts = []
    for key, value in (("Intensity", intensity), ("TimeStart", time_start), ("TimeIn", time_in),
                       ("TimeDur", time_dur), ("TimeOut", time_out)):
        if value is not None:
            parts.append(f"{key} {format_number(value)}")
    return (" " + " ".join(parts)) if parts else ""


def _parse_actors(r: Response) -> list[str]:
    return (r.get("Actor Names") or "").split()


def _parse_actions(r: Response) -> dict[str, list[str]]:
    groups: dict[str, list[str]] = {}
    current = None
    for line in r.body:
        if line.startswith("ActionGroup:"):
            current = line.split(":", 1)[1].strip()
            groups[current] = []
        elif line.startswith("Actions:") and current is not None:
            groups[current] = line.split(":", 1)[1].split()
    return groups


def _parse_list(r: Response, key: str) -> list[str]:
    return (r.get(key) or "").split()


def _parse_started(r: Response) -> tuple[int, str]:
    for line in r.body:
        match = _ACTION_ID.match(line)
        if match:
            return int(match.group(3)), match.group(2)
    raise ProtocolViolation(f"no ActionId in {r}")


def _parse_groups(r: Response) -> list[GroupInfo]:
    groups: list[GroupInfo] = []
    fields: dict[str, str] = {}

    def flush() -> None:
        if fields:
            active = fields.get("Active", "").split()
            groups.append(GroupInfo(fields["ActionGroup"], float(fields.get("Transparency", "0")),
                                    fields.get("Mode", "over"), fields.get("Default") or None,
                                    active[0] if active else None,
                                    int(active[2]) if len(active) >= 3 else None))

    for line in r.body:
        key, _, value = line.partition(":")
        if key == "ActionGroup":
            flush()
            fields = {}
        if key in ("ActionGroup", "Transparency", "Mode", "Default", "Active"):
            fields[key] = value.strip()
    flush()
    return groups


def _names(words: Iterable[str], what: str) -> str:
    words = list(words)
    for word in words:
        if not word or any(c.isspace() for c in word):
            raise ValueError(f"{what} {word!r} is not one IFP word")
    return " ".join(words)


class _Base:
    def __init__(self, host: str, port: int, timeout: float):
        self.host = host
        self.port = port
        self.timeout = timeout
        self.notices: deque[Notice] = deque(maxlen=10000)
        self.ended: set[int] = set()
        self._reader = MessageReader()
        self._responses: deque[Response] = deque()
        self._arrivals: deque[Response | Notice] | None = None   # next_message() mode

    def _take(self, messages: Sequence[tuple[str, ...]]) -> None:
        for lines in messages:
            message = classify(lines)
            if self._arrivals is not None:
                self._arrivals.append(message)
            if isinstance(message, Response):
                if self._arrivals is None:
                    self._responses.append(message)
            else:
                self.notices.append(message)
                if message.ended is not None:
                    self.ended.add(message.ended)

    @staticmethod
    def _check(response: Response, request: str) -> Response:
        if not response.ok:
            raise IFPError(response, request)
        return response


class Client(_Base):
    """A blocking IFP/1.0 connection. Use as a context manager."""

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, timeout: float = 10.0):
        super().__init__(host, port, timeout)
        self._sock: socket.socket | None = socket.create_connection((host, port), timeout=timeout)
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def close(self) -> None:
        if self._sock is not None:
            try:
                self._sock.close()
            finally:
                self._sock = None

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _read(self, deadline: float | None) -> bool:
        """Read once; False on timeout. Raises ConnectionError at EOF."""
        if self._sock is None:
            raise ConnectionError("client is closed")
        remaining = None if deadline is None else deadline - time.monotonic()
        if remaining is not None and remaining <= 0:
            return False
        self._sock.settimeout(remaining)
        try:
            data = self._sock.recv(65536)
        except (socket.timeout, BlockingIOError):
            return False
        if not data:
            raise ConnectionError("the server closed the connection")
        self._take(self._reader.feed(data))
        return True

    def send_raw(self, data: bytes) -> None:
        """Send bytes as they are (tests, tools); read answers with :meth:`response`."""
        if self._sock is None:
            raise ConnectionError("client is closed")
        self._sock.sendall(data)

    def response(self, timeout: float | None = None) -> Response:
        """The next response, reading as needed (notices are collected on the way)."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while not self._responses:
            if not self._read(deadline):
                raise TimeoutError("no response from the IFP server in time")
        return self._responses.popleft()

    def request(self, command: str, timeout: float | None = None) -> Response:
        self.send_raw(format_request(command))
        return self.response(timeout)

    def next_message(self, timeout: float | None = None) -> Response | Notice:
        """The next response or notice, in the order they arrive (a console
        that prints everything uses this; do not mix it with :meth:`request`).
        ``timeout`` None waits for ever; TimeoutError when nothing came."""
        if self._arrivals is None:
            self._arrivals = deque(self._responses)
            self._responses.clear()
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._arrivals:
            if not self._read(deadline):
                raise TimeoutError("no message from the IFP server in time")
        return self._arrivals.popleft()

    def poll(self, timeout: float = 0.0) -> list[Notice]:
        """Read what has arrived within ``timeout`` and return new notices."""
        before = len(self.notices)
        deadline = time.monotonic() + timeout
        while self._read(deadline):
            deadline = time.monotonic() + 0.001   # then only what is already there
        return list(self.notices)[before:] if len(self.notices) >= before else []

    def wait_ended(self, ids: int | Iterable[int], timeout: float = 10.0) -> bool:
        """Read until every action in ``ids`` has been reported ended."""
        wanted = {ids} if isinstance(ids, int) else set(ids)
        deadline = time.monotonic() + timeout
        while not wanted <= self.ended:
            if not self._read(deadline):
                return False
        return True

    # -- the commands -------------------------------------------------------
    def call(self, command: str) -> Response:
        """``request`` that raises :class:`IFPError` unless the answer is 200."""
        return self._check(self.request(command), command)

    def auth(self, login: str, secret: str) -> None:
        self.call(f"AUTH {_names([login, secret], 'login/secret')}")

    def actors(self) -> list[str]:
        return _parse_actors(self.call("GET Actors"))

    def actions(self, actor: str) -> dict[str, list[str]]:
        return _parse_actions(self.call(f"GET Actions {_names([actor], 'actor')}"))

    def expressions(self, actor: str) -> list[str]:
        return _parse_list(self.call(f"GET Expressions {_names([actor], 'actor')}"), "Expressions")

    def animations(self, actor: str) -> list[str]:
        return _parse_list(self.call(f"GET Animations {_names([actor], 'actor')}"), "Animations")

    def groups(self, actor: str) -> list[GroupInfo]:
        return _parse_groups(self.call(f"GET Groups {_names([actor], 'actor')}"))

    def execute(self, actor: str, group: str, action: str, intensity: float | None = None,
                time_start: float | None = None, time_in: float | None = None,
                time_dur: float | None = None, time_out: float | None = None) -> int:
        """Start an action; returns its ActionId."""
        command = (f"ACTOR {_names([actor], 'actor')} ExecuteAction {_names([group, action], 'name')}"
                   + _overrides(intensity, time_start, time_in, time_dur, time_out))
        return _parse_started(self.call(command))[0]

    def execute_random(self, actor: str, group: str) -> tuple[int, str]:
        """Start a random action of ``group``; returns (ActionId, action name)."""
        return _parse_started(self.call(
            f"ACTOR {_names([actor], 'actor')} ExecuteActionFromActionGroup {_names([group], 'group')}"))

    def stop(self, actor: str, action_id: int) -> None:
        self.call(f"ACTOR {_names([actor], 'actor')} StopAction {int(action_id)}")

    def stop_action(self, actor: str, group: str, action: str) -> None:
        self.call(f"ACTOR {_names([actor], 'actor')} StopAction {_names([group, action], 'name')}")

    def stop_group(self, actor: str, group: str) -> None:
        self.call(f"ACTOR {_names([actor], 'actor')} StopActionGroup {_names([group], 'group')}")

    def stop_all(self, actor: str) -> None:
        self.call(f"ACTOR {_names([actor], 'actor')} StopAll")

    def execute_animation(self, actor: str, name: str, time_scale: float | None = None) -> None:
        scale = "" if time_scale is None else f" TimeScale {format_number(time_scale)}"
        self.call(f"ACTOR {_names([actor], 'actor')} ExecuteAnimation {_names([name], 'animation')}{scale}")

    def set_transparency(self, actor: str, group: str, transparency: float) -> None:
        self.call(f"ACTOR {_names([actor], 'actor')} SetTransparency {_names([group], 'group')} "
                  f"{format_number(transparency)}")

    def set_mode(self, actor: str, group: str, mode: str) -> None:
        self.call(f"ACTOR {_names([actor], 'actor')} SetMode {_names([group, mode], 'name')}")

    def set_order(self, actor: str, groups: Sequence[str]) -> None:
        self.call(f"ACTOR {_names([actor], 'actor')} SetOrder {_names(groups, 'group')}")

    def quit(self) -> None:
        try:
            self.call("QUIT")
        finally:
            self.close()


class AsyncClient(_Base):
    """An asyncio IFP/1.0 connection: ``client = await AsyncClient.connect(...)``."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter,
                 host: str, port: int, timeout: float):
        super().__init__(host, port, timeout)
        self._stream = reader
        self._writer = writer

    @classmethod
    async def connect(cls, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                      timeout: float = 10.0) -> "AsyncClient":
        reader, writer = await asyncio.wait_for(asyncio.open_connection(host, port), timeout)
        sock = writer.get_extra_info("socket")
        if sock is not None:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return cls(reader, writer, host, port, timeout)

    async def close(self) -> None:
        if not self._writer.is_closing():
            self._writer.close()
            try:
                await self._writer.wait_closed()
            except (ConnectionError, OSError):
                pass

    async def __aenter__(self) -> "AsyncClient":
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def _read(self, deadline: float) -> bool:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        try:
            data = await asyncio.wait_for(self._stream.read(65536), remaining)
        except asyncio.TimeoutError:
            return False
        if not data:
            raise ConnectionError("the server closed the connection")
        self._take(self._reader.feed(data))
        return True

    async def send_raw(self, data: bytes) -> None:
        self._writer.write(data)
        await self._writer.drain()

    async def response(self, timeout: float | None = None) -> Response:
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while not self._responses:
            if not await self._read(deadline):
                raise TimeoutError("no response from the IFP server in time")
        return self._responses.popleft()

    async def request(self, command: str, timeout: float | None = None) -> Response:
        await self.send_raw(format_request(command))
        return await self.response(timeout)

    async def wait_ended(self, ids: int | Iterable[int], timeout: float = 10.0) -> bool:
        wanted = {ids} if isinstance(ids, int) else set(ids)
        deadline = time.monotonic() + timeout
        while not wanted <= self.ended:
            if not await self._read(deadline):
                return False
        return True

    async def call(self, command: str) -> Response:
        return self._check(await self.request(command), command)

    async def auth(self, login: str, secret: str) -> None:
        await self.call(f"AUTH {_names([login, secret], 'login/secret')}")

    async def actors(self) -> list[str]:
        return _parse_actors(await self.call("GET Actors"))

    async def actions(self, actor: str) -> dict[str, list[str]]:
        return _parse_actions(await self.call(f"GET Actions {_names([actor], 'actor')}"))

    async def expressions(self, actor: str) -> list[str]:
        return _parse_list(await self.call(f"GET Expressions {_names([actor], 'actor')}"), "Expressions")

    async def animations(self, actor: str) -> list[str]:
        return _parse_list(await self.call(f"GET Animations {_names([actor], 'actor')}"), "Animations")

    async def groups(self, actor: str) -> list[GroupInfo]:
        return _parse_groups(await self.call(f"GET Groups {_names([actor], 'actor')}"))

    async def execute(self, actor: str, group: str, action: str, intensity: float | None = None,
                      time_start: float | None = None, time_in: float | None = None,
                      time_dur: float | None = None, time_out: float | None = None) -> int:
        command = (f"ACTOR {_names([actor], 'actor')} ExecuteAction {_names([group, action], 'name')}"
                   + _overrides(intensity, time_start, time_in, time_dur, time_out))
        return _parse_started(await self.call(command))[0]

    async def execute_random(self, actor: str, group: str) -> tuple[int, str]:
        return _parse_started(await self.call(
            f"ACTOR {_names([actor], 'actor')} ExecuteActionFromActionGroup {_names([group], 'group')}"))

    async def stop(self, actor: str, action_id: int) -> None:
        await self.call(f"ACTOR {_names([actor], 'actor')} StopAction {int(action_id)}")

    async def stop_action(self, actor: str, group: str, action: str) -> None:
        await self.call(f"ACTOR {_names([actor], 'actor')} StopAction {_names([group, action], 'name')}")

    async def stop_group(self, actor: str, group: str) -> None:
        await self.call(f"ACTOR {_names([actor], 'actor')} StopActionGroup {_names([group], 'group')}")

    async def stop_all(self, actor: str) -> None:
        await self.call(f"ACTOR {_names([actor], 'actor')} StopAll")

    async def execute_animation(self, actor: str, name: str, time_scale: float | None = None) -> None:
        scale = "" if time_scale is None else f" TimeScale {format_number(time_scale)}"
        await self.call(f"ACTOR {_names([actor], 'actor')} ExecuteAnimation {_names([name], 'animation')}{scale}")

    async def set_transparency(self, actor: str, group: str, transparency: float) -> None:
        await self.call(f"ACTOR {_names([actor], 'actor')} SetTransparency {_names([group], 'group')} "
                        f"{format_number(transparency)}")

    async def set_mode(self, actor: str, group: str, mode: str) -> None:
        await self.call(f"ACTOR {_names([actor], 'actor')} SetMode {_names([group, mode], 'name')}")

    async def set_order(self, actor: str, groups: Sequence[str]) -> None:
        await self.call(f"ACTOR {_names([actor], 'actor')} SetOrder {_names(groups, 'group')}")

    async def quit(self) -> None:
        try:
            await self.call("QUIT")
        finally:
            await self.close()
