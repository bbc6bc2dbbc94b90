"""Grading jobs that outlive a request (and a restart): SQLite by default.

A job is its request, its progress and, when done, its result.  The runner takes queued
jobs one at a time (each one spreads its scenes over the render processes).  At start, a
job left "running" by a stopped service is queued again, so none is silently lost; it is
graded again from the start, which gives the same result (grading is deterministic).
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
import uuid
from pathlib import Path

SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    status TEXT NOT NULL,        -- queued | running | done | failed
    done INTEGER NOT NULL DEFAULT 0,
    total INTEGER NOT NULL,
    request TEXT NOT NULL,
    result TEXT,
    error TEXT,
    created REAL NOT NULL,
    attempts INTEGER NOT NULL DEFAULT 0
)
"""


class JobStore:
    def __init__(self, path: str | Path) -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute(SCHEMA)
        self._lock = threading.Lock()

    def _exec(self, sql: str, args: tuple = ()) -> list[tuple]:
        with self._lock:
            return self._db.execute(sql, args).fetchall()

    def create(self, kind: str, request: dict, total: int) -> str:
        job_id = uuid.uuid4().hex
        self._exec(
            "INSERT INTO jobs (id, kind, status, total, request, created) VALUES (?, ?, 'queued', ?, ?, ?)",
            (job_id, kind, total, json.dumps(request, sort_keys=True), time.time()),
        )
        return job_id

    def get(self, job_id: str) -> dict | None:
        rows = self._exec("SELECT id, kind, status, done, total, result, error, attempts FROM jobs WHERE id = ?", (job_id,))
        if not rows:
            return None
        jid, kind, status, done, total, result, error, attempts = rows[0]
        out = {"id": jid, "kind": kind, "status": status, "done": done, "total": total, "attempts": attempts}
        if result is not None:
            out["result"] = json.loads(result)
        if error is not None:
            out["error"] = json.loads(error)
        return out

    def claim_next(self) -> tuple[str, dict] | None:
        with self._lock:
            row = self._db.execute(
                "SELECT id, request FROM jobs WHERE status = 'queued' ORDER BY created LIMIT 1"
            ).fetchone()
            if row is None:
                return None
            self._db.execute("UPDATE jobs SET status = 'running', done = 0, attempts = attempts + 1 WHERE id = ?", (row[0],))
        return row[0], json.loads(row[1])

    def progress(self, job_id: str, done: int) -> None:
        self._exec("UPDATE jobs SET done = ? WHERE id = ?", (done, job_id))

    def finish(self, job_id: str, result: dict) -> None:
        self._exec("UPDATE jobs SET status = 'done', result = ?, done = total WHERE id = ?", (json.dumps(result), job_id))

    def fail(self, job_id: str, error: dict) -> None:
        self._exec("UPDATE jobs SET status = 'failed', error = ? WHERE id = ?", (json.dumps(error), job_id))

    def requeue_interrupted(self) -> int:
        """Jobs a stopped service left running go back in the queue."""
        with self._lock:
            cur = self._db.execute("UPDATE jobs SET status = 'queued', done = 0 WHERE status = 'running'")
            return cur.rowcount

    def close(self) -> None:
        with self._lock:
            self._db.close()
