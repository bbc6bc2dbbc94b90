"""A student's light counts folded into constants (server/shading/fold.py) render what the
uniforms rendered, and every shader that folding could change compiles, fails or renders
as it did before.

The unfolded program is reached through the API: a count the request sets in
``shader.uniforms`` is the student's own value, never folded, and given the scene's count
it is the program the service ran before folding."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from server.errors import ShadeplayError
from server.reference import reference_image
from server.shading.compose import program_source
from server.shading.features import FeatureKey
from tests.support import errors_255, interior, scene, smooth_interior

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"
LECTURE_FRAG = (EXAMPLES / "blinn_phong.frag").read_text()
ONE = [{"type": "point", "position": [2, 3, 4]}]
SEVERAL = [{"type": "point", "position": [2, 3, 4]}, {"type": "point", "position": [-3, 1, 2], "diffuse": [0.3, 0.6, 0.2]},
           {"type": "point", "position": [0, -2, 3], "diffuse": [0.2, 0.2, 0.5], "specular": [0.4, 0.4, 0.4]}]
# Every count's loop, for the directional and spot counts too.
ALL_COUNTS = """#version 410 core
in vec3 v_position;
in vec3 v_normal;
struct D { vec3 to_light; vec3 ambient; vec3 diffuse; vec3 specular; };
struct P { vec3 position; vec3 attenuation; vec3 ambient; vec3 diffuse; vec3 specular; };
struct S { vec3 position; vec3 direction; float cos_cutoff; float exponent; vec3 attenuation; vec3 ambient; vec3 diffuse; vec3 specular; };
uniform D u_directional[8];
uniform P u_point[8];
uniform S u_spot[8];
uniform int u_num_directional_lights;
uniform int u_num_point_lights;
uniform int u_num_spot_lights;
out vec4 color;
void main() {
    vec3 N = normalize(v_normal), c = vec3(0.0);
    for (int i = 0; i < u_num_directional_lights; ++i) c += max(dot(N, u_directional[i].to_light), 0.0) * u_directional[i].diffuse;
    for (int i = 0; i < u_num_point_lights; ++i) c += max(dot(N, normalize(u_point[i].position - v_position)), 0.0) * u_point[i].diffuse;
    for (int i = 0; i < u_num_spot_lights; ++i) c += max(dot(N, normalize(u_spot[i].position - v_position)), 0.0) * u_spot[i].diffuse;
    color = vec4(clamp(c * 0.5, 0.0, 1.0), 1.0);
}
"""


def _pair(renderer, fragment, lights, **fields):
    """(folded render, unfolded render) of one scene: the counts as the service folds them,
    and the same counts given in shader.uniforms (the program as written)."""
    counts = {f"u_num_{kind}_lights": sum(light["type"] == kind for light in lights) for kind in ("directional", "point", "spot")}
    used = {k: v for k, v in counts.items() if k in fragment}
    folded = scene(width=96, height=96, lights=lights, shader={"fragment": fragment}, **fields)
    written = scene(width=96, height=96, lights=lights, shader={"fragment": fragment, "uniforms": used}, **fields)
    return folded, renderer.render(folded), renderer.render(written)


def _program(renderer, s):
    program, _ = renderer.programs.get(FeatureKey.of(s))
    return program


@pytest.mark.parametrize("lights", [ONE, SEVERAL], ids=["one light", "three lights"])
def test_the_folded_lecture_shader_renders_the_uniform_one_and_the_reference(renderer, lights):
    s, folded, written = _pair(renderer, LECTURE_FRAG, lights)
    assert "u_num_point_lights" not in _program(renderer, s)  # folded: no such uniform left
    # to the scene's count (a count too high would render the same: the slots past the
    # scene's lights are zero)
    assert f"const int u_num_point_lights = {len(lights)};" in program_source(FeatureKey.of(s))[1].source
    assert np.array_equal(folded.pixels, written.pixels)
    # And the float64 reference, as tests/gpu/test_student_shaders.py holds the lecture's
    # shader to it (the core tolerance, off silhouettes).  Measured: max 1/255, RMS 0.09
    # (one light) and 0.11/255 (three), folded and as written alike.
    ref = reference_image({"width": 96, "height": 96, "lights": lights})
    mask = interior(ref.mask, folded.coverage) & smooth_interior(ref)
    assert mask.sum() > 0.5 * ref.mask.sum()
    worst, rms = errors_255(folded.pixels, ref.quantized(), mask)
    assert worst <= 2 and rms <= 0.6, (worst, rms)


@pytest.mark.parametrize("lights", [
    [{"type": "directional", "direction": [-1, -1, -1]}],
    [{"type": "directional", "direction": [-1, -1, -1]}, *SEVERAL, {"type": "spot", "position": [0, 0, 4], "direction": [0, 0, -1]}],
], ids=["no point light", "every kind"])
def test_every_count_folds_and_renders_as_its_uniform(renderer, lights):
    s, folded, written = _pair(renderer, ALL_COUNTS, lights)
    program = _program(renderer, s)
    assert not any(f"u_num_{kind}_lights" in program for kind in ("directional", "point", "spot"))
    assert np.array_equal(folded.pixels, written.pixels) and folded.pixels.max() > 40


def test_the_counts_are_part_of_the_program_key(renderer):
    """The same source with one light and with three: two programs, each its own count."""
    src = LECTURE_FRAG.replace("clamp(result, 0.0, 1.0)", "clamp(result * 0.999, 0.0, 1.0)")  # a source of its own
    one = renderer.render(scene(width=32, height=32, lights=ONE, shader={"fragment": src}))
    three = renderer.render(scene(width=32, height=32, lights=SEVERAL, shader={"fragment": src}))
    assert one.compiled and three.compiled and not np.array_equal(one.pixels, three.pixels)
    again = renderer.render(scene(width=32, height=32, lights=ONE, shader={"fragment": src}))
    assert not again.compiled and np.array_equal(again.pixels, one.pixels)


def test_a_count_the_request_sets_is_the_students_value(renderer):
    """shader.uniforms.u_num_point_lights = 0: the loop runs no light, so only black is left
    where the sphere is (folded to the scene's 1, it would be lit)."""
    lit = renderer.render(scene(width=32, height=32, shader={"fragment": LECTURE_FRAG}))
    none = renderer.render(scene(width=32, height=32, shader={"fragment": LECTURE_FRAG, "uniforms": {"u_num_point_lights": 0}}))
    inside = lit.coverage >= 1  # off the silhouette, where the background shows too
    assert inside.sum() > 300 and lit.pixels[inside].max() > 100 and none.pixels[inside].max() == 0


def test_a_declaration_with_an_initialiser_is_a_uniform_the_service_writes(renderer):
    src = LECTURE_FRAG.replace("uniform int u_num_point_lights;", "uniform int u_num_point_lights = 5;")
    s = scene(width=32, height=32, shader={"fragment": src})
    assert np.array_equal(renderer.render(s).pixels, renderer.render(scene(width=32, height=32)).pixels)
    assert "u_num_point_lights" in _program(renderer, s)


def test_a_count_declared_float_is_still_the_interface_error(renderer):
    src = LECTURE_FRAG.replace("uniform int u_num_point_lights;", "uniform float u_num_point_lights;").replace(
        "i < u_num_point_lights", "float(i) < u_num_point_lights")
    with pytest.raises(ShadeplayError) as info:
        renderer.render(scene(width=16, height=16, shader={"fragment": src}))
    assert info.value.type == "shader_interface_error" and "declared float" in info.value.message


@pytest.mark.parametrize("change", [
    ("vec3 result = vec3(0.0);", "vec3 result = vec3(0.0); float w[u_num_point_lights];"),  # an array size: a constant's
    ("vec3 result = vec3(0.0);", "vec3 result = vec3(0.0); const int n = u_num_point_lights;"),
    ("vec3 result = vec3(0.0);", "vec3 result = vec3(0.0); u_num_point_lights = 2;"),  # a uniform is read-only
], ids=["array size", "constant initialiser", "assignment"])
def test_what_only_a_constant_allows_is_still_a_compile_error(renderer, change):
    with pytest.raises(ShadeplayError) as info:
        renderer.render(scene(width=16, height=16, shader={"fragment": LECTURE_FRAG.replace(*change)}))
    assert info.value.type == "shader_compile_error", info.value.message


def test_a_shader_that_folding_breaks_runs_as_written(renderer):
    """u_point[u_num_point_lights - 1] with no point light: a constant index of -1 does not
    compile, a uniform one does (it reads outside the array, as it always did)."""
    src = LECTURE_FRAG.replace("color = vec4(clamp(result, 0.0, 1.0), 1.0);",
                               "color = vec4(clamp(result + 0.0 * u_point[u_num_point_lights - 1].diffuse, 0.0, 1.0), 1.0);")
    s = scene(width=16, height=16, lights=[{"type": "directional"}], shader={"fragment": src})
    out = renderer.render(s)
    assert out.pixels.shape == (16, 16, 3)
    assert "u_num_point_lights" in _program(renderer, s)  # the program as written


def test_a_loop_that_never_ends_keeps_its_uniform(renderer):
    """tests/grading_class's Victor: ``while (i < u_num_point_lights)`` never advances ``i``.
    Folded, the compiler drops the loop and the shader draws black; as written it runs until
    the render timeout, the submission's own cost (tests/api/test_grade_cli.py).  Compiled
    here, never drawn."""
    src = (Path(__file__).resolve().parents[1] / "grading_class" / "victor_hangs" / "blinn_phong.frag").read_text()
    s = scene(width=16, height=16, shader={"fragment": src})
    assert FeatureKey.of(s).folded  # the scene would fold it: the source does not let it
    with renderer.gpu.job():
        assert "u_num_point_lights" in _program(renderer, s)
