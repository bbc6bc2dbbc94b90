"""Who owns each uploaded asset: a small SQLite table in the store's directory
(``owners.sqlite3``), shared by every process that writes the store (the web replicas, the
CPU pool's workers, the render processes' bakes).

One row per (asset, owner): an asset uploaded by two people has two rows.  ``shared``: this
owner (an instructor) shared it with everyone.  ``released``: this owner deleted it while a
stored job still needed the asset; the row no longer makes the asset theirs (not listed,
not visible), it only says why the file is still kept.  ``name``: the file name this owner
uploaded it under (what the playground lists it by).  Each write is one SQLite
transaction: a crash leaves it whole or not at all, never half-written.
"""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Iterable
from pathlib import Path

FILE = "owners.sqlite3"
SCHEMA = """
CREATE TABLE IF NOT EXISTS owners (
    asset TEXT NOT NULL,
    owner TEXT NOT NULL,
    shared INTEGER NOT NULL DEFAULT 0,
    released INTEGER NOT NULL DEFAULT 0,
    since REAL NOT NULL,
    name TEXT,
    PRIMARY KEY (asset, owner)
) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS owners_by_owner ON owners (owner, asset);
"""
BUSY_MS = 10_000  # another process's write waits at most this long, then raises


class Owners:
    """The owners table of one store directory.  A connection per call: the table is read
    per request (an index lookup) and written by several processes, so nothing is cached."""

    def __init__(self, root: str | Path) -> None:
        self.path = Path(root) / FILE
        self._ready = False  # the table exists (made by the first write, so a store nobody owns has no file)

    def _connect(self) -> sqlite3.Connection:
        return sqlite3.connect(self.path, timeout=BUSY_MS / 1e3, isolation_level=None)

    def _tx(self, fn):
        """``fn(db)`` in one write transaction (BEGIN IMMEDIATE: the writers take turns)."""
        db = self._connect()
        try:
            if not self._ready:
                db.execute("PRAGMA journal_mode=WAL")  # readers never wait for a writer (it persists in the file)
                db.executescript(SCHEMA)
                if "name" not in {row[1] for row in db.execute("PRAGMA table_info(owners)")}:
                    db.execute("ALTER TABLE owners ADD COLUMN name TEXT")  # a table from before names
                self._ready = True
            db.execute("BEGIN IMMEDIATE")
            try:
                out = fn(db)
            except BaseException:
                db.execute("ROLLBACK")
                raise
            db.execute("COMMIT")
            return out
        finally:
            db.close()

    def _read(self, sql: str, args: tuple = ()) -> list[tuple]:
        if not self._ready and not self.path.exists():
            return []  # no owner was ever written here
        db = self._connect()
        try:
            return db.execute(sql, args).fetchall()
        except sqlite3.OperationalError as exc:
            if "no such table" in str(exc):  # another process's first write is making it
                return []
            raise
        finally:
            db.close()

    def add(self, asset_id: str, owner: str, shared: bool = False, name: str | None = None) -> None:
        """``owner`` owns ``asset_id`` (again: a released row is theirs once more); sharing,
        once asked for, stays until this owner deletes the asset; ``name``, when given, is
        this owner's latest name for it."""
        self._tx(lambda db: db.execute(
            "INSERT INTO owners (asset, owner, shared, released, since, name) VALUES (?, ?, ?, 0, ?, ?) "
            "ON CONFLICT (asset, owner) DO UPDATE SET released = 0, shared = max(shared, excluded.shared), "
            "name = coalesce(excluded.name, name)",
            (asset_id, owner, int(shared), time.time(), name)))

    def name_for(self, asset_id: str, owner: str | None) -> str | None:
        """What ``owner`` calls the asset: their own upload's file name, else the name it was
        shared under; None (an admin) any owner's; None where nobody gave one."""
        # Only the caller's own row or a sharing owner's: never another student's file name.
        rows = self._read(
            "SELECT name FROM owners WHERE asset = ? AND released = 0 AND name IS NOT NULL "
            "AND (? IS NULL OR owner = ? OR shared = 1) ORDER BY (owner IS ?) DESC, shared DESC, since LIMIT 1",
            (asset_id, owner, owner, owner))
        return rows[0][0] if rows else None

    def owns(self, asset_id: str, owner: str) -> bool:
        return bool(self._read("SELECT 1 FROM owners WHERE asset = ? AND owner = ? AND released = 0", (asset_id, owner)))

    def visible(self, asset_id: str, owner: str) -> bool:
        """``owner`` owns it, or an owner shared it."""
        return bool(self._read("SELECT 1 FROM owners WHERE asset = ? AND released = 0 AND (owner = ? OR shared = 1)",
                               (asset_id, owner)))

    def visible_ids(self, owner: str | None) -> set[str]:
        """The ids ``owner`` owns or that are shared; None: every id anyone owns."""
        if owner is None:
            return {r[0] for r in self._read("SELECT DISTINCT asset FROM owners WHERE released = 0")}
        return {r[0] for r in self._read("SELECT DISTINCT asset FROM owners WHERE released = 0 "
                                         "AND (owner = ? OR shared = 1)", (owner,))}

    def owners_of(self, asset_id: str) -> list[str]:
        return [r[0] for r in self._read("SELECT owner FROM owners WHERE asset = ? AND released = 0 ORDER BY owner",
                                         (asset_id,))]

    def shared(self, asset_id: str) -> bool:
        return bool(self._read("SELECT 1 FROM owners WHERE asset = ? AND released = 0 AND shared = 1", (asset_id,)))

    def release(self, asset_id: str, owner: str | None, in_use: bool, remove) -> bool:
        """``owner`` (None: every owner, an admin's delete) stops owning ``asset_id``.  When
        no owner is left and no stored job needs it (``in_use``), ``remove()`` deletes the
        file within the same transaction, so that an upload of the same content in another
        process either counts as an owner here or writes the file anew.  Returns whether
        the file went."""

        def release(db: sqlite3.Connection) -> bool:
            who, args = ("", ()) if owner is None else (" AND owner = ?", (owner,))
            if in_use:
                db.execute(f"UPDATE owners SET released = 1, shared = 0 WHERE asset = ?{who}", (asset_id, *args))
            else:
                db.execute(f"DELETE FROM owners WHERE asset = ?{who}", (asset_id, *args))
            if in_use or db.execute("SELECT 1 FROM owners WHERE asset = ? AND released = 0", (asset_id,)).fetchone():
                return False
            db.execute("DELETE FROM owners WHERE asset = ?", (asset_id,))
            remove()
            return True

        return self._tx(release)

    def kept_for_jobs(self) -> list[str]:
        """Ids no owner holds any more, kept only because a stored job needed them."""
        return [r[0] for r in self._read("SELECT asset FROM owners GROUP BY asset HAVING min(released) = 1")]

    def drop(self, asset_ids: Iterable[str], remove) -> int:
        """Delete each id's file (``remove(id)``) and rows, if still no owner holds it."""
        gone = 0
        for asset_id in asset_ids:
            def drop(db: sqlite3.Connection, asset_id=asset_id) -> bool:
                if db.execute("SELECT 1 FROM owners WHERE asset = ? AND released = 0", (asset_id,)).fetchone():
                    return False
                db.execute("DELETE FROM owners WHERE asset = ?", (asset_id,))
                remove(asset_id)
                return True
            gone += self._tx(drop)
        return gone
