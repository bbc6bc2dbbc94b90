"""The uber-shader of the comparison in docs/benchmarks.md draws what the composed
programs draw, so the comparison measures only how the features are chosen."""

from __future__ import annotations

import numpy as np
import pytest

from bench.scenes import FEATURES
from server.gpu.renderer import Renderer
from server.scene.parse import parse_scene
from server.shading.features import FeatureKey
from server.shading.uber import UBER, program_footprint


@pytest.fixture(scope="module")
def uber_renderer(assets):
    return Renderer(assets=assets, uber=True)


# Textures each scene really samples: the composed program's units.
UNITS = {"cel + outline": 1, "diffuse map": 1, "normal + env map": 2, "glossy env (prefiltered)": 1, "unlit (a baked map)": 1}


@pytest.mark.parametrize("name", list(FEATURES))
def test_uber_renders_the_same_pixels(name, renderer, uber_renderer, assets):
    scene = parse_scene(FEATURES[name] | {"width": 96, "height": 96}, assets=assets)
    composed = renderer.render(scene).pixels.astype(int)
    uber = uber_renderer.render(scene).pixels.astype(int)
    # Measured on llvmpipe: identical (0 of 255) for every scene; 1 allows a driver to
    # contract the branch-selected code differently.
    assert np.abs(composed - uber).max() <= 1
    assert (composed != uber).mean() < 0.001

    mine = program_footprint(renderer.programs.get(FeatureKey.of(scene))[0])
    everything = program_footprint(uber_renderer.programs.get(UBER)[0])
    assert mine["texture_units"] == UNITS.get(name, 0)
    assert everything["texture_units"] == 4
    assert mine["active_uniforms"] * 5 < everything["active_uniforms"]


def test_uber_rejects_student_stages(uber_renderer, assets):
    scene = parse_scene({"width": 8, "height": 8, "shader": {"fragment": "out vec4 c; void main() { c = vec4(1); }"}})
    with pytest.raises(ValueError, match="student"):
        uber_renderer.render(scene)
