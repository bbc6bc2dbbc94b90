"""Scene -> FeatureKey -> composed GLSL, with only what the scene needs."""

from __future__ import annotations

import re

import pytest

from server.shading.compose import GLSL_VERSION, program_source, shader_dir
from server.shading.features import FeatureKey, bake_key
from server.shading.uber import UBER
from tests.support import scene


def _sources(**fields):
    return program_source(FeatureKey.of(scene(**fields)))


def test_one_directional_light_has_no_point_spot_or_attenuation_code():
    for stage in _sources(lights=[{"type": "directional"}]):
        found = re.findall(r"(?i)point|spot|attenuation", stage.source)
        assert found == [], found
        assert "#define NUM_DIRECTIONAL_LIGHTS 1" in stage.source or "u_directional" not in stage.source
    vertex, fragment = _sources(lights=[{"type": "directional"}])
    assert "u_directional[NUM_DIRECTIONAL_LIGHTS]" in fragment.source  # Phong shading: lit per fragment
    assert "u_directional" not in vertex.source


def test_each_light_type_brings_its_own_chunks():
    _, frag = _sources(
        lights=[{"type": "point", "attenuation": {"constant": 1, "linear": 0.1, "quadratic": 0}}, {"type": "spot"}]
    )
    src = frag.source
    assert "#define NUM_POINT_LIGHTS 1" in src and "#define NUM_SPOT_LIGHTS 1" in src
    assert "NUM_DIRECTIONAL_LIGHTS" not in src and "DirectionalLight" not in src
    assert "float distance_factor(vec3 c, float d)" in src and "spot_factor" in src


def test_identity_attenuation_compiles_no_attenuation_function():
    _, frag = _sources(lights=[{"type": "point"}])  # default (1, 0, 0): f_a = 1 everywhere
    assert "float distance_factor(" not in frag.source
    assert "#define DISTANCE_FACTOR(light, d) 1.0" in frag.source


def test_lighting_model_chunks_are_exclusive():
    for lighting, present, absent in [
        ("lambert", [], ["pow_safe(max(dot(R", "normalize_or(L + V"]),
        ("phong", ["vec3 R = 2.0 * n_dot_l * N - L"], ["normalize_or(L + V"]),
        ("blinn_phong", ["normalize_or(L + V, -N)"], ["vec3 R = 2.0"]),
    ]:
        _, frag = _sources(lighting=lighting)
        for text in present:
            assert text in frag.source, (lighting, text)
        for text in absent:
            assert text not in frag.source, (lighting, text)


@pytest.mark.parametrize("shading, lit_in", [("flat", "vertex"), ("gouraud", "vertex"), ("phong", "fragment")])
def test_lighting_goes_to_the_stage_the_shading_says(shading, lit_in):
    vertex, fragment = _sources(shading=shading)
    lit, unlit = (vertex, fragment) if lit_in == "vertex" else (fragment, vertex)
    assert "vec3 shade(vec3 P, vec3 N, vec3 albedo)" in lit.source
    assert "shade(" not in unlit.source
    assert ("a_face_center" in vertex.source) == (shading == "flat")


def test_key_ignores_what_is_only_uniforms():
    a = FeatureKey.of(scene(material={"diffuse": [1, 0, 0]}, lights=[{"type": "point", "position": [1, 2, 3]}]))
    b = FeatureKey.of(scene(material={"preset": "gold"}, lights=[{"type": "point", "position": [-4, 0, 9]}], width=64))
    assert a == b and hash(a) == hash(b)
    c = FeatureKey.of(scene(lights=[{"type": "point"}, {"type": "point"}]))
    assert c != a and c.point_lights == 2


def test_line_directives_map_back_to_files():
    """After each `#line 1 N` the next line is the first line of file N, and after the
    restoring `#line K M` comes line K of file M: compile errors point at real lines."""
    checked = 0
    for stage in _sources(lights=[{"type": "directional"}, {"type": "point"}, {"type": "spot"}], shading="gouraud"):
        lines = stage.source.splitlines()
        assert lines[0] == GLSL_VERSION
        files = {i: (shader_dir() / name).read_text().splitlines() for i, name in enumerate(stage.sources)}
        current_file, current_line = None, None
        for line in lines:
            m = re.fullmatch(r"#line (\d+) (\d+)", line)
            if m:
                current_line, current_file = int(m.group(1)), int(m.group(2))
                continue
            if current_file is None:
                continue
            original = files[current_file][current_line - 1]
            if line:  # an include that resolved to nothing leaves an empty line
                assert line == original, (stage.sources[current_file], current_line, line, original)
                checked += 1
            current_line += 1
    assert checked > 60


def test_every_chunk_is_used_by_some_key():
    used = set()
    for shading in ("flat", "gouraud", "phong"):
        for lighting in ("lambert", "phong", "blinn_phong", "cel", "normalized_phong", "normalized_blinn_phong", "ggx"):
            for space in ("eye", "world"):
                for att in ({"constant": 1, "linear": 0, "quadratic": 0}, {"constant": 1, "linear": 1, "quadratic": 0}):
                    lights = [{"type": "directional"}, {"type": "point", "attenuation": att}, {"type": "spot"}]
                    for stage in _sources(shading=shading, lighting=lighting, space=space, lights=lights):
                        used.update(stage.sources)
    for material in (
        {"diffuse_map": "builtin:checker", "normal_map": {"texture": "builtin:bricks-normal"}},
        {"normal_map": {"texture": "builtin:bricks-normal", "space": "object"}},
    ):
        for mode in ("prefiltered", "monte_carlo"):
            for roughness in (0.0, 0.3):
                env = {"cubemap": "builtin:sky", "reflect": {"strength": 0.5, "roughness": roughness}}
                for stage in _sources(material=material, environment=env, quality={"environment": mode}):
                    used.update(stage.sources)
    for stage in program_source(UBER):  # the comparison's uber-shader (server/shading/uber.py)
        used.update(stage.sources)
    for stage in program_source(bake_key(scene(lighting="lambert"))):  # baking (server/gpu/bake.py)
        used.update(stage.sources)
    for stage in _sources(lighting="unlit", material={"diffuse_map": "builtin:checker"}):
        used.update(stage.sources)
    for lighting in ("phong", "blinn_phong"):  # the conventions' chunks (docs/conventions.md)
        lights = [{"type": "point", "attenuation": {"constant": 1, "linear": 1, "quadratic": 0}},
                  {"type": "spot", "inner_cutoff_deg": 10}]
        conventions = {"specular_gate": False, "attenuate_ambient": True, "clamp_attenuation": False}
        for stage in _sources(lighting=lighting, lights=lights, conventions=conventions):
            used.update(stage.sources)
    on_disk = {f"chunks/{p.name}" for p in (shader_dir() / "chunks").glob("*.glsl")}
    assert on_disk <= used, on_disk - used


@pytest.mark.parametrize("lighting", ["lambert", "phong", "blinn_phong", "cel", "normalized_phong", "normalized_blinn_phong", "ggx"])
def test_model_code_only_where_the_model_is_used(lighting):
    _, frag = _sources(lighting=lighting)
    src = frag.source
    assert ("u_toon_lut" in src) == (lighting == "cel")
    assert ("D_GGX" in src or "roughness" in src or "f0" in src) == (lighting == "ggx")
    assert ("u_specular_normalization" in src) == lighting.startswith("normalized_")
    assert ("INV_PI" in src) == (lighting in ("normalized_phong", "normalized_blinn_phong", "ggx"))
    assert ("CEL_GRADIENT" in src) == (lighting == "cel")
    assert "outline" not in src.lower()


def test_cel_gradient_and_outline_are_keyed():
    plain = FeatureKey.of(scene(lighting="cel", cel={"gradient": False}))
    lecture = FeatureKey.of(scene(lighting="cel"))
    outlined = FeatureKey.of(scene(lighting="cel", cel={"outline": {"width_px": 3}}))
    assert not plain.cel_gradient and lecture.cel_gradient and not lecture.outline and outlined.outline
    _, frag = program_source(plain)
    assert "#define CEL_GRADIENT" not in frag.source
    assert "#define CEL_GRADIENT" in program_source(lecture)[1].source
    assert not FeatureKey.of(scene(lighting="ggx")).outline


def test_surface_detail_only_when_asked_for():
    """No UV or tangent attribute, sampler or cubemap in the program unless the scene uses it."""
    plain_v, plain_f = _sources()
    for text in ("a_uv", "a_tangent", "sampler2D", "samplerCube", "u_environment", "v_tangent"):
        assert text not in plain_v.source + plain_f.source, text
    v, f = _sources(material={"diffuse_map": "builtin:checker"})
    assert "a_uv" in v.source and "u_diffuse_map" in f.source
    assert "a_tangent" not in v.source and "samplerCube" not in f.source and "u_normal_map" not in f.source
    v, f = _sources(material={"normal_map": {"texture": "builtin:bricks-normal"}})
    assert "layout(location = 2) in vec4 a_tangent" in v.source and "u_normal_map" in f.source
    assert "u_diffuse_map" not in f.source
    v, f = _sources(material={"normal_map": {"texture": "builtin:bricks-normal", "space": "object"}})
    assert "a_tangent" not in v.source and "u_normal_map" in f.source
    v, f = _sources(material={"bump_map": {"texture": "builtin:bricks"}})
    assert "a_tangent" in v.source  # a bump map becomes a tangent-space normal map
    v, f = _sources(environment={"cubemap": "builtin:sky", "skybox": True})
    assert "samplerCube" not in f.source  # a skybox alone: its own program, the mesh's has none
    v, f = _sources(environment={"cubemap": "builtin:sky", "reflect": {}})
    assert "uniform samplerCube u_environment" in f.source and "a_uv" not in v.source
    assert "environment_glossy" not in f.source  # a mirror has no lobe code


@pytest.mark.parametrize("mode", ["prefiltered", "monte_carlo"])
def test_glossy_reflection_holds_only_its_own_path(mode):
    other = {"prefiltered": "u_env_samples", "monte_carlo": "u_env_lod"}[mode]
    own = {"prefiltered": "u_env_lod", "monte_carlo": "u_env_samples"}[mode]
    _, f = _sources(environment={"cubemap": "builtin:sky", "reflect": {"roughness": 0.4}}, quality={"environment": mode})
    assert own in f.source and other not in f.source


# --- conventions (docs/conventions.md) -------------------------------------------------------

LEARNOPENGL = {"specular_gate": False, "attenuate_ambient": True, "clamp_attenuation": False}
SCENE_MD_BITS = ("specular_gate", "attenuate_ambient", "clamp_attenuation", "spot_soft_edge")
ATTENUATING = {"type": "point", "attenuation": {"constant": 1, "linear": 0.1, "quadratic": 0}}
LIGHTS = [ATTENUATING, {"type": "spot", "cutoff_deg": 30}]
CONVENTION_CODE = {
    # bit: (the fields that use it, chunk files it brings, text no other chunk has)
    "specular_gate": ({"conventions": {"specular_gate": False}}, ["chunks/reflection_blinn_phong_ungated.glsl"],
                      "+ u_material.specular * light_specular * pow_safe(max(dot(N, H), 0.0)"),
    "attenuate_ambient": ({"conventions": {"attenuate_ambient": True}},
                          ["chunks/light_point_attenuate_ambient.glsl", "chunks/light_spot_attenuate_ambient.glsl"],
                          "* (u_material.ambient * u_spot[i].ambient"),
    "clamp_attenuation": ({"conventions": {"clamp_attenuation": False}},
                          ["chunks/attenuation_unclamped.glsl"], "return 1.0 / (c.x + c.y * d + c.z * d * d);"),
    "spot_soft_edge": ({"lights": [ATTENUATING, {"type": "spot", "cutoff_deg": 30, "inner_cutoff_deg": 20}]},
                       ["chunks/light_spot_soft_edge_pars.glsl", "chunks/light_spot_soft_edge.glsl"], "edge_scale"),
}


@pytest.mark.parametrize("bit", list(CONVENTION_CODE))
def test_a_convention_composes_code_only_when_used(bit):
    fields, chunks, text = CONVENTION_CODE[bit]
    base = {"lights": LIGHTS}
    with_bit = FeatureKey.of(scene(**base | fields))
    without = FeatureKey.of(scene(**base))
    assert getattr(with_bit, bit) != getattr(without, bit)
    assert {f for f in SCENE_MD_BITS if getattr(with_bit, f) != getattr(without, f)} == {bit}
    for shading in ("phong", "gouraud"):
        lit = 1 if shading == "phong" else 0  # the stage that lights
        used = program_source(FeatureKey.of(scene(shading=shading, **base | fields)))[lit]
        plain = program_source(FeatureKey.of(scene(shading=shading, **base)))[lit]
        assert set(chunks) <= set(used.sources) and text in used.source
        assert not set(chunks) & set(plain.sources) and text not in plain.source
    # No chunk of any convention in a scene that uses none of them.
    for stage in program_source(without):
        assert not any(s.endswith(("_ungated.glsl", "_unclamped.glsl", "_attenuate_ambient.glsl", "_soft_edge.glsl",
                                   "_soft_edge_pars.glsl")) for s in stage.sources)
        assert "edge_scale" not in stage.source and "versine" not in stage.source


@pytest.mark.parametrize("fields", [
    {"lighting": "lambert", "conventions": {"specular_gate": False}},  # no highlight to gate
    {"lighting": "ggx", "conventions": {"specular_gate": False}},  # N·L ≤ 0 zeroes it anyway
    {"lights": [{"type": "directional"}], "conventions": {"attenuate_ambient": True}},  # f_spot = f_a = 1
    {"lights": [{"type": "point"}], "conventions": {"attenuate_ambient": True, "clamp_attenuation": False}},  # c = (1, 0, 0)
    {"lights": [{"type": "directional"}], "conventions": {"clamp_attenuation": False}},
    {"lights": [{"type": "point"}], "conventions": {"specular_gate": True, "attenuate_ambient": False, "clamp_attenuation": True}},
    {"lighting": "unlit", "lights": [{"type": "spot", "inner_cutoff_deg": 10}], "conventions": LEARNOPENGL},
])
def test_a_convention_that_changes_no_pixel_shares_the_plain_program(fields):
    plain = {k: v for k, v in fields.items() if k != "conventions"}
    if fields.get("lighting") == "unlit":
        plain["lights"] = []
    assert FeatureKey.of(scene(**fields)) == FeatureKey.of(scene(**plain))


def test_unclamped_attenuation_needs_code_where_the_clamp_made_it_one():
    """c = (0.5, 0, 0): min(1/0.5, 1) = 1 everywhere, but without the min f_a = 2."""
    light = [{"type": "point", "attenuation": {"constant": 0.5, "linear": 0, "quadratic": 0}}]
    assert not FeatureKey.of(scene(lights=light)).attenuates
    key = FeatureKey.of(scene(lights=light, conventions={"clamp_attenuation": False}))
    assert key.attenuates and not key.clamp_attenuation
    assert "chunks/attenuation_unclamped.glsl" in program_source(key)[1].sources


def test_the_uber_shader_refuses_conventions():
    """The uber-shader draws SCENE.md's equation only (docs/conventions.md): a scene with a
    convention or a soft-edged spot is refused, naming the field, rather than drawn wrong."""
    from server.shading.uber import uber_uniforms

    for fields, named in [
        ({"conventions": {"specular_gate": False}}, "conventions.specular_gate"),
        ({"conventions": {"attenuate_ambient": True}, "lights": [{"type": "spot"}]}, "conventions.attenuate_ambient"),
        ({"conventions": {"clamp_attenuation": False}, "lights": [ATTENUATING]}, "conventions.clamp_attenuation"),
        ({"lights": [{"type": "spot", "inner_cutoff_deg": 5}]}, "inner_cutoff_deg"),
    ]:
        with pytest.raises(ValueError, match=named):
            uber_uniforms(FeatureKey.of(scene(**fields)), {})
    # SCENE.md's conventions spelled out are SCENE.md's scene.
    uber_uniforms(FeatureKey.of(scene(conventions={"specular_gate": True}, lights=[ATTENUATING, {"type": "spot"}])), {})
    for stage in program_source(UBER):
        assert "edge_scale" not in stage.source and "_ungated" not in "".join(stage.sources)
