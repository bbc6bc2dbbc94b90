"""Baking, measured (docs/bake.md):

    .venv/bin/python -m bench.bake [--repeats N] [--smoke]

1. What a bake costs and what it saves: for scenes of rising lighting cost, the bake's
   time per map size and the median render of the live and of the baked scene (256²).
2. How the error grows when the view or the light moves away from the bake: RMSE and max
   (1/255, interior pixels) against the float64 reference of the moved scene, with and
   without a specular term, from one 512² bake.

``--smoke``: one scene, one repeat, 64² views and 64² maps, two view angles.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time

import numpy as np

from bench import SMOKE_HELP
from server.assets.library import Assets
from server.assets.store import AssetStore
from server.encode import encode_png
from server.gpu.bake import bake
from server.gpu.renderer import Renderer
from server.reference import reference_image
from server.render.tradeoff import keep_baked
from server.scene.baked import baked_scene
from server.scene.parse import parse_scene
from support.measure import interior
from support.timing import median_ms

ASSETS = Assets(AssetStore(tempfile.mkdtemp(prefix="shadeplay-bench-")))
VIEW = {"width": 256, "height": 256}
THREE_LIGHTS = [
    {"type": "point", "position": [2, 3, 4]},
    {"type": "spot", "position": [-2, 2, 3], "direction": [0.6, -0.6, -1], "cutoff_deg": 35},
    {"type": "directional", "direction": [0, -1, -1], "diffuse": [0.3, 0.3, 0.3]},
]
GLOSSY = {"cubemap": "builtin:sky", "skybox": False, "reflect": {"strength": 0.5, "roughness": 0.4}}
COST_SCENES = {
    "Blinn-Phong, 1 point light": {},
    "3 lights (point, spot, directional)": {"lights": THREE_LIGHTS},
    "normal map + 3 lights": {"lights": THREE_LIGHTS, "material": {"normal_map": {"texture": "builtin:bricks-normal"}}},
    "glossy env, Monte Carlo 64": {"environment": GLOSSY, "quality": {"environment": "monte_carlo", "environment_samples": 64}},
}
SIZES = (256, 512, 1024, 2048)
SHOWN = 1024  # the map whose baked scene is timed
MOTION_MAP = 512
ANGLES = (0, 10, 20, 40, 90)


def timed_render(renderer, scene, repeats: int) -> float:
    return median_ms(lambda: encode_png(renderer.render(scene).pixels), repeats)


def cost_table(repeats: int, scenes: dict = COST_SCENES, frame: dict = VIEW, sizes=SIZES, shown_size=SHOWN) -> list[str]:
    r = Renderer(assets=ASSETS)
    lines = [f"| scene | live render ms | bake {' / '.join(f'{n}²' for n in sizes)} ms | baked render ms ({shown_size}² map) "
             "| live ÷ baked |", "|---|---:|---:|---:|---:|"]
    for name, fields in scenes.items():
        scene = parse_scene(frame | fields, assets=ASSETS)
        live = timed_render(r, scene, repeats)
        bakes, shown = [], None
        for size in sizes:
            t0 = time.perf_counter()
            result = bake(r, scene, size)
            bakes.append((time.perf_counter() - t0) * 1e3)
            if size == shown_size:
                shown = parse_scene(baked_scene(scene, keep_baked(r, result.pixels)), assets=ASSETS)
        baked = timed_render(r, shown, repeats)
        lines.append(f"| {name} | {live:.1f} | {' / '.join(f'{b:.0f}' for b in bakes)} | {baked:.1f} | {live / baked:.1f} |")
    return lines


def _orbit(deg: float) -> dict:
    t = math.radians(deg)
    return {"camera": {"eye": [3 * math.sin(t), 0.0, 3 * math.cos(t)]}}


def _light_turned(deg: float) -> dict:
    x, y, z = parse_scene({}).lights[0].position
    t = math.radians(deg)
    return {"lights": [{"type": "point", "position": [x * math.cos(t) + z * math.sin(t), y, -x * math.sin(t) + z * math.cos(t)]}]}


def motion_table(frame: dict = VIEW, map_size: int = MOTION_MAP, angles=ANGLES) -> list[str]:
    r = Renderer(assets=ASSETS)
    lines = ["| material | moved | by | RMSE baked | max baked | RMSE live |", "|---|---|---:|---:|---:|---:|"]
    for label, material in (("k_s 0.7 (default)", {}), ("k_s 0 (diffuse only)", {"material": {"specular": [0, 0, 0]}})):
        source = frame | material
        asset_id = keep_baked(r, bake(r, parse_scene(source, assets=ASSETS), map_size).pixels)
        for what, move in (("view", _orbit), ("light", _light_turned)):
            for deg in angles:
                if what == "light" and deg == 0:
                    continue
                view = parse_scene(source | move(deg), assets=ASSETS)
                ref = reference_image(view)
                live = r.render(view)
                mask = interior(ref.mask, live.coverage)
                truth = ref.quantized().astype(float)
                shown = r.render(parse_scene(baked_scene(view, asset_id), assets=ASSETS)).pixels.astype(float)
                d, e = (shown - truth)[mask], (live.pixels.astype(float) - truth)[mask]
                lines.append(f"| {label} | {what} | {deg}° | {np.sqrt(np.mean(d * d)):.2f} | {np.abs(d).max():.0f} | "
                             f"{np.sqrt(np.mean(e * e)):.2f} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    print(f"GL renderer: `{Renderer().info['renderer']}`\n")
    if args.smoke:
        small = {"width": 64, "height": 64}
        first = dict(list(COST_SCENES.items())[:1])
        print("\n".join(cost_table(1, first, small, sizes=(64,), shown_size=64)))
        print()
        print("\n".join(motion_table(small, map_size=64, angles=(0, 10))))
        return
    print("\n".join(cost_table(args.repeats)))
    print()
    print("\n".join(motion_table()))


if __name__ == "__main__":
    main()
