"""The IFP/1.0 transport: asyncio over TCP. It frames requests, enforces the
limits, authenticates and time-stamps; what a request does is
:class:`aria.ifp.commands.Commands`' (words and a time → a result), which
session replay uses without any socket.

Commands are queued in the compositor and applied at the show's next frame;
the server never touches compositor internals. When an action ends, the
compositor tells its listeners from the frame thread; the server hops onto
its own loop (``call_soon_threadsafe``) and pushes ``Action <id> ended.`` to
the connection that started the action.

Defences, all configurable in :class:`Limits`: a line longer than
``max_line`` or a request longer than ``max_request`` is answered 400 and the
connection closed (its framing can no longer be trusted); a request must be
finished within ``request_timeout`` of its first line; a connection idle for
``idle_timeout`` is closed; at most ``max_clients`` at once; a client that
stops reading is dropped once ``max_output`` bytes wait for it. Any exception
inside a command is answered 400 and logged: the server keeps serving.

Beyond loopback, IFP needs a users file: :func:`check_bind` is that rule,
for this server and for the commands that start one."""

from __future__ import annotations

import asyncio
import ipaddress
import logging
import itertools
import math
import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from aria.actions.compositor import ActionEvent, Compositor
from aria.ifp.auth import Throttle, Users
from aria.ifp.commands import Commands, ShowLike
from aria.ifp.protocol import (BAD_REQUEST, DEFAULT_PORT, OK, UNAUTHORIZED, ProtocolError, Request, bad,
                               decode_line, format_notice, format_number, format_response, parse_request,
                               shorten)
from aria.ifp.record import log_record
from aria.limits import MAX_CLIENTS_PER_ADDRESS

log = logging.getLogger("aria.ifp")


@dataclass(frozen=True)
class Limits:
    """Bounds that keep one client from hurting the others."""

    max_line: int = 4096            # bytes in one line
    max_request: int = 16384        # bytes in one request
    idle_timeout: float = 300.0     # seconds without a request before closing
    request_timeout: float = 10.0   # seconds from a request's first line to its blank line
    write_timeout: float = 10.0     # seconds a response may wait for the client to read
    max_clients: int = 512
    max_output: int = 1 << 20       # bytes queued for a client that does not read
    socket_buffer: int = 256 * 1024  # kernel send buffer per client (fixed, so a silent reader is noticed)
    max_auth_waiting: int = 4       # AUTH checks queued per login and address before refusing
    max_per_address: int = MAX_CLIENTS_PER_ADDRESS   # connections at once from one address …
    loopback_exempt: bool = True    # … except this machine's own programs (benchmarks run 200)


def _is_loopback_address(address: str) -> bool:
    try:
        return ipaddress.ip_address(address).is_loopback
    except ValueError:
        return False


def is_loopback(host: str) -> bool:
    """True when every address ``host`` names is a loopback address."""
    if host in ("", "*"):
        return False
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(host, None)
    except OSError:
        return False
    return bool(infos) and all(ipaddress.ip_address(info[4][0]).is_loopback for info in infos)


def check_bind(host: str, users: object, users_option: str = "a users file") -> None:
    """Refuse (``ValueError``) to serve IFP on ``host`` without ``users`` unless
    every address it names is this machine's own. ``users_option`` names how
    the caller passes users (``--users FILE`` for the commands)."""
    if users is None and not is_loopback(host):
        raise ValueError(f"refusing to listen on {host} without {users_option}: beyond loopback IFP "
                         "requires authentication (create users with `aria passwd USER --users FILE`)")


@dataclass(eq=False)
class _Connection:
    writer: asyncio.StreamWriter
    address: str
    authed: bool
    user: str | None = None
    ids: set[int] = field(default_factory=set)
    closed: bool = False
    quit: bool = False
    number: int = 0

    def send(self, data: bytes, limit: int) -> None:
        """Queue bytes without waiting; drop a client that reads nothing."""
        if self.closed:
            return
        transport = self.writer.transport
        if transport.is_closing():
            self.closed = True
            return
        if transport.get_write_buffer_size() + len(data) > limit:
            log.warning("ifp: %s does not read its responses; closing", self.address)
            self.closed = True
            transport.abort()
            return
        self.writer.write(data)


def _nothing() -> None:
    pass


class IFPServer:
    """IFP/1.0 for the actors of ``show``.

    ``users`` (a :class:`Users` or a path) turns authentication on; without
    it every client is authorized, which is allowed on loopback only."""

    def __init__(self, show: ShowLike, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                 users: Users | str | Path | None = None, limits: Limits = Limits(),
                 throttle: Throttle | None = None, recorder: Callable[[dict], None] | None = None):
        if isinstance(users, (str, Path)):
            users = Users(users)
        check_bind(host, users)
        self.show = show
        self.commands = Commands(show)
        self.host = host
        self.requested_port = port
        self.users = users
        self.limits = limits
        self.throttle = throttle or Throttle()
        self._server: asyncio.base_events.Server | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._connections: set[_Connection] = set()
        self._tasks: set[asyncio.Task] = set()
        self._owners: dict[int, _Connection] = {}     # instance id → the connection that started it
        self._auth_locks: dict[str, asyncio.Lock] = {}
        self._per_address: dict[str, int] = {}      # open connections by client address
        self._auth_waiting: dict[str, int] = {}
        self.requests = 0
        # Every command is time-stamped with the show time it arrived at
        # (SPEC: "commands … time-stamped"), estimated from the last frame's
        # start; so it starts exactly there, and a recorded session replays
        # with identical results. ``recorder`` gets each command that changed
        # the show (see aria.ifp.record).
        self.recorder = recorder
        self._anchor: tuple[float, float] | None = None     # (show time, perf_counter) of the last frame
        self._connection_numbers = itertools.count(1)
        self._unhook: Callable[[], None] = _nothing
        self.attach(show)

    def attach(self, show: ShowLike) -> None:
        """Drive ``show`` from now on (a kiosk or a live performance moving to
        the next production): commands are stamped on its frames, and the
        instance ids started on the previous show are forgotten."""
        # The show that leaves the stage may keep stepping (a kiosk's attract
        # scene, a test's stepper): its frames must stop stamping commands, or
        # they land at the old show's time in the new one.
        self._unhook()
        self.show = show
        self.commands.attach(show)
        self._anchor = None
        self._owners.clear()
        hook = getattr(show, "before_frame", None)
        removal = hook(self._frame_started) if hook is not None else None
        self._unhook = removal if callable(removal) else _nothing

    @property
    def auth_required(self) -> bool:
        return self.users is not None

    @property
    def compositor(self) -> Compositor:
        return self.show.compositor

    @property
    def port(self) -> int:
        """The bound port (useful with port 0)."""
        if self._server is None or not self._server.sockets:
            raise RuntimeError("server not started")
        return self._server.sockets[0].getsockname()[1]

    @property
    def client_count(self) -> int:
        return len(self._connections)

    # -- life cycle ---------------------------------------------------------
    async def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        # +2 so a max_line line still fits with its CR LF.
        self._server = await asyncio.start_server(self._client, self.host, self.requested_port,
                                                  limit=self.limits.max_line + 2, reuse_address=True,
                                                  backlog=max(128, self.limits.max_clients))
        self.compositor.add_listener(self._on_event)

    async def stop(self) -> None:
        self.compositor.remove_listener(self._on_event)
        if self._server is not None:
            self._server.close()
        for conn in list(self._connections):
            conn.closed = True
            conn.writer.transport.abort()
        for task in list(self._tasks):
            task.cancel()
        if self._tasks:
            await asyncio.gather(*self._tasks, return_exceptions=True)
        if self._server is not None:
            await self._server.wait_closed()

    async def serve_forever(self) -> None:
        await self.start()
        try:
            await asyncio.Event().wait()
        finally:
            await self.stop()

    # -- time stamps ------------------------------------------------------------
    def _frame_started(self, t: float) -> None:
        # Frame thread, at the start of each step: one tuple assignment, atomic.
        self._anchor = (t, time.perf_counter())

    def now(self) -> float | None:
        """The show time now, from the last frame's start (None before the first
        frame: commands then apply at the first). Extrapolated at most 0.25 s,
        so a paused show does not push commands into its future. Never before
        the last frame the compositor took, so the stamp is what it applies."""
        anchor = self._anchor
        if anchor is None:
            # No frame since this server began: the last frame's time, if any.
            last = self.compositor.time
            return last if math.isfinite(last) else None
        t, wall = anchor
        return t + min(max(time.perf_counter() - wall, 0.0), 0.25)

    # -- action events (frame thread → loop) ---------------------------------
    def _on_event(self, event: ActionEvent) -> None:
        # Called from the thread running Show.step; only hop threads here. The
        # owner lookup happens on the loop, where ExecuteAction registered the
        # id before this callback can run (both run on the loop, in order).
        if event.kind != "ended":
            return
        loop = self._loop
        if loop is None:
            return
        try:
            loop.call_soon_threadsafe(self._ended, event.instance)
        except RuntimeError:
            pass   # loop closed: the server is shutting down

    def _ended(self, instance: int) -> None:
        self.commands.forget(instance)
        conn = self._owners.pop(instance, None)
        if conn is None:
            return
        conn.ids.discard(instance)
        conn.send(format_notice([f"Action {instance} ended."]), self.limits.max_output)

    # -- connections ----------------------------------------------------------
    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if task is not None:
            self._tasks.add(task)
        peer = writer.get_extra_info("peername")
        address = str(peer[0]) if isinstance(peer, tuple) and peer else "?"
        conn = _Connection(writer, address, authed=not self.auth_required,
                           number=next(self._connection_numbers))
        sock = writer.get_extra_info("socket")
        if sock is not None and self.limits.socket_buffer:
            try:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.limits.socket_buffer)
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            except OSError:
                pass
        try:
            if len(self._connections) >= self.limits.max_clients:
                writer.write(format_response(BAD_REQUEST, error=f"too many clients ({self.limits.max_clients}); "
                                                                "try again later"))
                await self._drain(conn)
                return
            if self._per_address.get(address, 0) >= self.limits.max_per_address and not (
                    self.limits.loopback_exempt and _is_loopback_address(address)):
                writer.write(format_response(BAD_REQUEST, error=f"too many connections from {address} "
                                                                f"({self.limits.max_per_address}); try again later"))
                await self._drain(conn)
                return
            self._connections.add(conn)
            self._per_address[address] = self._per_address.get(address, 0) + 1
            await self._serve(conn, reader)
        except (ConnectionError, asyncio.IncompleteReadError):
            pass
        except asyncio.CancelledError:
            pass     # stop(): end quietly (asyncio's stream callback logs a cancelled handler)
        except Exception:   # never let one client take the server down
            log.exception("ifp: connection %s failed", address)
        finally:
            if conn in self._connections:
                self._connections.discard(conn)
                left = self._per_address.pop(address, 1) - 1
                if left:
                    self._per_address[address] = left
            for instance in conn.ids:
                self._owners.pop(instance, None)
                self.commands.forget(instance)
            conn.ids.clear()
            conn.closed = True
            try:
                writer.close()
            except Exception:
                pass
            if task is not None:
                self._tasks.discard(task)

    async def _serve(self, conn: _Connection, reader: asyncio.StreamReader) -> None:
        limits = self.limits
        loop = asyncio.get_running_loop()
        while not conn.closed:
            lines: list[str] = []
            error: ProtocolError | None = None
            size = 0
            started = False
            eof = False
            # One timer per request, moved when its first line arrives (cheaper
            # than a wait_for task per line): idle_timeout before, request_timeout after.
            try:
                async with asyncio.timeout(limits.idle_timeout) as deadline:
                    while True:
                        raw = await reader.readline()
                        eof = not raw.endswith(b"\n")
                        size += len(raw)
                        if size > limits.max_request:
                            await self._answer(conn, format_response(
                                BAD_REQUEST, error=f"request longer than {limits.max_request} bytes"))
                            return
                        text = raw.rstrip(b"\r\n")
                        if text.strip(b" \t"):
                            if not started:
                                started = True
                                deadline.reschedule(loop.time() + limits.request_timeout)
                            if error is None:
                                try:
                                    lines.append(decode_line(text))
                                except ProtocolError as exc:
                                    error = exc
                            if not eof:
                                continue
                        if lines or error is not None:
                            break         # a blank line (or the end) closes the request
                        if eof:
                            return        # the client left between requests
            except TimeoutError:
                if started:
                    await self._answer(conn, format_response(
                        BAD_REQUEST, error=f"incomplete request: no blank line within "
                                           f"{format_number(limits.request_timeout)} s"))
                    return
                if conn.ids:
                    continue              # waiting for its actions' ended notices is not idling
                return                    # idle: nothing to answer, just close
            except ValueError:            # the stream's line limit
                await self._answer(conn, format_response(
                    BAD_REQUEST, error=f"line longer than {limits.max_line} bytes"))
                return
            # A request cut short by the end of the stream is still answered
            # (``printf 'GET Actors IFP/1.0\n' | nc`` works), then we close.
            response = await self._respond(conn, lines, error)
            await self._answer(conn, response)
            if conn.quit or eof:
                return

    async def _answer(self, conn: _Connection, data: bytes) -> None:
        conn.send(data, self.limits.max_output + len(data))
        # drain() only waits above the transport's high-water mark; skip the
        # timer when there is nothing to wait for.
        if not conn.closed and conn.writer.transport.get_write_buffer_size() > 0:
            await self._drain(conn)

    async def _drain(self, conn: _Connection) -> None:
        try:
            async with asyncio.timeout(self.limits.write_timeout):
                await conn.writer.drain()
        except (TimeoutError, ConnectionError):
            conn.closed = True
            conn.writer.transport.abort()

    # -- requests -------------------------------------------------------------
    async def _respond(self, conn: _Connection, lines: Sequence[str], error: ProtocolError | None) -> bytes:
        self.requests += 1
        try:
            if error is not None:
                raise error
            request = parse_request(lines)
        except ProtocolError as exc:
            if not conn.authed:
                return format_response(UNAUTHORIZED)
            return format_response(exc.code, error=exc.message)
        command = request.command
        if not conn.authed and command not in ("AUTH", "QUIT"):
            return format_response(UNAUTHORIZED)
        if command == "AUTH":
            try:
                return await self._auth(conn, request)
            except ProtocolError as exc:
                return format_response(exc.code, error=exc.message)
            except Exception as exc:
                log.exception("ifp: AUTH failed")
                return format_response(BAD_REQUEST, error=f"request failed: {shorten(str(exc), 120)}")
        at = self.now()
        result = self.commands.run(request.words, at)
        if result.started is not None:
            # Registered before the response is written and before any frame's
            # event can be delivered on this loop, so ``ended`` always follows it.
            self._owners[result.started.instance] = conn
            conn.ids.add(result.started.instance)
        conn.quit = conn.quit or result.quit
        if result.changed and self.recorder is not None:
            try:
                self.recorder(log_record(at, conn.number, request.words, result))
            except Exception:      # a full disk must not stop the show
                log.exception("ifp: recording failed")
        return format_response(result.code, result.body, error=result.error)

    async def _auth(self, conn: _Connection, request: Request) -> bytes:
        if len(request.words) != 3:
            raise bad("AUTH needs a login and a secret: AUTH <login> <secret> IFP/1.0")
        login, secret = request.words[1], request.words[2]
        if self.users is None:
            conn.authed = True        # authentication is off: everyone is authorized
            conn.user = login
            return format_response(OK)
        # Throttled per login and address: guesses at one login slow that
        # login down from that address, never the other users of the address.
        key = f"{login}@{conn.address}"
        if self._auth_waiting.get(key, 0) >= self.limits.max_auth_waiting:
            return format_response(UNAUTHORIZED)
        self._auth_waiting[key] = self._auth_waiting.get(key, 0) + 1
        try:
            lock = self._auth_locks.setdefault(key, asyncio.Lock())
            async with lock:     # one check per login and address at a time: no parallel guessing
                wait = self.throttle.delay(key)
                if wait > 0:
                    await asyncio.sleep(wait)
                loop = asyncio.get_running_loop()
                ok = await loop.run_in_executor(None, self.users.check, login, secret)
                if ok:
                    self.throttle.succeeded(key)
                else:
                    self.throttle.failed(key)
                    log.warning("ifp: failed AUTH for %r from %s (%d in a row)", shorten(login), conn.address,
                                self.throttle.failures(key))
        finally:
            self._auth_waiting[key] -= 1
            if not self._auth_waiting[key]:
                del self._auth_waiting[key]
                if not lock.locked():
                    self._auth_locks.pop(key, None)
        conn.authed = ok
        conn.user = login if ok else None
        return format_response(OK if ok else UNAUTHORIZED)


class ServerThread:
    """An :class:`IFPServer` on its own event loop in a daemon thread, for a
    program whose main thread runs the frame loop (``aria serve``, tests).

    ``start()`` returns once the socket is bound (or raises the bind error
    in the caller's thread); ``stop()`` closes every connection."""

    def __init__(self, server: IFPServer):
        self.server = server
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._stop: asyncio.Event | None = None

    @property
    def port(self) -> int:
        return self.server.port

    @property
    def running(self) -> bool:
        """True from start() until the loop's thread ends (stop(), or a failure)."""
        return self._thread is not None and self._thread.is_alive()

    def start(self, timeout: float = 10.0) -> "ServerThread":
        self._thread = threading.Thread(target=self._run, name="ifp-server", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise RuntimeError("the IFP server did not start in time")
        if self._error is not None:
            raise self._error
        return self

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:   # reported to start() when it happens before ready
            if not self._ready.is_set():
                self._error = exc
                self._ready.set()
            else:
                log.exception("ifp: server loop failed")

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        await self.server.start()
        self._ready.set()
        try:
            await self._stop.wait()
        finally:
            await self.server.stop()

    def stop(self, timeout: float = 5.0) -> None:
        if self._loop is not None and self._stop is not None and not self._loop.is_closed():
            try:
                self._loop.call_soon_threadsafe(self._stop.set)
            except RuntimeError:
                pass
        if self._thread is not None:
            self._thread.join(timeout)

    def __enter__(self) -> "ServerThread":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
