"""A shader interface error's machine-readable `fix`: fields to merge into the request's
`shader` (a dialect that declares the names), which the playground applies with one click.
Applied as the API says, the shader renders the model its tutorial teaches."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from server.api.models import Error
from server.app import create_app
from server.config import Settings
from server.encode import decode_png
from server.reference import reference_image
from tests.shader_corpus import CORRECT
from tests.support import errors_255, interior

SIZE = {"width": 96, "height": 96}


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    d = tmp_path_factory.mktemp("fixes")
    with TestClient(create_app(Settings(workers=1, asset_dir=str(d / "assets"), jobs_db=str(d / "jobs.sqlite3")))) as c:
        yield c


def test_a_learnopengl_shader_without_its_dialect_gets_the_fix_and_applying_it_renders_the_lecture(api):
    student, builtin = CORRECT["learnopengl/basic_lighting"]
    shader = {"fragment": student["shader"]["fragment"]}  # the dialect left out
    body = {**SIZE, "material": student["material"], "lights": student["lights"], "shader": shader}
    r = api.post("/v1/render", json=body)
    assert r.status_code == 422, r.text
    answer = r.json()
    assert answer["type"] == "shader_interface_error"
    Error.model_validate(answer)  # the documented model holds the new field
    names = {e["name"]: e for e in answer["errors"]}
    assert set(names) == {"Normal", "FragPos", "lightPos", "viewPos", "lightColor", "objectColor"}
    for e in names.values():
        assert e["fix"] == {"dialect": "learnopengl"}, e
        assert '"dialect": "learnopengl"' in e["suggestion"]  # the words say what the fix does
    fixes = {tuple(sorted(e["fix"].items())) for e in answer["errors"]}
    assert len(fixes) == 1

    # Applied as documented: merged into the request's shader.
    applied = {**body, "shader": {**shader, **answer["errors"][0]["fix"]}}
    r = api.post("/v1/render", json=applied)
    assert r.status_code == 200, r.text
    image = decode_png(r.content)
    # Against the float64 reference of the model the chapter is (Phong, no gate, its
    # ambient and specular strengths folded into the material: tests/shader_corpus).
    # Measured on llvmpipe: max 0.57/255, RMS 0.29/255 over the sphere's interior (96²).
    ref = reference_image({**SIZE, **builtin})
    mask = interior(ref.mask)
    assert mask.sum() > 1500 and image[mask].mean() > 40  # a lit sphere, not a blank
    worst, rms = errors_255(image, ref.color * 255, mask)
    assert worst <= 1.0 and rms <= 0.5, (worst, rms)


def test_a_name_no_dialect_declares_gets_no_fix(api):
    frag = ("#version 410 core\nuniform vec3 u_lightColour;\nuniform vec3 lightPos;\nout vec4 c;\n"
            "void main() { c = vec4(u_lightColour + lightPos, 1.0); }\n")
    r = api.post("/v1/render", json={**SIZE, "shader": {"fragment": frag}})
    assert r.status_code == 422, r.text
    names = {e["name"]: e for e in r.json()["errors"]}
    assert "fix" not in names["u_lightColour"], names["u_lightColour"]  # no dialect's word
    assert '"dialect"' not in names["u_lightColour"]["suggestion"]
    assert names["lightPos"]["fix"] == {"dialect": "learnopengl"}  # each entry its own


def test_the_fix_is_in_the_openapi_document(api):
    item = api.get("/openapi.json").json()["components"]["schemas"]["ShaderErrorItem"]
    assert item["properties"]["fix"]["type"] == "object"
    assert "fix" not in item.get("required", [])
