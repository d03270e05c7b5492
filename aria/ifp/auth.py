"""IFP users: a file of salted scrypt hashes, constant-time checks and a
throttle for failed attempts.

The thesis' AUTH sent a DES ``crypt()`` of the password and was never
implemented. Here the client sends its secret (over loopback, or a tunnel:
IFP/1.0 has no encryption) and the server compares a scrypt hash of it with
the stored one. One line per user::

    # comments and blank lines are ignored
    alice:scrypt:16384:8:1:<salt, base64>:<hash, base64>

The file never holds a secret in clear, and is written atomically with mode
0600 (``aria passwd``)."""

from __future__ import annotations

import base64
import hashlib
import hmac
import re
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from aria.errors import FileError, Problem
from aria.tomlfile import write_atomically

SCHEME = "scrypt"
# scrypt cost: n=2**14, r=8 takes ~16 MiB and some tens of milliseconds — cheap
# for one login, expensive for a password guesser.
DEFAULT_N = 2 ** 14
DEFAULT_R = 8
DEFAULT_P = 1
SALT_BYTES = 16
HASH_BYTES = 32
_MAX_COST = 2 ** 20          # refuse files that would make one check take minutes
_USER = re.compile(r"[A-Za-z0-9_.@+-]{1,64}\Z")


def valid_user_name(name: str) -> bool:
    """Logins are single IFP words: letters, digits and ``_ . @ + -``."""
    return bool(_USER.match(name))


@dataclass(frozen=True)
class PasswordHash:
    """One user's stored hash and the scrypt parameters that made it."""

    n: int
    r: int
    p: int
    salt: bytes
    digest: bytes

    @classmethod
    def create(cls, secret: str, n: int = DEFAULT_N, r: int = DEFAULT_R, p: int = DEFAULT_P) -> "PasswordHash":
        salt = secrets.token_bytes(SALT_BYTES)
        return cls(n, r, p, salt, _scrypt(secret, salt, n, r, p, HASH_BYTES))

    def matches(self, secret: str) -> bool:
        """Hash ``secret`` the same way and compare in constant time."""
        candidate = _scrypt(secret, self.salt, self.n, self.r, self.p, len(self.digest))
        return hmac.compare_digest(candidate, self.digest)

    def encode(self) -> str:
        b64 = lambda data: base64.b64encode(data).decode("ascii")  # noqa: E731
        return f"{SCHEME}:{self.n}:{self.r}:{self.p}:{b64(self.salt)}:{b64(self.digest)}"

    @classmethod
    def decode(cls, text: str) -> "PasswordHash":
        parts = text.split(":")
        if len(parts) != 6 or parts[0] != SCHEME:
            raise ValueError(f"expected {SCHEME}:N:r:p:salt:hash")
        try:
            n, r, p = (int(x) for x in parts[1:4])
            salt = base64.b64decode(parts[4], validate=True)
            digest = base64.b64decode(parts[5], validate=True)
        except ValueError:
            raise ValueError("bad number or base64 in the hash") from None
        if n < 2 or n & (n - 1) or n > _MAX_COST or not 1 <= r <= 64 or not 1 <= p <= 16:
            raise ValueError("scrypt parameters out of range")
        if len(salt) < 8 or len(digest) < 16:
            raise ValueError("salt or hash too short")
        return cls(n, r, p, salt, digest)


def _scrypt(secret: str, salt: bytes, n: int, r: int, p: int, length: int) -> bytes:
    return hashlib.scrypt(secret.encode("utf-8"), salt=salt, n=n, r=r, p=p,
                          maxmem=256 * 1024 * 1024, dklen=length)


class Users:
    """The users of one file, re-read when the file changes (so ``aria passwd``
    takes effect without restarting the server)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._lock = threading.Lock()
        self._stamp: tuple[int, int] | None = None
        self._hashes: dict[str, PasswordHash] = {}
        # Unknown logins are checked against a hash made with the same scrypt
        # cost as a stored one, so the answer takes as long as for a known
        # login with a wrong secret.
        self._dummies: dict[tuple[int, int, int], PasswordHash] = {}
        self._reload(force=True)

    def _reload(self, force: bool = False) -> None:
        try:
            st = self.path.stat()
        except OSError as exc:
            if force:
                raise FileError.single(self.path, 0, f"cannot read users file: {exc.strerror}") from None
            return   # keep the users we had if the file vanishes while serving
        stamp = (st.st_mtime_ns, st.st_size)
        if stamp == self._stamp and not force:
            return
        try:
            self._hashes = read_users(self.path)
        except FileError:
            if force:
                raise
            return   # a half-written edit by hand: keep the last good table
        self._stamp = stamp

    def names(self) -> tuple[str, ...]:
        with self._lock:
            self._reload()
            return tuple(sorted(self._hashes))

    def check(self, login: str, secret: str) -> bool:
        """True when ``login`` exists and ``secret`` is its password. Slow on
        purpose (scrypt); call it off the event loop."""
        with self._lock:
            self._reload()
            stored = self._hashes.get(login)
        if stored is None:
            self._dummy().matches(secret)
            return False
        return stored.matches(secret)

    def _dummy(self) -> PasswordHash:
        with self._lock:
            sample = next(iter(self._hashes.values()), None)
            cost = (sample.n, sample.r, sample.p) if sample else (DEFAULT_N, DEFAULT_R, DEFAULT_P)
            dummy = self._dummies.get(cost)
            if dummy is None:
                dummy = self._dummies[cost] = PasswordHash.create(secrets.token_hex(16), *cost)
            return dummy


def read_users(path: str | Path) -> dict[str, PasswordHash]:
    """Parse a users file; any bad line rejects the file (``path:line: …``)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FileError.single(path, 0, f"cannot read users file: {exc}") from None
    users: dict[str, PasswordHash] = {}
    problems: list[Problem] = []
    for number, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        name, sep, rest = line.partition(":")
        if not sep or not valid_user_name(name):
            problems.append(Problem(str(path), number, "expected user:scrypt:N:r:p:salt:hash"))
            continue
        if name in users:
            problems.append(Problem(str(path), number, f"user {name!r} listed twice"))
            continue
        try:
            users[name] = PasswordHash.decode(rest)
        except ValueError as exc:
            problems.append(Problem(str(path), number, f"user {name!r}: {exc}"))
    if problems:
        raise FileError(problems)
    return users


def set_password(path: str | Path, login: str, secret: str, n: int = DEFAULT_N) -> bool:
    """Add ``login`` or change its password; True when the user is new. The
    file is replaced atomically and readable by its owner only."""
    if not valid_user_name(login):
        raise ValueError(f"bad user name {login!r}: use 1-64 letters, digits or _ . @ + -")
    if not secret:
        raise ValueError("the password must not be empty")
    if any(c.isspace() for c in secret):
        raise ValueError("the password must not contain whitespace (AUTH sends it as one word)")
    path = Path(path)
    users = read_users(path) if path.exists() else {}
    new = login not in users
    users[login] = PasswordHash.create(secret, n=n)
    _write_users(path, users)
    return new


def delete_user(path: str | Path, login: str) -> bool:
    """Remove ``login``; False when it was not there."""
    path = Path(path)
    users = read_users(path) if path.exists() else {}
    if login not in users:
        return False
    del users[login]
    _write_users(path, users)
    return True


def _write_users(path: Path, users: dict[str, PasswordHash]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = "# IFP/1.0 users (aria passwd): user:scrypt:N:r:p:salt:hash\n" + "".join(
        f"{name}:{h.encode()}\n" for name, h in sorted(users.items()))
    write_atomically(path, text, mode=0o600)     # fsynced, file and folder; only its owner reads it


class Throttle:
    """Failed logins slow down every later attempt from the same address.

    Each failure doubles the wait before the address' next check (``base``,
    2×base, … up to ``ceiling``); a success clears the address. The server
    runs one check per address at a time, so opening many connections does
    not buy parallel guesses."""

    def __init__(self, base: float = 0.5, ceiling: float = 8.0, forget_after: float = 600.0,
                 clock: Callable[[], float] = time.monotonic):
        self.base = base
        self.ceiling = ceiling
        self.forget_after = forget_after
        self._clock = clock
        self._failures: dict[str, int] = {}
        self._next: dict[str, float] = {}

    def delay(self, address: str) -> float:
        """Seconds to wait before checking an attempt from ``address``."""
        now = self._clock()
        self._forget(now)
        return max(0.0, self._next.get(address, now) - now)

    def failed(self, address: str) -> None:
        now = self._clock()
        count = self._failures.get(address, 0) + 1
        self._failures[address] = count
        self._next[address] = now + min(self.ceiling, self.base * 2 ** min(count - 1, 30))

    def succeeded(self, address: str) -> None:
        self._failures.pop(address, None)
        self._next.pop(address, None)

    def failures(self, address: str) -> int:
        return self._failures.get(address, 0)

    def _forget(self, now: float) -> None:
        # Bounded memory: addresses quiet for a while start again from zero.
        if len(self._next) < 1024:
            return
        for address in [a for a, due in self._next.items() if now - due > self.forget_after]:
            self._next.pop(address, None)
            self._failures.pop(address, None)
