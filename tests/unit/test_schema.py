"""The scene contract: defaults, canonical form, and every rejection with its loc."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from server.errors import ShadeplayError
from server.scene.parse import canonical_json, loads, parse_scene, scene_hash
from server.scene.presets import MATERIAL_PRESETS
from server.scene.schema import PointLight, Scene
from tests.rejections import REJECTIONS


def _parse(body):
    return parse_scene(loads(body) if isinstance(body, str) else body)


def test_defaults_are_the_lectures_blinn_phong_sphere():
    s = parse_scene({})
    assert s.mesh.primitive == "sphere" and s.mesh.subdivisions == 5
    assert s.material.diffuse == (0.5, 0.2, 0.7) and s.material.specular == (0.7, 0.7, 0.7)
    assert s.material.shininess == 200 and s.material.ambient == (0, 0, 0)
    assert s.lighting == "blinn_phong" and s.shading == "phong" and s.space == "eye"
    assert isinstance(s.lights[0], PointLight) and s.lights[0].position == (100, 100, 100)
    assert (s.width, s.height, s.msaa) == (512, 512, 4) and s.background == (0.1, 0.1, 0.1)
    assert s.camera.eye == (0, 0, 3) and s.camera.fov_y_deg == 45


@pytest.mark.parametrize("name, body, loc", REJECTIONS, ids=[r[0] for r in REJECTIONS])
def test_rejected_with_loc(name, body, loc):
    with pytest.raises(ShadeplayError) as info:
        _parse(body)
    err = info.value
    assert err.status == 422 and err.type == "validation_error"
    assert err.loc == loc, (err.loc, err.message)
    # The message names the field, so a student knows where to look.
    assert ".".join(str(p) for p in loc) in err.message


def test_limits_come_from_settings():
    from server.config import Settings

    small = Settings(max_width=64, max_height=32, max_lights=2)
    with pytest.raises(ShadeplayError) as info:
        parse_scene({"width": 65}, small)
    assert "limit of 64" in info.value.message
    with pytest.raises(ShadeplayError) as info:
        parse_scene({"lights": [{"type": "point"}] * 3}, small)
    assert info.value.loc == ["lights"] and "limit of 2" in info.value.message
    assert parse_scene({"width": 64, "height": 32}, small).width == 64


def test_invalid_json_and_non_objects():
    for body, kind in [("{", "invalid_json"), ("[1, 2]", "validation_error"), ('"x"', "validation_error")]:
        with pytest.raises(ShadeplayError) as info:
            _parse(body)
        assert info.value.type == kind and info.value.status == 422
    with pytest.raises(ShadeplayError) as info:
        _parse("[" * 100000 + "]" * 100000)
    assert info.value.type == "invalid_json"


def test_preset_resolves_and_overrides():
    s = parse_scene({"material": {"preset": "bronze", "shininess": 10}})
    bronze = MATERIAL_PRESETS["bronze"]
    assert s.material.preset is None
    assert s.material.diffuse == bronze["diffuse"] and s.material.specular == bronze["specular"]
    assert s.material.shininess == 10
    plain = parse_scene({"material": {k: v for k, v in bronze.items() if k != "source"} | {"shininess": 10}})
    assert canonical_json(s) == canonical_json(plain) and scene_hash(s) == scene_hash(plain)


def test_lecture_presets_present_with_sources():
    for name in ("aluminium", "bronze", "chrome", "stainless_steel", "gold", "plastic", "rubber"):
        assert name in MATERIAL_PRESETS and MATERIAL_PRESETS[name]["source"]
        parse_scene({"material": {"preset": name}})


def test_canonical_json_is_stable_and_fills_defaults():
    a = parse_scene({"width": 100})
    b = parse_scene(json.loads(canonical_json(a)))
    assert canonical_json(a) == canonical_json(b)
    assert '"subdivisions":5' in canonical_json(a)


def test_schema_cli_prints_the_json_schema():
    out = subprocess.run([sys.executable, "-m", "server", "schema"], capture_output=True, text=True, check=True)
    schema = json.loads(out.stdout)
    assert schema == Scene.model_json_schema()
    light_union = schema["properties"]["lights"]["items"]
    assert light_union["discriminator"]["propertyName"] == "type"
    assert schema["additionalProperties"] is False
