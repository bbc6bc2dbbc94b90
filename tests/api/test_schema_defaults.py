"""GET /v1/schema: the scene's JSON Schema unchanged, and under "x-shadeplay" the defaults the
server owns (physical models, their 1/d² attenuation, the conventions), as the models give them."""

from __future__ import annotations

from server.api import models as M
from server.scene.parse import parse_scene, resolve_lights
from server.scene.schema import PHYSICAL_MODELS, Scene, conventions_of


def test_schema_carries_the_server_defaults(client):
    body = client.get("/v1/schema").json()
    extension = body.pop("x-shadeplay")
    assert body == Scene.model_json_schema()
    assert extension == {
        "physical_models": ["normalized_phong", "normalized_blinn_phong", "ggx"],
        "physical_default_attenuation": {"constant": 0.0, "linear": 0.0, "quadratic": 1.0},
        "conventions": {"specular_gate": True, "attenuate_ambient": False, "clamp_attenuation": True},
    }
    assert extension["physical_models"] == list(PHYSICAL_MODELS)
    M.SceneSchema.model_validate({**body, "x-shadeplay": extension})


def test_the_defaults_are_what_a_scene_gets(client):
    """The served defaults are the ones parsing applies: a physical model's point light
    without attenuation gets 1/d², a scene without conventions gets these."""
    extension = client.get("/v1/schema").json()["x-shadeplay"]
    for model in extension["physical_models"]:
        scene = parse_scene({"lighting": model, "lights": [{"type": "point", "position": [0, 2, 2]}]})
        assert resolve_lights(scene)[0].attenuation.model_dump() == extension["physical_default_attenuation"], model
    assert conventions_of(Scene()).model_dump() == extension["conventions"]


def test_the_openapi_documents_the_extension(client):
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    ref = schemas["SceneSchema"]["properties"]["x-shadeplay"]
    assert ref == {"$ref": "#/components/schemas/ServerDefaults"}
    assert set(schemas["ServerDefaults"]["properties"]) == {"physical_models", "physical_default_attenuation", "conventions"}
    assert schemas["SceneSchema"]["required"] == ["x-shadeplay"]
