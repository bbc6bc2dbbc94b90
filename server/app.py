"""create_app(): the routers, the static playground, and the worker pool's lifetime."""

from __future__ import annotations

import asyncio
import contextlib
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import Depends, FastAPI
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.openapi.utils import get_openapi
from fastapi.staticfiles import StaticFiles

from server import __version__
from server.api import assets, bake, batch, errors, grade, health, meta, render, shader, tradeoff
from server.api.context import RequestContext
from server.api.deadline import Deadline
from server.api.openapi import AUTHENTICATED, document
from server.api.openapi import errors as documented_errors
from server.assets.library import Assets
from server.assets.store import AssetStore
from server.auth.http import identify
from server.auth.tokens import TokenStore
from server.config import Settings, get_settings
from server.jobs import make_jobs
from server.logs import configure_logging
from server.metrics import Metrics
from server.png_cache import PngCache
from server.render_service import RenderService
from server.worker.cpu import CpuPool, memory_mb
from server.worker.pool import WorkerPool

STATIC_DIR = Path(__file__).resolve().parents[1] / "static"
EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "docs" / "examples"
API_DESCRIPTION = (
    "A headless shading service: a JSON scene in, an image out; grading, batches, assets, bakes and "
    "speed-accuracy sweeps. Every error, whatever its status, is the Error schema. docs/api.md says how to "
    "generate a client from this document."
)


def operation_id(route) -> str:
    """A route's operationId where it names none: its function's name in camelCase (every
    route names its own: docs/api.md lists them)."""
    first, *rest = route.name.split("_")
    return first + "".join(word.title() for word in rest)


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()
    configure_logging(settings.log_format, settings.log_level)
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        pool = WorkerPool(
            settings.workers, settings.render_timeout_s, settings.max_queue, metrics,
            config={"asset_dir": str(Path(settings.asset_dir).resolve()),
                    "memory_limit_mb": settings.render_memory_limit_mb()},
            crash_retries=settings.crash_retries, ping_timeout_s=settings.ping_timeout_s,
            max_waiting=settings.max_queue_per_identity, budget_s=settings.render_seconds_per_minute,
        )
        pool.assets = app.state.assets
        app.state.render_service = RenderService(pool, PngCache(settings.png_cache_bytes), metrics)
        # First the job backend: a Redis that refuses us stops the start here, before any
        # render process is spawned, saying why (server/jobs/rq.py).
        await jobs.start(app.state.render_service)
        # CPU work that is not rendering (uploads, storing bakes) runs in processes of its
        # own, so that the event loop only does I/O (server/worker/cpu.py).
        cpu = CpuPool(settings.cpu_workers, settings.cpu_queue, metrics, memory_mb(settings),
                      settings.log_format, settings.log_level)
        cpu.start()
        try:
            await pool.start()
        except BaseException:
            await jobs.close()
            await cpu.close()
            raise
        app.state.pool = pool
        app.state.cpu = cpu
        runner = asyncio.create_task(jobs.run())
        try:
            yield
        finally:
            runner.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await runner
            app.state.pool = None
            app.state.cpu = None
            await pool.close()
            await cpu.close()
            await jobs.close()

    # /docs and /redoc are served below from vendored assets (no CDN).
    # One schema per model for requests and answers alike (the answers are documented, not
    # re-serialised: docs/api.md), and operationIds the routes choose.
    app = FastAPI(title="shadeplay", version=__version__, lifespan=lifespan, docs_url=None, redoc_url=None,
                  separate_input_output_schemas=False, generate_unique_id_function=operation_id,
                  description=API_DESCRIPTION)
    app.state.settings = settings
    app.state.metrics = metrics
    app.state.pool = None
    app.state.cpu = None
    app.state.assets = Assets(AssetStore(settings.asset_dir))
    # The job backend, picked once: SQLite, or the Redis queue with SHADEPLAY_REDIS_URL.
    app.state.jobs = jobs = make_jobs(settings, app.state.assets)
    # Who is asking (server/auth/): the token store, opened now so that a tokens file that
    # does not parse stops the start; none when auth is off.
    app.state.tokens = TokenStore.open(settings) if settings.auth_mode != "off" else None
    errors.install(app)
    # Deadline first, then RequestContext around it (the last added is the outermost): a
    # 504 from Deadline is logged and counted like any other answer.  Both are plain ASGI
    # (server/api/context.py says why).
    app.add_middleware(Deadline, settings=settings)
    app.add_middleware(RequestContext, metrics=metrics)

    # Every /v1 route but the schema and the materials needs an identity; health.py's
    # /healthz and /metrics need an admin's (server/auth/http.py).
    for module in (health, meta):
        app.include_router(module.router)
    for module in (render, batch, shader, assets, bake, grade, tradeoff):
        app.include_router(module.router, dependencies=[Depends(identify)], responses=documented_errors(*AUTHENTICATED))

    # FastAPI's self-hosting recipe: Swagger UI and ReDoc from static/vendor/ (built by
    # scripts/build-vendor.sh from npm, versions and licences beside them), no fonts from a CDN.
    @app.get("/docs", include_in_schema=False)
    async def swagger_ui():
        return get_swagger_ui_html(
            openapi_url=app.openapi_url, title=f"{app.title}: API", swagger_js_url="/vendor/swagger-ui/swagger-ui-bundle.js",
            swagger_css_url="/vendor/swagger-ui/swagger-ui.css", swagger_favicon_url="/vendor/swagger-ui/favicon-32x32.png",
            swagger_ui_parameters={"validatorUrl": None})

    @app.get("/redoc", include_in_schema=False)
    async def redoc():
        return get_redoc_html(
            openapi_url=app.openapi_url, title=f"{app.title}: API", redoc_js_url="/vendor/redoc/redoc.standalone.js",
            redoc_favicon_url="/vendor/swagger-ui/favicon-32x32.png", with_google_fonts=False)

    def openapi() -> dict:
        # The request bodies are read by hand (to reject NaN with a loc, enforce the byte
        # limit while reading and apply the configured limits): their models, the scene's
        # with this deployment's limits, and the error statuses come from server/api/openapi.py.
        if app.openapi_schema is None:
            spec = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes,
                               separate_input_output_schemas=False)
            app.openapi_schema = document(spec, settings)
        return app.openapi_schema

    app.openapi = openapi
    # The interface's worked examples, for the playground's "load the lecture's shader".
    app.mount("/examples", StaticFiles(directory=EXAMPLES_DIR), name="examples")
    app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="static")
    return app
