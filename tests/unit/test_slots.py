"""The slot table (server/shading/features.py) against the shaders/ tree: every include is a
slot or a chunk file, every chunk a slot can name is a file, every define a key emits is read
by some GLSL file, and the table resolves as the if-chain it replaced did (issue 18, point 4)."""

from __future__ import annotations

import itertools
import random
import re
from dataclasses import fields

import pytest

from server.errors import ShadeplayError
from server.shading.compose import program_source, shader_dir
from server.shading.features import HARNESS_FUNCTIONS as FUNCTIONS
from server.shading.features import (
    OUTPUT_SLOTS, SLOTS, FeatureKey, OutlineKey, PrefilterKey, ProgramKey, SkyboxKey, bake_key, harness_key,
)
from server.shading.uber import UBER
from tests.support import scene

STAGES = ("vertex", "fragment")
_INCLUDE = re.compile(r"^[ \t]*#include\s*<([A-Za-z0-9_]+)>[ \t]*$", re.MULTILINE)

# Each FeatureKey field that decides a chunk, and values for it (the schema's, and counts
# past one); the student-stage fields decide none.
VALUES = {
    "shading": ("flat", "gouraud", "phong"),
    "lighting": ("lambert", "phong", "blinn_phong", "normalized_phong", "normalized_blinn_phong", "cel", "ggx", "unlit"),
    "space": ("eye", "world"),
    "directional_lights": (0, 1, 2),
    "point_lights": (0, 1, 3),
    "spot_lights": (0, 1, 2),
    "normal_map": ("", "tangent", "object"),
    "environment": ("", "mirror", "prefiltered", "monte_carlo", "ibl_split_sum", "ibl_monte_carlo"),
    "output": ("", "none", "srgb", "aces"),
}
BOOLS = ("attenuates", "cel_gradient", "outline", "uv", "diffuse_map", "skybox", "specular_gate", "attenuate_ambient",
         "clamp_attenuation", "spot_soft_edge", "falloff")


def _keys(n: int = 6000) -> list[FeatureKey]:
    """Every value of each field at least once, then random combinations (fixed seed): any
    three or four fields a rule reads meet in most of their combinations."""
    rng = random.Random(18)
    keys = []
    for i in range(n):
        values = {f: vs[i % len(vs)] if i < 8 else rng.choice(vs) for f, vs in VALUES.items()}
        values |= {f: bool(i % 2) if i < 2 else rng.random() < 0.5 for f in BOOLS}
        keys.append(FeatureKey(**values))
    return keys


KEYS = _keys()


def _glsl_files() -> dict[str, str]:
    return {str(p.relative_to(shader_dir())): p.read_text() for p in sorted(shader_dir().rglob("*")) if p.suffix in (".glsl", ".vert", ".frag")}


def _includes() -> set[str]:
    return {name for text in _glsl_files().values() for name in _INCLUDE.findall(text)}


def _chunk_file(chunk: str) -> bool:
    return (shader_dir() / "chunks" / f"{chunk}.glsl").is_file()


# --- the old if-chain, kept here as the oracle ---------------------------------------------

_OLD_OUTPUT_CHUNKS = ("output_pars", "output_fragment", "lighting_return", "srgb_encode")


def _old_output_chunk(output, name, stage, lighting_stage, image_based):
    if name == "lighting_return":
        if not output:
            return "lighting_return_clamped"
        return "pbr/lighting_return_hdr" if lighting_stage == "fragment" else "pbr/lighting_return_output"
    if name == "output_pars":
        return f"pbr/output_{output}" if output else None
    if name == "srgb_encode":
        return "pbr/srgb_encode" if output in ("srgb", "aces") else None
    if output and lighting_stage == "fragment":
        return "pbr/output_fragment"
    return "pbr/clamp_fragment" if image_based and not output else None


def _old_chunk_for(self, name, stage):
    """FeatureKey.chunk_for before the table (commit dd78bd9), ``attenuation`` read as ``attenuates``."""
    if name in _OLD_OUTPUT_CHUNKS:
        return _old_output_chunk(self.output, name, stage, self.lighting_stage, self.image_based)
    if name in ("lighting_vertex", "lighting_fragment"):
        if name != f"lighting_{self.lighting_stage}":
            return None
        return "lighting_unlit" if self.lighting == "unlit" else "lighting"
    if name in ("shading_vertex", "shading_fragment"):
        return f"shading_{self.shading}_{stage}"
    if name in ("uv_pars_vertex", "uv_vertex", "uv_pars_fragment"):
        return name if self.uv else None
    if name in ("tangent_pars_vertex", "tangent_vertex"):
        return name if self.normal_map == "tangent" else None
    if name in ("normal_map_pars", "normal_map_fragment"):
        if not self.normal_map:
            return None
        return f"normal_map_{self.normal_map}" + ("_pars" if name.endswith("_pars") else "")
    if name in ("diffuse_map_pars", "diffuse_map_fragment"):
        return name if self.diffuse_map else None
    if name == "environment_pars":
        return name if self.environment else None
    if name == "environment_fragment":
        if not self.environment:
            return None
        if self.image_based:
            return "pbr/environment_ibl"
        return "environment_mirror" if self.environment == "mirror" else "environment_glossy"
    if name == "environment_mode_pars":
        if self.image_based:
            return f"pbr/environment_{self.environment}_pars"
        return f"environment_{self.environment}_pars" if self.environment in ("prefiltered", "monte_carlo") else None
    if name == "view":
        return f"view_{self.space}"
    if name == "reflection":
        return f"reflection_{self.lighting}" + ("" if self.specular_gate else "_ungated")
    if name == "material_pars":
        family = {"cel": "cel", "ggx": "ggx"}.get(self.lighting, "phong")
        return f"material_pars_{family}"
    if name == "attenuation":
        if not (self.point_lights or self.spot_lights):
            return None
        if self.falloff:
            return "pbr/attenuation_falloff"
        if not self.attenuates:
            return "attenuation_none"
        return "attenuation" if self.clamp_attenuation else "attenuation_unclamped"
    if name in ("light_point_falloff_pars", "light_spot_falloff_pars"):
        return name if self.falloff else None
    if name == "light_point" and self.point_lights and self.attenuate_ambient and (self.attenuates or self.falloff):
        return "light_point_attenuate_ambient"
    if name == "light_spot" and self.spot_lights and self.attenuate_ambient:
        return "light_spot_attenuate_ambient"
    if name in ("light_spot_soft_edge", "light_spot_soft_edge_pars"):
        return name if self.spot_soft_edge else None
    for kind, count in (("directional", self.directional_lights), ("point", self.point_lights), ("spot", self.spot_lights)):
        if name in (f"light_{kind}", f"light_{kind}_pars"):
            return name if count else None
    return name


def test_the_table_resolves_every_include_as_the_if_chain_did():
    names = sorted(_includes() | set(SLOTS) | {"no_such_slot"})
    for key in KEYS:
        for name in names:
            for stage in STAGES:
                assert key.chunk_for(name, stage) == _old_chunk_for(key, name, stage), (key, name, stage)


def test_the_skybox_resolves_the_output_slots_as_before():
    for output in VALUES["output"]:
        key = SkyboxKey(output=output)
        for name in sorted(_includes() | set(SLOTS)):
            for stage in STAGES:
                old = _old_output_chunk(output, name, stage, "fragment", False) if name in _OLD_OUTPUT_CHUNKS else name
                assert key.chunk_for(name, stage) == old, (output, name, stage)


def test_the_keys_cover_every_value():
    for field, values in VALUES.items():
        assert {getattr(k, field) for k in KEYS} == set(values), field
    assert set(VALUES) | set(BOOLS) == {f.name for f in fields(FeatureKey)} - {"custom_vertex", "custom_fragment", "dialect", "folded"}


# --- the table against shaders/ --------------------------------------------------------------


def test_every_include_is_a_slot_or_a_chunk_file():
    files = _glsl_files()
    assert len(files) > 60 and any(p.startswith("chunks/pbr/") for p in files)  # every subfolder was read
    unresolved = {name for name in _includes() if name not in SLOTS and not _chunk_file(name)}
    assert unresolved == set(), unresolved
    # And every slot is included somewhere: a slot no template has is dead.
    assert set(SLOTS) <= _includes(), set(SLOTS) - _includes()


def _program_keys() -> list:
    s = scene(lighting="lambert")
    return [UBER, OutlineKey(), PrefilterKey(), bake_key(s),
            *(SkyboxKey(output=o) for o in VALUES["output"]),
            *(harness_key(lighting, f) for lighting in VALUES["lighting"][:-1] for f in FUNCTIONS)]


LIGHT_SETS = [
    [{"type": "directional"}],
    [{"type": "point"}],
    [{"type": "point", "attenuation": {"constant": 1, "linear": 0.1, "quadratic": 0}}, {"type": "spot"}],
    [{"type": "point", "attenuation": {"constant": 0.5}}, {"type": "spot", "inner_cutoff_deg": 10}],
    [{"type": "directional"}, {"type": "point", "falloff": {"form": "windowed", "range": 30}}, {"type": "spot", "falloff": {"form": "decay"}}],
    [{"type": "spot", "falloff": {"form": "lecture"}}, {"type": "directional"}, {"type": "directional"}],
]
SURFACES = [{}, {"diffuse_map": "builtin:checker", "normal_map": {"texture": "builtin:bricks-normal"}},
            {"normal_map": {"texture": "builtin:bricks-normal", "space": "object"}}, {"bump_map": {"texture": "builtin:bricks"}}]
ENVIRONMENTS = [None, {"cubemap": "builtin:sky", "skybox": True, "reflect": {}}, {"cubemap": "builtin:sky", "reflect": {"roughness": 0.4}}]
CONVENTIONS = [None, {"specular_gate": False, "attenuate_ambient": True, "clamp_attenuation": False}, {"attenuate_ambient": True}]
OUTPUTS = [None, {"transform": "srgb"}, {"transform": "aces", "exposure": 1}]


def _scene_keys() -> set[FeatureKey]:
    """The keys of real scenes: each model, shading and light set, with the other features
    taken in turn."""
    keys = set()
    for i, (shading, lighting, lights) in enumerate(itertools.product(VALUES["shading"], VALUES["lighting"], LIGHT_SETS)):
        for j in range(4):
            fields = {"shading": shading, "lighting": lighting, "lights": lights, "space": VALUES["space"][(i + j) % 2],
                      "quality": {"environment": ("prefiltered", "monte_carlo")[j % 2]}}
            for name, options in (("material", SURFACES), ("environment", ENVIRONMENTS), ("conventions", CONVENTIONS),
                                  ("output", OUTPUTS)):
                value = options[(i + j * (1 + len(name))) % len(options)]
                if value is not None and not (name == "material" and shading != "phong"):
                    fields[name] = value
            try:
                keys.add(FeatureKey.of(scene(**fields)))
            except ShadeplayError:  # e.g. GGX's environment takes no reflect.roughness
                pass
    return keys


SCENE_KEYS = sorted(_scene_keys(), key=repr)


def test_every_chunk_the_table_can_name_is_a_file():
    """Over real scenes' keys (an arbitrary key can ask for what no scene does: Lambert's
    highlight ungated).  The one name with no file is reflection_unlit, at a slot an unlit
    program never reaches: chunks/lighting_unlit.glsl includes no <reflection>."""
    keys = SCENE_KEYS
    assert len(keys) > 300 and {k.environment for k in keys} == set(VALUES["environment"])
    missing = set()
    for key in keys:
        for name, rule in SLOTS.items():
            for stage in STAGES:
                chunk = rule(key, stage)
                if chunk is not None and not _chunk_file(chunk):
                    missing.add((name, chunk))
    assert missing == {("reflection", "reflection_unlit")}, sorted(missing)
    assert "reflection" not in _INCLUDE.findall((shader_dir() / "chunks" / "lighting_unlit.glsl").read_text())


def test_every_program_key_composes_from_files():
    """Real scenes' includes are files, and so are the fixed programs' and the ones the
    subclasses' own rules (BakeKey's, UberKey's, the harness's) give: composing raises on a
    missing chunk."""
    for key in [*SCENE_KEYS, *_program_keys()]:
        for stage in program_source(key):
            assert stage.sources and all((shader_dir() / f).is_file() for f in stage.sources)


_COMMENT = re.compile(r"//[^\n]*|/\*.*?\*/", re.DOTALL)
_DEFINITION = re.compile(r"^[ \t]*#[ \t]*(?:define|undef)[ \t]+(\w+)", re.MULTILINE)


def _read_tokens() -> set[str]:
    """Every identifier a GLSL file under shaders/ reads: in code, in #if/#ifdef/#elif
    conditions, in a macro's body, but not the name a #define or #undef sets."""
    tokens: set[str] = set()
    for text in _glsl_files().values():
        text = _DEFINITION.sub("", _COMMENT.sub("", text))
        tokens.update(re.findall(r"\b[A-Za-z_]\w*\b", text))
    return tokens


def _emitted_defines() -> set[str]:
    return {name for key in [*KEYS, *SCENE_KEYS, *_program_keys()] for name, _ in key.defines()}


def test_every_define_a_key_emits_is_read_by_some_chunk():
    emitted = _emitted_defines()
    assert {"NUM_DIRECTIONAL_LIGHTS", "NUM_POINT_LIGHTS", "NUM_SPOT_LIGHTS", "CEL_GRADIENT"} <= emitted
    assert {f"HARNESS_{f.upper()}" for f in FUNCTIONS} <= emitted
    unread = emitted - _read_tokens()
    assert unread == set(), sorted(unread)


def test_the_reader_sees_through_comments_and_definitions():
    """The check above would pass on a define only named in a comment or only defined: not so."""
    text = "// CEL_GRADIENT\n#define NUM_FOO 3\n#ifdef USED_ONE\n#endif\nx = NUM_BAR;\n/* SPAN\nNED */"
    tokens = set(re.findall(r"\b[A-Za-z_]\w*\b", _DEFINITION.sub("", _COMMENT.sub("", text))))
    assert {"USED_ONE", "NUM_BAR"} <= tokens and not {"CEL_GRADIENT", "NUM_FOO", "SPAN", "NED"} & tokens


@pytest.mark.parametrize("key", _program_keys(), ids=lambda k: type(k).__name__)
def test_every_program_key_is_a_program_key(key):
    assert isinstance(key, ProgramKey)
    assert key.custom is False and key.custom_source("vertex") is None and key.dialect == "shadeplay"
    hash(key)


def test_a_student_stage_is_the_keys_custom_source():
    key = FeatureKey.of(scene(shader={"fragment": "void main() {}"}))
    assert isinstance(key, ProgramKey) and key.custom
    assert key.custom_source("fragment") == "void main() {}" and key.custom_source("vertex") is None


def test_output_slots_are_the_skyboxs_and_the_meshs():
    assert OUTPUT_SLOTS.items() <= SLOTS.items() and SkyboxKey.slots is OUTPUT_SLOTS
