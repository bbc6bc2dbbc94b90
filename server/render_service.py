"""A validated scene -> PNG bytes, through the PNG cache and the worker pool.

Shared by /v1/render and /v1/render/batch.  The ETag is the hash of the scene's canonical
JSON together with what else decides the bytes: the GL implementation the render
processes run on and this service's version.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

from server import __version__
from server.metrics import Metrics
from server.png_cache import PngCache
from server.scene.parse import canonical_json
from server.scene.schema import Scene
from server.worker.pool import WorkerPool

PHASES = ("compile", "draw", "readback", "encode")


@dataclass
class Rendered:
    png: bytes
    etag: str
    meta: dict[str, Any]
    timings_ms: dict[str, float]
    cache_hit: bool


class RenderService:
    def __init__(self, pool: WorkerPool, cache: PngCache, metrics: Metrics) -> None:
        self.pool, self.cache, self.metrics = pool, cache, metrics

    def etag(self, scene: Scene) -> str:
        gl = self.pool.gl_info or {}
        identity = f"shadeplay {__version__}|{gl.get('renderer')}|{gl.get('version')}|"
        return '"' + hashlib.sha256((identity + canonical_json(scene)).encode()).hexdigest() + '"'

    async def render(self, scene: Scene, debug: dict | None = None, etag: str | None = None) -> Rendered:
        etag = etag or self.etag(scene)
        cached = self.cache.get(etag) if not debug else None
        if cached is not None:
            self.metrics.png_cache.labels("hit").inc()
            return Rendered(cached.png, etag, cached.meta, {}, True)
        self.metrics.png_cache.labels("miss").inc()
        out = await self.pool.render(scene.model_dump(mode="json"), debug)
        timings = {"queue": out.queue_ms, **out.meta["timings_ms"]}
        for phase in ("queue",) + PHASES:
            if phase in timings:
                self.metrics.render_phase.labels(phase).observe(timings[phase] / 1e3)
        self.metrics.program_cache.labels("miss" if out.meta["compiled"] else "hit").inc()
        self.cache.put(etag, out.png, out.meta)
        return Rendered(out.png, etag, out.meta, timings, False)
