"""SQLite jobs shared by replicas on one host: a claim is atomic across processes (no job
taken twice, none skipped), and a job is taken over from a replica only once that replica is
dead (its owner lock free), never from a live one; and the runner survives any write that
fails (a full disk, real or refused by the store), and /readyz says when it has stopped."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap

import pytest

from server.jobs import JobStore
from tests.live import ROOT

REQUEST = {"submission": {}, "reference": {"lighting": "phong"}, "scenes": [{}]}
CLAIMERS = 4
JOBS = 2000  # enough claims that the losers of the first lock get back in (SQLite busy backoff)


def _claimer(db: str, out: str) -> subprocess.Popen:
    code = textwrap.dedent(f"""
        import json, sys, time
        from server.jobs import JobStore
        store, got = JobStore({db!r}), []
        print("ready", flush=True)
        sys.stdin.read(1)  # the start line: every claimer is ready before any claims
        while (job := store.claim_next()) is not None:
            got.append(job[0])
            # A runner runs its job before it claims again: without a pause, one claimer took
            # the write lock back at once, every time, and the others (asleep in SQLite's
            # busy backoff) never got in, 1 run in 8 (the test then saw no race).
            time.sleep(0.0005)
        open({out!r}, "w").write(json.dumps(got))
    """)
    return subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE)


def test_claims_across_processes_are_exclusive(tmp_path):
    db = str(tmp_path / "jobs.sqlite3")
    store = JobStore(db)
    ids = [store.create("grade", REQUEST, 1) for _ in range(JOBS)]
    procs = [_claimer(db, str(tmp_path / f"claimed-{i}.json")) for i in range(CLAIMERS)]
    for p in procs:  # all imported and connected: then a start line for all at once, rather
        assert p.stdout.readline() == b"ready\n"  # than whoever starts first taking every job
    for p in procs:
        p.stdin.write(b"g")
    for p in procs:
        p.stdin.close()
    for p in procs:
        assert p.wait(120) == 0
    claimed = [j for i in range(CLAIMERS) for j in json.loads((tmp_path / f"claimed-{i}.json").read_text())]
    assert len(claimed) == len(set(claimed)) == JOBS and set(claimed) == set(ids)
    assert sum(1 for i in range(CLAIMERS) if json.loads((tmp_path / f"claimed-{i}.json").read_text())) > 1  # they raced
    assert all(store.get(j)["status"] == "running" and store.get(j)["attempts"] == 1 for j in ids)


def test_a_job_is_taken_over_only_from_a_dead_replica(tmp_path):
    db = str(tmp_path / "jobs.sqlite3")
    survivor = JobStore(db)
    job_id = survivor.create("grade", REQUEST, 1)
    # Another replica claims it and keeps running: its job stays its own.
    code = textwrap.dedent(f"""
        import sys, time
        from server.jobs import JobStore
        store = JobStore({db!r})
        print(store.claim_next()[0], flush=True)
        sys.stdin.read()  # runs until killed
    """)
    other = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == job_id
        assert survivor.requeue_interrupted() == 0 and survivor.get(job_id)["status"] == "running"
        assert survivor.claim_next() is None
        other.send_signal(signal.SIGKILL)  # that replica dies mid-job
        other.wait(30)
    finally:
        if other.poll() is None:
            other.kill()
    assert survivor.requeue_interrupted() == 1
    assert survivor.claim_next()[0] == job_id and survivor.get(job_id)["attempts"] == 2
    # And the survivor's own running job is never taken from it.
    assert survivor.requeue_interrupted() == 0 and survivor.get(job_id)["status"] == "running"
    survivor.close()


# --- the runner survives any failing write -------------------------------------------

GRADE = {"submission": {"lighting": "blinn_phong"}, "reference": {"lighting": "blinn_phong"},
         "scenes": [{"width": 16, "height": 16, "msaa": 0}], "async": True}


def _app(tmp_path, **settings):
    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    return TestClient(create_app(Settings(workers=1, asset_dir=str(tmp_path / "a"), log_level="WARNING",
                                          **{"jobs_db": str(tmp_path / "j.db"), **settings})))


def test_the_runner_survives_a_write_that_fails_and_writes_it_later(tmp_path):
    """The store refuses the result once ("database or disk is full", as a full disk does):
    the runner logs it, keeps the result, writes it on its next round, and runs the next job.
    Once its fail() raised inside its except and ended the runner: later jobs stayed queued."""
    import sqlite3

    from tests.support import wait_for_job

    with _app(tmp_path) as client:
        jobs = client.app.state.jobs
        finish, refused = jobs.store.finish, []

        def full_once(job_id, result):
            if not refused:
                refused.append(job_id)
                raise sqlite3.OperationalError("database or disk is full")
            return finish(job_id, result)

        jobs.store.finish = full_once
        first = client.post("/v1/grade", json=GRADE).json()["url"]
        job = wait_for_job(client, first, timeout=120)
        if job["status"] == "failed":  # the reason it said while the write was refused
            assert job["error"]["type"] == "storage_error" and "disk is full" in job["error"]["message"], job
            job = wait_for_job_status(client, first, "done")
        assert refused and job["status"] == "done" and job["result"]["score"] == 1.0, job
        second = wait_for_job(client, client.post("/v1/grade", json=GRADE).json()["url"], timeout=120)
        assert second["status"] == "done" and second["result"]["score"] == 1.0
        assert client.get("/readyz").status_code == 200


def wait_for_job_status(client, url: str, status: str, timeout: float = 60) -> dict:
    from tests.live import wait_until

    return wait_until(lambda: (j := client.get(url).json())["status"] == status and j, timeout, f"job {status}")


def test_readyz_says_when_the_runner_has_stopped(tmp_path):
    import asyncio

    from tests.live import wait_until

    with _app(tmp_path) as client:
        assert client.get("/readyz").status_code == 200

        def stop_runner():
            for task in asyncio.all_tasks():
                if task.get_coro().__qualname__.endswith("Jobs.run"):
                    task.cancel()

        client.portal.call(stop_runner)
        r = wait_until(lambda: (r := client.get("/readyz")).status_code == 503 and r, 10, "readyz 503")
        assert r.json()["type"] == "jobs_runner_stopped" and "job runner" in r.json()["message"]
        assert client.get("/livez").status_code == 200  # alive: only not ready


def test_a_new_job_is_refused_below_the_free_space_floor(tmp_path):
    with _app(tmp_path, min_free_mb=10**9) as client:
        r = client.post("/v1/grade", json=GRADE)
        assert r.status_code == 507 and r.json()["type"] == "insufficient_storage", r.text
        assert "a new job" in r.json()["message"] and "SHADEPLAY_MIN_FREE_MB" in r.json()["message"]
        # A synchronous grade stores nothing: it is not refused.
        assert client.post("/v1/grade", json=dict(GRADE, **{"async": False})).status_code == 200


def _mount_tmpfs(path, size: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                          capture_output=True).returncode == 0


def test_the_runner_survives_a_real_full_disk(tmp_path):
    """The jobs database on a 2 MiB tmpfs, filled while a job waits for its render: every
    write of that job fails (progress, result, the reason); /readyz stays 200; once the disk
    has room, the kept result is written and a job created afterwards runs to done."""
    import threading

    from tests.live import LiveServer, wait_until
    from tests.support import wait_for_job

    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "2m"):
        pytest.skip("no tmpfs can be mounted here (needs root)")
    server = None
    try:
        # One render process, held by a render that sleeps past the render timeout (a test
        # hook), so that the job is claimed and waits while the disk fills.
        server = LiveServer(workers=1, asset_dir=str(tmp_path / "a"), jobs_db=str(disk / "j.db"), min_free_mb="0",
                            test_hooks="1", render_timeout_s="10")
        client = server.client
        held = threading.Thread(target=lambda: client.post("/v1/render", json={"width": 8, "height": 8},
                                                           headers={"X-Shadeplay-Test-Sleep-S": "600"}))
        held.start()
        wait_until(lambda: "shadeplay_jobs_in_flight 1.0" in client.get("/metrics").text, 30, "the render process held")
        url = client.post("/v1/grade", json=GRADE).json()["url"]
        wait_until(lambda: client.get(url).json()["status"] == "running", 30, "the job claimed")
        filler = disk / "filler"
        with open(filler, "wb") as f:  # the disk, full
            try:
                while True:
                    f.write(b"\0" * 65536)
                    f.flush()
            except OSError:
                pass
        held.join(60)  # the held render is stopped at the render timeout; the job's pair runs
        wait_until(lambda: "database or disk is full" in server.log(), 60, "the result's write refused")
        assert client.get("/readyz").status_code == 200  # the runner runs
        assert client.get(url).json()["status"] in ("running", "failed")
        filler.unlink()  # room again: the kept result is written
        job = wait_for_job_status(client, url, "done", timeout=60)
        assert job["result"]["score"] == 1.0
        later = wait_for_job(client, client.post("/v1/grade", json=GRADE).json()["url"], timeout=120)
        assert later["status"] == "done" and later["result"]["score"] == 1.0
    finally:
        if server is not None:
            server.stop()
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)
