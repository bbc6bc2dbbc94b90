"""The body of one render process: it owns an EGL context and answers jobs over a pipe.

Messages in:  ("render", scene, debug | None, format | None) · ("grade", pair) · ("tradeoff", plan)
              · ("bake", scene_dict, size) · ("info",) · ("ping",) · ("stop",)
Messages out: ("ready", gl_info) once, then per job
              ("ok", image_bytes, meta) · ("ok", answer) · ("ok", pixels, meta) · ("info", gl_info)
              · ("pong",) · ("error", type, message, errors, loc, {"replace": bool})

``config`` (from the pool): ``asset_dir``, ``gpu_cache_mb``, and ``memory_limit_mb``, this process's memory
limit, set as its RLIMIT_DATA before anything else loads (_limit_memory).  A job that runs
out of it (MemoryError, or an allocation the GL driver could not make) is answered
``render_memory_exceeded`` with ``replace`` set: the pool replaces this process.  After any
failed job the process renders a probe scene and compares it with the probe's first pixels;
if they differ (or the probe fails) the reply asks to be replaced too, so a job never
leaves a process other than it found it.

A render's ``scene`` is the web process's validated :class:`Scene` itself (pickled by the
pipe: unpickling a pydantic model does not validate it again; measured, the two cost the
same ~30 µs, but a scene is validated once, with the configured limits, in one place); a
dict is validated here (the queue worker's path, server/jobs/tasks.py).  ``format`` is
``{"type": "png" | "webp" | "jpeg", "quality": int | None}`` (server/encode.py); the
image is encoded here, so only its bytes cross the pipe.  Every reply's meta carries
``job_ms``, the time from the message to the reply, so that the web process can tell the
pipe's cost from the job's (Server-Timing ``ipc``).

The render process never parses HTTP; the web process never touches GL.
"""

from __future__ import annotations

import logging
import os
import signal
import time
import traceback
from multiprocessing.connection import Connection

from server.errors import ShadeplayError

MiB = 1024 * 1024
# Rendered after a failed job, compared with its first pixels (the warm-up's scene: its
# program is always cached; measured 9.7 ms median on the loaded 2-core machine).
PROBE_SCENE = {"width": 16, "height": 16, "msaa": 0}
# What a GL driver's failed allocation looks like from moderngl: llvmpipe leaves the
# framebuffer's storage unallocated (measured at 4096² × supersample 2 × MSAA 4 under a
# 1500 MiB limit: "the framebuffer is not complete (INCOMPLETE_ATTACHMENT)").
_GL_ALLOCATION_FAILED = ("INCOMPLETE_ATTACHMENT", "OUT_OF_MEMORY", "out of memory")


def memory_exceeded(limit_mb: int | None) -> ShadeplayError:
    """The 422 for a job that needed more than a render process's memory limit."""
    limit = f"the limit of {limit_mb} MiB per render process (SHADEPLAY_RENDER_MEMORY_MB={limit_mb})" \
        if limit_mb else "the memory this render process could get"
    return ShadeplayError(
        "render_memory_exceeded",
        f"the render needed more memory than {limit}: lower width and height, quality.supersample or "
        "msaa, or simplify the shader",
    )


def _limit_memory(limit_mb: int | None) -> None:
    """This process's memory limit, enforced by the kernel: an allocation past it fails.

    RLIMIT_DATA, not RLIMIT_AS (measured on a warm render process, llvmpipe, 2 cores: VSZ
    1.0 GB for 0.22 GB RSS and 0.34 GB VmData; with LP_NUM_THREADS=16, VSZ 1.9 GB, VmData
    0.57 GB, RSS the same): the address space counts what LLVM, the libraries (0.24 GB)
    and glibc's per-thread malloc arenas reserve without using, and grows with the cores,
    so a limit on it would refuse ordinary renders on a big machine and say nothing about
    memory.  RLIMIT_DATA (Linux 4.7+) counts private writable mappings, heap and anonymous
    mmap alike: what a render, the compiler and numpy allocate.  Shared mappings (a GPU
    driver's device memory) are not counted; the pool's watchdog on RSS covers the rest."""
    if not limit_mb:
        return
    import resource

    limit = limit_mb * MiB
    resource.setrlimit(resource.RLIMIT_DATA, (limit, limit))  # hard too: nothing here may raise it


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

    def _render(self, renderer):
        from server.scene.schema import Scene

        return renderer.render(Scene.model_validate(PROBE_SCENE)).pixels

    def capture(self, renderer) -> None:
        if self.pixels is None:
            self.pixels = self._render(renderer)

    def sound(self, renderer, log: logging.Logger) -> bool:
        import numpy as np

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


def _rss_bytes() -> int | None:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return None


def _tradeoff(renderer, plan: dict, assets) -> dict:
    from server.quality.tradeoff import measure
    from server.scene.parse import canonical
    from server.scene.schema import Scene

    # The web process checked the plan against its limits and assets; here it is only rebuilt.
    return measure(renderer, plan, lambda d, prefix=(): canonical(Scene.model_validate(d)))


def _bake(renderer, scene_dict: dict, size: int) -> tuple:
    from server.gpu.bake import bake
    from server.scene.schema import Scene

    result = bake(renderer, Scene.model_validate(scene_dict), size)
    meta = {"coverage": result.coverage, "uv_area": result.uv_area, "timings_ms": result.timings_ms}
    return result.pixels, meta


def _scene(scene):
    from server.scene.schema import Scene

    return scene if isinstance(scene, Scene) else Scene.model_validate(scene)


def render_job(renderer, scene, fmt: dict | None = None) -> tuple:
    """A scene (a validated Scene, or its dict) -> (image bytes, meta); PNG unless ``fmt``."""
    from server.encode import encode_image
    from server.worker.render_warnings import render_warnings

    scene = _scene(scene)
    result = renderer.render(scene)
    t = time.perf_counter()
    body = encode_image(result, scene.quality.png_bits, fmt)
    timings = dict(result.timings_ms, encode=(time.perf_counter() - t) * 1e3)
    meta = {
        "timings_ms": timings,
        "compiled": result.compiled,
        "key": result.key.to_dict(),
        "samples": result.samples,
        "faces": result.face_count,
        "pixels_per_triangle": round(result.pixels_per_triangle, 3),
        "warnings": render_warnings(result),
        "programs_compiled": renderer.programs.compiles,
        "program_hits": renderer.programs.hits,
    }
    return body, meta


def _grade(renderer, assets, pair: dict) -> dict:
    from server.quality.grading import grade_pair

    if (pair.get("debug") or {}).get("crash"):  # test-only hook: grading sends it only with SHADEPLAY_TEST_HOOKS
        os.kill(os.getpid(), signal.SIGKILL)
    return grade_pair(lambda scene: renderer.render(_scene(scene)).pixels, assets, pair)


class _Context:
    """What every job of this process shares."""

    def __init__(self, conn: Connection, log: logging.Logger, renderer, limit_mb: int | None) -> None:
        self.conn, self.log, self.renderer, self.limit_mb = conn, log, renderer, limit_mb
        self.probe = _Probe()


def _answer(cx: _Context, kind: str, job, timed: bool = False) -> None:
    """Send job()'s reply; the project error as ("error", type, message, errors, loc, status),
    an allocation refused as render_memory_exceeded, and anything else as an internal
    error, logged here (the web process sees no traceback).  ``timed``: the reply ends in a
    meta dict, which gets the job's own time, ``job_ms``."""
    t0 = time.perf_counter()
    try:
        reply = job()
        if cx.renderer.ctx.error == "GL_OUT_OF_MEMORY":  # an allocation refused without an exception
            raise MemoryError("GL_OUT_OF_MEMORY")
        if timed:
            reply[-1]["job_ms"] = (time.perf_counter() - t0) * 1e3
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
        if kind == "render":
            cx.probe.capture(cx.renderer)  # the probe's pixels, once, from a process that renders
        return
    # An allocation refused midway may have left anything half made: always a fresh process
    # then (a target refused before allocating, server/gpu/limits.py, is no such case).
    replace = refused or not cx.probe.sound(cx.renderer, cx.log)
    cx.conn.send(("error", error.type, error.message, error.errors, error.loc, {"replace": replace}))


RENDER_NICENESS = 5  # the CPU pool's processes (server/worker/cpu.py) run at 10


def worker_main(conn: Connection, config: dict | None = None) -> None:
    config = config or {}
    _limit_memory(config.get("memory_limit_mb"))  # first: everything loads under it
    # Below the web process: when renders take every core, the event loop still gets one
    # at once (/livez and the queue answer while a heavy render runs); alone, a render
    # runs as fast as before.
    os.nice(RENDER_NICENESS)
    # Imported here so that the web process, which imports this module to spawn it,
    # never loads the GL stack.
    from server.assets.library import Assets
    from server.assets.store import AssetStore
    from server.gpu.renderer import Renderer

    log = logging.getLogger("shadeplay.worker")
    # FLIP (flip_evaluator) runs on OpenMP: one thread here, since grading runs pairs in
    # parallel across the render processes; its default (a thread per core, spinning while
    # it waits) measured 1.9× slower per FLIP on this loaded 2-core machine (334 against
    # 180 ms at 256²).  Read when the library loads, on a grade's first comparison.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        assets = Assets(AssetStore(config["asset_dir"])) if config.get("asset_dir") else None
        # The GPU cache's bound and the memory a target may take: the pool's, else the settings'.
        mib = {k: config[k] * MiB if config.get(k) else None for k in ("gpu_cache_mb", "memory_limit_mb")}
        renderer = Renderer(assets=assets, cache_bytes=mib["gpu_cache_mb"], memory_bytes=mib["memory_limit_mb"])
    except Exception as exc:  # no EGL here (or no memory for it): say so and end, the pool reports it
        conn.send(("failed", f"{type(exc).__name__}: {exc}"))
        return
    cx = _Context(conn, log, renderer, config.get("memory_limit_mb"))
    conn.send(("ready", renderer.info))
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return  # the web process went away
        kind = message[0]
        if kind == "stop":
            return
        if kind == "ping":
            conn.send(("pong",))
        elif kind == "info":
            conn.send(("info", dict(renderer.info, resources=renderer.resources(), rss_bytes=_rss_bytes())))
        elif kind == "tradeoff":
            _answer(cx, kind, lambda: ("ok", _tradeoff(renderer, message[1], assets)))
        elif kind == "bake":
            _answer(cx, kind, lambda: ("ok", *_bake(renderer, message[1], message[2])))
        elif kind == "render":
            debug = message[2] if len(message) > 2 else None
            if debug:
                # Test-only hooks; the web process sends them only when SHADEPLAY_TEST_HOOKS is on.
                # "crash": True dies on every attempt, N on the first N (the pool adds "attempt").
                crash = debug.get("crash")
                if crash is True or (crash and debug.get("attempt", 1) <= crash):
                    os.kill(os.getpid(), signal.SIGKILL)
                if debug.get("sleep_s"):
                    time.sleep(float(debug["sleep_s"]))
            fmt = message[3] if len(message) > 3 else None
            _answer(cx, kind, lambda: ("ok", *render_job(renderer, message[1], fmt)), timed=True)
        elif kind == "grade":
            _answer(cx, kind, lambda: ("ok", _grade(renderer, assets, message[1])))
        else:
            conn.send(("error", "internal_error", f"unknown job {kind!r}"))
