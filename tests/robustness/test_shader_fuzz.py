"""No shader, however wrong, gets a 5xx: the corpus's shaders, mutated the ways students
break them (a line lost or doubled, a type changed, a name swapped, a stray declaration),
sent over HTTP in every dialect.  Each answer is a 200 PNG or a 422 of the shader kinds,
and the service keeps serving."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from server.app import create_app
from server.config import Settings
from server.scene.schema import DIALECTS
from tests.shader_corpus import CORRECT, INTERFACE_MISTAKES

SOURCES = sorted({(fields["shader"]["dialect"], fields["shader"]["fragment"], fields["shader"].get("vertex"))
                  for fields, _ in CORRECT.values()})
TYPES = ["float", "int", "bool", "vec2", "vec3", "vec4", "mat3", "mat4", "sampler2D", "samplerCube", "ivec3"]
NAMES = ["u_eye", "u_model", "u_material", "lightPos", "viewPos", "material", "light", "Light", "Material",
         "u_color", "u_lightColor", "modelMatrix", "normalMatrix", "u_point", "pointLights", "FragPos", "Normal",
         "v_normal", "v_position", "aPos", "a_position", "position", "VertexPosition", "MVP", "cameraPosition"]
KINDS = {"shader_compile_error", "shader_interface_error", "validation_error"}
RAGGED_FRAGMENT = "#version 330\nuniform mat2 u_m;\nout vec4 c;\nvoid main() { c = vec4(u_m[0][0]); }\n"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    with TestClient(create_app(Settings(workers=1, asset_dir=str(d / "a"), jobs_db=str(d / "j.db"), log_level="WARNING"))) as c:
        yield c


@st.composite
def mutated(draw):
    dialect, fragment, vertex = draw(st.sampled_from(SOURCES))
    stage = draw(st.sampled_from(["fragment", "vertex"] if vertex else ["fragment"]))
    src = fragment if stage == "fragment" else vertex
    lines = src.split("\n")
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        how = draw(st.sampled_from(["drop", "double", "retype", "rename", "declare", "array"]))
        if how == "drop":
            del lines[i]
        elif how == "double":
            lines.insert(i, lines[i])
        elif how == "retype":
            lines[i] = re.sub(r"\b(float|vec[234]|mat[34]|int|sampler2D)\b", draw(st.sampled_from(TYPES)), lines[i], count=1)
        elif how == "rename":
            lines[i] = re.sub(r"\b[A-Za-z_]\w*\b(?=\s*[;,)\[.])", draw(st.sampled_from(NAMES)), lines[i], count=1)
        elif how == "declare":
            storage = draw(st.sampled_from(["uniform", "in", "out", "attribute", "varying"]))
            lines.insert(max(i, 1), f"{storage} {draw(st.sampled_from(TYPES))} {draw(st.sampled_from(NAMES))};")
        else:
            lines[i] = re.sub(r"\[(\d+)\]|\b(\w+);", lambda m: "[64]" if m.group(1) else f"{m.group(2)}[3];", lines[i], count=1)
    shader = {"dialect": draw(st.sampled_from([dialect, dialect, *DIALECTS])), "fragment": fragment}
    if vertex:
        shader["vertex"] = vertex
    shader[stage] = "\n".join(lines)
    return shader


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(shader=mutated())
# The issue's own cases: a uniform of another type than the interface's (once a 502).
@example(shader=INTERFACE_MISTAKES["learnopengl/light_color_vec4"][0]["shader"])
@example(shader=INTERFACE_MISTAKES["glsl_cookbook/position_vec3"][0]["shader"])
# A ragged matrix among the shader's own uniforms (once a 502), and a string there (once
# answered with the validator's internal names).
@example(shader={"fragment": RAGGED_FRAGMENT, "uniforms": {"u_m": [[1, 0], [0, 1, 0]]}})
@example(shader={"fragment": RAGGED_FRAGMENT, "uniforms": {"u_m": [[1, 0, 0], [0, 1], [0, 0, 1]]}})
@example(shader={"fragment": RAGGED_FRAGMENT, "uniforms": {"u_m": "identity"}})
def test_no_shader_gets_a_5xx(client, shader):
    r = client.post("/v1/render", json={"width": 16, "height": 16, "msaa": 0, "shader": shader})
    assert r.status_code in (200, 422), (r.status_code, r.text[:500])
    if r.status_code == 422:
        body = r.json()
        assert body["type"] in KINDS, body
        assert body["message"] and "Traceback" not in body["message"] and "function-after" not in body["message"]


def test_the_service_still_serves_after_the_fuzz(client):
    r = client.post("/v1/render", json={"width": 16, "height": 16})
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
