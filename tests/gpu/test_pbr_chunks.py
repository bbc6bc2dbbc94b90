"""The chunks of the output transform, image-based lighting and falloff forms
(shaders/chunks/pbr/): each is used by some scene's program (tests/unit/test_compose.py holds
shaders/chunks/*.glsl to the same rule), and each program they make compiles."""

from __future__ import annotations

import pytest

from server.shading.compose import program_source, shader_dir
from server.shading.features import FeatureKey, PrefilterKey, skybox_key
from tests.support import scene

ENV = {"cubemap": "builtin:sky", "skybox": True, "reflect": {}}
LIGHTS = [{"type": "point", "falloff": {"form": "windowed", "range": 300}}, {"type": "spot", "falloff": {"form": "decay"}},
          {"type": "directional"}]


def _scenes():
    for shading in ("flat", "gouraud", "phong"):
        for transform in ("none", "srgb", "aces"):
            yield scene(lighting="ggx", shading=shading, lights=LIGHTS, environment=ENV, output={"transform": transform, "exposure": 1})
    for mode in ("prefiltered", "monte_carlo"):
        yield scene(lighting="ggx", environment=ENV, quality={"environment": mode})
        yield scene(lighting="ggx", environment=ENV, quality={"environment": mode}, output={"transform": "srgb"})


def test_every_pbr_chunk_is_used_by_some_key():
    used = set()
    for s in _scenes():
        for key in (FeatureKey.of(s), skybox_key(s)):
            for stage in program_source(key):
                used.update(stage.sources)
    on_disk = {f"chunks/pbr/{p.name}" for p in (shader_dir() / "chunks" / "pbr").glob("*.glsl")}
    assert on_disk <= used, on_disk - used


@pytest.mark.parametrize("index", range(len(list(_scenes()))))
def test_the_programs_compile(renderer, index):
    s = list(_scenes())[index]
    with renderer.ctx:  # another test's renderer may hold the current context
        for key in (FeatureKey.of(s), skybox_key(s), PrefilterKey()):
            program, _ = renderer.programs.get(key)
            assert program is not None
