"""What a mesh four times coarser changes, by pixels per triangle (docs/benchmarks.md,
"Pixels per triangle and what a coarser mesh changes"; issue 28).

    .venv/bin/python -m bench.coarsening [--sizes 128 256 512 1024] [--smoke]

The warning "N pixels per triangle, under 5: ... fewer triangles would look the same"
(server/render/warnings.py, the lecture's rule) claims that the next coarser mesh would
give the same image.  For the icosphere at levels 2…6 and each image size, the render at
level L against L+1 (4× the triangles) and against level 7: max abs (/255), the share of
pixels over 2/255, FLIP's mean (server/quality/flip.py); Blinn-Phong lighting, Phong and
Gouraud shading.  The in-process renderer, so no HTTP.
"""

from __future__ import annotations

import argparse
import os
import tempfile

import numpy as np

from bench import SMOKE_HELP


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512, 1024])
    ap.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = ap.parse_args()
    levels, finest = range(2, 7), 7
    if args.smoke:
        args.sizes, levels, finest = [32], range(2, 3), 3
    os.environ.setdefault("SHADEPLAY_ASSET_DIR", tempfile.mkdtemp(prefix="sp-coarsening-"))
    from server.assets.library import Assets
    from server.assets.store import AssetStore
    from server.gpu.renderer import Renderer
    from server.quality import flip
    from server.scene.parse import parse_scene

    renderer = Renderer(assets=Assets(AssetStore(os.environ["SHADEPLAY_ASSET_DIR"])))

    def render(level: int, size: int, shading: str):
        return renderer.render(parse_scene({"width": size, "height": size, "shading": shading, "lighting": "blinn_phong",
                                            "mesh": {"primitive": "sphere", "subdivisions": level}}))

    def diff(a, b) -> str:
        d = np.abs(a.pixels.astype(int) - b.pixels.astype(int))
        f = flip.mean(flip.error_map(flip.planes(b.pixels), flip.planes(a.pixels)))
        return f"{d.max()}, {100 * (d.max(axis=-1) > 2).mean():.2f} %, {f:.4f}"

    print("| shading | size | level | triangles | px/triangle | vs level+1: max abs, % > 2/255, FLIP | vs the finest: max, %, FLIP |")
    print("|---|---:|---:|---:|---:|---|---|")
    for shading in ("phong", "gouraud"):
        for size in args.sizes:
            images = {level: render(level, size, shading) for level in [*levels, levels[-1] + 1, finest]}
            for level in levels:
                a = images[level]
                print(f"| {shading} | {size} | {level} | {20 * 4**level} | {a.pixels_per_triangle:.2f} | "
                      f"{diff(a, images[level + 1])} | {diff(a, images[finest])} |", flush=True)


if __name__ == "__main__":
    main()
