"""The interface check's own rules, beyond the corpus: binding by location, custom
uniforms, #version after comments, samplers a scene does not bind, the nothing-drawn
warning, and no 5xx for a mistyped interface uniform."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from server.errors import ShadeplayError
from server.reference import reference_image
from server.render.warnings import render_warnings
from tests.support import errors_255, interior, scene

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"
LECTURE_FRAG = (EXAMPLES / "blinn_phong.frag").read_text()

# The built-in Phong vertex stage with attribute names of one's own, bound by location.
BY_LOCATION = """#version 410 core
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
uniform mat4 u_model;
uniform mat3 u_normal_matrix;
uniform mat4 u_lighting_to_clip;
out vec3 v_position;
out vec3 v_normal;
void main() {
    vec4 P = u_model * vec4(aPos, 1.0);
    v_position = P.xyz;
    v_normal = u_normal_matrix * aNormal;
    gl_Position = u_lighting_to_clip * P;
}
"""


def _interface_error(renderer, **fields) -> ShadeplayError:
    with pytest.raises(ShadeplayError) as info:
        renderer.render(scene(width=16, height=16, **fields))
    assert info.value.type == "shader_interface_error" and info.value.status == 422, info.value.message
    return info.value


def test_attributes_bind_by_location(renderer):
    builtin = renderer.render(scene(width=64, height=64)).pixels
    student = renderer.render(scene(width=64, height=64, shader={"vertex": BY_LOCATION})).pixels
    assert np.array_equal(builtin, student)


def test_an_attribute_with_neither_name_nor_location_is_named(renderer):
    src = BY_LOCATION.replace("layout(location = 1) in vec3 aNormal;", "in vec3 aNormal;")
    err = _interface_error(renderer, shader={"vertex": src})
    assert err.errors[0]["name"] == "aNormal" and err.errors[0]["line"] == 3
    assert "LearnOpenGL" in err.errors[0]["suggestion"]


def test_version_after_a_header_comment(renderer):
    header = "// Assignment 3: Blinn-Phong\n// Student: A. N. Other\n/* course header */\n\n"
    builtin = renderer.render(scene(width=32, height=32)).pixels
    student = renderer.render(scene(width=32, height=32, shader={"fragment": header + LECTURE_FRAG})).pixels
    assert np.array_equal(builtin, student)
    with pytest.raises(ShadeplayError) as info:  # and its errors keep the student's lines
        renderer.render(scene(width=8, height=8, shader={"fragment": header + LECTURE_FRAG.replace("vec3 N =", "vec3 N = nope +")}))
    line = (header + LECTURE_FRAG).split("\n").index(next(l for l in LECTURE_FRAG.split("\n") if "vec3 N =" in l)) + 1
    assert info.value.errors[0]["line"] == line


def test_a_mistyped_interface_uniform_is_a_422_not_a_5xx(renderer):
    src = LECTURE_FRAG.replace("struct Material {\n    vec3 ambient;", "struct Material {\n    vec4 ambient;").replace(
        "u_material.ambient *", "u_material.ambient.rgb *")
    assert src != LECTURE_FRAG
    err = _interface_error(renderer, shader={"fragment": src})
    e = next(e for e in err.errors if e["name"] == "u_material.ambient")
    assert "vec3" in e["message"] and e["line"] == src.split("\n").index(next(l for l in src.split("\n") if "vec4 ambient" in l)) + 1


def test_custom_uniforms_are_written_and_checked(renderer):
    frag = "#version 410 core\nuniform vec3 tint;\nuniform mat2 m;\nuniform int k;\nout vec4 c;\nvoid main() { c = vec4(tint * m[0][1] * float(k), 1.0); }\n"
    pixels = renderer.render(scene(width=8, height=8, msaa=0, background=[0, 0, 0],
                                   shader={"fragment": frag, "uniforms": {"tint": [0.2, 0.1, 0.05], "m": [[1, 0], [2, 1]], "k": 2}})).pixels
    # m[0][1] is column 0, row 1 = the row-major [1][0] = 2: matrices are given as rows.
    assert tuple(pixels[4, 4]) == (204, 102, 51)
    err = _interface_error(renderer, shader={"fragment": frag, "uniforms": {"tint": [1, 2], "m": [[1, 0], [0, 1]], "k": 1}})
    assert err.loc == ["shader", "uniforms", "tint"] and "vec3" in err.message
    err = _interface_error(renderer, shader={"fragment": frag, "uniforms": {"tint": [1, 1, 1], "m": [[1, 0], [0, 1]], "k": 1.5}})
    assert err.loc == ["shader", "uniforms", "k"]
    err = _interface_error(renderer, shader={"fragment": frag, "uniforms": {"tint": [1, 1, 1], "m": [[1, 0], [0, 1]], "k": 1, "tnit": 1}})
    assert err.loc == ["shader", "uniforms", "tnit"] and "tint" in err.errors[0]["suggestion"]


def test_a_sampler_the_scene_does_not_bind(renderer):
    out = "layout(location = 0) out vec4 color;"
    frag = LECTURE_FRAG.replace(out, "uniform sampler2D u_diffuse_map;\nin vec2 v_uv;\n" + out).replace(
        "color = vec4(clamp", "color = texture(u_diffuse_map, v_uv) * vec4(clamp")
    assert frag != LECTURE_FRAG
    err = _interface_error(renderer, shader={"fragment": frag})
    assert {e["name"] for e in err.errors} >= {"u_diffuse_map"}
    assert "material.diffuse_map" in err.message
    ok = renderer.render(scene(width=16, height=16, shader={"fragment": frag}, material={"diffuse_map": "builtin:checker"}))
    assert ok.pixels.mean() > 5


def test_learnopengl_sampler_without_a_map_is_its_constant_colour(renderer):
    from tests.shader_corpus import source

    frag = source("learnopengl/lighting_maps.frag")
    fields = {"material": {"diffuse": [0.2, 0.6, 0.4], "specular": [0.5] * 3, "shininess": 64},
              "lights": [{"type": "point", "position": [1.2, 1.0, 2.0]}]}
    student = renderer.render(scene(width=64, height=64, shader={"fragment": frag, "dialect": "learnopengl"}, **fields))
    # Against the float64 reference of the model LearnOpenGL's chapter is (Phong, no gate):
    # the constant-colour samplers give k_d and k_s exactly.  Measured 0.70 max, 0.27 RMS.
    ref = reference_image(scene(width=64, height=64, lighting="phong", conventions={"specular_gate": False}, **fields))
    worst, rms = errors_255(student.pixels, ref.color * 255, interior(ref.mask, student.coverage))
    assert worst <= 1.0 and rms <= 0.6, (worst, rms)


def test_nothing_drawn_is_a_warning_not_a_triangle_count(renderer):
    src = BY_LOCATION.replace("gl_Position = u_lighting_to_clip * P;", "gl_Position = vec4(5.0, 5.0, 0.0, 1.0);")
    result = renderer.render(scene(width=16, height=16, shader={"vertex": src}))
    assert result.covered == 0.0
    assert render_warnings(result) == ["nothing was drawn: check gl_Position"]


def test_a_dialect_needs_the_fragment_stage():
    with pytest.raises(ShadeplayError) as info:
        scene(shader={"vertex": BY_LOCATION, "dialect": "learnopengl"})
    assert info.value.loc == ["shader"] and "fragment" in info.value.message


def test_a_uniform_block_is_named(renderer):
    frag = ("#version 410 core\n// the Cookbook's third edition, chapter 4\nin vec3 Position;\n"
            "uniform LightInfo {\n    vec4 LightPosition;\n    vec3 La;\n};\nout vec4 c;\n"
            "void main() { c = LightPosition + vec4(La, 1.0) + vec4(Position, 0.0); }\n")
    err = _interface_error(renderer, shader={"fragment": frag, "dialect": "glsl_cookbook"})
    e = next(e for e in err.errors if e["name"] == "LightInfo")
    assert e["line"] == 4 and "uniform struct" in e["suggestion"]


def test_a_light_slot_past_the_interface_is_named(renderer):
    src = LECTURE_FRAG.replace("uniform PointLight u_point[8];", "uniform PointLight u_point[12];").replace(
        "for (int i = 0; i < u_num_point_lights; ++i)", "for (int i = 0; i < 12; ++i)")
    assert src != LECTURE_FRAG
    err = _interface_error(renderer, shader={"fragment": src})
    e = next(e for e in err.errors if e["name"].startswith("u_point[8]"))
    assert "8 slots" in e["message"] and "u_point[8]" in e["suggestion"]


def test_three_js_prelude_keeps_the_students_line_numbers(renderer):
    """three.js's declarations go in after the student's #version: an error's line is still
    the student's own, with or without a #version (and a header comment before it)."""
    body = "varying vec3 vNormal;\nvoid main() {\n    gl_FragColor = vec4(vNormal * nope, 1.0);\n}\n"
    for head in ("", "// header\n#version 100\n", "#version 300 es\n"):
        src = head + (body.replace("varying", "in").replace("gl_FragColor", "o").replace("void main", "out vec4 o;\nvoid main")
                      if "300" in head else body)
        with pytest.raises(ShadeplayError) as info:
            renderer.render(scene(width=8, height=8, shader={"fragment": src, "dialect": "threejs"}))
        line = src.split("\n").index(next(l for l in src.split("\n") if "nope" in l)) + 1
        assert info.value.errors[0]["line"] == line, (head, info.value.errors)
        assert "nope" in info.value.errors[0]["message"]


_LOGL_HEAD = "#version 330 core\nout vec4 FragColor;\nin vec3 FragPos;\nin vec3 Normal;\n"
_LOGL_SPOT = _LOGL_HEAD + (
    "struct Light { vec3 position; vec3 direction; float cutOff; vec3 diffuse; };\nuniform Light light;\n"
    "void main() {\n    vec3 L = normalize(light.position - FragPos);\n"
    "    float theta = dot(L, normalize(-light.direction));\n"
    "    FragColor = vec4(light.diffuse * max(dot(normalize(Normal), L), 0.0) * (theta > light.cutOff ? 1.0 : 0.0), 1.0);\n}\n")
_LOGL_DIR = _LOGL_HEAD + (
    "struct DirLight { vec3 direction; vec3 diffuse; };\nuniform DirLight dirLight;\n"
    "void main() { FragColor = vec4(dirLight.diffuse * max(dot(normalize(Normal), -dirLight.direction), 0.0), 1.0); }\n")


def _interface_errors(renderer, **fields) -> dict[str, dict]:
    with pytest.raises(ShadeplayError) as info:
        renderer.render(scene(width=16, height=16, **fields))
    assert info.value.type == "shader_interface_error"
    return {e["name"]: e for e in info.value.errors}


def test_a_name_the_scene_cannot_fill_says_which_light_it_lacks(renderer):
    """Issue 28: a LearnOpenGL spot shader against a point light was told "`light.cutOff`
    ... did you mean `light.diffuse`?", and `dirLight.direction` "did you mean
    `light.position`?".  What the student needed: the first light is not a spot, and the
    scene has no directional light.  Following the advice renders."""
    point = [{"type": "point", "position": [1, 1, 2]}]
    got = _interface_errors(renderer, lights=point, shader={"fragment": _LOGL_SPOT, "dialect": "learnopengl"})
    for name in ("light.direction", "light.cutOff"):
        assert "first light (lights[0]), a point light here" in got[name]["message"], got[name]
        assert "make the first light a spot light" in got[name]["message"] and got[name]["suggestion"] is None
    spot = [{"type": "spot", "position": [0, 0, 3], "direction": [0, 0, -1], "cutoff_deg": 20}]
    assert renderer.render(scene(width=16, height=16, lights=spot, shader={"fragment": _LOGL_SPOT, "dialect": "learnopengl"})).covered > 0
    got = _interface_errors(renderer, lights=point, shader={"fragment": _LOGL_DIR, "dialect": "learnopengl"})
    for name in ("dirLight.direction", "dirLight.diffuse"):
        assert "from the scene's directional light, and the scene has none: add one to lights" in got[name]["message"]
        assert "did you mean" not in got[name]["message"]
    lights = point + [{"type": "directional", "direction": [-1, -1, -1]}]
    assert renderer.render(scene(width=16, height=16, lights=lights, shader={"fragment": _LOGL_DIR, "dialect": "learnopengl"})).covered > 0


def test_a_suggestion_is_a_name_of_the_same_type(renderer):
    """`u_lightColor` (vec3) was "did you mean `u_lighting_to_clip`?", a mat4.  A misspelt
    float field still gets its float."""
    frag = "#version 410 core\nin vec3 v_normal;\nuniform vec3 u_lightColor;\nout vec4 c;\nvoid main() { c = vec4(u_lightColor * v_normal, 1.0); }\n"
    got = _interface_errors(renderer, shader={"fragment": frag})["u_lightColor"]
    assert "u_lighting_to_clip" not in got["suggestion"] and 'shader.uniforms["u_lightColor"]' in got["suggestion"]
    frag = ("#version 410 core\nin vec3 v_normal;\nstruct SpotLight { vec3 position; float cos_cutof; };\nuniform SpotLight u_spot[8];\n"
            "out vec4 c;\nvoid main() { c = vec4(v_normal * u_spot[0].cos_cutof, 1.0); }\n")
    spot = [{"type": "spot", "position": [0, 0, 3], "direction": [0, 0, -1]}]
    got = _interface_errors(renderer, lights=spot, shader={"fragment": frag})["u_spot[0].cos_cutof"]
    assert got["suggestion"] == "did you mean `u_spot[0].cos_cutoff`?"
