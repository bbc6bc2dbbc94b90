"""A validated scene -> image bytes, through the PNG cache and the worker pool.

Shared by /v1/render and /v1/render/batch.  The ETag is the hash of the scene's canonical
JSON together with what else decides the bytes: the GL implementation the render
processes run on, this service's version and the image format (PNG, or a WebP or JPEG
preview with its quality), so that the cache, keyed by ETag, keeps each format apart.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

from server import __version__
from server.encode import MEDIA_TYPES
from server.metrics import Metrics
from server.png_cache import PngCache
from server.scene.parse import canonical_json
from server.scene.schema import Scene
from server.worker.pool import WorkerPool

PHASES = ("compile", "draw", "readback", "encode")
PNG = {"type": "png", "quality": None}


def format_tag(fmt: dict | None) -> str:
    """"png", "png;encoder=fast", "webp" (lossless), "webp;q=80", "jpeg;q=90": the part of
    the ETag a format adds (a PNG encoder other than the default makes its own bytes)."""
    fmt = fmt or PNG
    quality, encoder = fmt.get("quality"), fmt.get("encoder", "default")
    return (fmt["type"] + ("" if encoder == "default" else f";encoder={encoder}")
            + ("" if quality is None else f";q={quality}"))


@dataclass
class Rendered:
    png: bytes  # the image's bytes, in ``media_type`` (PNG unless a format was asked for)
    etag: str
    meta: dict[str, Any]
    timings_ms: dict[str, float]
    cache_hit: bool
    media_type: str = "image/png"


class RenderService:
    def __init__(self, pool: WorkerPool, cache: PngCache, metrics: Metrics) -> None:
        self.pool, self.cache, self.metrics = pool, cache, metrics

    @property
    def processes(self) -> int:
        """How many jobs can run at once: one per render process."""
        return self.pool.size

    def etag(self, scene: Scene, fmt: dict | None = None) -> str:
        gl = self.pool.gl_info or {}
        identity = f"shadeplay {__version__}|{gl.get('renderer')}|{gl.get('version')}|"
        tag = format_tag(fmt)
        if tag != "png":  # a PNG's ETag is what it was before formats were offered
            identity += tag + "|"
        return '"' + hashlib.sha256((identity + canonical_json(scene)).encode()).hexdigest() + '"'

    async def render(self, scene: Scene, debug: dict | None = None, etag: str | None = None, fmt: dict | None = None) -> Rendered:
        etag = etag or self.etag(scene, fmt)
        media_type = MEDIA_TYPES[(fmt or PNG)["type"]]
        cached = self.cache.get(etag) if not debug else None
        if cached is not None:
            self.metrics.png_cache.labels("hit").inc()
            return Rendered(cached.png, etag, cached.meta, {}, True, media_type)
        self.metrics.png_cache.labels("miss").inc()
        # The Scene itself goes to the render process: it is not validated a second time there.
        out = await self.pool.render(scene, debug, None if fmt is None or fmt == PNG else fmt)
        timings = {"queue": out.queue_ms, **out.meta["timings_ms"], "ipc": out.ipc_ms}
        for phase in ("queue",) + PHASES:
            if phase in timings:
                self.metrics.render_phase.labels(phase).observe(timings[phase] / 1e3)
        self.metrics.program_cache.labels("miss" if out.meta["compiled"] else "hit").inc()
        self.cache.put(etag, out.png, out.meta)
        return Rendered(out.png, etag, out.meta, timings, False, media_type)

    async def reference_png(self, scene: Scene) -> bytes:
        """A grade's reference scene as its PNG, through the PNG cache (keyed by its ETag):
        a class's submissions over the same scenes render each reference once, while the
        cache holds it (server/quality/grading.py: grade)."""
        return (await self.render(scene)).png

    async def grade_pair(self, pair: dict) -> dict:
        """One reference/submission pair rendered and compared on a render process."""
        return await self.pool.grade_pair(pair)
