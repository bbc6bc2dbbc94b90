"""The scale-out job backend: Redis with RQ, JSON only.

Why RQ: the jobs are plain functions over JSON (a grade request, a scene), and a queue
worker must keep one GL context for its whole life.  RQ's ``SimpleWorker`` runs jobs in the
worker's own process (no fork per job, which would break the GL context); Celery brings a
broker abstraction and prefork pools this does not need, and arq is asyncio-first where the
work here is blocking GL calls.

What travels through Redis is JSON and nothing else (RQ's ``JSONSerializer`` for job data,
meta and results; a PNG as base64): RQ's default, pickle, would let anyone who can write
to Redis run code in every worker.  A worker also runs only the two task functions of
``server/render/queue_worker.py`` on one JSON object each, and refuses anything else
(:class:`ShadeplayJob`).  Redis itself needs a password (an ACL user, docker/redis-start.sh).

This module is the web process's side (and the classes both sides share); it never imports
the GL stack.  Every Redis call runs on the backend's own threads, never on the event loop.

Retention: a grade's keys (its hash with the request, its results stream) carry RQ's
``result_ttl``/``failure_ttl`` of SHADEPLAY_JOB_TTL_S, which RQ sets as an EXPIRE when the
job ends, so Redis drops them itself; queued or running, a job has no expiry (RQ persists
its hash while it runs).  Whose a job is travels in its meta (a field of its hash).
Deleting a job leaves a tombstone (:func:`deleted`) for as long as it could still be
running: a worker neither starts it, nor writes its progress, and deletes whatever its end
wrote again.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import logging
import re
import threading
import time
import uuid
import zlib
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path
from urllib.parse import urlsplit

from redis import Redis
from redis.exceptions import AuthenticationError
from redis.exceptions import ConnectionError as RedisConnectionError
from rq import Queue, Retry, SimpleWorker
from rq.worker import WorkerStatus
from rq.exceptions import DeserializationError, NoSuchJobError
from rq.job import Job, JobStatus
from rq.registry import StartedJobRegistry
from rq.serializers import JSONSerializer

from server.errors import RenderFailed, public_message
from server.jobs import JOB_ID, too_many

log = logging.getLogger("shadeplay.jobs")

GRADE_QUEUE = "shadeplay-grade"
RENDER_QUEUE = "shadeplay-render"
GRADE_TASK = "server.render.queue_worker.grade"
RENDER_TASK = "server.render.queue_worker.render_png"
TASKS = frozenset({GRADE_TASK, RENDER_TASK})
GRADE_TIMEOUT_S = 3600
# A batch's render jobs: read once by the web process that waits for them.
RENDER_RESULT_TTL_S = 600
# A running job's worker renews its claim every HEARTBEAT_S; a claim not renewed for
# CLAIM_TTL_S (the worker died) is handed back to the queue by whoever looks next: the
# web processes every REAP_S, the workers between jobs.  Each job is retried up to RETRIES
# times (a worker that dies mid-job is one try).
HEARTBEAT_S = 2
CLAIM_TTL_S = 10
REAP_S = 2.0
RETRIES = 2
# "This job was deleted", for as long as a worker may still be running it (then nothing is left to guard).
# Under rq: (the ACL user's keys, docker/redis-start.sh).
TOMBSTONE = "rq:shadeplay-deleted:{}"
TOMBSTONE_TTL_S = GRADE_TIMEOUT_S + 2 * CLAIM_TTL_S
# Each identity's outstanding grades (SHADEPLAY_MAX_JOBS_PER_IDENTITY): a sorted set of job
# ids scored by when they were admitted.  It is never decremented by a worker: each check
# first drops the ids whose job hash says ended (or is gone: deleted, expired, or failed for
# good after a worker crash), so a job's end, deletion or expiry frees its place however it
# came, and a crashed worker's job counts exactly as long as RQ still holds it queued or
# running.  An id admitted but not yet enqueued (no hash yet) counts for ADMIT_GRACE_S: a
# web process that died between the two leaks its place for that long only.
OUTSTANDING = "rq:shadeplay-outstanding:{}"
ADMIT_GRACE_S = 30
# KEYS[1]: the identity's set; ARGV: limit, the new id, grace.  1: admitted, 0: refused.
# One script, so that the count and the admission are one step for every web process.  It
# reads the jobs' hashes by name (one Redis, not a cluster; all under rq:, as the ACL allows).
# RQ's statuses of a job not ended: queued, started, deferred, scheduled (a retry's wait).
ADMIT = """
local now = tonumber(redis.call('TIME')[1])
local pending = {queued = true, started = true, deferred = true, scheduled = true}
local ids = redis.call('ZRANGE', KEYS[1], 0, -1, 'WITHSCORES')
for i = 1, #ids, 2 do
  local status = redis.call('HGET', 'rq:job:' .. ids[i], 'status')
  if (status and not pending[status]) or (not status and tonumber(ids[i + 1]) + tonumber(ARGV[3]) < now) then
    redis.call('ZREM', KEYS[1], ids[i])
  end
end
if redis.call('ZCARD', KEYS[1]) >= tonumber(ARGV[1]) then
  return 0
end
redis.call('ZADD', KEYS[1], now, ARGV[2])
return 1
"""


class ConfigurationError(RuntimeError):
    """The service cannot use the configured Redis: the message says what to change."""


def _where(url: str) -> str:
    """The URL without its password, for messages and logs."""
    parts = urlsplit(url)
    host = parts.hostname or ""
    netloc = (f"{parts.username}@" if parts.username else "") + host + (f":{parts.port}" if parts.port else "")
    return f"{parts.scheme}://{netloc}{parts.path}"


def connect(settings) -> Redis:
    """A client for SHADEPLAY_REDIS_URL, with the password from SHADEPLAY_REDIS_PASSWORD_FILE."""
    kwargs: dict = {"socket_connect_timeout": 10, "health_check_interval": 30, "retry_on_timeout": True}
    if settings.redis_password_file:
        try:
            kwargs["password"] = Path(settings.redis_password_file).read_text().strip()
        except OSError as exc:
            raise ConfigurationError(
                f"cannot read SHADEPLAY_REDIS_PASSWORD_FILE ({settings.redis_password_file}): {exc.strerror}") from None
    return Redis.from_url(settings.redis_url, **kwargs)


def check(conn: Redis, settings) -> None:
    """Raise ConfigurationError, saying what to change, unless Redis answers us."""
    where = _where(settings.redis_url)
    has_password = bool(settings.redis_password_file or urlsplit(settings.redis_url).password)
    try:
        conn.ping()
    except AuthenticationError as exc:
        if not has_password:
            raise ConfigurationError(
                f"Redis at {where} asks for a password (authentication required), and none is configured: "
                "put it in a file and point SHADEPLAY_REDIS_PASSWORD_FILE at it (in compose, the redis_password "
                "secret), with the ACL user in SHADEPLAY_REDIS_URL (redis://shadeplay@host:6379/0)") from None
        if "without any password" in str(exc) or "no password is set" in str(exc):
            raise ConfigurationError(
                f"Redis at {where} has no password, and one is configured: give Redis its ACL user "
                "(docker/redis-start.sh) rather than run the queue open") from None
        raise ConfigurationError(f"Redis at {where} refused the configured user and password") from None
    except RedisConnectionError as exc:
        raise ConfigurationError(f"cannot reach Redis at {where}: {exc}") from None


class RefusedJob(DeserializationError):
    """A job that is not one of ours: not JSON, another function, or other arguments.  (A
    DeserializationError, which RQ's failure handling expects of a job it cannot read: any
    other exception there would stop the worker.)"""


class DeletedJob(RefusedJob):
    """A job deleted (DELETE /v1/jobs/{id}) before or while a worker ran it."""


def deleted(conn: Redis, job_id: str) -> bool:
    """Whether the job was deleted and may still be in a worker's hands."""
    return bool(conn.exists(TOMBSTONE.format(job_id)))


class ShadeplayJob(Job):
    """A job that runs only as one of TASKS on one JSON object; anything else fails at once,
    without retries and without running."""

    @property
    def func_name(self):
        try:
            return super().func_name
        except Exception as exc:  # a payload JSON cannot read (a pickle, say): never unpickled
            self.retries_left = 0
            raise RefusedJob(f"refused job {self.id}: its payload is not JSON ({type(exc).__name__})") from None

    @property
    def func(self):
        name, instance, args, kwargs = self.func_name, self.instance, self.args, self.kwargs
        if name not in TASKS or instance is not None:
            self.retries_left = 0
            raise RefusedJob(f"refused job {self.id}: {name!r} is not a shadeplay task")
        if len(args) != 1 or not isinstance(args[0], dict) or kwargs:
            self.retries_left = 0
            raise RefusedJob(f"refused job {self.id}: a task takes one JSON object")
        if deleted(self.connection, self.id):
            self.retries_left = 0
            raise DeletedJob(f"job {self.id} was deleted: not run")
        return super().func

    def save_meta(self):
        """The task's progress, unless the job was deleted: then the grade stops here, and its
        hash is not written again."""
        if deleted(self.connection, self.id):
            self.retries_left = 0
            raise DeletedJob(f"job {self.id} was deleted while it ran: stopped")
        super().save_meta()


class ShadeplayWorker(SimpleWorker):
    """RQ's in-process worker (the GL context lives as long as the worker), with a claim on
    the running job that a thread renews every HEARTBEAT_S: SimpleWorker renews nothing while
    a job runs, so its claim would last the job's whole timeout and a dead worker's grade
    would wait an hour to be retried."""

    def get_heartbeat_ttl(self, job: Job, working_time: float = 0.0) -> int:
        return CLAIM_TTL_S

    def execute_job(self, job: Job, queue: Queue) -> None:
        execution = self.prepare_execution(job)
        done = threading.Event()

        def renew() -> None:
            while not done.wait(HEARTBEAT_S):
                try:
                    self.maintain_heartbeats(job, execution)
                except Exception:  # the next beat tries again; a missed one is within the TTL
                    log.warning("could not renew the claim on job %s", job.id, exc_info=True)

        beat = threading.Thread(target=renew, name="shadeplay-heartbeat", daemon=True)
        beat.start()
        try:
            self.perform_job(job, queue, execution)
        finally:
            done.set()
            beat.join()
        if deleted(self.connection, job.id):
            job.delete()  # what its end wrote (status, result, a retry's requeue) goes too
        self.set_state(WorkerStatus.IDLE)


def queues(conn: Redis) -> tuple[Queue, Queue]:
    make = partial(Queue, connection=conn, serializer=JSONSerializer, job_class=ShadeplayJob)
    return make(GRADE_QUEUE), make(RENDER_QUEUE)


def hand_back_abandoned(conn: Redis) -> None:
    """Jobs whose worker stopped renewing its claim: retried (or failed, out of retries)."""
    for name in (GRADE_QUEUE, RENDER_QUEUE):
        StartedJobRegistry(name, connection=conn, serializer=JSONSerializer, job_class=ShadeplayJob).cleanup()


def _error_text(job: Job) -> str:
    result = job.latest_result()
    text = (getattr(result, "exc_string", None) or "the job failed").strip().splitlines()[-1][:300]
    return public_message(text, "the job failed; the failure is in the queue worker's log")


STATUS = {"queued": "queued", "deferred": "queued", "scheduled": "queued", "started": "running",
          "finished": "done", "failed": "failed", "stopped": "failed", "canceled": "failed"}


class RqJobs:
    """The Jobs protocol (server/jobs/__init__.py) on Redis; the work is done by
    ``python -m server worker`` (server/render/queue_worker.py)."""

    name = "redis"

    def __init__(self, settings) -> None:
        self.settings = settings
        self.conn = connect(settings)  # no I/O until the first command
        self.grade_q, self.render_q = queues(self.conn)
        # Redis calls block: they run here.  A batch waits on one of these threads.
        self._threads = ThreadPoolExecutor(max_workers=32, thread_name_prefix="shadeplay-redis")
        self._admit = self.conn.register_script(ADMIT)

    def _io(self, fn, *args):
        return asyncio.get_running_loop().run_in_executor(self._threads, partial(fn, *args))

    async def start(self, service) -> None:
        await self._io(check, self.conn, self.settings)

    async def create(self, kind: str, request: dict, total: int, identity: str | None = None,
                     limit: int | None = None) -> str:
        ttl = self.settings.job_ttl_s

        def enqueue() -> str:
            job_id = uuid.uuid4().hex
            outstanding = OUTSTANDING.format(identity)
            if limit is not None and not self._admit(keys=[outstanding], args=[limit, job_id, ADMIT_GRACE_S]):
                raise too_many(limit)
            try:
                job = self.grade_q.enqueue_call(
                    GRADE_TASK, args=(request,), job_id=job_id, result_ttl=ttl, failure_ttl=ttl,
                    timeout=GRADE_TIMEOUT_S, meta={"done": 0, "total": total, "identity": identity},
                    retry=Retry(max=RETRIES))
            except BaseException:
                if limit is not None:
                    with contextlib.suppress(Exception):
                        self.conn.zrem(outstanding, job_id)  # not queued: its place is free again
                raise
            return job.id

        return await self._io(enqueue)

    def _fetch(self, job_id: str) -> ShadeplayJob | None:
        if not re.match(JOB_ID, job_id) or deleted(self.conn, job_id):
            return None
        try:
            return ShadeplayJob.fetch(job_id, connection=self.conn, serializer=JSONSerializer)
        except NoSuchJobError:
            return None

    def _status(self, job_id: str) -> dict | None:
        job = self._fetch(job_id)
        if job is None:
            return None
        status = STATUS.get(str(job.get_status(refresh=True).value), "queued")
        meta = job.meta if isinstance(job.meta, dict) else {}
        out = {"id": job.id, "kind": "grade", "status": status, "done": meta.get("done", 0), "total": meta.get("total"),
               "identity": meta.get("identity"),
               "attempts": 1 + RETRIES - (job.retries_left if job.retries_left is not None else RETRIES)}
        if status == "done":
            out["result"] = job.return_value()
            out["done"] = out["total"]
        elif status == "failed":
            out["error"] = {"type": "job_failed", "message": _error_text(job)}
        return out

    async def get(self, job_id: str) -> dict | None:
        return await self._io(self._status, job_id)

    def _delete(self, job_id: str) -> bool:
        job = self._fetch(job_id)
        if job is None:
            return False
        # The tombstone first: a worker that takes the job meanwhile sees it.
        self.conn.set(TOMBSTONE.format(job_id), 1, ex=TOMBSTONE_TTL_S)
        job.delete()  # its hash, results, executions, and its place in the queue and registries
        meta = job.meta if isinstance(job.meta, dict) else {}
        self.conn.zrem(OUTSTANDING.format(meta.get("identity")), job_id)  # its place free now, not at the next check
        return True

    async def delete(self, job_id: str) -> bool:
        return await self._io(self._delete, job_id)

    def _asset_in_use(self, asset_id: str) -> bool:
        needle = asset_id.encode()
        for key in self.conn.scan_iter("rq:job:*", count=500):
            if not re.fullmatch(rb"rq:job:[0-9a-f]{32}", key):
                continue  # RQ's own keys beside the jobs' (dependents, ...)
            data = self.conn.hget(key, "data")
            # RQ keeps a job's call (its request) zlib-compressed JSON.
            with contextlib.suppress(zlib.error, TypeError):
                if needle in zlib.decompress(data):
                    return True
        return False

    async def asset_in_use(self, asset_id: str) -> bool:
        """A scan of the jobs' requests (batch render jobs' scenes among them): stored jobs
        are bounded by SHADEPLAY_JOB_TTL_S, and an asset's deletion is rare."""
        return await self._io(self._asset_in_use, asset_id)

    runner_stopped = False  # /readyz: the task below ended (it never should while the app runs)

    async def run(self) -> None:
        """Keep the queue moving: hand back the jobs of workers that died (see CLAIM_TTL_S)."""
        try:
            while True:
                try:
                    await self._io(hand_back_abandoned, self.conn)
                except Exception:  # Redis away for a moment: try again next time
                    log.warning("could not look for abandoned jobs", exc_info=True)
                await asyncio.sleep(REAP_S)
        finally:
            self.runner_stopped = True

    def _render_all(self, scenes: list[dict], deadline: float) -> list:
        timeout = int(self.settings.render_timeout_s) + 1
        ttl = min(RENDER_RESULT_TTL_S, self.settings.job_ttl_s)
        jobs = [self.render_q.enqueue_call(RENDER_TASK, args=(s,), job_id=uuid.uuid4().hex, result_ttl=ttl, failure_ttl=ttl,
                                           timeout=timeout, retry=Retry(max=RETRIES)) for s in scenes]
        results: list = [None] * len(jobs)
        while True:
            pending = [i for i, r in enumerate(results) if r is None]
            if not pending:
                return results
            with self.conn.pipeline(transaction=False) as pipe:
                for i in pending:
                    pipe.hget(jobs[i].key, "status")
                statuses = pipe.execute()
            for i, raw in zip(pending, statuses):
                status = raw.decode() if raw else None
                if status == JobStatus.FINISHED.value:
                    results[i] = base64.b64decode(jobs[i].return_value(refresh=True)["png"])
                elif status in (JobStatus.FAILED.value, JobStatus.STOPPED.value, JobStatus.CANCELED.value, None):
                    message = _error_text(jobs[i]) if status else "the render job's record is gone"
                    results[i] = RenderFailed(message)
            if time.monotonic() > deadline:
                return [r if r is not None else RenderFailed("the queue did not render it in time") for r in results]
            time.sleep(0.02)

    async def render_many(self, scenes: list) -> list:
        # Within the route's budget (SHADEPLAY_LONG_REQUEST_TIMEOUT_S), with time to answer.
        deadline = time.monotonic() + max(1.0, self.settings.long_request_timeout_s - 10)
        pngs = await self._io(self._render_all, [s.model_dump(mode="json") for s in scenes], deadline)
        return [png if isinstance(png, Exception) else _Queued(png) for png in pngs]

    async def close(self) -> None:
        self._threads.shutdown(wait=False, cancel_futures=True)
        await asyncio.to_thread(self.conn.close)


class _Queued:
    """A batch scene rendered by a queue worker (its ETag is the worker's business)."""

    def __init__(self, png: bytes) -> None:
        self.png, self.etag = png, None
