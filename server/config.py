"""Service settings, read from the environment (prefix ``SHADEPLAY_``).

Every limit a request can hit is here, with its default; the README lists them.
"""

from __future__ import annotations

import os
from functools import lru_cache

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

MiB = 1024 * 1024


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SHADEPLAY_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    # Render processes, each with its own EGL context.  Default: one per CPU.
    workers: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1, le=64)
    # A render still running after this is killed together with its process.
    render_timeout_s: float = Field(10.0, gt=0)
    # A /v1/tradeoff sweep (many renders and a float64 reference) gets this long instead.
    tradeoff_timeout_s: float = Field(300.0, gt=0)
    # Jobs waiting for a free render process; one more is answered 503 with Retry-After.
    max_queue: int = Field(64, ge=0)

    # Limits on what a request may ask for.  Over a limit -> 413 or 422 naming it.
    max_width: int = Field(4096, ge=1)
    max_height: int = Field(4096, ge=1)
    max_pixels: int = Field(4096 * 4096, ge=1)
    max_lights: int = Field(8, ge=0, le=8)
    max_body_bytes: int = Field(1 * MiB, ge=1024)
    max_mesh_faces: int = Field(2_000_000, ge=1)
    max_upload_bytes: int = Field(32 * MiB, ge=1024)
    max_texture_side: int = Field(4096, ge=1)
    max_batch: int = Field(64, ge=1)
    max_grade_scenes: int = Field(32, ge=1, le=32)

    # Where uploaded assets live (content-addressed .npz files; survive restarts).
    asset_dir: str = "./data/assets"
    # Grading jobs (POST /v1/grade with "async": true) persist here...
    jobs_db: str = "./data/jobs.sqlite3"
    # ...unless a Redis URL is set: then async grades and batch renders go through an RQ
    # queue that `python -m server worker` processes on any number of machines.
    redis_url: str | None = None

    # Recent PNGs kept in memory, keyed by ETag; 0 turns the cache off.
    png_cache_bytes: int = Field(64 * MiB, ge=0)

    # Logs: "json" (one object a line, with the request id) or "text".
    log_format: str = Field("json", pattern="^(json|text)$")
    log_level: str = "INFO"

    # Test-only hooks (X-Shadeplay-Test-* headers that make a render sleep or its
    # process die).  Off unless a test turns them on; never enable in production.
    test_hooks: bool = False


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    return Settings()
