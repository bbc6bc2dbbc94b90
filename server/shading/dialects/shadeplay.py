"""shadeplay's own names (docs/shader-interface.md): the service's uniforms (``u_model``,
``u_point[i]``, ``u_material``, ...), which the renderer writes for every program; the
default dialect.  Its table adds what a student's stage may also declare: the light slots
past the scene's lights, and the scene's samplers."""

from __future__ import annotations

from typing import TYPE_CHECKING

from server.scene.schema import Scene
from server.shading.dialects.dialect import (
    NORMAL,
    POSITION,
    TANGENT,
    UV,
    Dialect,
    Missing,
    Sampler,
)
from server.shading.dialects.tables import MAX_LIGHTS, normal_sampler

if TYPE_CHECKING:
    from server.shading.features import FeatureKey


def uniforms(scene: Scene, key: FeatureKey) -> dict[str, object]:
    u: dict[str, object] = {}
    counts = {"directional": 0, "point": 0, "spot": 0}
    for light in scene.lights:
        counts[light.type] += 1
    fields = {"directional": ("to_light", "ambient", "diffuse", "specular"),
              "point": ("position", "attenuation", "ambient", "diffuse", "specular"),
              "spot": ("position", "direction", "cos_cutoff", "sin_cutoff", "exponent", "attenuation", "ambient", "diffuse", "specular")}
    for kind, names in fields.items():  # slots past the scene's lights: declared, left at zero
        for i in range(counts[kind], MAX_LIGHTS):
            for f in names:
                u[f"u_{kind}[{i}].{f}"] = 0.0 if f in ("cos_cutoff", "sin_cutoff", "exponent") else (0.0, 0.0, 0.0)
    m, env = scene.material, scene.environment
    u["u_diffuse_map#sampler"] = (
        Sampler("image", m.diffuse_map) if m.diffuse_map else Missing("it is bound only when the scene sets material.diffuse_map")
    )
    u["u_normal_map#sampler"] = normal_sampler(scene)
    u["u_environment#sampler"] = (
        Sampler("cube", env.cubemap) if env is not None and env.reflect is not None
        else Missing("it is bound only when the scene sets environment.reflect")
    )
    if scene.lighting == "cel":
        u["u_toon_lut#sampler"] = Sampler("color", (0.0, 0.0, 0.0))  # bound by server/gpu/binding.py
    if key.environment == "prefiltered":
        u["u_env_lod"] = 0.0  # written by server/gpu/binding.py
    return u


DIALECT = Dialect(
    "shadeplay", "shadeplay",
    attributes={POSITION: POSITION, NORMAL: NORMAL, TANGENT: TANGENT, UV: UV, "a_face_center": "a_face_center"},
    locations={0: POSITION, 1: NORMAL, 2: TANGENT, 3: UV},
    uniforms=uniforms,
    own_uniforms_only=False,
    concepts={
        "position_in": "a_position", "normal_in": "a_normal", "uv_in": "a_uv",
        "position_var": "v_position", "normal_var": "v_normal", "uv_var": "v_uv",
        "model": "u_model", "normal_matrix": "u_normal_matrix", "projection": "u_lighting_to_clip",
        "eye": "u_eye", "kd": "u_material.diffuse", "ks": "u_material.specular", "shininess": "u_material.shininess",
        "light_position": "u_point[0].position",
    },
)
