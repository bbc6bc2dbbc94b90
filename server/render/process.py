"""The body of one render process: it owns an EGL context and answers jobs over a pipe.

Spawned by the pool through server/worker/launch.py (which sets the memory limit and the
priority first), it sends ``Ready(gl_info)`` (or ``StartFailed``), then answers each job of
server/protocol.py, run by its handler (server/render/dispatch.py), with ``Done(result,
job_ms)`` or ``Failed`` until ``Stop``.

``config`` (from the pool): ``asset_dir``, ``gpu_cache_mb``, and ``memory_limit_mb``, this
process's memory limit (its RLIMIT_DATA).  A job that runs out of it (MemoryError, or an
allocation the GL driver could not make) is answered ``render_memory_exceeded`` with
``replace`` set: the pool replaces this process.  After any failed job the process
renders a probe scene and compares it with the probe's first pixels; if they differ (or
the probe fails) the reply asks to be replaced too, so a job never leaves a process other
than it found it.

The render process never parses HTTP; the web process never touches GL.
"""

from __future__ import annotations

import logging
import os
import signal
import time
import traceback
from multiprocessing.connection import Connection

import numpy as np

from server.assets.library import Assets
from server.assets.store import AssetStore
from server.errors import ShadeplayError
from server.gpu.renderer import Renderer
from server.protocol import Done, Failed, GradePair, Job, MiB, Ready, Render, StartFailed, Stop, memory_exceeded
from server.render.dispatch import run
from server.scene.schema import Scene

# Rendered after a failed job, compared with its first pixels (the warm-up's scene: its
# program is always cached; measured 9.7 ms median on the loaded 2-core machine).
PROBE_SCENE = {"width": 16, "height": 16, "msaa": 0}
# What a GL driver's failed allocation looks like from moderngl: llvmpipe leaves the
# framebuffer's storage unallocated (measured at 4096² × supersample 2 × MSAA 4 under a
# 1500 MiB limit: "the framebuffer is not complete (INCOMPLETE_ATTACHMENT)").
_GL_ALLOCATION_FAILED = ("INCOMPLETE_ATTACHMENT", "OUT_OF_MEMORY", "out of memory")


def _out_of_memory(exc: BaseException) -> bool:
    """An exception that is an allocation refused: Python's or numpy's MemoryError, or the GL
    driver's (moderngl reports it as an incomplete framebuffer or GL_OUT_OF_MEMORY)."""
    if isinstance(exc, MemoryError):
        return True
    return type(exc).__module__.endswith("moderngl") and any(s in str(exc) for s in _GL_ALLOCATION_FAILED)


class _Probe:
    """Whether the renderer still draws what it drew at first (checked after a failed job)."""

    def __init__(self) -> None:
        self.pixels = None

    def _render(self, renderer: Renderer) -> np.ndarray:
        return renderer.render(Scene.model_validate(PROBE_SCENE)).pixels

    def capture(self, renderer: Renderer) -> None:
        if self.pixels is None:
            self.pixels = self._render(renderer)

    def sound(self, renderer: Renderer, log: logging.Logger) -> bool:
        try:
            if self.pixels is None:
                self.capture(renderer)
                return True
            same = np.array_equal(self._render(renderer), self.pixels)
        except Exception:
            log.error("the probe render failed after a failed job:\n%s", traceback.format_exc())
            return False
        if not same:
            log.error("the probe render differs after a failed job: this process will be replaced")
        return same


class _Context:
    """What every job of this process shares."""

    def __init__(self, conn: Connection, log: logging.Logger, renderer: Renderer, limit_mb: int | None) -> None:
        self.conn, self.log, self.renderer, self.limit_mb = conn, log, renderer, limit_mb
        self.probe = _Probe()


def _test_hooks(job: Job) -> None:
    """Test-only hooks; the web process sends them only when SHADEPLAY_TEST_HOOKS is on.  A
    render's "crash": True dies on every attempt, N on the first N (the pool adds
    "attempt"); "sleep_s" sleeps first.  A grade pair's "crash" dies; its "sleep_s" sleeps first."""
    debug = getattr(job, "debug", None)
    if not debug:
        return
    crash = debug.get("crash")
    if isinstance(job, GradePair):
        if crash:
            os.kill(os.getpid(), signal.SIGKILL)
        if debug.get("sleep_s"):
            time.sleep(float(debug["sleep_s"]))
        return
    if crash is True or (crash and debug.get("attempt", 1) <= crash):
        os.kill(os.getpid(), signal.SIGKILL)
    if debug.get("sleep_s"):
        time.sleep(float(debug["sleep_s"]))


def _answer(cx: _Context, job: Job) -> None:
    """Send the job's ``Done``; the project error as ``Failed``, an allocation refused as
    render_memory_exceeded, and anything else as an internal error, logged here (the web
    process sees no traceback)."""
    kind = type(job).__name__.lower()
    t0 = time.perf_counter()
    try:
        result = run(cx.renderer, job)
        if cx.renderer.ctx.error == "GL_OUT_OF_MEMORY":  # an allocation refused without an exception
            raise MemoryError("GL_OUT_OF_MEMORY")
        reply = Done(result, (time.perf_counter() - t0) * 1e3)
    except ShadeplayError as exc:
        error, refused = exc.with_traceback(None), False  # its frames hold the failed job's arrays
    except Exception as exc:  # MemoryError included: it is an Exception
        refused = _out_of_memory(exc)
        if refused:
            cx.log.warning("%s ran out of memory (%s: %s)", kind, type(exc).__name__, exc)
            error = memory_exceeded(cx.limit_mb)
        else:
            cx.log.error("%s failed:\n%s", kind, traceback.format_exc())
            error = ShadeplayError("internal_error", "the render process failed; see the service log")
    else:
        cx.conn.send(reply)
        if isinstance(job, Render):
            cx.probe.capture(cx.renderer)  # the probe's pixels, once, from a process that renders
        return
    # An allocation refused midway may have left anything half made: always a fresh process
    # then (a target refused before allocating, server/gpu/limits.py, is no such case).
    replace = refused or not cx.probe.sound(cx.renderer, cx.log)
    cx.conn.send(Failed(error.type, error.message, error.errors, error.loc, replace))


def serve(conn: Connection, config: dict) -> None:
    """Make the renderer, say ``Ready``, then answer jobs until ``Stop`` or the pipe closes."""
    log = logging.getLogger("shadeplay.worker")
    try:
        assets = Assets(AssetStore(config["asset_dir"])) if config.get("asset_dir") else None
        # The GPU cache's bound and the memory a target may take: the pool's, else the settings'.
        mib = {k: config[k] * MiB if config.get(k) else None for k in ("gpu_cache_mb", "memory_limit_mb")}
        renderer = Renderer(assets=assets, cache_bytes=mib["gpu_cache_mb"], memory_bytes=mib["memory_limit_mb"])
    except Exception as exc:  # no EGL here (or no memory for it): say so and end, the pool reports it
        conn.send(StartFailed(f"{type(exc).__name__}: {exc}"))
        return
    cx = _Context(conn, log, renderer, config.get("memory_limit_mb"))
    conn.send(Ready(renderer.info))
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return  # the web process went away
        if isinstance(job, Stop):
            return
        _test_hooks(job)
        _answer(cx, job)
