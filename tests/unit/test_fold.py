"""The light counts folded into a student's source (server/shading/fold.py): which
declarations become constants, and which scenes fold which counts (no GL)."""

from __future__ import annotations

import pytest

from server.shading.compose import program_source
from server.shading.features import FeatureKey
from server.shading.fold import constants_of, fold
from tests.support import scene

POINT = {"type": "point", "position": [2, 3, 4]}


@pytest.mark.parametrize("declaration, folded", [
    ("uniform int u_num_point_lights;", "const int u_num_point_lights = 3;"),
    ("  uniform   highp int u_num_point_lights ; // how many", "  const   highp int u_num_point_lights = 3; // how many"),
    ("\tuniform mediump int u_num_point_lights;", "\tconst mediump int u_num_point_lights = 3;"),
])
def test_a_plain_declaration_becomes_a_constant_on_its_line(declaration, folded):
    source = f"#version 410 core\n{declaration}\nvoid main() {{}}\n"
    assert fold(source, (("u_num_point_lights", 3),)) == f"#version 410 core\n{folded}\nvoid main() {{}}\n"


@pytest.mark.parametrize("declaration", [
    "uniform float u_num_point_lights;",  # the interface's type error, as before
    "uniform uint u_num_point_lights;",
    "uniform int u_num_point_lights = 2;",  # the service writes the uniform over its initialiser
    "uniform int n, u_num_point_lights;",
    "uniform int u_num_point_lights_2;",
    "uniform int u_num_point_lightsX;",
    "x = 1; uniform int u_num_point_lights;",
])
def test_any_other_declaration_is_left_as_written(declaration):
    source = f"#version 410 core\n{declaration}\nvoid main() {{}}\n"
    assert fold(source, (("u_num_point_lights", 3),)) == source


def test_each_count_folds_its_own_name_only():
    source = "uniform int u_num_point_lights;\nuniform int u_num_spot_lights;\nuniform int u_num_directional_lights;\n"
    out = fold(source, (("u_num_directional_lights", 2), ("u_num_point_lights", 1), ("u_num_spot_lights", 0)))
    assert out == ("const int u_num_point_lights = 1;\nconst int u_num_spot_lights = 0;\n"
                   "const int u_num_directional_lights = 2;\n")


def test_the_counts_are_the_scenes_lights_by_type():
    lights = [POINT, {"type": "directional"}, {**POINT, "position": [-1, 0, 2]}, {"type": "spot"}]
    s = scene(lights=lights, shader={"fragment": "void main() {}"})
    assert constants_of(s) == (("u_num_directional_lights", 1), ("u_num_point_lights", 2), ("u_num_spot_lights", 1))
    assert FeatureKey.of(s).folded == constants_of(s)


def test_nothing_folds_without_a_student_stage_or_for_a_count_the_request_sets():
    assert constants_of(scene()) == () and FeatureKey.of(scene()).folded == ()
    s = scene(shader={"fragment": "void main() {}", "uniforms": {"u_num_point_lights": 0}})
    assert [name for name, _ in constants_of(s)] == ["u_num_directional_lights", "u_num_spot_lights"]



def test_a_dialect_fed_only_its_own_names_folds_nothing():
    """LearnOpenGL's names hold no u_num_point_lights: declared, it stays the interface error."""
    source = ("#version 330 core\nuniform int u_num_point_lights;\nout vec4 c;\nvoid main() {\n    c = vec4(0.0);\n"
              "    for (int i = 0; i < u_num_point_lights; ++i) c += vec4(0.1);\n}\n")
    key = FeatureKey.of(scene(shader={"fragment": source, "dialect": "learnopengl"}))
    assert program_source(key)[1].source.count("uniform int u_num_point_lights;") == 1
    shadeplay = FeatureKey.of(scene(shader={"fragment": source}))
    assert "const int u_num_point_lights = 1;" in program_source(shadeplay)[1].source


def test_the_counts_are_in_the_program_key_but_not_in_its_json():
    one = FeatureKey.of(scene(lights=[POINT], shader={"fragment": "void main() {}"}))
    two = FeatureKey.of(scene(lights=[POINT, POINT], shader={"fragment": "void main() {}"}))
    unlit_one = FeatureKey.of(scene(lighting="unlit", lights=[POINT], shader={"fragment": "void main() {}"}))
    unlit_two = FeatureKey.of(scene(lighting="unlit", lights=[POINT, POINT], shader={"fragment": "void main() {}"}))
    # An unlit scene's key counts no light, but a student's loop still sees every light.
    assert unlit_one.point_lights == unlit_two.point_lights == 0 and unlit_one != unlit_two
    assert one != two and "folded" not in one.to_dict()


LOOP = "void main() {{\n    vec3 c = vec3(0.0);\n    {loop}\n    color = vec4(c, 1.0);\n}}\n"
DECLARED = "#version 410 core\nuniform int u_num_point_lights;\nout vec4 color;\n"


@pytest.mark.parametrize("loop", [
    "for (int i = 0; i < u_num_point_lights; ++i) { c += vec3(0.1); }",
    "for (int k = 0; k < u_num_point_lights; k++) c += vec3(0.1);",
    "for (int i = 0; i < u_num_point_lights; i += 1) { for (int j = 0; j < 2; ++j) c += vec3(0.1); }",
    "for (int i = 0; i < 8; ++i) { if (i >= u_num_point_lights) break; c += vec3(0.1); }",  # GLSL ES 1.00's form
    "for (int i = 0; i < 8; ++i) {\n        if (i >= u_num_point_lights) { break; }\n        c += vec3(0.1);\n    }",
    "for (int i = 0; i < u_num_point_lights; ++i) { c += f(i); } // a comment: while (i < u_num_point_lights)",
])
def test_a_count_that_bounds_loops_that_end_anyway_is_folded(loop):
    source = DECLARED + LOOP.format(loop=loop)
    assert "const int u_num_point_lights = 2;" in fold(source, (("u_num_point_lights", 2),))


@pytest.mark.parametrize("loop", [
    "int i = 0;\n    while (i < u_num_point_lights) { c += vec3(0.1); }",  # never ends: so with the constant too
    "for (int i = 0; i < u_num_point_lights; ++i) { c += vec3(0.1); i--; }",  # the body moves the counter
    "for (int i = 0; i < u_num_point_lights; ++i) { c += vec3(0.1); i = 0; }",
    "for (int i = 0; i < u_num_point_lights; i += 2) { c += vec3(0.1); }",
    "for (int i = 0; i < u_num_point_lights; ++j) { c += vec3(0.1); }",
    "for (int i = 0; i <= u_num_point_lights; ++i) { c += vec3(0.1); }",
    "int i = 0;\n    while (true) { if (i >= u_num_point_lights) break; c += vec3(0.1); }",
    "c = vec3(float(u_num_point_lights));",  # a value that could flow into some loop's condition
    "int n = u_num_point_lights;\n    for (int i = 0; i < n; ++i) c += vec3(0.1);",
])
def test_any_other_use_leaves_the_uniform(loop):
    source = DECLARED + LOOP.format(loop=loop)
    assert fold(source, (("u_num_point_lights", 2),)) == source


def test_a_count_a_macro_names_is_left_as_written():
    source = DECLARED.replace("out vec4", "#define N u_num_point_lights\nout vec4") + LOOP.format(
        loop="for (int i = 0; i < N; ++i) c += vec3(0.1);")
    assert fold(source, (("u_num_point_lights", 2),)) == source
