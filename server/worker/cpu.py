"""A bounded pool of processes for CPU work that is not rendering (upload parsing and
decoding, normalising, hashing, compressing assets into the store).

The event loop only does I/O: a multipart body of 32 MiB, an OBJ parse or a cubemap's
decode would hold it for seconds, and every route (``/livez`` too) would wait.  Jobs go
to ``cpu_workers`` spawned processes (``concurrent.futures.ProcessPoolExecutor``); at most
``cpu_workers`` run and ``cpu_queue`` wait, and one more is refused at once with 503
``busy`` and ``Retry-After``.  Only plain data crosses: a job is one of server/protocol.py's
``CpuJob`` dataclasses, run in the process by its handler here (:data:`HANDLERS`, over
server/assets/upload.py, which never imports GL), and its :class:`ShadeplayError` comes
back as data (the exception does not pickle), raised here.  Adding a kind is one
dataclass there and one handler here.

A process that dies (killed, out of memory in the kernel's eyes) breaks the executor:
a fresh one replaces it, and the jobs it held get 503 ``worker_lost`` to retry — a death
is the infrastructure's, never the input's (an input that needs too much memory hits the
process's RLIMIT_AS first and is a 413 from the job itself).
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing as mp
import os
import resource
import time
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, TypeVar

from server.assets.upload import ingest_upload, store_image
from server.errors import ShadeplayError
from server.logs import configure_logging
from server.metrics import Metrics
from server.protocol import CpuJob, IngestUpload, StoreImage

log = logging.getLogger("shadeplay.cpu")

_MP = mp.get_context("spawn")  # as the render processes: no inherited threads or locks
MiB = 1024 * 1024


def _init(memory_mb: int | None, log_format: str, log_level: str) -> None:
    """Each pool process: its memory bounded by the kernel, a lower priority, logs as the service's."""
    configure_logging(log_format, log_level)
    # Below the web process and the renders: a busy pool costs them as little CPU as it can.
    os.nice(10)
    if memory_mb:
        limit = memory_mb * MiB
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


J = TypeVar("J", bound=CpuJob)
HANDLERS: dict[type[CpuJob], Callable[[Any], Any]] = {}


def handles(kind: type[J]) -> Callable[[Callable[[J], Any]], Callable[[J], Any]]:
    """Registers the decorated function as the handler of ``kind``, run in a pool process."""
    def register(fn: Callable[[J], Any]) -> Callable[[J], Any]:
        assert kind not in HANDLERS, f"two handlers for {kind.__name__}"
        HANDLERS[kind] = fn
        return fn
    return register


@handles(IngestUpload)
def _ingest(job: IngestUpload) -> tuple[bool, dict]:
    return ingest_upload(job.path, job.content_type, job.limits, job.root, job.owner, job.may_share)


@handles(StoreImage)
def _store_image(job: StoreImage) -> tuple[str, bool, dict, bytes | None]:
    return store_image(job.root, job.pixels, job.as_png, job.owner)


def _pid() -> int:
    return os.getpid()


def _run(job: CpuJob) -> tuple:
    """In a pool process: ("ok", result) or ("error", the ShadeplayError's fields)."""
    try:
        return "ok", HANDLERS[type(job)](job)
    except ShadeplayError as exc:
        return "error", (exc.type, exc.message, exc.status, exc.loc, exc.errors, exc.headers)
    except MemoryError:
        return "error", ("too_large", "the upload needs more memory to decode than a CPU worker may use "
                         "(SHADEPLAY_RENDER_MEMORY_MB); send a smaller file", 413, ["file"], None, {})


class CpuPool:
    def __init__(self, workers: int, queue: int, metrics: Metrics | None = None, memory_mb: int | None = None,
                 log_format: str = "json", log_level: str = "INFO") -> None:
        self.workers, self.queue = workers, queue
        self.metrics = metrics or Metrics()
        self._init_args = (memory_mb, log_format, log_level)
        self._executor: ProcessPoolExecutor | None = None
        self._ready: asyncio.Future | None = None  # the executor's processes started
        self.admitted = 0  # running + waiting: counted until the job's process is done with it
        self.replaced = 0  # executors replaced after a process died
        self._job_s = 0.2  # moving average of one job, for Retry-After

    def start(self) -> None:
        """The processes start on a thread, not here: spawning one writes its start-up data
        to a pipe that the child reads only once its interpreter runs (a 0.5 s stall of
        the loop, measured, had the first job started them)."""
        self._executor = self._new()

    def _new(self) -> ProcessPoolExecutor:
        executor = ProcessPoolExecutor(self.workers, mp_context=_MP, initializer=_init, initargs=self._init_args)
        self._ready = asyncio.ensure_future(asyncio.to_thread(self._warm, executor))
        return executor

    def _warm(self, executor: ProcessPoolExecutor) -> None:
        # One job per process to be: the executor spawns a process for a job that finds none idle.
        for future in [executor.submit(_pid) for _ in range(self.workers)]:
            try:
                future.result(timeout=120)
            except Exception:  # broken or shut down meanwhile: the jobs will say so
                return

    @property
    def pids(self) -> list[int]:
        executor = self._executor
        procs = getattr(executor, "_processes", None) or {}  # no public accessor in 3.11
        return [p.pid for p in list(procs.values()) if p.is_alive()]

    def _busy(self) -> ShadeplayError:
        self.metrics.rejected.labels("cpu_busy").inc()
        retry = max(1, round(self.admitted / self.workers * self._job_s + 0.5))
        return ShadeplayError(
            "busy",
            f"all {self.workers} CPU workers are busy and {self.admitted - self.workers} jobs are waiting "
            f"(the limits are SHADEPLAY_CPU_WORKERS={self.workers} and SHADEPLAY_CPU_QUEUE={self.queue}); retry shortly",
            status=503, headers={"Retry-After": str(retry)})

    def _lost(self, executor: ProcessPoolExecutor) -> ShadeplayError:
        if executor is self._executor:  # the first job to see it replaces it
            log.error("a CPU worker process died; replacing the pool's processes")
            self.replaced += 1
            self.metrics.worker_restarts.labels("cpu_crash").inc()
            self._executor = self._new()
            executor.shutdown(wait=False, cancel_futures=True)
        return ShadeplayError("worker_lost", "the CPU worker handling this request died (not because of what was sent); "
                              "it has been replaced: retry", status=503, headers={"Retry-After": "1"})

    async def run(self, job: CpuJob) -> Any:
        """The job's result, computed on a pool process; its ShadeplayError raised here."""
        if self._executor is None:
            raise ShadeplayError("not_ready", "the service is starting or stopping", status=503, headers={"Retry-After": "1"})
        if self.admitted >= self.workers + self.queue:
            raise self._busy()
        # Counted from here until the process is done with the job, not until this coroutine
        # is: a request that is cancelled (a client gone, a deadline) frees no slot still working.
        self.admitted += 1
        t0 = time.perf_counter()
        try:
            if not self._ready.done():
                await asyncio.shield(self._ready)
            executor = self._executor
            if executor is None:
                raise ShadeplayError("not_ready", "the service is stopping", status=503, headers={"Retry-After": "1"})
            future: Future = executor.submit(_run, job)
        except BrokenProcessPool:
            self._done(t0)
            raise self._lost(executor) from None
        except RuntimeError:  # shut down meanwhile
            self._done(t0)
            raise ShadeplayError("not_ready", "the service is stopping", status=503, headers={"Retry-After": "1"}) from None
        except BaseException:
            self._done(t0)
            raise
        loop = asyncio.get_running_loop()
        future.add_done_callback(lambda _: loop.call_soon_threadsafe(self._done, t0))
        try:
            kind, value = await asyncio.wrap_future(future)
        except BrokenProcessPool:
            raise self._lost(executor) from None
        if kind == "error":
            etype, message, status, loc, errors, headers = value
            raise ShadeplayError(etype, message, status=status, loc=loc, errors=errors, headers=headers)
        return value

    def _done(self, t0: float) -> None:
        self.admitted -= 1
        self._job_s = 0.8 * self._job_s + 0.2 * (time.perf_counter() - t0)

    async def close(self, timeout_s: float = 10.0) -> None:
        """Let running jobs finish (for at most ``timeout_s``), then stop the processes."""
        executor, self._executor = self._executor, None
        if executor is None:
            return
        procs = list((getattr(executor, "_processes", None) or {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        deadline = time.monotonic() + timeout_s
        for p in procs:
            await asyncio.to_thread(p.join, max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                await asyncio.to_thread(p.join, 5)


def memory_mb(settings) -> int | None:
    """The CPU workers' RLIMIT_AS: a render process's share of memory (they decode what the
    render processes will hold), or none where the kernel would not honour it."""
    return settings.render_memory_limit_mb() if hasattr(os, "sysconf") else None
