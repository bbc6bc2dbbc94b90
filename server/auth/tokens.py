"""Bearer tokens and the store that maps them to identities.

A token is ``"spt_" + secrets.token_urlsafe(32)``: 256 random bits.  Only its SHA-256 is
stored.  A fast hash is enough here: slow hashes (bcrypt, argon2) exist to make guessing a
low-entropy password expensive, and nobody can enumerate 2**256 tokens whatever the hash;
a slow one would only cost every request milliseconds.

Two backends with the same interface, chosen by :meth:`TokenStore.open`:

- :class:`SqliteTokenStore`: table ``tokens`` in the jobs database (SHADEPLAY_JOBS_DB),
  WAL, so the CLI can add a token while the service reads;
- :class:`FileTokenStore`: a JSON file (SHADEPLAY_TOKENS_FILE) written atomically
  (temp file + rename) under a lock file, and re-read by the service whenever its
  inode, size or mtime changes, so a ``token add`` takes effect without a restart.

A name holds at most one active token; revoking it keeps the row (``token list`` shows
when), and the name may then be given a new token.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
import secrets
import sqlite3
import tempfile
import threading
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any

from server.auth.identity import ANONYMOUS, LOCAL, RANK, ROLES, Identity

if TYPE_CHECKING:
    from server.config import Settings

log = logging.getLogger("shadeplay.auth")

PREFIX = "spt_"
# Longer than any token this module makes (4 + 43 characters); a longer one is unknown
# without being hashed.
MAX_TOKEN_CHARS = 256
MAX_NAME_CHARS = 200


class TokenError(ValueError):
    """A store operation refused: a bad name or role, or a name that already holds a token."""


@dataclass(frozen=True)
class TokenInfo:
    """One token as ``token list`` shows it: never the token, never its hash."""

    name: str
    role: str
    created: str  # ISO 8601, UTC
    revoked: str | None = None  # ISO 8601, UTC; None while active


def new_token() -> str:
    return PREFIX + secrets.token_urlsafe(32)


def digest(token: str) -> str:
    """The hex SHA-256 of ``token``: what the store keeps."""
    return hashlib.sha256(token.encode("utf-8", "surrogatepass")).hexdigest()


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def check_name(name: str) -> str:
    """``name`` stripped, or TokenError: names go into log lines, so no control characters."""
    name = name.strip()
    if not name or len(name) > MAX_NAME_CHARS or not name.isprintable():
        raise TokenError(f"a token name is 1 to {MAX_NAME_CHARS} printable characters, got {name!r}")
    # Ownership is by name: a token named like the built-in identities would share their
    # assets and jobs (the local admin's under auth off, every anonymous caller's).
    if name in (LOCAL.name, ANONYMOUS.name):
        raise TokenError(f"{name!r} is the name of a built-in identity; choose another")
    return name


def check_role(role: str) -> str:
    if role not in RANK:
        raise TokenError(f"unknown role {role!r}: one of {', '.join(ROLES)}")
    return role


class TokenStore(ABC):
    """Tokens by name: add, list, revoke, and look up the identity a token stands for."""

    @staticmethod
    def open(settings: "Settings") -> "TokenStore":
        """The store this deployment uses: SHADEPLAY_TOKENS_FILE if set, else the jobs database."""
        if settings.tokens_file:
            return FileTokenStore(settings.tokens_file)
        return SqliteTokenStore(settings.jobs_db)

    @abstractmethod
    def add(self, name: str, role: str) -> str:
        """A new token for ``name`` with ``role``; the plaintext is returned once, never stored.
        TokenError for a bad name or role, or a name that holds an active token."""

    @abstractmethod
    def list(self) -> list[TokenInfo]:
        """Every token ever added, active and revoked, oldest first."""

    @abstractmethod
    def revoke(self, name: str) -> bool:
        """Revoke ``name``'s active token; False if it has none."""

    @abstractmethod
    def _active(self, sha256: str) -> tuple[str, str] | None:
        """(name, role) of the active token with this digest."""

    def lookup(self, token: str) -> Identity | None:
        """The identity ``token`` stands for, or None (unknown, revoked, or not a token at all)."""
        if not token or len(token) > MAX_TOKEN_CHARS:
            return None
        # Looked up by digest: timing tells nothing about any stored token.
        found = self._active(digest(token))
        return Identity(found[0], found[1]) if found else None  # type: ignore[arg-type]

    def close(self) -> None:
        pass


class SqliteTokenStore(TokenStore):
    """Tokens in table ``tokens`` of an SQLite file (the jobs database), safe across processes."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(str(self.path), check_same_thread=False, isolation_level=None, timeout=30)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute(
            "CREATE TABLE IF NOT EXISTS tokens (id INTEGER PRIMARY KEY, name TEXT NOT NULL, role TEXT NOT NULL,"
            " sha256 TEXT NOT NULL UNIQUE, created TEXT NOT NULL, revoked TEXT)"
        )
        # One active token per name, held by the database even when two CLIs race.
        self._db.execute("CREATE UNIQUE INDEX IF NOT EXISTS tokens_active_name ON tokens(name) WHERE revoked IS NULL")

    def add(self, name: str, role: str) -> str:
        name, role = check_name(name), check_role(role)
        token = new_token()
        try:
            with self._lock:
                self._db.execute(
                    "INSERT INTO tokens (name, role, sha256, created) VALUES (?, ?, ?, ?)",
                    (name, role, digest(token), _now()),
                )
        except sqlite3.IntegrityError:
            raise TokenError(f"{name!r} already holds an active token; revoke it first") from None
        return token

    def list(self) -> list[TokenInfo]:
        with self._lock:
            rows = self._db.execute("SELECT name, role, created, revoked FROM tokens ORDER BY id").fetchall()
        return [TokenInfo(*row) for row in rows]

    def revoke(self, name: str) -> bool:
        with self._lock:
            cur = self._db.execute(
                "UPDATE tokens SET revoked = ? WHERE name = ? AND revoked IS NULL", (_now(), name.strip())
            )
        return cur.rowcount > 0

    def _active(self, sha256: str) -> tuple[str, str] | None:
        with self._lock:
            return self._db.execute(
                "SELECT name, role FROM tokens WHERE sha256 = ? AND revoked IS NULL", (sha256,)
            ).fetchone()

    def close(self) -> None:
        self._db.close()


class FileTokenStore(TokenStore):
    """Tokens in a JSON file, ``{"tokens": [{name, role, sha256, created, revoked}, ...]}``.

    Writers (the CLI) take an exclusive lock on ``<file>.lock``, read, change and replace
    the file atomically; readers never lock: they see the old file or the new one, and
    re-read it when its inode, size or mtime differ from the copy they hold.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        self._stamp: tuple[int, int, int] | None = None
        self._entries: list[dict[str, Any]] = []
        self._by_digest: dict[str, tuple[str, str]] = {}
        self._load(strict=True)

    # -- reading ---------------------------------------------------------------------
    def _read(self) -> tuple[tuple[int, int, int] | None, list[dict[str, Any]]]:
        try:
            with open(self.path, "rb") as f:
                st = os.fstat(f.fileno())
                raw = f.read()
        except FileNotFoundError:
            return None, []
        data = json.loads(raw) if raw.strip() else {"tokens": []}
        entries = data["tokens"]
        if not isinstance(entries, list) or not all(
            isinstance(e, dict) and {"name", "role", "sha256", "created"} <= e.keys() and e["role"] in RANK
            for e in entries
        ):
            raise ValueError("each token needs name, a known role, sha256 and created")
        return (st.st_ino, st.st_size, st.st_mtime_ns), entries

    def _load(self, strict: bool = False) -> None:
        """Re-read the file if it changed.  A file that does not parse is an error when the
        store opens; later, the last good copy stays in use (a hand edit half done)."""
        try:
            st = os.stat(self.path)
            stamp: tuple[int, int, int] | None = (st.st_ino, st.st_size, st.st_mtime_ns)
        except FileNotFoundError:
            stamp = None
        if stamp == self._stamp and (stamp is not None or not self._entries):
            return
        try:
            stamp, entries = self._read()
        except (ValueError, KeyError, TypeError) as exc:
            if strict:
                raise TokenError(f"{self.path}: not a tokens file ({exc})") from None
            log.warning("tokens file %s does not parse; keeping the previous tokens", self.path)
            self._stamp = stamp
            return
        self._stamp, self._entries = stamp, entries
        self._by_digest = {e["sha256"]: (e["name"], e["role"]) for e in entries if not e.get("revoked")}

    def _active(self, sha256: str) -> tuple[str, str] | None:
        with self._lock:
            self._load()
            return self._by_digest.get(sha256)

    def list(self) -> list[TokenInfo]:
        with self._lock:
            self._load()
            return [TokenInfo(e["name"], e["role"], e["created"], e.get("revoked")) for e in self._entries]

    # -- writing ---------------------------------------------------------------------
    def _change(self, change) -> Any:
        """Apply ``change`` to the entries under the writers' lock and replace the file."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._lock, open(self.path.with_name(self.path.name + ".lock"), "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            self._stamp = None
            self._load(strict=True)
            entries = [dict(e) for e in self._entries]
            result = change(entries)
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=self.path.name + ".", suffix=".tmp")
            try:
                with os.fdopen(fd, "w") as f:  # mkstemp: mode 0600
                    json.dump({"tokens": entries}, f, indent=1)
                    f.flush()
                    os.fsync(f.fileno())
                os.replace(tmp, self.path)
            except BaseException:
                os.unlink(tmp)
                raise
            self._stamp = None
            self._load(strict=True)
            return result

    def add(self, name: str, role: str) -> str:
        name, role = check_name(name), check_role(role)
        token = new_token()

        def change(entries: list[dict[str, Any]]) -> None:
            if any(e["name"] == name and not e.get("revoked") for e in entries):
                raise TokenError(f"{name!r} already holds an active token; revoke it first")
            entries.append(asdict(TokenInfo(name, role, _now())) | {"sha256": digest(token)})

        self._change(change)
        return token

    def revoke(self, name: str) -> bool:
        name = name.strip()

        def change(entries: list[dict[str, Any]]) -> bool:
            for e in entries:
                if e["name"] == name and not e.get("revoked"):
                    e["revoked"] = _now()
                    return True
            return False

        return self._change(change)
