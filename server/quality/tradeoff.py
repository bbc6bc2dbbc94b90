"""The speed–accuracy trade of one scene, measured (docs/tradeoff.md).

A sweep renders the scene at every combination of the knobs' values, each setting
``repeats`` times back to back on one render process (each setting a job of its own, so
that a sweep takes turns with other identities' work), and compares each with the float64 reference:
the scene's analytic sphere, each pixel the average over 4×4 points of its area, so that
antialiasing counts.  Time is the median of the repeats' render time (draw + readback +
PNG encode, as a render request spends it, without the queue).  The Pareto frontier is
the settings no other setting beats on both time and RMSE.

This module holds the knobs, their defaults and limits, how a setting is written into the
scene, and the frontier.  A request is checked into a plan by its model
(server/quality/requests.py: TradeoffRequest, with the web process's limits and assets);
the plan is measured on a render process (server/render/tradeoff.py: measure).
"""

from __future__ import annotations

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


def default_knobs(scene) -> dict[str, list]:
    """The sweep of a request that names no knobs: the glossy one where the scene's
    environment is glossy (a rough reflection, or GGX's image-based lighting)."""
    env = scene.environment
    glossy = env is not None and env.reflect is not None and (env.reflect.roughness > 0 or scene.lighting == "ggx")
    return dict(DEFAULT_GLOSSY_KNOBS if glossy else DEFAULT_KNOBS)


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


def answer(points: list[dict], reference_s: float, repeats: int, renderer: str | None) -> dict:
    """The JSON answer of /v1/tradeoff from its measured points (in the plan's order), each
    marked on or off the frontier."""
    frontier = pareto(points)
    for i, p in enumerate(points):
        p["pareto"] = i in frontier
    return {
        "units": {"time_ms": "median ms over repeats (draw, readback, encode)", "rmse": "1/255", "max_abs": "1/255",
                  "flip": "mean FLIP of the 8-bit image vs the rounded reference"},
        "reference": {"kind": "analytic sphere, float64", "samples_per_pixel": AREA_SAMPLES**2,
                      "seconds": round(reference_s, 3)},
        "repeats": repeats,
        "renderer": renderer,
        "points": points,
        "frontier": frontier,
    }
