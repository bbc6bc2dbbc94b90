"""The uber-shader: one program with every feature behind runtime branches.

It exists to measure the alternative this project does not take ("model only what a scene
requires", docs/benchmarks.md): the composed program of a scene holds only its chunks,
the uber-shader holds them all and picks by int uniforms.  The service never renders
with it; ``Renderer(uber=True)`` does, for bench/uber.py and tests/gpu/test_uber.py.
"""

from __future__ import annotations

from dataclasses import dataclass

from server.shading.features import Define, FeatureKey, FixedProgram

# The schema allows 8 lights in all, so each kind's array must hold 8.
MAX_LIGHTS_PER_KIND = 8
LIGHTING_INDEX = {
    "lambert": 0, "phong": 1, "blinn_phong": 2, "normalized_phong": 3,
    "normalized_blinn_phong": 4, "cel": 5, "ggx": 6, "unlit": 7,
}
SHADING_INDEX = {"flat": 0, "gouraud": 1, "phong": 2}
NORMAL_MAP_INDEX = {"": 0, "tangent": 1, "object": 2}
ENVIRONMENT_INDEX = {"": 0, "mirror": 1, "prefiltered": 2, "monte_carlo": 3}
# Chunks included from inside other chunks that only a scene's conventions select.
CONVENTION_CHUNKS = ("light_spot_soft_edge_pars", "light_spot_soft_edge")


@dataclass(frozen=True)
class UberKey(FixedProgram):
    templates = ("uber.vert", "uber.frag")
    name = "uber"
    # Every other include is its own file.  uber.frag includes both glossy modes itself, under
    # their own names; the conventions' chunks stay out (uber_uniforms refuses a scene that
    # uses one).
    slots = dict.fromkeys(("environment_mode_pars", *CONVENTION_CHUNKS), lambda k, stage: None)

    def defines(self) -> list[Define]:
        n = str(MAX_LIGHTS_PER_KIND)
        return [("NUM_DIRECTIONAL_LIGHTS", n), ("NUM_POINT_LIGHTS", n), ("NUM_SPOT_LIGHTS", n)]


UBER = UberKey()
# The FeatureKey bits of docs/conventions.md: SCENE.md's value, and the scene field that sets them.
SCENE_MD_CONVENTIONS = {
    "specular_gate": (True, "conventions.specular_gate"),
    "attenuate_ambient": (False, "conventions.attenuate_ambient"),
    "clamp_attenuation": (True, "conventions.clamp_attenuation"),
    "spot_soft_edge": (False, "a spot's inner_cutoff_deg"),
}


def uber_uniforms(key: FeatureKey, uniforms: dict[str, object]) -> dict[str, object]:
    """The switches that stand in for the composer's choices, for a scene's key."""
    if key.custom:
        raise ValueError("the uber-shader has no student stages")
    # The comparison of docs/benchmarks.md is over SCENE.md's equation: the conventions are
    # refused rather than drawn as SCENE.md's, which would give other pixels than the scene's.
    used = [field for bit, (value, field) in SCENE_MD_CONVENTIONS.items() if getattr(key, bit) != value]
    if used:
        raise ValueError(f"the uber-shader draws SCENE.md's conventions only; this scene sets {', '.join(used)}")
    # Nor does it have the later features: refused by name rather than drawn without them.
    later = [name for name, on in (("an output block", key.output), ("a light's falloff form", key.falloff),
                                   ("image-based lighting (GGX with environment.reflect)", key.environment.startswith("ibl")))
             if on]
    if later:
        raise ValueError(f"the uber-shader predates {', '.join(later)}; compare such scenes with the composed program")
    out: dict[str, object] = {
        "u_shading": SHADING_INDEX[key.shading],
        "u_lighting": LIGHTING_INDEX[key.lighting],
        "u_cel_gradient": int(key.cel_gradient),
        "u_space_eye": int(key.space == "eye"),
        "u_num_directional_lights": key.directional_lights,
        "u_num_point_lights": key.point_lights,
        "u_num_spot_lights": key.spot_lights,
        "u_normal_map_mode": NORMAL_MAP_INDEX[key.normal_map],
        "u_use_diffuse_map": int(key.diffuse_map),
        "u_environment_mode": ENVIRONMENT_INDEX[key.environment],
    }
    if "u_specular_normalization" in uniforms:
        out["u_specular_normalization_blinn"] = uniforms["u_specular_normalization"]
    return out


# GL_SAMPLER_2D, GL_SAMPLER_CUBE: the sampler types these programs declare.
SAMPLER_TYPES = {0x8B5E, 0x8B60}


def program_footprint(program) -> dict[str, int]:
    """What a linked program asks of each draw: its active uniforms (array elements and
    struct members counted one by one, as GL enumerates them) and the texture units its
    active samplers need."""
    uniforms = [program[name] for name in program if type(program[name]).__name__ == "Uniform"]
    return {
        "active_uniforms": len(uniforms),
        "texture_units": sum(u.gl_type in SAMPLER_TYPES for u in uniforms),
    }
