"""The body of one render process: it owns an EGL context and answers jobs over a pipe.

Messages in:  ("render", scene, debug | None, format | None) · ("grade", pair) · ("tradeoff", plan)
              · ("bake", scene_dict, size) · ("info",) · ("stop",)
Messages out: ("ready", gl_info) once, then per job
              ("ok", image_bytes, meta) · ("ok", answer) · ("ok", pixels, meta) · ("info", gl_info)
              · ("error", type, message, errors, loc)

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

    return grade_pair(lambda scene: renderer.render(_scene(scene)).pixels, assets, pair)


def _answer(conn: Connection, log: logging.Logger, kind: str, job, timed: bool = False) -> None:
    """Send job()'s reply; the project error as ("error", type, message, errors, loc), and
    anything else as an internal error, logged here (the web process sees no traceback).
    ``timed``: the reply ends in a meta dict, which gets the job's own time, ``job_ms``."""
    t0 = time.perf_counter()
    try:
        reply = job()
        if timed:
            reply[-1]["job_ms"] = (time.perf_counter() - t0) * 1e3
        conn.send(reply)
    except ShadeplayError as exc:
        conn.send(("error", exc.type, exc.message, exc.errors, exc.loc))
    except Exception:
        log.error("%s failed:\n%s", kind, traceback.format_exc())
        conn.send(("error", "internal_error", "the render process failed; see the service log"))


def worker_main(conn: Connection, config: dict | None = None) -> None:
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
        config = config or {}
        assets = Assets(AssetStore(config["asset_dir"])) if config.get("asset_dir") else None
        renderer = Renderer(assets=assets)
    except Exception as exc:  # no EGL here: say so and end, the pool reports it
        conn.send(("failed", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", renderer.info))
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return  # the web process went away
        kind = message[0]
        if kind == "stop":
            return
        if kind == "info":
            conn.send(("info", dict(renderer.info, resources=renderer.resources(), rss_bytes=_rss_bytes())))
        elif kind == "tradeoff":
            _answer(conn, log, kind, lambda: ("ok", _tradeoff(renderer, message[1], assets)))
        elif kind == "bake":
            _answer(conn, log, kind, lambda: ("ok", *_bake(renderer, message[1], message[2])))
        elif kind == "render":
            debug = message[2] if len(message) > 2 else None
            if debug:
                # Test-only hooks; the web process sends them only when SHADEPLAY_TEST_HOOKS is on.
                if debug.get("crash"):
                    os.kill(os.getpid(), signal.SIGKILL)
                if debug.get("sleep_s"):
                    time.sleep(float(debug["sleep_s"]))
            fmt = message[3] if len(message) > 3 else None
            _answer(conn, log, kind, lambda: ("ok", *render_job(renderer, message[1], fmt)), timed=True)
        elif kind == "grade":
            _answer(conn, log, kind, lambda: ("ok", _grade(renderer, assets, message[1])))
        else:
            conn.send(("error", "internal_error", f"unknown job {kind!r}"))
