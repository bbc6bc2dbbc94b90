"""The embedded job backend: grading jobs in SQLite, run by this process's render processes.

A job is its request, its progress and, when done, its result.  Each web process runs one
job at a time (each one spreads its scenes over the render processes).

Several replicas on one host may share the file:

* the claim is one ``UPDATE … RETURNING`` statement, so two processes never take the same
  job (SQLite serialises writers; WAL lets readers go on);
* every store holds an exclusive ``flock`` on a file of its own beside the database (its
  owner token) for as long as it is open.  A job left "running" by an owner whose lock is
  free (its process died or stopped) goes back in the queue, at start and every
  ``ADOPT_S`` while running, and is graded again from the start, which gives the same result
  (grading is deterministic).  So no job is lost with its replica.

Retention: a job that ended (done or failed) is deleted SHADEPLAY_JOB_TTL_S after it
ended, by a purge at start and every ``PURGE_S`` on the runner's loop; the file is in
incremental auto-vacuum mode so that a purge gives its pages back (JobStore.reclaim).
Deleting a job deletes its row: a queued job is never claimed, and a running one's later
writes update no row (the process grading it also stops the grade).  ``clock`` is injected
(tests move it; nothing sleeps).

Across hosts, use Redis (server/jobs/rq.py): SQLite's locking and flock are not to be
trusted on network file systems.

The runner survives any failure of its own (a full disk, a locked or broken database): it
logs it, marks the job failed with a reason where it can, keeps a result it could not
write and writes it later, and goes on; a new job is refused (507) below the free-space
floor before it is written.  /readyz says so if the runner ever stops.
"""

from __future__ import annotations

import asyncio
import contextlib
import fcntl
import json
import logging
import os
import sqlite3
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path

from server.auth.identity import Identity, asking
from server.disk import require_free
from server.errors import RenderFailed, ShadeplayError, public_message
from server.quality.grading import NothingGraded, grade
from server.quality.requests import GradeRequest, parse

log = logging.getLogger("shadeplay.jobs")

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
    attempts INTEGER NOT NULL DEFAULT 0,
    owner TEXT,                  -- the store that runs it (status running)
    identity TEXT,               -- whose job: the name of the identity that created it
    finished REAL,               -- when it ended (done or failed): retention counts from here
    started REAL                 -- when it was last claimed
);
CREATE TABLE IF NOT EXISTS turns (  -- when each identity's last job was claimed: whose turn is next
    identity TEXT PRIMARY KEY,      -- '' for the jobs of no identity
    last REAL NOT NULL
) WITHOUT ROWID
"""
# Columns a file from an older service lacks, added when it is opened.  A job from before
# identities has none: only an admin reads it.
MIGRATIONS = {"owner": "owner TEXT", "identity": "identity TEXT", "finished": "finished REAL", "started": "started REAL"}
# How often a running service looks for jobs whose owner died.
ADOPT_S = 2.0
# After a failure of the runner's own (the store's writes), it tries again this much later.
RETRY_S = 1.0
# How often the runner deletes the jobs past SHADEPLAY_JOB_TTL_S (and once at start).
PURGE_S = 60.0
INCREMENTAL = 2  # PRAGMA auto_vacuum's value for incremental


class JobStore:
    """The jobs table of one SQLite file.  ``clock`` (seconds since the epoch) stamps when a
    job ends and decides which have outlived their retention (tests pass their own)."""

    def __init__(self, path: str | Path, clock=time.time) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.clock = clock
        self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None, timeout=30)
        # A new file is made with incremental auto-vacuum (it takes effect only before the first
        # table): purged jobs' pages can then go back to the file system (reclaim()).
        self._db.execute("PRAGMA auto_vacuum = INCREMENTAL")
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.executescript(SCHEMA)
        columns = {row[1] for row in self._db.execute("PRAGMA table_info(jobs)")}
        for name, decl in MIGRATIONS.items():
            if name not in columns:
                self._db.execute(f"ALTER TABLE jobs ADD COLUMN {decl}")
        # The queued jobs of each identity in order, by index (claim_next).
        self._db.execute("CREATE INDEX IF NOT EXISTS jobs_queue ON jobs (status, identity, created)")
        self._lock = threading.Lock()
        # This store's owner token, and the lock that says it is alive.
        self._owners = path.with_name(path.name + ".owners")
        self._owners.mkdir(exist_ok=True)
        self.owner = uuid.uuid4().hex
        self._owner_fd = os.open(self._owners / self.owner, os.O_RDWR | os.O_CREAT, 0o600)
        fcntl.flock(self._owner_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)

    def _exec(self, sql: str, args: tuple = ()) -> list[tuple]:
        with self._lock:
            return self._db.execute(sql, args).fetchall()

    def create(self, kind: str, request: dict, total: int, identity: str | None = None,
               limit: int | None = None) -> str:
        """A new queued job's id.  With ``limit``: refused (server.jobs.too_many) where
        ``identity`` already has that many queued or running, counted in the insert's own
        write transaction (BEGIN IMMEDIATE), so that no other writer, of this process or
        another replica's, creates one between the count and the insert."""
        from server.jobs import too_many  # server.jobs imports this module

        job_id = uuid.uuid4().hex
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                if limit is not None:
                    (outstanding,), = self._db.execute(
                        "SELECT COUNT(*) FROM jobs WHERE identity IS ? AND status IN ('queued', 'running')",
                        (identity,)).fetchall()
                    if outstanding >= limit:
                        raise too_many(limit)
                self._db.execute(
                    "INSERT INTO jobs (id, kind, status, total, request, created, identity) "
                    "VALUES (?, ?, 'queued', ?, ?, ?, ?)",
                    (job_id, kind, total, json.dumps(request, sort_keys=True), self.clock(), identity))
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")
        return job_id

    def get(self, job_id: str) -> dict | None:
        """The job as the API shows it, and whose it is ("identity": None for a job from before identities)."""
        rows = self._exec("SELECT id, kind, status, done, total, result, error, attempts, identity FROM jobs WHERE id = ?",
                          (job_id,))
        if not rows:
            return None
        jid, kind, status, done, total, result, error, attempts, identity = rows[0]
        out = {"id": jid, "kind": kind, "status": status, "done": done, "total": total, "attempts": attempts,
               "identity": identity}
        if result is not None:
            out["result"] = json.loads(result)
        if error is not None:
            out["error"] = json.loads(error)
        return out

    def claim_next(self) -> tuple[str, dict, str | None] | None:
        """The next queued job, now running and owned by this store: atomic across processes
        (one write transaction).  Identities take turns: the oldest job of the identity whose
        last job was claimed longest ago (one never served first; table ``turns``), so that
        one student's backlog of grades does not hold back another's.  (id, request, identity)."""
        now = self.clock()
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                # Whose turn: among the identities with a queued job (by the index), the one
                # served longest ago; then that identity's oldest job.
                turn = self._db.execute(
                    "SELECT q.who FROM (SELECT identity AS who, MIN(created) AS first FROM jobs "
                    "WHERE status = 'queued' GROUP BY identity) AS q "
                    "LEFT JOIN turns AS t ON t.identity = coalesce(q.who, '') "
                    "ORDER BY t.last NULLS FIRST, q.first LIMIT 1").fetchall()
                rows = [] if not turn else self._db.execute(
                    "UPDATE jobs SET status = 'running', done = 0, attempts = attempts + 1, owner = ?, started = ? "
                    "WHERE id = (SELECT id FROM jobs WHERE status = 'queued' AND identity IS ? ORDER BY created, id LIMIT 1) "
                    "RETURNING id, request, identity",
                    (self.owner, now, turn[0][0])).fetchall()
                if rows:
                    self._db.execute("INSERT INTO turns (identity, last) VALUES (coalesce(?, ''), ?) "
                                     "ON CONFLICT (identity) DO UPDATE SET last = excluded.last", (rows[0][2], now))
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
        if not rows:
            return None
        return rows[0][0], json.loads(rows[0][1]), rows[0][2]

    def progress(self, job_id: str, done: int) -> None:
        self._exec("UPDATE jobs SET done = ? WHERE id = ? AND owner = ?", (done, job_id, self.owner))

    def finish(self, job_id: str, result: dict) -> None:
        # allow_nan=False: a result JSON cannot carry is refused here (ValueError), not stored
        # to make every GET of the job a 500.
        # A job deleted meanwhile has no row: nothing is written, nothing recreated.
        self._exec("UPDATE jobs SET status = 'done', result = ?, done = total, finished = ? WHERE id = ? AND owner = ?",
                   (json.dumps(result, allow_nan=False), self.clock(), job_id, self.owner))

    def fail(self, job_id: str, error: dict) -> None:
        self._exec("UPDATE jobs SET status = 'failed', error = ?, finished = ? WHERE id = ? AND owner = ?",
                   (json.dumps(error), self.clock(), job_id, self.owner))

    def delete(self, job_id: str) -> bool:
        """The job's row gone, whatever its state: a queued job is never claimed, and a running
        one's progress and outcome then update no row.  Whether there was one."""
        with self._lock:
            return self._db.execute("DELETE FROM jobs WHERE id = ?", (job_id,)).rowcount > 0

    def purge(self, ttl_s: float) -> int:
        """Jobs that ended (done or failed) ``ttl_s`` or more ago deleted, request, result and
        heatmaps together, and their space given back to the file system: how many.  A job
        queued or running is never purged (its retention starts when it ends).  A job from
        before the "finished" column counts from its creation."""
        with self._lock:
            purged = self._db.execute(
                "DELETE FROM jobs WHERE status IN ('done', 'failed') AND COALESCE(finished, created) <= ?",
                (self.clock() - ttl_s,)).rowcount
            # An identity's last turn is kept as long as its jobs are (it names the identity).
            self._db.execute("DELETE FROM turns WHERE last <= ?", (self.clock() - ttl_s,))
        if purged:
            self.reclaim()
        return purged

    def reclaim(self) -> None:
        """Free pages handed back to the file system.  A file made without incremental
        auto-vacuum (an older service's, or one the token store made first) is converted once,
        by a VACUUM that rewrites only its live pages; after that each purge frees its pages
        incrementally.  The WAL is truncated too, where no reader holds it."""
        with self._lock:
            if self._db.execute("PRAGMA auto_vacuum").fetchone()[0] != INCREMENTAL:
                self._db.execute("PRAGMA auto_vacuum = INCREMENTAL")
                self._db.execute("VACUUM")
            else:
                # executescript steps it to the end (execute() frees one page per step taken).
                self._db.executescript("PRAGMA incremental_vacuum;")
            self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchall()

    def asset_in_use(self, asset_id: str) -> bool:
        """Whether a stored job's request names ``asset_id``.  Ids are content hashes
        ("sha256:<64 hex>") that JSON writes unescaped, so a substring of the stored request
        is exact: no other text is that id."""
        return bool(self._exec("SELECT 1 FROM jobs WHERE instr(request, ?) > 0 LIMIT 1", (asset_id,)))

    def _owner_alive(self, owner: str | None) -> bool:
        if owner is None:
            return False
        if owner == self.owner:
            return True
        try:
            fd = os.open(self._owners / owner, os.O_RDWR)
        except (FileNotFoundError, ValueError):
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True  # its store holds the lock: alive
        finally:
            os.close(fd)
        (self._owners / owner).unlink(missing_ok=True)
        return False

    def requeue_interrupted(self) -> int:
        """Jobs left running by a store that is gone (a stopped or dead service) go back in
        the queue; those of live stores, this one's and other replicas', stay theirs."""
        owners = [row[0] for row in self._exec("SELECT DISTINCT owner FROM jobs WHERE status = 'running'")]
        requeued = 0
        for owner in owners:
            if not self._owner_alive(owner):
                with self._lock:
                    cur = self._db.execute(
                        "UPDATE jobs SET status = 'queued', done = 0, owner = NULL WHERE status = 'running' AND owner IS ?",
                        (owner,),
                    )
                    requeued += cur.rowcount
        return requeued

    def close(self) -> None:
        with self._lock:
            self._db.close()
            if self._owner_fd >= 0:
                os.close(self._owner_fd)  # releases the lock: this store's jobs may be taken over
                (self._owners / self.owner).unlink(missing_ok=True)
                self._owner_fd = -1


class SqliteJobs:
    """The Jobs protocol (server/jobs/__init__.py) on SQLite and this process's render processes."""

    name = "sqlite"

    def __init__(self, settings, assets, clock=time.time) -> None:
        self.settings, self.assets = settings, assets
        # Seconds since the epoch: when jobs are created and end, and which have outlived
        # SHADEPLAY_JOB_TTL_S.  An attribute, read at each call, so a test may set its own.
        self.clock = clock
        self.store: JobStore | None = None
        self._running: tuple[str, asyncio.Task] | None = None  # the job this process grades now
        self._purged_at: float | None = None
        self.service = None
        self._wakeup = asyncio.Event()
        self._unwritten: dict[str, tuple] = {}  # job id -> (store method's name, payload) not yet written
        self._progress_writes: set[asyncio.Task] = set()
        self._runner_stopped = False
        # The store's calls, in order, off the event loop (a write may wait for another
        # replica's transaction).
        self._io_thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix="shadeplay-jobs")

    def _io(self, fn, *args):
        return asyncio.get_running_loop().run_in_executor(self._io_thread, partial(fn, *args))

    async def start(self, service) -> None:
        self.service = service
        self.store = await self._io(JobStore, self.settings.jobs_db, lambda: self.clock())
        requeued = await self._io(self.store.requeue_interrupted)
        if requeued:
            log.warning("re-queued %d grading jobs a stop interrupted", requeued)
        await self.purge()
        await self._io(self.store.reclaim)  # converts an older file to incremental vacuum, once

    async def create(self, kind: str, request: dict, total: int, identity: str | None = None,
                     limit: int | None = None) -> str:
        # Below the free-space floor a job is refused before it is written: its result
        # could not be stored.
        require_free(Path(self.settings.jobs_db).parent, self.settings.min_free_mb, "a new job")
        job_id = await self._io(self.store.create, kind, request, total, identity, limit)
        self._wakeup.set()
        return job_id

    async def get(self, job_id: str) -> dict | None:
        return await self._io(self.store.get, job_id)

    async def delete(self, job_id: str) -> bool:
        deleted = await self._io(self.store.delete, job_id)
        if deleted and self._running is not None and self._running[0] == job_id:
            self._running[1].cancel()  # graded here: stop it; another replica's finds no row to write
        return deleted

    async def asset_in_use(self, asset_id: str) -> bool:
        return await self._io(self.store.asset_in_use, asset_id)

    async def purge(self) -> int:
        """The jobs past SHADEPLAY_JOB_TTL_S deleted (server/jobs/sqlite.py: JobStore.purge)."""
        self._purged_at = self.clock()
        purged = await self._io(self.store.purge, self.settings.job_ttl_s)
        if purged:
            log.info("deleted %d jobs older than SHADEPLAY_JOB_TTL_S (%d s)", purged, self.settings.job_ttl_s)
        return purged

    @property
    def runner_stopped(self) -> bool:
        """The runner task ended (it never should while the app runs): /readyz says so."""
        return self._runner_stopped

    async def run(self) -> None:
        """One job at a time, forever (cancelled at shutdown); a dead replica's jobs adopted.
        No exception ends it: a failed step is logged and tried again RETRY_S later."""
        self._runner_stopped = False
        try:
            adopted_at = time.monotonic()
            while True:
                try:
                    await self._flush()
                    if self.clock() - self._purged_at >= PURGE_S:
                        await self.purge()
                    if time.monotonic() - adopted_at > ADOPT_S:
                        adopted_at = time.monotonic()
                        if await self._io(self.store.requeue_interrupted):
                            log.warning("took over grading jobs of a replica that is gone")
                    claimed = await self._io(self.store.claim_next)
                    if claimed is not None:
                        await self._run_job(*claimed)
                        continue
                except asyncio.CancelledError:
                    raise
                except Exception:
                    log.exception("the job runner's step failed; trying again in %g s", RETRY_S)
                    await asyncio.sleep(RETRY_S)
                    continue
                self._wakeup.clear()
                try:
                    await asyncio.wait_for(self._wakeup.wait(), timeout=RETRY_S if self._unwritten else 1.0)
                except asyncio.TimeoutError:
                    pass
        finally:
            self._runner_stopped = True

    async def _run_job(self, job_id: str, req: dict, identity: str | None = None) -> None:
        service = self.service
        task = None
        # Its pairs take their turns in the render pool as its owner's (server/worker/fair_share.py);
        # the task below copies this context.  A job from before identities is the local user's.
        asking.set(None if identity in (None, "local") else Identity(identity, "student"))
        try:
            # A stored request is parsed again by the route's model: one stored before a check
            # existed (a threshold of 1e400) fails with that check's error instead of a result
            # JSON cannot carry.
            debug = req.pop("debug", None)
            req = dict(parse(GradeRequest, req, self.settings).request(), debug=debug)
            # Like a synchronous grade: each pair rendered and compared on a render process.
            # Its own task, so that deleting the job stops it (delete()).
            task = asyncio.ensure_future(grade(req, service, self.settings, self.assets,
                                               progress=lambda n: self._progress(job_id, n),
                                               concurrency=service.processes))
            self._running = (job_id, task)
            try:
                result = await task
            finally:
                self._running = None
        except asyncio.CancelledError:
            if task is not None and task.cancelled() and not asyncio.current_task().cancelling():
                log.info("grading job %s was deleted while it ran: its result is discarded", job_id)
                return
            raise  # shutdown: the job stays "running" and is taken over once this store is closed
        except ShadeplayError as exc:
            await self._write("fail", job_id, exc.to_dict())
            return
        except NothingGraded as exc:
            await self._write("fail", job_id, {"type": "infrastructure_error", "message": str(exc)})
            return
        except Exception:
            log.exception("grading job %s failed", job_id)
            await self._write("fail", job_id, {
                "type": "internal_error", "message": "the grading job failed on an internal error; it has been logged"})
            return
        try:
            json.dumps(result, allow_nan=False)
        except ValueError:
            log.error("grading job %s has a result JSON cannot carry", job_id)
            await self._write("fail", job_id, {"type": "internal_error", "message": "the grade's result holds a "
                                               "number JSON cannot carry; it has been logged"})
            return
        await self._write("finish", job_id, result)

    def _progress(self, job_id: str, done: int) -> None:
        """Progress is a courtesy: a write that fails (a full disk) does not stop the grade."""
        async def write() -> None:
            try:
                await self._io(self.store.progress, job_id, done)
            except Exception as exc:
                log.warning("could not record job %s's progress: %s", job_id, exc)

        task = asyncio.get_running_loop().create_task(write())
        self._progress_writes.add(task)
        task.add_done_callback(self._progress_writes.discard)

    async def _write(self, kind: str, job_id: str, payload: dict) -> None:
        """A job's outcome ("finish" or "fail") into the store; one that cannot be written now
        (a full disk) is kept and written later (_flush), so that no result is lost."""
        try:
            await self._io(getattr(self.store, kind), job_id, payload)
        except Exception as exc:
            log.error("could not write job %s's outcome (%s); keeping it to write again in %g s", job_id, exc, RETRY_S)
            self._unwritten[job_id] = (kind, payload)
            # A short write may still pass: the job says why its result is late.
            if kind == "finish":
                with contextlib.suppress(Exception):
                    reason = public_message(str(exc), "the job store refused the write")
                    await self._io(self.store.fail, job_id, {
                        "type": "storage_error",
                        "message": f"the grade's result could not be stored ({reason}); it is kept and stored again "
                                   "when the service's disk allows"})

    async def _flush(self) -> None:
        for job_id, (kind, payload) in list(self._unwritten.items()):
            await self._io(getattr(self.store, kind), job_id, payload)  # raises while the store still refuses: run() retries
            del self._unwritten[job_id]
            log.info("wrote job %s's outcome after an earlier failure", job_id)

    async def render_many(self, scenes: list) -> list:
        # As many at a time as there are render processes: a batch shares the queue fairly.
        gate = asyncio.Semaphore(self.service.processes)

        async def one(scene):
            try:
                async with gate:
                    return await self.service.render(scene)
            except (ShadeplayError, RenderFailed) as exc:
                return exc

        return list(await asyncio.gather(*(one(s) for s in scenes)))

    async def close(self) -> None:
        if self.store is not None:
            await self._io(self.store.close)
            self.store = None
