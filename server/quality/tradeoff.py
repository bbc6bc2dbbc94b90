"""The speed–accuracy trade of one scene, measured (docs/tradeoff.md).

A sweep renders the scene at every combination of the knobs' values, each ``repeats``
times on one renderer (one render process), and compares each with the float64 reference:
the scene's analytic sphere, each pixel the average over 4×4 points of its area, so that
antialiasing counts.  Time is the median of the repeats' render time (draw + readback +
PNG encode, as a render request spends it, without the queue).  The Pareto frontier is
the settings no other setting beats on both time and RMSE.

This module is the web side: the knobs, a request checked into a plan (the web process
checks it against its limits and assets) and the frontier.  The plan is measured on a
render process (server/render/tradeoff.py: measure).
"""

from __future__ import annotations

import itertools
from typing import Any

from server.errors import ShadeplayError, invalid, is_int

# Each knob: the scene fields it sets.  "tessellation" is the sphere's subdivisions;
# "bake" N > 0 bakes the lighting into an N² map first (docs/bake.md) and times the
# render of the baked scene, 0 renders the lighting live.
KNOBS = ("msaa", "supersample", "tessellation", "shading", "precision", "environment", "bake")
DEFAULT_KNOBS: dict[str, list] = {
    "msaa": [0, 4],
    "supersample": [1, 2],
    "tessellation": [1, 3, 5],
    "shading": ["flat", "gouraud", "phong"],
    "precision": ["rgba8", "rgba32f"],
}
# With a glossy environment (or GGX's image-based lighting): a mip lookup (the split sum for
# GGX), or Monte Carlo with N samples, at fewer other settings (each Monte Carlo render costs
# N lookups per pixel, 2N for GGX).
DEFAULT_GLOSSY_KNOBS: dict[str, list] = {
    "msaa": [0, 4], "tessellation": [3, 5], "environment": ["prefiltered", 16, 64, 256],
}
MAX_POINTS = 96
# A sweep renders up to 96 × 10 times and the reference casts 16 rays a pixel: bounded.
MAX_PIXELS = 256 * 256
MAX_SWEEP_SAMPLES = 256
MAX_SWEEP_BAKE = 1024
MAX_REPEATS = 9
AREA_SAMPLES = 4  # the reference's points per pixel along each axis
# GGX's image-based lighting in the reference: Monte Carlo directions per point and term; with
# 4×4 points a pixel averages 1024 of each (docs/tradeoff.md).
IBL_REFERENCE_SAMPLES = 64


def check_request(body: Any, parse) -> dict:
    """{"scene": {...}, "knobs": {...}?, "repeats": 3?} -> a checked plan (422 otherwise).
    ``parse`` validates a scene dict (server.scene.parse.parse_scene with the limits)."""
    if not isinstance(body, dict):
        raise invalid([], "a tradeoff request is a JSON object")
    unknown = set(body) - {"scene", "knobs", "repeats"}
    if unknown:
        raise invalid([sorted(unknown)[0]], f"unknown field {sorted(unknown)[0]!r}")
    scene_dict = body.get("scene", {})
    scene = parse(scene_dict, ("scene",))
    if scene.width * scene.height > MAX_PIXELS:
        raise invalid(["scene", "width"], f"a sweep renders at most {MAX_PIXELS} pixels (256²); this scene has {scene.width * scene.height}")
    if getattr(scene.mesh, "primitive", None) != "sphere" or scene.shader is not None:
        raise invalid(["scene", "mesh"], "the trade is measured against the analytic float64 sphere: give a sphere mesh and no shader")
    if scene.material.diffuse_map or scene.material.normal_map or scene.material.bump_map:
        raise invalid(["scene", "material"], "textured scenes have no analytic reference here; leave the maps out")
    env = scene.environment
    if env is not None and env.cubemap != "builtin:sky":
        raise invalid(["scene", "environment", "cubemap"], "the reference knows the environment builtin:sky only (as a function)")
    repeats = body.get("repeats", 3)
    if not is_int(repeats) or not 1 <= repeats <= MAX_REPEATS:
        raise invalid(["repeats"], f"repeats must be an integer from 1 to {MAX_REPEATS}")
    knobs = body.get("knobs")
    glossy = env is not None and env.reflect is not None and (env.reflect.roughness > 0 or scene.lighting == "ggx")
    if knobs is None:
        knobs = dict(DEFAULT_GLOSSY_KNOBS if glossy else DEFAULT_KNOBS)
    if not isinstance(knobs, dict):
        raise invalid(["knobs"], "knobs is an object of knob -> list of values")
    for name, values in knobs.items():
        if name not in KNOBS:
            raise invalid(["knobs", name], f"unknown knob {name!r}; known: {', '.join(KNOBS)}")
        if not isinstance(values, list) or not values or len(values) > 16:
            raise invalid(["knobs", name], "a knob takes a list of 1 to 16 values")
        if name == "environment" and any(v != "prefiltered" and not (is_int(v) and 1 <= v <= MAX_SWEEP_SAMPLES) for v in values):
            raise invalid(["knobs", name], f'environment values are "prefiltered" or a sample count from 1 to {MAX_SWEEP_SAMPLES}')
        if name == "bake" and any(not (is_int(v) and (v == 0 or 16 <= v <= MAX_SWEEP_BAKE)) for v in values):
            raise invalid(["knobs", name], f"bake values are 0 (live lighting) or a map side from 16 to {MAX_SWEEP_BAKE}")
    count = 1
    for values in knobs.values():
        count *= len(values)
    if count > MAX_POINTS:
        raise invalid(["knobs"], f"the knobs make {count} settings, over the limit of {MAX_POINTS}")
    points = []
    for combo in itertools.product(*knobs.values()):
        settings = dict(zip(knobs.keys(), combo))
        patched = apply(scene_dict, settings)
        try:
            parse(patched, ("knobs",))
        except ShadeplayError as exc:
            raise invalid(["knobs"], f"the setting {settings} gives an invalid scene: {exc.message}") from None
        points.append({"settings": settings, "scene": patched})
    return {"scene": scene_dict, "points": points, "repeats": repeats}


def apply(scene_dict: dict, settings: dict) -> dict:
    """The scene with a setting's knobs written into its fields."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in scene_dict.items()}
    quality = dict(out.get("quality", {}))
    for name, value in settings.items():
        if name in ("msaa", "shading"):
            out[name] = value
        elif name in ("supersample", "precision"):
            quality[name] = value
        elif name == "tessellation":
            out["mesh"] = {"primitive": "sphere", "subdivisions": value}
        elif name == "bake":
            pass  # measure() bakes the scene as the other knobs leave it
        elif name == "environment":
            if value == "prefiltered":
                quality["environment"] = "prefiltered"
            else:
                quality.update(environment="monte_carlo", environment_samples=int(value))
    if quality:
        out["quality"] = quality
    return out


def pareto(points: list[dict], x: str = "time_ms", y: str = "rmse") -> list[int]:
    """Indices of the points no other point beats on both x and y (ties kept), by x."""
    order = sorted(range(len(points)), key=lambda i: (points[i][x], points[i][y]))
    frontier, best = [], float("inf")
    for i in order:
        if points[i][y] < best:
            frontier.append(i)
            best = points[i][y]
    return frontier
