"""The queue worker's side of the Redis backend: ``python -m server worker``.

One process, one GL context for its whole life (made before it takes a job), and two tasks,
the only ones a worker runs (server/jobs/rq.py: ShadeplayJob, which names them by their
path here, :data:`server.jobs.rq.TASKS`):

* ``render_png(scene)``: a validated scene -> ``{"png": base64}``, rendered by the same
  handler as a render process's render (server/render/dispatch.py), so the bytes are the same;
* ``grade(request)``: a whole grade, its progress in the job's meta: each pair rendered to
  PNG through that handler, decoded and compared here (server/render/grading.py: PngPairs).
"""

from __future__ import annotations

import asyncio
import base64
import logging

from rq import get_current_job
from rq.serializers import JSONSerializer

from server.assets.library import Assets
from server.assets.store import AssetStore
from server.config import Settings
from server.gpu.renderer import Renderer
from server.jobs.rq import CLAIM_TTL_S, ShadeplayJob, ShadeplayWorker, check, connect, queues
from server.logs import configure_logging
from server.protocol import Render
from server.quality.grading import grade as grade_request
from server.render.dispatch import run
from server.render.grading import PngPairs
from server.scene.schema import Scene

log = logging.getLogger("shadeplay.worker")


class _Context:
    """The worker's settings, assets and renderer (its GL context)."""

    settings: Settings | None = None
    assets: Assets | None = None
    renderer: Renderer | None = None

    @classmethod
    def get(cls) -> "_Context":
        if cls.renderer is None:
            cls.settings = cls.settings or Settings()
            cls.assets = Assets(AssetStore(cls.settings.asset_dir))
            cls.renderer = Renderer(assets=cls.assets)
        return cls


def _png(scene: Scene) -> bytes:
    return run(_Context.get().renderer, Render(scene)).body


def render_png(scene: dict) -> dict:
    """One scene (validated by the web process) -> its PNG at the scene's png_bits, base64."""
    png = _png(Scene.model_validate(scene))
    return {"png": base64.b64encode(png).decode("ascii")}


def grade(request: dict) -> dict:
    """A whole grade on this worker's renderer; progress kept in the job's meta."""
    ctx = _Context.get()
    job = get_current_job()

    async def render(scene: Scene) -> bytes:
        # Through its JSON, as a render_png task's scene comes.
        return _png(Scene.model_validate(scene.model_dump(mode="json")))

    def progress(done: int) -> None:
        if job is not None:
            job.meta["done"] = done
            job.save_meta()

    return asyncio.run(grade_request(request, PngPairs(render, ctx.assets), ctx.settings, ctx.assets,
                                     progress=progress, concurrency=1))


def work(settings: Settings) -> int:
    """Process both queues until stopped (SIGTERM: after the job in hand)."""
    configure_logging(settings.log_format, settings.log_level)
    conn = connect(settings)
    check(conn, settings)
    _Context.settings = settings
    info = _Context.get().renderer.info
    grade_q, render_q = queues(conn)
    worker = ShadeplayWorker(
        [render_q, grade_q], connection=conn, serializer=JSONSerializer, job_class=ShadeplayJob,
        # Idle, it looks for abandoned jobs every few seconds (maintenance) between waits.
        worker_ttl=CLAIM_TTL_S + 20, maintenance_interval=5,
    )
    log.info("queue worker ready", extra={"worker": worker.name, "gl_renderer": info.get("renderer")})
    worker.work(with_scheduler=False, logging_level=settings.log_level)
    return 0
