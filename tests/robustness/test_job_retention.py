"""Retention and deletion of jobs in both backends: SQLite with its clock injected (the
tests advance it, nothing sleeps) and a real Redis (docker/redis-start.sh's) with one real
queue worker, whose keys must all carry an expiry no longer than SHADEPLAY_JOB_TTL_S."""

from __future__ import annotations

import asyncio
import json
import os
import sqlite3

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.auth.identity import Identity
from server.config import Settings
from server.jobs import JobStore, SqliteJobs, visible
from server.jobs.sqlite import PURGE_S
from tests.robustness.servers import RedisServer, queue_worker, wait_for_workers, wait_until
from tests.support import wait_for_job

TTL = 3600
ASSET = "sha256:" + "ab" * 32
REQUEST = {"submission": {}, "reference": {"image": ASSET}, "scenes": [{"width": 16, "height": 16}], "metric": "flip",
           "threshold": 0.01, "tolerance": 2, "async": True}


class Clock:
    """Seconds since the epoch that move only when a test says so."""

    def __init__(self, now: float = 1.7e9) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now


def _finished(store: JobStore, result: dict | None = None) -> str:
    job_id = store.create("grade", REQUEST, 1, "alice")
    assert store.claim_next()[0] == job_id
    store.finish(job_id, result or {"score": 1.0})
    return job_id


def test_an_ended_job_is_purged_ttl_after_it_ended_and_a_pending_one_never(tmp_path):
    clock = Clock()
    store = JobStore(tmp_path / "jobs.sqlite3", clock=clock)
    running = store.create("grade", REQUEST, 1, "alice")
    assert store.claim_next()[0] == running
    done = store.create("grade", REQUEST, 1, "alice")
    assert store.claim_next()[0] == done
    queued = store.create("grade", REQUEST, 1, "alice")
    clock.now += 10 * TTL  # all three old; one ends now
    store.finish(done, {"score": 1.0})
    clock.now += TTL - 1
    assert store.purge(TTL) == 0 and store.get(done)["status"] == "done"
    clock.now += 1  # TTL seconds after it ended
    assert store.purge(TTL) == 1 and store.get(done) is None
    assert (store.get(running)["status"], store.get(queued)["status"]) == ("running", "queued")
    store.close()


def test_a_purge_gives_the_space_back(tmp_path):
    """A 48 MiB-class job (16 heatmaps of 3 MiB, as a 16-scene 1024² grade stores): the file
    shrinks back once it is purged."""
    db = tmp_path / "jobs.sqlite3"
    clock = Clock()
    store = JobStore(db, clock=clock)
    heatmaps = [os.urandom(3 * 2**20 * 3 // 4).hex()[: 3 * 2**20] for _ in range(16)]
    _finished(store, {"score": 1.0, "scenes": [{"heatmap": h} for h in heatmaps]})

    def size() -> int:
        return sum(p.stat().st_size for p in tmp_path.iterdir() if p.name.startswith("jobs.sqlite3") and p.is_file())

    store.reclaim()  # the WAL checkpointed: the file holds the job
    before = size()
    clock.now += TTL
    assert store.purge(TTL) == 1
    after = size()
    print(f"jobs file: {before / 2**20:.1f} MiB with the job, {after / 2**20:.2f} MiB after its purge")
    assert before > 48 * 2**20 and after < 2**20
    store.close()


def test_the_runner_purges_at_start_and_on_its_loop(tmp_path):
    clock = Clock()
    settings = Settings(jobs_db=str(tmp_path / "jobs.sqlite3"), job_ttl_s=TTL)
    store = JobStore(settings.jobs_db, clock=clock)
    old, recent = _finished(store), None
    clock.now += TTL
    recent = _finished(store)
    store.close()

    async def scenario() -> None:
        jobs = SqliteJobs(settings, None, clock=clock)
        await jobs.start(None)  # no render service: no job is queued for it to run
        try:
            assert await jobs.get(old) is None and (await jobs.get(recent))["status"] == "done"
            clock.now += max(TTL, PURGE_S)
            runner = asyncio.create_task(jobs.run())
            for _ in range(500):  # the loop's first turn purges; bounded, not timed
                if await jobs.get(recent) is None:
                    break
                await asyncio.sleep(0.01)
            assert await jobs.get(recent) is None
            runner.cancel()
        finally:
            await jobs.close()

    asyncio.run(scenario())


def test_a_deleted_job_is_never_run_and_a_running_one_is_not_written_again(tmp_path):
    db = tmp_path / "jobs.sqlite3"
    web, replica = JobStore(db), JobStore(db)  # the replica runs the jobs
    first, second = web.create("grade", REQUEST, 1, "alice"), web.create("grade", REQUEST, 1, "alice")
    assert web.delete(first)
    assert replica.claim_next()[0] == second and replica.claim_next() is None  # the deleted one never
    assert web.delete(second)  # while the replica grades it
    replica.progress(second, 1)
    replica.finish(second, {"score": 1.0})
    replica.fail(second, {"type": "x", "message": "y"})
    assert web.get(second) is None
    assert sqlite3.connect(db).execute("SELECT COUNT(*) FROM jobs").fetchone()[0] == 0
    assert not web.delete(second)
    web.close()
    replica.close()


def test_asset_in_use_finds_the_stored_requests_that_name_it(tmp_path):
    store = JobStore(tmp_path / "jobs.sqlite3")
    job_id = store.create("grade", REQUEST, 1, "alice")
    assert store.asset_in_use(ASSET)
    assert not store.asset_in_use("sha256:" + "cd" * 32) and not store.asset_in_use("builtin:checker")
    store.delete(job_id)
    assert not store.asset_in_use(ASSET)
    store.close()


def test_an_older_database_gains_the_columns_and_keeps_its_jobs(tmp_path):
    """A file an older service wrote (no owner, identity or finished; no incremental vacuum):
    opened, it gains them; its jobs are an admin's to read, and age from their creation."""
    db = tmp_path / "jobs.sqlite3"
    with sqlite3.connect(db) as old:
        old.execute("CREATE TABLE jobs (id TEXT PRIMARY KEY, kind TEXT NOT NULL, status TEXT NOT NULL, "
                    "done INTEGER NOT NULL DEFAULT 0, total INTEGER NOT NULL, request TEXT NOT NULL, result TEXT, "
                    "error TEXT, created REAL NOT NULL, attempts INTEGER NOT NULL DEFAULT 0)")
        old.execute("INSERT INTO jobs (id, kind, status, total, request, result, created) VALUES "
                    "(?, 'grade', 'done', 1, ?, '{\"score\": 1.0}', ?)", ("a" * 32, json.dumps(REQUEST), 1000.0))
    old.close()
    clock = Clock(1000.0 + TTL - 1)
    store = JobStore(db, clock=clock)
    columns = {row[1] for row in sqlite3.connect(db).execute("PRAGMA table_info(jobs)")}
    assert {"owner", "identity", "finished"} <= columns
    job = store.get("a" * 32)
    assert job["identity"] is None and job["result"] == {"score": 1.0}
    assert visible(job, Identity("root", "admin")) and not visible(job, Identity("alice", "student"))
    assert store.purge(TTL) == 0
    clock.now += 1
    assert store.purge(TTL) == 1
    assert sqlite3.connect(db).execute("PRAGMA auto_vacuum").fetchone()[0] == 2  # converted by the reclaim
    store.close()


# --- Redis --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def redis_server(tmp_path_factory):
    server = RedisServer(tmp_path_factory.mktemp("redis"))
    yield server
    server.stop()


@pytest.fixture(scope="module")
def queue(redis_server, tmp_path_factory):
    """The service on Redis (SHADEPLAY_JOB_TTL_S of an hour), before any queue worker runs."""
    d = tmp_path_factory.mktemp("web")
    settings = Settings(workers=1, log_level="WARNING", asset_dir=str(d / "assets"), jobs_db=str(d / "j.db"),
                        redis_url=redis_server.url, redis_password_file=str(redis_server.password_file), job_ttl_s=TTL)
    with TestClient(create_app(settings)) as client:
        yield client


def _keys(redis, job_id: str) -> list[bytes]:
    return [k for k in redis.scan_iter(f"*{job_id}*")]


def _grade(scenes: int, side: int) -> dict:
    # Distinct scenes (their sizes differ), each a pair of its own.
    return {"submission": {"lighting": "phong"}, "reference": {"lighting": "blinn_phong"}, "async": True,
            "scenes": [{"width": side + i, "height": side} for i in range(scenes)]}


def test_redis_drops_a_job_ttl_after_it_ended_and_a_deleted_one_at_once(queue, redis_server, tmp_path):
    redis, jobs = redis_server.client(), queue.app.state.jobs
    # Queued (no worker yet): it names an asset; deleted, it never runs.
    queued = queue.portal.call(jobs.create, "grade", REQUEST, 1, "alice")
    assert queue.portal.call(jobs.asset_in_use, ASSET)
    assert not queue.portal.call(jobs.asset_in_use, "sha256:" + "cd" * 32)
    assert queue.delete(f"/v1/jobs/{queued}").status_code == 204
    assert queue.get(f"/v1/jobs/{queued}").status_code == 404
    assert not queue.portal.call(jobs.asset_in_use, ASSET)
    assert _keys(redis, queued) == [f"rq:shadeplay-deleted:{queued}".encode()]
    # Deleted just as a worker took it (the tombstone set, the queue not yet emptied): not run.
    raced = queue.portal.call(jobs.create, "grade", REQUEST, 1, "alice")
    redis.set(f"rq:shadeplay-deleted:{raced}", 1, ex=600)

    worker = queue_worker("worker", tmp_path, dict(os.environ, **redis_server.env(), SHADEPLAY_LOG_LEVEL="INFO"))
    try:
        wait_for_workers(redis, 1)
        # Running: deleted, it stops, and what its end writes goes too.
        running = queue.post("/v1/grade", json=_grade(12, 192)).json()["job"]
        wait_until(lambda: queue.get(f"/v1/jobs/{running}").json()["status"] == "running", 60, "the grade running",
                   poll=0.01)
        assert queue.delete(f"/v1/jobs/{running}").status_code == 204
        # One worker, so once the next job is done the deleted one has ended.
        done = queue.post("/v1/grade", json=_grade(1, 16)).json()["job"]
        assert wait_for_job(queue, f"/v1/jobs/{done}", timeout=120)["status"] == "done"
        assert _keys(redis, running) == [f"rq:shadeplay-deleted:{running}".encode()]
        assert _keys(redis, raced) == [f"rq:shadeplay-deleted:{raced}".encode()]
        assert queue.get(f"/v1/jobs/{running}").status_code == 404
        log = worker.log()
        assert done in log and running in log and queued not in log  # the queued one never reached it
        assert f"job {raced} was deleted: not run" in log
        assert f"job {running} was deleted while it ran: stopped" in log  # at its next scene
        # Every key the ended job left expires, within the TTL; the registries forget it by then.
        keys = _keys(redis, done)
        assert keys and all(0 < redis.ttl(k) <= TTL for k in keys), {k: redis.ttl(k) for k in keys}
        for registry in redis.scan_iter("rq:*:shadeplay-grade"):
            if redis.type(registry) == b"zset" and (score := redis.zscore(registry, done)) is not None:
                assert score <= redis.time()[0] + TTL, registry
    finally:
        worker.stop()

