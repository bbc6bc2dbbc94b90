"""The trade-off's render side: a checked plan (server/quality/requests.py: TradeoffRequest.plan)
measured, each setting against the float64 reference (docs/tradeoff.md): the reference and
each setting are jobs of their own (server/protocol.py: TradeoffReference, TradeoffSetting),
so that a sweep takes turns with other identities' work.

A "bake" knob bakes on the renderer's GPU side (server/gpu/bake.py, which stores nothing);
the map is stored here, through the renderer's Assets (:func:`keep_baked`), and handed to
the GPU resources under its asset id, as /v1/bake stores it on the API side.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from server.assets import builtin
from server.assets.store import content_id, image_asset
from server.gpu.bake import bake
from server.gpu.renderer import Renderer
from server.quality.metrics import flip_mean
from server.quality.tradeoff import AREA_SAMPLES, IBL_REFERENCE_SAMPLES, answer
from server.reference import reference_image
from server.reference.ibl import cubemap_radiance
from server.scene.baked import baked_scene
from server.scene.schema import Scene


def reference(scene: Scene) -> np.ndarray:
    """The float64 truth: the analytic sphere, averaged over AREA_SAMPLES² points per pixel,
    through the scene's output transform.  GGX's image-based lighting integrates the very
    texels of the cubemap (the split sum's error is then the approximation's, not the
    cubemap's resolution); the lecture's reflections read the sky's function."""
    k = AREA_SAMPLES
    big = scene.model_copy(update={"width": scene.width * k, "height": scene.height * k})
    env = scene.environment
    ibl = scene.lighting == "ggx" and env is not None and env.reflect is not None
    envs = {"builtin:sky": cubemap_radiance(builtin.sky()) if ibl else builtin.sky_radiance}
    color = reference_image(big, environments=envs, ibl_samples=IBL_REFERENCE_SAMPLES).color
    return color.reshape(scene.height, k, scene.width, k, 3).mean(axis=(1, 3))


def keep_baked(renderer: Renderer, pixels: np.ndarray) -> str:
    """A baked map as an image asset: stored through the renderer's Assets where it has
    them (so that a scene naming it renders anywhere), else only named by its content, and
    adopted by the renderer's GPU resources (no store read to draw it); returns the id."""
    assets = renderer.assets
    asset_id = assets.put_image(pixels)[0] if assets is not None else content_id("image", image_asset(pixels)[0])
    renderer.gpu.adopt_image(asset_id, pixels)
    return asset_id


def measure_reference(plan: dict, parse) -> tuple[np.ndarray, float]:
    """A checked plan's float64 truth (:func:`reference`) and the seconds it took."""
    t0 = time.perf_counter()
    truth = reference(parse(plan["scene"], ("scene",)))
    return truth, time.perf_counter() - t0


def measure_setting(renderer: Renderer, point: dict, truth: np.ndarray, repeats: int, parse) -> dict:
    """One setting of a checked plan (``{"settings", "scene"}``) on ``renderer``: baked first
    if it asks, warmed once, rendered ``repeats`` times back to back and compared with
    ``truth``; one entry of the answer's ``points``."""
    truth_8 = np.round(truth * 255.0).astype(np.uint8)
    scene = parse(point["scene"], ("knobs",))
    shown, bake_ms = point["scene"], None
    if point["settings"].get("bake"):
        # Baked once, before timing: the render then shows the map (a precomputation).
        t = time.perf_counter()
        baked = bake(renderer, scene, point["settings"]["bake"])
        bake_ms = round((time.perf_counter() - t) * 1e3, 3)
        shown = baked_scene(scene, keep_baked(renderer, baked.pixels))
        scene = parse(shown, ("knobs",))
    renderer.render(scene)  # warm: compile, upload; not timed
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        result = renderer.render(scene)
        result.png(scene.quality.png_bits)
        times.append((time.perf_counter() - t) * 1e3)
    d = np.abs(result.color.astype(np.float64) - truth) * 255.0
    return {
        "settings": point["settings"],
        "scene": shown,
        **({"bake_ms": bake_ms} if bake_ms is not None else {}),
        "time_ms": round(statistics.median(times), 3),
        "times_ms": [round(t, 3) for t in times],
        "rmse": round(float(np.sqrt(np.mean(d * d))), 4),
        "max_abs": round(float(d.max()), 3),
        "flip": round(flip_mean(truth_8, result.pixels), 6),
        "pixels_per_triangle": round(result.pixels_per_triangle, 3),
    }


def measure(renderer: Renderer, plan: dict, parse) -> dict:
    """Run a checked plan on ``renderer`` in one go (the CLI and the benches; the service
    sends its reference and each setting as jobs of their own): the JSON answer of /v1/tradeoff."""
    truth, reference_s = measure_reference(plan, parse)
    points = [measure_setting(renderer, point, truth, plan["repeats"], parse) for point in plan["points"]]
    return answer(points, reference_s, plan["repeats"], renderer.info.get("renderer"))
