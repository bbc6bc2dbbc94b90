"""create_app(): the routers, the static playground, and the worker pool's lifetime."""

from __future__ import annotations

import uuid
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.openapi.utils import get_openapi
from fastapi.staticfiles import StaticFiles

from server.api import errors, health, meta, render, shader
from server.config import Settings, get_settings
from server.scene.schema import Scene
from server.worker.pool import WorkerPool

STATIC_DIR = Path(__file__).resolve().parents[1] / "static"


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        pool = WorkerPool(settings.workers, settings.render_timeout_s)
        await pool.start()
        app.state.pool = pool
        try:
            yield
        finally:
            await pool.close()

    app = FastAPI(title="shadeplay", version="0.1.0", lifespan=lifespan)
    app.state.settings = settings
    errors.install(app)

    @app.middleware("http")
    async def request_id(request: Request, call_next):
        rid = request.headers.get("x-request-id") or uuid.uuid4().hex
        request.state.request_id = rid[:128]
        response = await call_next(request)
        response.headers["X-Request-Id"] = request.state.request_id
        return response

    for module in (render, shader, meta, health):
        app.include_router(module.router)

    def openapi() -> dict:
        # The scene is parsed by hand (to reject NaN with a loc and apply the configured
        # limits); put its schema where the routes' request bodies refer to it.
        if app.openapi_schema is None:
            spec = get_openapi(title=app.title, version=app.version, routes=app.routes)
            defs = Scene.model_json_schema(ref_template="#/components/schemas/{model}")
            components = spec.setdefault("components", {}).setdefault("schemas", {})
            components.update(defs.pop("$defs", {}))
            components["Scene"] = defs
            app.openapi_schema = spec
        return app.openapi_schema

    app.openapi = openapi
    app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="static")
    return app
