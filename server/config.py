"""Service settings, read from the environment (prefix ``SHADEPLAY_``).

Every limit a request can hit is here, with its default; the README lists them.
"""

from __future__ import annotations

import os
from functools import lru_cache

from pydantic import Field, model_validator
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
    # Every request is answered within its route's budget: past it, a JSON 504
    # request_timeout (the work goes on and may fill the PNG cache).  A proxy in front
    # waits longer than these (docker/nginx.conf), so the client always gets the
    # service's own answer.  Batches, synchronous grades and trade-off sweeps get the long one.
    request_timeout_s: float = Field(120.0, gt=0)
    long_request_timeout_s: float = Field(600.0, gt=0)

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

    # Where the GLSL templates and chunks live (default: shaders/ of the checkout).
    shader_dir: str | None = None
    # Where uploaded assets live (content-addressed .npz files; survive restarts).
    asset_dir: str = "./data/assets"
    # Grading jobs (POST /v1/grade with "async": true) persist here...
    jobs_db: str = "./data/jobs.sqlite3"
    # Seconds a job (its request with the student's sources, its result and heatmaps) is
    # kept after it ends (done or failed), in SQLite and in Redis alike; then it is deleted.
    job_ttl_s: int = Field(7 * 24 * 3600, ge=60)
    # Async grades one identity may have queued or running at once; one more is answered
    # 429 rate_limited.  Admins (and so SHADEPLAY_AUTH=off's local admin) are exempt; the
    # anonymous identity (SHADEPLAY_AUTH=optional) is one identity, all its callers one count.
    max_jobs_per_identity: int = Field(8, ge=1)
    # Fair share between identities (docs/reliability.md): jobs one identity may have
    # waiting for a render process (one more: 429 rate_limited), and the render processes'
    # seconds a student's (or the anonymous identity's) jobs may take in a minute before
    # their new requests are answered 429 rate_limited (0: no budget).  The local user of
    # SHADEPLAY_AUTH=off is held to neither.
    max_queue_per_identity: int = Field(16, ge=1)
    render_seconds_per_minute: float = Field(30.0, ge=0)
    # ...unless a Redis URL is set: then async grades and batch renders go through an RQ
    # queue that `python -m server worker` processes on any number of machines.  Give the
    # ACL user in the URL (redis://shadeplay@redis:6379/0; rediss:// for TLS across hosts)
    # and its password in a file (a compose secret), not in the URL.
    redis_url: str | None = Field(None, pattern=r"^$|^(redis|rediss|unix)://")
    redis_password_file: str | None = None

    # Memory of each render process, MiB, enforced by the kernel (RLIMIT_DATA set in the
    # spawned process) and by a watchdog on its RSS.  None: derived from the machine's
    # memory (or its cgroup's) and the number of render processes: render_memory_default_mb().
    render_memory_mb: int | None = Field(None, ge=256)
    # Bytes the GPU caches of one render process may hold (textures, cubemaps, IBL levels,
    # meshes, framebuffers), MiB.  None: a quarter of the render memory limit.
    gpu_cache_mb: int | None = Field(None, ge=16)
    # Uploads, bakes and new jobs are refused (507 insufficient_storage) while the data
    # directory's file system has less free space than this, MiB.
    min_free_mb: int = Field(512, ge=0)
    # CPU work that is not rendering (upload parsing, image metrics, ZIP building) runs in
    # a bounded pool of processes of its own; past cpu_workers running plus cpu_queue
    # waiting, 503 busy with Retry-After.
    cpu_workers: int = Field(default_factory=lambda: max(1, min(4, os.cpu_count() or 1)), ge=1, le=64)
    cpu_queue: int = Field(8, ge=0)
    # Bytes one batch answer may hold (its PNGs together); past it the batch is refused.
    max_output_bytes: int = Field(256 * MiB, ge=MiB)
    # A job whose render process dies is retried on a fresh process up to this many more
    # times; past that it ends as infrastructure_error (never a student's failed scene).
    crash_retries: int = Field(2, ge=0, le=5)
    # An idle render process that does not answer a ping within this is replaced before
    # a job reaches it.
    ping_timeout_s: float = Field(2.0, gt=0)
    # HTTP: seconds an idle keep-alive connection is kept, and the time a client has to
    # send its request's headers (slow-client protection without a proxy).
    keep_alive_s: float = Field(5.0, gt=0)
    header_timeout_s: float = Field(10.0, gt=0)

    # Recent PNGs kept in memory, keyed by ETag; 0 turns the cache off.
    png_cache_bytes: int = Field(64 * MiB, ge=0)
    # A grade's reference scenes rendered through that cache (keyed by the reference's
    # ETag), so that a class's submissions render each reference once, not once each.
    # Off: every pair renders its reference again (the scores are the same either way).
    grade_reference_cache: bool = True

    # Logs: "json" (one object a line, with the request id) or "text".
    log_format: str = Field("json", pattern="^(json|text)$")
    log_level: str = "INFO"

    # Who may ask (docs/security.md): "off" (every caller is the local admin), "optional"
    # (a token names the caller; without one, an anonymous student) or "required" (a
    # bearer token on every /v1 route but the schema and materials).  Unset: off when the
    # service listens on a loopback address only, else required.
    auth: str | None = Field(None, pattern="^(|off|optional|required)$")
    # Tokens in this JSON file (re-read when it changes) instead of the jobs database.
    tokens_file: str | None = None

    # Test-only hooks (X-Shadeplay-Test-* headers that make a render sleep or its
    # process die).  Off unless a test turns them on; never enable in production.
    test_hooks: bool = False

    @model_validator(mode="after")
    def _budgets(self) -> "Settings":
        # A sweep may wait for a render process, then run for its own timeout.
        if self.long_request_timeout_s <= self.tradeoff_timeout_s:
            raise ValueError(
                f"SHADEPLAY_LONG_REQUEST_TIMEOUT_S ({self.long_request_timeout_s:g}) must be above "
                f"SHADEPLAY_TRADEOFF_TIMEOUT_S ({self.tradeoff_timeout_s:g})"
            )
        if self.request_timeout_s <= self.render_timeout_s:
            raise ValueError(
                f"SHADEPLAY_REQUEST_TIMEOUT_S ({self.request_timeout_s:g}) must be above "
                f"SHADEPLAY_RENDER_TIMEOUT_S ({self.render_timeout_s:g})"
            )
        return self

    @property
    def auth_mode(self) -> str:
        """SHADEPLAY_AUTH, or its default for ``host``: off on loopback, else required."""
        if self.auth:
            return self.auth
        return "off" if self.host.strip("[]") in LOOPBACK else "required"

    def render_memory_limit_mb(self) -> int:
        """SHADEPLAY_RENDER_MEMORY_MB, or its default for this machine."""
        return self.render_memory_mb or render_memory_default_mb(self.workers)

    def gpu_cache_limit_mb(self) -> int:
        """SHADEPLAY_GPU_CACHE_MB, or a quarter of the render memory limit."""
        return self.gpu_cache_mb or max(64, self.render_memory_limit_mb() // 4)

    def budget_s(self, path: str) -> float:
        """The time within which the service answers a request for ``path``."""
        return self.long_request_timeout_s if path in LONG_ROUTES else self.request_timeout_s


def machine_memory_mb() -> int:
    """The memory this service may use: the cgroup's limit where there is one, else the machine's."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // MiB
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            raw = open(path).read().strip()
        except OSError:
            continue
        if raw.isdigit():
            total = min(total, int(raw) // MiB)
    return total


def render_memory_default_mb(workers: int) -> int:
    """Three quarters of the memory, shared by the render processes and one share for the
    web process (and the CPU pool), so that all of them at their limits still fit."""
    return max(1024, machine_memory_mb() * 3 // 4 // (workers + 1))


LOOPBACK = frozenset({"127.0.0.1", "::1", "localhost"})

# Routes whose work is many renders or a sweep: they get SHADEPLAY_LONG_REQUEST_TIMEOUT_S.
LONG_ROUTES = frozenset({"/v1/render/batch", "/v1/grade", "/v1/tradeoff"})


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    return Settings()
