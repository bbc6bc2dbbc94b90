"""Programs are compiled once per FeatureKey per context."""

from __future__ import annotations

import numpy as np

from server.gpu.renderer import Renderer
from tests.support import scene


def test_second_render_of_a_key_compiles_nothing():
    r = Renderer()  # its own context and cache
    first = r.render(scene(lights=[{"type": "directional"}], width=64, height=64))
    assert first.compiled and r.programs.compiles == 1
    # Same key, other uniforms: colours, light direction, size, material preset.
    second = r.render(
        scene(
            lights=[{"type": "directional", "direction": [1, -2, 0], "diffuse": [1, 0, 0]}],
            material={"preset": "gold"},
            width=96,
            height=80,
        )
    )
    assert not second.compiled
    assert r.programs.compiles == 1 and r.programs.hits == 1 and len(r.programs) == 1
    # The cached program really drew the new uniforms: red light on gold differs from before.
    assert second.pixels.shape == (80, 96, 3) and not np.array_equal(first.pixels[:64, :64], second.pixels[:64, :64])
    third = r.render(scene(lights=[{"type": "directional"}, {"type": "point"}], width=64, height=64))
    assert third.compiled and r.programs.compiles == 2


def test_caches_are_per_context():
    a, b = Renderer(), Renderer()
    s = scene(width=32, height=32)
    assert a.render(s).compiled and b.render(s).compiled
    assert not a.render(s).compiled
