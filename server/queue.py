"""The shared job queue for scale-out: Redis with RQ.

Why RQ: the jobs are plain Python functions over JSON (a grade request, a scene), results
are small JSON or PNG bytes, and a queue worker must keep one GL context for its whole
life.  RQ's ``SimpleWorker`` runs jobs in the worker's own process (no fork per job, which
would break the GL context); Celery brings a broker abstraction and prefork pools this does
not need, and arq is asyncio-first where the work here is blocking GL calls.

Without ``SHADEPLAY_REDIS_URL`` nothing here is used: the embedded default is the
in-process worker pool and SQLite jobs (server/jobs.py).
"""

from __future__ import annotations

import asyncio
import time
from functools import lru_cache

GRADE_QUEUE = "shadeplay-grade"
RENDER_QUEUE = "shadeplay-render"
RESULT_TTL_S = 7 * 24 * 3600


def connect(url: str):
    from redis import Redis

    return Redis.from_url(url)


def queues(url: str):
    from rq import Queue

    conn = connect(url)
    return Queue(GRADE_QUEUE, connection=conn), Queue(RENDER_QUEUE, connection=conn)


# --- in the queue worker (one GL context per process, made on first use) -------------------


@lru_cache(maxsize=1)
def _worker_state():
    from server.assets.library import Assets
    from server.assets.store import AssetStore
    from server.config import Settings
    from server.gpu.renderer import Renderer

    settings = Settings()
    assets = Assets(AssetStore(settings.asset_dir))
    return settings, assets, Renderer(assets=assets)


def render_job(scene_dict: dict) -> bytes:
    """One scene (already validated by the web process) -> PNG bytes, at its png_bits."""
    from server.scene.schema import Scene

    _, _, renderer = _worker_state()
    scene = Scene.model_validate(scene_dict)
    return renderer.render(scene).png(scene.quality.png_bits)


def grade_job(request: dict) -> dict:
    """A whole grade, rendered by this worker, progress kept in the job's meta."""
    from rq import get_current_job

    from server.quality.grading import grade

    settings, assets, renderer = _worker_state()
    job = get_current_job()

    async def render(scene) -> bytes:
        return render_job(scene.model_dump(mode="json"))

    def progress(done: int) -> None:
        if job is not None:
            job.meta["done"] = done
            job.save_meta()

    return asyncio.run(grade(request, render, settings, assets, progress=progress, concurrency=1))


def run_worker(url: str) -> None:
    """`python -m server worker`: process both queues until stopped."""
    from rq import SimpleWorker

    grade_q, render_q = queues(url)
    SimpleWorker([render_q, grade_q], connection=grade_q.connection).work(with_scheduler=False)


# --- in the web process ---------------------------------------------------------------------


def enqueue_grade(url: str, request: dict, total: int) -> str:
    grade_q, _ = queues(url)
    job = grade_q.enqueue_call(grade_job, args=(request,), result_ttl=RESULT_TTL_S, failure_ttl=RESULT_TTL_S,
                               timeout=3600, meta={"done": 0, "total": total})
    return job.id


def job_status(url: str, job_id: str) -> dict | None:
    from rq.exceptions import NoSuchJobError
    from rq.job import Job

    try:
        job = Job.fetch(job_id, connection=connect(url))
    except NoSuchJobError:
        return None
    status = str(job.get_status(refresh=True).value)
    mapped = {"queued": "queued", "deferred": "queued", "scheduled": "queued", "started": "running",
              "finished": "done", "failed": "failed", "stopped": "failed", "canceled": "failed"}.get(status, status)
    out = {"id": job.id, "kind": "grade", "status": mapped, "done": job.meta.get("done", 0), "total": job.meta.get("total")}
    if mapped == "done":
        out["result"] = job.return_value()
        out["done"] = out["total"]
    elif mapped == "failed":
        out["error"] = {"type": "job_failed", "message": (job.exc_info or "the job failed").strip().splitlines()[-1][:300]}
    return out


async def render_many(url: str, scenes: list[dict], timeout_s: float) -> list[bytes | Exception]:
    """Batch renders through the shared queue: enqueue all, then wait for each result."""
    _, render_q = queues(url)
    jobs = [render_q.enqueue_call(render_job, args=(s,), result_ttl=600, failure_ttl=600, timeout=int(timeout_s) + 1)
            for s in scenes]
    deadline = time.monotonic() + timeout_s * max(1, len(scenes))
    results: list[bytes | Exception | None] = [None] * len(jobs)
    while any(r is None for r in results):
        for i, job in enumerate(jobs):
            if results[i] is not None:
                continue
            status = job.get_status(refresh=True).value
            if status == "finished":
                results[i] = job.return_value()
            elif status in ("failed", "stopped", "canceled"):
                results[i] = RuntimeError((job.exc_info or "render failed").strip().splitlines()[-1][:300])
        if time.monotonic() > deadline:
            results = [r if r is not None else TimeoutError("the queue did not render it in time") for r in results]
            break
        await asyncio.sleep(0.02)
    return results  # type: ignore[return-value]

