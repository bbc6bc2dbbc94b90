"""Scale-out through a real queue: a real redis-server (Debian's), a real
`python -m server worker`, and the service sending async grades and batch renders there."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import time
import zipfile

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.config import Settings
from tests.grading_corpus import CASES, STANDARD_SCENES
from tests.live import ROOT, free_port
from tests.support import wait_for_job

REDIS = shutil.which("redis-server") or "/usr/bin/redis-server"


@pytest.fixture(scope="module")
def redis_url(tmp_path_factory):
    d = tmp_path_factory.mktemp("redis")
    port = free_port()
    proc = subprocess.Popen([REDIS, "--port", str(port), "--bind", "127.0.0.1", "--dir", str(d), "--save", "", "--appendonly", "no"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"redis://127.0.0.1:{port}/0"
    from redis import Redis

    for _ in range(100):
        try:
            if Redis.from_url(url).ping():
                break
        except Exception:
            time.sleep(0.05)
    yield url
    proc.terminate()
    proc.wait(10)


@pytest.fixture(scope="module")
def env(redis_url, tmp_path_factory):
    d = tmp_path_factory.mktemp("queue")
    settings = dict(asset_dir=str(d / "a"), jobs_db=str(d / "j.db"), redis_url=redis_url)
    environment = dict(os.environ, SHADEPLAY_REDIS_URL=redis_url, SHADEPLAY_ASSET_DIR=settings["asset_dir"])
    # Two queue workers, as if on two machines: both take jobs from the one queue.
    workers = [subprocess.Popen([sys.executable, "-m", "server", "worker"], cwd=ROOT, env=environment,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
    with TestClient(create_app(Settings(workers=1, log_level="WARNING", **settings))) as client:
        yield client
    for w in workers:
        w.terminate()
        w.wait(10)



def test_async_grade_goes_through_the_queue(env):
    submission, reference, _ = CASES["specular not gated"]
    body = {"submission": submission, "reference": reference, "scenes": STANDARD_SCENES}
    r = env.post("/v1/grade", json=dict(body, **{"async": True}))
    assert r.status_code == 202
    job = wait_for_job(env, r.json()["url"], timeout=120)
    assert job["status"] == "done" and job["done"] == job["total"] == len(STANDARD_SCENES)
    # The queue worker's grade is the service's: same verdicts and the same numbers.
    sync = env.post("/v1/grade", json=body).json()
    strip = lambda res: [{k: v for k, v in s.items() if k != "heatmap"} for s in res["scenes"]]  # noqa: E731
    assert strip(job["result"]) == strip(sync) and job["result"]["score"] == sync["score"]
    assert env.get("/v1/jobs/not-a-job").status_code == 404


def test_batch_renders_go_through_the_queue(env):
    scenes = [{"width": 40, "height": 30}, {"width": -1}, {"width": 32, "height": 32, "lighting": "phong"},
              {"width": 24, "height": 24, "quality": {"precision": "rgba16f", "png_bits": 16}}]
    r = env.post("/v1/render/batch", json={"scenes": scenes})
    assert r.status_code == 200
    zf = zipfile.ZipFile(io.BytesIO(r.content))
    manifest = json.loads(zf.read("manifest.json"))
    assert [e["status"] for e in manifest["results"]] == [200, 422, 200, 200]
    for i in (0, 2, 3):  # the queue workers' PNGs are the service's own, byte for byte (16-bit too)
        assert zf.read(f"{i:03d}.png") == env.post("/v1/render", json=scenes[i]).content
