"""Student shaders in each dialect, written for these tests in the tutorials' own words
and conventions: the correct ones (each with the built-in scene that should match it) and
the usual mistakes (each with what the service must say).  tests/gpu/test_shader_corpus.py
runs them all; docs/shader-interface.md lists the dialects' names.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
KD = [1.0, 0.5, 0.31]  # LearnOpenGL's coral objectColor


def source(path: str) -> str:
    return (HERE / path).read_text()


def shader(dialect: str, fragment: str, vertex: str | None = None, **extra) -> dict:
    out = {"dialect": dialect, "fragment": source(fragment), **extra}
    if vertex is not None:
        out["vertex"] = source(vertex)
    return out


_SPOT = {"type": "spot", "position": [0, 0, 3], "direction": [0, 0, -1], "cutoff_deg": 17.5,
         "inner_cutoff_deg": 12.5, "exponent": 0, "attenuation": {"constant": 1, "linear": 0.09, "quadratic": 0.032},
         "specular": [0, 0, 0]}
_POINTS = [
    {"type": "point", "position": [0.7, 0.2, 2.0], "ambient": [0.05] * 3, "diffuse": [0.8] * 3, "specular": [1] * 3,
     "attenuation": {"constant": 1, "linear": 0.09, "quadratic": 0.032}},
    {"type": "point", "position": [-2.3, -1.3, 1.0], "ambient": [0.05] * 3, "diffuse": [0.6, 0.2, 0.2], "specular": [1] * 3,
     "attenuation": {"constant": 1, "linear": 0.09, "quadratic": 0.032}},
]

# name -> (the scene with the student's shader, the built-in scene that must match it).
# Each pair differs only in what the convention or the tutorial's hard-coded numbers say.
CORRECT: dict[str, tuple[dict, dict]] = {
    "learnopengl/basic_lighting": (
        {"material": {"diffuse": KD}, "lights": [{"type": "point", "position": [1.2, 1.0, 2.0]}],
         "shader": shader("learnopengl", "learnopengl/basic_lighting.frag")},
        # ambient 0.1 · lightColor · objectColor, specular 0.5 · spec · lightColor · objectColor, n = 32
        {"material": {"ambient": [0.1 * c for c in KD], "diffuse": KD, "specular": [0.5 * c for c in KD], "shininess": 32},
         "lights": [{"type": "point", "position": [1.2, 1.0, 2.0], "ambient": [1, 1, 1]}],
         "lighting": "phong", "conventions": {"specular_gate": False}},
    ),
    "learnopengl/materials": (
        {"material": {"ambient": KD, "diffuse": KD, "specular": [0.5] * 3, "shininess": 32},
         "lights": [{"type": "point", "position": [1.2, 1.0, 2.0], "ambient": [0.2] * 3, "diffuse": [0.5] * 3}],
         "shader": shader("learnopengl", "learnopengl/materials.frag", "learnopengl/materials.vert")},
        {"material": {"ambient": KD, "diffuse": KD, "specular": [0.5] * 3, "shininess": 32},
         "lights": [{"type": "point", "position": [1.2, 1.0, 2.0], "ambient": [0.2] * 3, "diffuse": [0.5] * 3}],
         "lighting": "phong", "conventions": {"specular_gate": False}},
    ),
    "learnopengl/lighting_maps": (
        # The chapter's ambient reads the diffuse map; with no ambient light both agree.
        {"material": {"diffuse": [1, 1, 1], "diffuse_map": "builtin:checker", "specular": [0.5] * 3, "shininess": 64},
         "lights": [{"type": "point", "position": [1.2, 1.0, 2.0]}],
         "shader": shader("learnopengl", "learnopengl/lighting_maps.frag")},
        {"material": {"diffuse": [1, 1, 1], "diffuse_map": "builtin:checker", "specular": [0.5] * 3, "shininess": 64},
         "lights": [{"type": "point", "position": [1.2, 1.0, 2.0]}],
         "lighting": "phong", "conventions": {"specular_gate": False}},
    ),
    "learnopengl/multiple_lights": (
        {"material": {"ambient": KD, "diffuse": KD, "specular": [0.5] * 3, "shininess": 32},
         "lights": [{"type": "directional", "direction": [-0.2, -1.0, -0.3], "ambient": [0.05] * 3, "diffuse": [0.4] * 3,
                     "specular": [0.5] * 3}, *_POINTS],
         "shader": shader("learnopengl", "learnopengl/multiple_lights.frag")},
        # The chapter dims a point light's ambient by its attenuation; its material's ambient is k_d.
        {"material": {"ambient": KD, "diffuse": KD, "specular": [0.5] * 3, "shininess": 32},
         "lights": [{"type": "directional", "direction": [-0.2, -1.0, -0.3], "ambient": [0.05] * 3, "diffuse": [0.4] * 3,
                     "specular": [0.5] * 3}, *_POINTS],
         "lighting": "phong", "conventions": {"specular_gate": False, "attenuate_ambient": True}},
    ),
    "learnopengl/spotlight": (
        {"material": {"diffuse": KD}, "lights": [_SPOT], "shader": shader("learnopengl", "learnopengl/spotlight.frag")},
        {"material": {"diffuse": KD}, "lights": [_SPOT], "lighting": "lambert"},
    ),
    "learnopengl/advanced_lighting": (
        # Interface blocks between the stages; ambient 0.05 · colour, specular vec3(0.3), n = 32.
        {"material": {"diffuse": KD}, "lights": [{"type": "point", "position": [1.2, 1.0, 2.0]}],
         "shader": shader("learnopengl", "learnopengl/advanced_lighting.frag", "learnopengl/advanced_lighting.vert")},
        {"material": {"ambient": [0.05 * c for c in KD], "diffuse": KD, "specular": [0.3] * 3, "shininess": 32},
         "lights": [{"type": "point", "position": [1.2, 1.0, 2.0], "ambient": [1, 1, 1]}],
         "lighting": "blinn_phong", "conventions": {"specular_gate": False}},
    ),
    "glsl_cookbook/spot": (
        {"material": {"ambient": [0.1] * 3, "diffuse": [0.9, 0.5, 0.3], "specular": [0.8] * 3, "shininess": 100},
         "lights": [{"type": "spot", "position": [1, 1.5, 2.5], "direction": [-0.35, -0.5, -1], "cutoff_deg": 25,
                     "exponent": 5, "ambient": [0.2] * 3, "diffuse": [0.9] * 3, "specular": [0.9] * 3}],
         "shader": shader("glsl_cookbook", "glsl_cookbook/spot.frag")},
        {"material": {"ambient": [0.1] * 3, "diffuse": [0.9, 0.5, 0.3], "specular": [0.8] * 3, "shininess": 100},
         "lights": [{"type": "spot", "position": [1, 1.5, 2.5], "direction": [-0.35, -0.5, -1], "cutoff_deg": 25,
                     "exponent": 5, "ambient": [0.2] * 3, "diffuse": [0.9] * 3, "specular": [0.9] * 3}],
         "lighting": "blinn_phong"},
    ),
    "webgl/spot_light": (
        # The lesson's hard-edged cone; its highlight is white (k_s = I_s = 1).
        {"material": {"diffuse": [0.2, 1, 0.2], "specular": [1, 1, 1], "shininess": 60},
         "lights": [{"type": "spot", "position": [0.5, 1, 3], "direction": [-0.2, -0.3, -1], "cutoff_deg": 20, "exponent": 0}],
         "shader": shader("webgl", "webgl/spot_light.frag")},
        {"material": {"diffuse": [0.2, 1, 0.2], "specular": [1, 1, 1], "shininess": 60},
         "lights": [{"type": "spot", "position": [0.5, 1, 3], "direction": [-0.2, -0.3, -1], "cutoff_deg": 20, "exponent": 0}],
         "lighting": "blinn_phong"},
    ),
    "glsl_cookbook/ads_gouraud": (
        {"material": {"ambient": [0.1] * 3, "diffuse": [0.9, 0.5, 0.3], "specular": [0.8] * 3, "shininess": 100},
         "lights": [{"type": "point", "position": [5, 5, 2], "ambient": [0.4] * 3}],
         "shader": shader("glsl_cookbook", "glsl_cookbook/ads_gouraud.frag", "glsl_cookbook/ads_gouraud.vert")},
        {"material": {"ambient": [0.1] * 3, "diffuse": [0.9, 0.5, 0.3], "specular": [0.8] * 3, "shininess": 100},
         "lights": [{"type": "point", "position": [5, 5, 2], "ambient": [0.4] * 3}],
         "lighting": "phong", "shading": "gouraud"},
    ),
    "glsl_cookbook/toon": (
        # The recipe's scene: Kd (0.9, 0.5, 0.3), Ka 0.3·Kd, L 0.9, La 0.2; three levels, floored
        # (cel.quantize "floor"), on N·L itself (exponent 1) and without the lecture's gradient.
        {"material": {"ambient": [0.27, 0.15, 0.09], "diffuse": [0.9, 0.5, 0.3]},
         "lights": [{"type": "point", "position": [5, 5, 2], "ambient": [0.2] * 3, "diffuse": [0.9] * 3}],
         "shader": shader("glsl_cookbook", "glsl_cookbook/toon.frag")},
        {"material": {"ambient": [0.27, 0.15, 0.09], "diffuse": [0.9, 0.5, 0.3]},
         "lights": [{"type": "point", "position": [5, 5, 2], "ambient": [0.2] * 3, "diffuse": [0.9] * 3}],
         "lighting": "cel", "cel": {"bands": 3, "quantize": "floor", "exponent": 1, "gradient": False}},
    ),
    "glsl_cookbook/blinnphong": (
        # One intensity L for diffuse and specular: the scene's diffuse and specular are equal.
        {"material": {"ambient": [0.1] * 3, "diffuse": [0.9, 0.5, 0.3], "specular": [0.8] * 3, "shininess": 100},
         "lights": [{"type": "point", "position": [5, 5, 2], "ambient": [0.4] * 3, "diffuse": [0.9] * 3, "specular": [0.9] * 3}],
         "shader": shader("glsl_cookbook", "glsl_cookbook/blinnphong.frag")},
        {"material": {"ambient": [0.1] * 3, "diffuse": [0.9, 0.5, 0.3], "specular": [0.8] * 3, "shininess": 100},
         "lights": [{"type": "point", "position": [5, 5, 2], "ambient": [0.4] * 3, "diffuse": [0.9] * 3, "specular": [0.9] * 3}],
         "lighting": "blinn_phong"},
    ),
    "webgl/point_light": (
        {"material": {"diffuse": [0.2, 1, 0.2], "specular": [0.8] * 3, "shininess": 150},
         "lights": [{"type": "point", "position": [2, 3, 4], "diffuse": [1, 0.9, 0.8]}],
         "shader": shader("webgl", "webgl/point_light.frag")},
        {"material": {"diffuse": [0.2, 1, 0.2], "specular": [0.8] * 3, "shininess": 150},
         "lights": [{"type": "point", "position": [2, 3, 4], "diffuse": [1, 0.9, 0.8]}], "lighting": "blinn_phong"},
    ),
    "webgl/point_light_300es": (
        {"material": {"diffuse": [0.2, 1, 0.2], "specular": [0.8] * 3, "shininess": 150},
         "lights": [{"type": "point", "position": [2, 3, 4], "diffuse": [1, 0.9, 0.8]}],
         "shader": shader("webgl", "webgl/point_light_300es.frag")},
        {"material": {"diffuse": [0.2, 1, 0.2], "specular": [0.8] * 3, "shininess": 150},
         "lights": [{"type": "point", "position": [2, 3, 4], "diffuse": [1, 0.9, 0.8]}], "lighting": "blinn_phong"},
    ),
    "webgl/directional": (
        {"material": {"diffuse": [0.2, 1, 0.2]}, "lights": [{"type": "directional", "direction": [-0.5, -0.7, -1]}],
         "shader": shader("webgl", "webgl/directional.frag", "webgl/directional.vert")},
        {"material": {"diffuse": [0.2, 1, 0.2]}, "lights": [{"type": "directional", "direction": [-0.5, -0.7, -1]}],
         "lighting": "lambert"},
    ),
    "threejs/lambert": (
        # The default camera's view rotation is the identity: view space = world directions.
        {"material": {"diffuse": [0.8, 0.3, 0.3]}, "lights": [{"type": "directional", "direction": [-1, -1, -1]}],
         "shader": shader("threejs", "threejs/lambert.frag",
                          uniforms={"diffuseColor": [0.8, 0.3, 0.3], "lightDirection": [0.5773502691896258] * 3})},
        {"material": {"diffuse": [0.8, 0.3, 0.3]}, "lights": [{"type": "directional", "direction": [-1, -1, -1]}],
         "lighting": "lambert"},
    ),
    "threejs/world_point": (
        {"lights": [{"type": "point", "position": [3, 4, 5]}],
         "shader": shader("threejs", "threejs/world_point.frag", "threejs/world_point.vert",
                          uniforms={"lightPosition": [3, 4, 5], "diffuseColor": [0.5, 0.2, 0.7],
                                    "specularColor": [0.7, 0.7, 0.7], "shininess": 200})},
        {"lights": [{"type": "point", "position": [3, 4, 5]}], "lighting": "blinn_phong", "space": "world"},
    ),
}

# name -> (the scene, [(error name, student line, a piece of the suggestion)]).
INTERFACE_MISTAKES: dict[str, tuple[dict, list[tuple[str, int | None, str]]]] = {
    "learnopengl/light_position_name": (
        {"shader": shader("learnopengl", "learnopengl/mistake_light_position_name.frag")},
        [("lightPosition", 8, "lightPos")],
    ),
    "learnopengl/light_color_vec4": (
        {"shader": shader("learnopengl", "learnopengl/mistake_light_color_vec4.frag")},
        [("lightColor", 10, "vec3")],
    ),
    "learnopengl/varying_case": (
        {"shader": shader("learnopengl", "learnopengl/mistake_varying_case.frag")},
        [("fragPos", 6, "FragPos")],
    ),
    "learnopengl/without_its_dialect": (
        {"shader": shader("shadeplay", "learnopengl/basic_lighting.frag")},
        [("Normal", 5, '"dialect": "learnopengl"'), ("FragPos", 6, "v_position"), ("lightPos", 8, "learnopengl"),
         ("viewPos", 9, "u_eye"), ("lightColor", 10, "learnopengl"), ("objectColor", 11, "learnopengl")],
    ),
    "learnopengl/spot_uniforms_without_a_spot": (
        {"shader": shader("learnopengl", "learnopengl/spotlight.frag")},  # the default scene: one point light
        [("light.direction", 6, ""), ("light.cutOff", 7, ""), ("light.outerCutOff", 8, "")],
    ),
    "glsl_cookbook/position_vec3": (
        {"shader": shader("glsl_cookbook", "glsl_cookbook/ads_gouraud.frag", "glsl_cookbook/mistake_position_vec3.vert")},
        [("Light.Position", 9, "vec4")],
    ),
    "glsl_cookbook/unbound_attribute": (
        {"shader": shader("glsl_cookbook", "glsl_cookbook/ads_gouraud.frag", "glsl_cookbook/mistake_unbound_attribute.vert")},
        [("VertexNorm", 4, "VertexNormal")],
    ),
    "webgl/colour_spelling": (
        {"shader": shader("webgl", "webgl/mistake_colour_spelling.frag")},
        [("u_lightColour", 10, "u_lightColor")],
    ),
    "webgl/unwritten_varying": (
        {"shader": shader("webgl", "webgl/mistake_unwritten_varying.frag")},
        [("v_surfaceToEye", 6, "v_surfaceTo")],
    ),
    "threejs/uniforms_not_given": (
        {"shader": shader("threejs", "threejs/lambert.frag")},
        [("diffuseColor", 2, 'shader.uniforms["diffuseColor"]'), ("lightDirection", 3, 'shader.uniforms["lightDirection"]')],
    ),
}

# A correct shader with a wrong formula: it renders, and grading must fail it.
GRADING_MISTAKES: dict[str, tuple[dict, str]] = {
    "learnopengl/light_direction_flipped": (
        {"material": {"diffuse": KD}, "lights": [{"type": "point", "position": [1.2, 1.0, 2.0]}],
         "shader": shader("learnopengl", "learnopengl/mistake_light_direction_flipped.frag")},
        "learnopengl/basic_lighting",
    ),
}
