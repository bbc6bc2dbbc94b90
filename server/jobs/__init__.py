"""Jobs: work that outlives one render, behind one protocol with two backends.

An async grade (``POST /v1/grade`` with ``"async": true``) is created, looked up, and run
somewhere; a batch (``POST /v1/render/batch``) is rendered somewhere.  Where is the
backend's business, chosen once by ``create_app`` (:func:`make_jobs`) and handed to the
routes as a dependency (``server/api/deps.py``: ``JobsDep``), so no route asks:

* ``server/jobs/sqlite.py`` (the embedded default): jobs in a SQLite file, run by this web
  process's own render processes; batches on the same processes.  Replicas on one host may
  share the file (the claim is atomic; a dead replica's jobs are taken over).
* ``server/jobs/rq.py`` (``SHADEPLAY_REDIS_URL``): jobs and batch renders on a Redis queue
  (RQ, JSON only: no pickles), run by ``python -m server worker`` processes on any number of
  machines (their side: ``server/render/queue_worker.py``).  Every Redis call runs on the backend's
  own threads, never on the event loop.

A job belongs to the identity that created it (its name is stored with it): only that
identity, or an admin, reads or deletes it (:func:`visible`); to anyone else it is an
unknown id.  A job is kept SHADEPLAY_JOB_TTL_S after it ends (done or failed), then deleted
by the backend: SQLite's runner purges it, Redis expires its keys.  A job still queued or
running is not deleted by age; its retention starts when it ends.

An identity has at most SHADEPLAY_MAX_JOBS_PER_IDENTITY jobs outstanding (queued or
running); one more is refused (:func:`too_many`, 429) by the backend's ``create``, counted in
the same atomic step as the creation, so that concurrent requests cannot both pass it.
Admins are not limited (:func:`job_limit`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from server.errors import ShadeplayError
from server.jobs.sqlite import JobStore, SqliteJobs

if TYPE_CHECKING:
    from server.auth.identity import Identity
    from server.config import Settings
    from server.render_service import RenderService
    from server.scene.schema import Scene

__all__ = ["Jobs", "JobStore", "SqliteJobs", "make_jobs", "visible", "job_limit", "too_many", "JOB_ID"]

# Both backends make job ids of 32 hex digits (uuid4); anything else is not a job.
JOB_ID = r"^[0-9a-f]{32}$"

# Retry-After of a refusal for too many outstanding jobs: a slot frees when the caller's
# oldest job ends, about one grade away, and a 32-scene grade on llvmpipe takes about 36 s
# (100 of them were an hour of backlog).  Polling GET /v1/jobs/{id} tells sooner.
RETRY_AFTER_S = 30


def job_limit(settings: Settings, identity: Identity) -> int | None:
    """How many jobs ``identity`` may have queued or running: None (no limit) for an admin,
    who runs the service (and is every caller under SHADEPLAY_AUTH=off)."""
    return None if identity.role == "admin" else settings.max_jobs_per_identity


def too_many(limit: int) -> ShadeplayError:
    """The refusal of one job more than ``limit`` outstanding."""
    return ShadeplayError(
        "rate_limited", f"{limit} grading jobs of yours are queued or running, the limit "
                        "(SHADEPLAY_MAX_JOBS_PER_IDENTITY); wait for one to finish",
        status=429, headers={"Retry-After": str(RETRY_AFTER_S)})


class Jobs(Protocol):
    """What the routes and the app's lifespan need of a job system."""

    name: str  # "sqlite" or "redis", for /healthz and the logs

    async def start(self, service: RenderService) -> None:
        """At startup: connect and check (a Redis that refuses us stops the start, saying why)."""

    async def create(self, kind: str, request: dict, total: int, identity: str | None = None,
                     limit: int | None = None) -> str:
        """Queue a job (kind "grade") belonging to the identity named ``identity``: its id.
        With ``limit``, :func:`too_many` is raised instead where that identity already has
        ``limit`` jobs queued or running (checked atomically with the creation)."""

    async def get(self, job_id: str) -> dict | None:
        """{"id", "kind", "status": queued|running|done|failed, "done", "total", "result"?, "error"?,
        "identity": whose it is (None: a job from before identities)}."""

    async def delete(self, job_id: str) -> bool:
        """The job gone, whether there was one.  Queued, it never runs; running, it is stopped
        where the backend can reach it and its outcome discarded (no record is written again)."""

    async def asset_in_use(self, asset_id: str) -> bool:
        """Whether a stored job's request names the asset ``asset_id`` (a content hash: a
        substring of the stored request is exact)."""

    runner_stopped: bool  # run() ended: /readyz answers 503 jobs_runner_stopped

    async def run(self) -> None:
        """For the app's lifetime (cancelled at shutdown): run, or keep moving, the jobs this
        web process is responsible for.  No exception ends it."""

    async def render_many(self, scenes: list[Scene]) -> list:
        """Validated scenes -> per scene a ``Rendered`` (png, etag) or the exception it failed with."""

    async def close(self) -> None:
        """At shutdown."""


def visible(job: dict, identity: Identity) -> bool:
    """Whether ``identity`` may read or delete ``job``: its creator, or an admin."""
    return identity.role == "admin" or (job.get("identity") is not None and job["identity"] == identity.name)


def make_jobs(settings: Settings, assets) -> Jobs:
    """The backend the settings ask for: Redis when SHADEPLAY_REDIS_URL is set, else SQLite."""
    if settings.redis_url:
        from server.jobs.rq import RqJobs  # only a Redis deployment loads redis and rq

        return RqJobs(settings)
    return SqliteJobs(settings, assets)
