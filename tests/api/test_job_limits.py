"""SHADEPLAY_MAX_JOBS_PER_IDENTITY through HTTP with tokens (SHADEPLAY_AUTH=required), on
both backends: one job more than the limit queued or running is 429 rate_limited with
Retry-After, another student is not affected, a job that ends or is deleted frees its
place, and concurrent submissions never pass the limit.  Jobs stay queued where the test
needs them to: the SQLite runner is held until the test lets it go, and the Redis queue has
no worker."""

from __future__ import annotations

import asyncio
import threading
from concurrent.futures import ThreadPoolExecutor

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from server.errors import ShadeplayError
from server.jobs.sqlite import JobStore
from tests.live import wait_until
from tests.robustness.servers import RedisServer

LIMIT = 2
BODY = {"submission": {"lighting": "phong"}, "reference": {"lighting": "blinn_phong"}, "async": True,
        "scenes": [{"width": 16, "height": 16}]}


def _app(d, **extra):
    app = create_app(Settings(auth="required", workers=1, max_jobs_per_identity=LIMIT, asset_dir=str(d / "assets"),
                              jobs_db=str(d / "jobs.sqlite3"), **extra))
    tokens = {name: {"Authorization": f"Bearer {app.state.tokens.add(name, role)}"}
              for name, role in (("alice", "student"), ("bob", "student"), ("root", "admin"))}
    return app, tokens


def _hold_runner(app) -> threading.Event:
    """The SQLite runner starts only once the returned event is set: until then every job stays queued."""
    jobs, go = app.state.jobs, threading.Event()
    run = jobs.run

    async def held() -> None:
        await asyncio.to_thread(go.wait)
        await run()

    jobs.run = held
    return go


@pytest.fixture(scope="module")
def redis_server(tmp_path_factory):
    server = RedisServer(tmp_path_factory.mktemp("redis"))
    yield server
    server.stop()


@pytest.fixture(params=["sqlite", "redis"])
def api(request, tmp_path):
    extra = {}
    if request.param == "redis":
        server = request.getfixturevalue("redis_server")
        extra = {"redis_url": server.url, "redis_password_file": str(server.password_file)}
        redis = server.client()
        for key in redis.scan_iter("rq:*"):  # the last test's jobs and counts (one server for the module)
            redis.delete(key)
    app, tokens = _app(tmp_path, **extra)
    go = _hold_runner(app) if request.param == "sqlite" else None
    with TestClient(app) as client:
        try:
            yield request.param, client, tokens, go
        finally:
            if go is not None:
                go.set()  # before the shutdown, which waits for the thread the held runner waits on


def _submit(client, headers):
    return client.post("/v1/grade", json=BODY, headers=headers)


def _refused(r) -> None:
    assert r.status_code == 429, r.text[:300]
    assert r.headers["Retry-After"].isdigit() and int(r.headers["Retry-After"]) > 0
    body = r.json()
    assert body["type"] == "rate_limited"
    assert f"{LIMIT} grading jobs" in body["message"] and "SHADEPLAY_MAX_JOBS_PER_IDENTITY" in body["message"]


def test_one_job_past_the_limit_is_refused_until_one_ends_or_is_deleted(api):
    backend, client, t, go = api
    mine = [_submit(client, t["alice"]) for _ in range(LIMIT)]
    assert [r.status_code for r in mine] == [202] * LIMIT
    _refused(_submit(client, t["alice"]))
    assert _submit(client, t["bob"]).status_code == 202  # another student: a count of his own
    assert _submit(client, t["root"]).status_code == 202  # an admin: not limited
    # A deleted job frees its place at once.
    assert client.delete(mine[0].json()["url"], headers=t["alice"]).status_code == 204
    again = _submit(client, t["alice"])
    assert again.status_code == 202
    _refused(_submit(client, t["alice"]))
    if backend == "sqlite":  # jobs that end (done) free theirs: the runner is let go
        go.set()
        for url in (mine[1].json()["url"], again.json()["url"]):
            wait_until(lambda u=url: client.get(u, headers=t["alice"]).json()["status"] == "done", 60, f"{url} done")
        assert [_submit(client, t["alice"]).status_code for _ in range(LIMIT)] == [202] * LIMIT


def test_concurrent_submissions_never_pass_the_limit(api):
    _, client, t, _ = api
    start = threading.Barrier(8)

    def one(_):
        start.wait()
        return _submit(client, t["alice"]).status_code

    with ThreadPoolExecutor(8) as pool:
        codes = list(pool.map(one, range(8)))
    assert sorted(codes) == [202] * LIMIT + [429] * (8 - LIMIT)


def test_two_replicas_count_one_limit(tmp_path):
    """Two stores on one file (two replicas), writing at once: the count and the insert are
    one transaction, so no more than the limit are ever created."""
    stores = [JobStore(tmp_path / "jobs.sqlite3") for _ in range(2)]
    start = threading.Barrier(16)

    def one(i):
        start.wait()
        try:
            stores[i % 2].create("grade", {}, 1, "alice", limit=LIMIT)
            return True
        except ShadeplayError as exc:
            assert exc.type == "rate_limited" and exc.status == 429, exc
            return False

    try:
        with ThreadPoolExecutor(16) as pool:
            assert sum(pool.map(one, range(16))) == LIMIT
        assert stores[0]._exec("SELECT COUNT(*) FROM jobs")[0][0] == LIMIT
    finally:
        for s in stores:
            s.close()
