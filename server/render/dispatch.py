"""One handler per job type (server/protocol.py), for a render process and a queue worker.

:func:`run` looks a job's type up in :data:`HANDLERS` and runs its handler on a renderer;
a handler registers with ``@handles(JobType)``.  Errors are raised as they are: a render
process turns them into ``Failed`` replies (server/render/process.py), a queue worker into
a failed task.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable, TypeVar

from server.encode import encode_image
from server.gpu.bake import bake
from server.gpu.renderer import Renderer
from server.protocol import (
    Bake, BakeResult, GradePair, Info, Job, Ping, Pong, Render, RenderResult, TradeoffReference, TradeoffSetting,
)
from server.render.grading import grade_pair
from server.render.tradeoff import measure_reference, measure_setting
from server.render.warnings import render_warnings
from server.scene.parse import canonical
from server.scene.schema import Scene

J = TypeVar("J", bound=Job)
Handler = Callable[[Renderer, Any], Any]
HANDLERS: dict[type[Job], Handler] = {}


def handles(kind: type[J]) -> Callable[[Callable[[Renderer, J], Any]], Callable[[Renderer, J], Any]]:
    """Registers the decorated function as the handler of ``kind``."""
    def register(fn: Callable[[Renderer, J], Any]) -> Callable[[Renderer, J], Any]:
        assert kind not in HANDLERS, f"two handlers for {kind.__name__}"
        HANDLERS[kind] = fn
        return fn
    return register


def run(renderer: Renderer, job: Job) -> Any:
    """The job's result, computed on ``renderer`` (KeyError: no handler for its type)."""
    return HANDLERS[type(job)](renderer, job)


def render_job(renderer: Renderer, scene: Scene | dict, fmt: dict | None = None) -> tuple[bytes, dict]:
    """A scene (a validated Scene, or its dict) -> (image bytes, meta); PNG unless ``fmt``."""
    scene = scene if isinstance(scene, Scene) else Scene.model_validate(scene)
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


@handles(Render)
def _render(renderer: Renderer, job: Render) -> RenderResult:
    return RenderResult(*render_job(renderer, job.scene, job.format))


@handles(GradePair)
def _grade(renderer: Renderer, job: GradePair) -> dict:
    return grade_pair(lambda scene: renderer.render(scene).pixels, renderer.assets, job)


def _rebuild(d: dict, prefix=()) -> dict:
    # The web process checked the plan against its limits and assets; here it is only rebuilt.
    return canonical(Scene.model_validate(d))


@handles(TradeoffReference)
def _tradeoff_reference(renderer: Renderer, job: TradeoffReference) -> tuple:
    return measure_reference(job.plan, _rebuild)


@handles(TradeoffSetting)
def _tradeoff_setting(renderer: Renderer, job: TradeoffSetting) -> dict:
    return measure_setting(renderer, job.point, job.truth, job.repeats, _rebuild)


@handles(Bake)
def _bake(renderer: Renderer, job: Bake) -> BakeResult:
    result = bake(renderer, job.scene, job.size)
    return BakeResult(result.pixels, result.coverage, result.uv_area, result.timings_ms)


@handles(Info)
def _info(renderer: Renderer, job: Info) -> dict:
    return dict(renderer.info, resources=renderer.resources(), rss_bytes=_rss_bytes())


@handles(Ping)
def _ping(renderer: Renderer, job: Ping) -> Pong:
    return Pong()


def _rss_bytes() -> int | None:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return None
