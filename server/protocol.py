"""What crosses the process boundary: one dataclass per job a render process (or a queue
worker) runs, and the replies that come back.

Both sides import this module and nothing else of each other: the web process (the pool,
server/worker/pool.py) builds the jobs and reads the replies; the render side
(server/render/) runs each job through one handler per job type
(server/render/dispatch.py); the CPU pool's jobs (``CpuJob``) likewise, by the CPU
processes' handlers (server/worker/cpu.py).  It imports no GL: a job holds a validated :class:`Scene`
(pickled by the pipe; unpickling a pydantic model does not validate it again) or plain
data.  Adding a job kind is one dataclass here and one handler there.

Over the pipe, per job: the job in, then ``Done`` (its result and ``job_ms``, the job's own
time, so that the web process can tell the pipe's cost from the job's: Server-Timing
``ipc``) or ``Failed``.  Once, as a process starts: ``Ready`` (its GL info) or
``StartFailed``.  ``Stop`` ends the process and has no reply.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from server.errors import ShadeplayError

if TYPE_CHECKING:
    import numpy as np

    from server.scene.schema import Scene

MiB = 1024 * 1024


class Job:
    """A job for a render process."""

    def scenes(self) -> tuple[Scene, ...]:
        """The scenes it renders whose student shaders could crash the compiler (the pool
        answers a shader that crashed it twice at once, server/worker/compiler_crash.py)."""
        return ()


@dataclass(frozen=True)
class Render(Job):
    """A scene -> its image bytes (``RenderResult``).  ``scene``: the web process's
    validated Scene, or a dict validated there (the pool's warm-up scenes; a queue
    worker's).  ``format``: ``{"type": "png" | "webp"
    | "jpeg", "quality": int | None}`` (server/encode.py), PNG when None; the image is
    encoded on the render side, so only its bytes cross.  ``debug``: test-only hooks, sent
    only with SHADEPLAY_TEST_HOOKS (``crash``: True or N, ``sleep_s``; the pool adds
    ``attempt``)."""

    scene: Scene | dict
    debug: dict | None = None
    format: dict | None = None

    def scenes(self) -> tuple[Scene, ...]:
        return (self.scene,)


@dataclass(frozen=True)
class GradePair(Job):
    """A reference and a submission rendered (or the reference image loaded) and compared
    on one render process: the JSON entry of one graded scene (server/render/grading.py).
    ``reference``: ``{"scene": Scene}``, ``{"image": asset id}`` or ``{"png": bytes}`` (the
    reference already rendered, from the web process's PNG cache: only decoded here);
    ``submission`` None: the same scene as the reference.  ``images``: the entry carries
    both images as PNG data URLs (the reference's only when it did not come as a PNG: the
    web process has those bytes).  Also /v1/compare's job (metric "flip", threshold 0)."""

    reference: dict
    submission: Scene | None
    metric: str
    threshold: float
    tolerance: int
    debug: dict | None = None  # test-only: {"crash": True} kills the process grading it; {"sleep_s": s} sleeps first
    images: bool = False

    def scenes(self) -> tuple[Scene, ...]:
        return tuple(s for s in (self.reference.get("scene"), self.submission) if s is not None)


@dataclass(frozen=True)
class TradeoffReference(Job):
    """A checked /v1/tradeoff plan's float64 reference (server/quality/requests.py:
    TradeoffRequest.plan; only its ``scene`` is read): ``(truth, seconds)``."""

    plan: dict


@dataclass(frozen=True)
class TradeoffSetting(Job):
    """One setting of a checked plan (``{"settings", "scene"}``), rendered ``repeats`` times
    back to back on one render process and compared with ``truth`` (the reference's
    float64 image): one entry of the answer's ``points``."""

    point: dict
    truth: np.ndarray
    repeats: int


@dataclass(frozen=True)
class Bake(Job):
    """A static scene's lighting as a ``size``² map of its UVs (``BakeResult``)."""

    scene: Scene
    size: int


@dataclass(frozen=True)
class Info(Job):
    """The process's GL info, its GPU resources and RSS (a dict)."""


@dataclass(frozen=True)
class Ping(Job):
    """Answered ``Pong`` at once: the pool pings a process before it hands it a job."""


@dataclass(frozen=True)
class Stop(Job):
    """Ends the render process (no reply)."""


class CpuJob:
    """A job for a CPU process (server/worker/cpu.py): upload parsing and storing, no GL.
    Its handler there returns plain data; a ShadeplayError comes back as data too."""


@dataclass(frozen=True)
class IngestUpload(CpuJob):
    """A multipart upload spooled to ``path`` -> (created, the stored asset's answer)
    (server/assets/upload.py: ingest_upload); ``limits``: max_upload_bytes,
    max_texture_side, max_mesh_faces.  ``owner``: who uploads it (an identity's name);
    ``may_share``: whether their role may ask for ``shared=true``."""

    path: str
    content_type: str
    limits: dict
    root: str
    owner: str | None = None
    may_share: bool = False


@dataclass(frozen=True)
class StoreImage(CpuJob):
    """A map the service made (a bake) stored as an image asset -> (id, created, metadata,
    PNG or None) (server/assets/upload.py: store_image)."""

    root: str
    pixels: np.ndarray
    as_png: bool
    owner: str | None = None  # who baked it (an identity's name)


@dataclass
class RenderResult:
    body: bytes  # the image, in the format asked for
    meta: dict[str, Any]  # timings_ms, compiled, key, samples, faces, warnings, ...


@dataclass
class BakeResult:
    pixels: np.ndarray
    coverage: float
    uv_area: float
    timings_ms: dict[str, float]


@dataclass
class Done:
    result: Any
    job_ms: float = 0.0


@dataclass
class Failed:
    """A job that failed as the project error (``internal_error`` for anything else);
    ``replace``: the process asks to be replaced (out of memory, or its probe render
    differs after the failure)."""

    type: str
    message: str
    errors: list | None = None
    loc: list | None = None
    replace: bool = False


@dataclass
class Ready:
    info: dict


@dataclass
class StartFailed:
    reason: str


@dataclass
class Pong:
    pass


def memory_exceeded(limit_mb: int | None) -> ShadeplayError:
    """The 422 for a job that needed more than a render process's memory limit."""
    limit = f"the limit of {limit_mb} MiB per render process (SHADEPLAY_RENDER_MEMORY_MB={limit_mb})" \
        if limit_mb else "the memory this render process could get"
    return ShadeplayError(
        "render_memory_exceeded",
        f"the render needed more memory than {limit}: lower width and height, quality.supersample or "
        "msaa, or simplify the shader",
    )
