"""Print the measured error of each lighting model × light type against the float64
reference, for the same scenes the tests use (tests/gpu/test_lighting_models.py).

    .venv/bin/python bench/accuracy.py
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from server.gpu.renderer import Renderer  # noqa: E402
from server.reference import reference_image  # noqa: E402
from tests.gpu.test_lighting_models import LIGHTS, MATERIAL, SIZE, _cone_edge  # noqa: E402
from tests.support import errors_255, interior, scene  # noqa: E402


def main() -> None:
    r = Renderer()
    print(f"| lighting | lights | max /255 | RMS /255 | pixels |  ({r.info['renderer']}, {SIZE}², subdivisions 5)")
    print("|---|---|---:|---:|---:|")
    for lighting in ("lambert", "phong", "blinn_phong"):
        for kind, lights in LIGHTS.items():
            s = scene(lighting=lighting, lights=lights, material=MATERIAL, width=SIZE, height=SIZE)
            res = r.render(s)
            ref = reference_image(s)
            mask = interior(ref.mask, res.coverage) & ~_cone_edge(ref, lights)
            worst, rms = errors_255(res.pixels, ref.quantized(), mask)
            print(f"| {lighting} | {kind} | {worst:.0f} | {rms:.3f} | {int(mask.sum())} |")


if __name__ == "__main__":
    main()
