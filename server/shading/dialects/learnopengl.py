"""LearnOpenGL's names (learnopengl.com, "Lighting" chapters): ``aPos``, ``FragPos``,
``material.diffuse``, ``pointLights[i]`` ... and its vertex stage."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from server.geometry.transforms import normal_matrix
from server.scene.schema import DirectionalLight, PointLight, Scene, SpotLight
from server.shading.dialects.dialect import (
    NORMAL,
    POSITION,
    TANGENT,
    UV,
    Dialect,
    Missing,
    Sampler,
)
from server.shading.dialects.tables import (
    MAX_LIGHTS,
    diffuse_sampler,
    first_of,
    lights_of,
    matrices,
    none_of,
    unit,
)

if TYPE_CHECKING:
    from server.shading.features import FeatureKey


def uniforms(scene: Scene, key: FeatureKey) -> dict[str, object]:
    M, V, P = matrices(scene)
    m = scene.material
    u: dict[str, object] = {
        "model": M, "view": V, "projection": P, "shadeplay_normal_matrix": normal_matrix(M),
        "viewPos": scene.camera.eye, "objectColor": m.diffuse,
        "material.ambient": m.ambient, "material.diffuse": m.diffuse, "material.specular": m.specular,
        "material.shininess": m.shininess,
        # Samplers of the lighting-maps chapter: the scene's map, else its constant colour.
        "material.diffuse#sampler": diffuse_sampler(scene),
        "material.specular#sampler": Sampler("color", tuple(m.specular)),
        "material.emission#sampler": Sampler("color", (0.0, 0.0, 0.0)),
    }
    lights = lights_of(scene)
    first = lights[0] if lights else None
    positional = first_of(scene, PointLight, SpotLight)
    u["lightPos"] = positional.position if positional else none_of("a point or spot light")
    u["lightColor"] = first.diffuse if first else none_of("a light")
    if first is not None:
        u.update(light_fields("light", first))
    directional, spot = first_of(scene, DirectionalLight), first_of(scene, SpotLight)
    if directional is not None:
        u.update(light_fields("dirLight", directional))
    if spot is not None:
        u.update(light_fields("spotLight", spot))
    points = [l for l in lights if isinstance(l, PointLight)]
    for i in range(MAX_LIGHTS):
        if i < len(points):
            u.update(light_fields(f"pointLights[{i}]", points[i]))
        else:  # an unused slot: dark, and c1 = 1 so that the tutorial's 1/(c1 + ...) stays finite
            u.update({f"pointLights[{i}].{k}": (0.0, 0.0, 0.0) for k in ("position", "ambient", "diffuse", "specular")})
            u.update({f"pointLights[{i}].constant": 1.0, f"pointLights[{i}].linear": 0.0, f"pointLights[{i}].quadratic": 0.0})
    return u


def light_fields(prefix: str, light) -> dict[str, object]:
    u: dict[str, object] = {f"{prefix}.ambient": light.ambient, f"{prefix}.diffuse": light.diffuse, f"{prefix}.specular": light.specular}
    if isinstance(light, DirectionalLight):
        u[f"{prefix}.direction"] = unit(light.direction)
        u[f"{prefix}.position"] = Missing(f"the scene's light that `{prefix}` stands for is directional")
        return u
    a = light.attenuation
    u.update({f"{prefix}.position": light.position, f"{prefix}.constant": a.constant,
              f"{prefix}.linear": a.linear, f"{prefix}.quadratic": a.quadratic})
    if isinstance(light, SpotLight):
        inner = light.inner_cutoff_deg if light.inner_cutoff_deg is not None else light.cutoff_deg
        u.update({f"{prefix}.direction": unit(light.direction),
                  f"{prefix}.cutOff": math.cos(math.radians(inner)),
                  f"{prefix}.outerCutOff": math.cos(math.radians(light.cutoff_deg))})
    return u


DIALECT = Dialect(
    "learnopengl", "LearnOpenGL",
    attributes={"aPos": POSITION, "aNormal": NORMAL, "aTexCoords": UV, "aTangent": TANGENT},
    locations={0: POSITION, 1: NORMAL, 2: UV, 3: TANGENT},
    uniforms=uniforms,
    vertex="dialects/learnopengl.vert",
    concepts={
        "position_in": "aPos", "normal_in": "aNormal", "uv_in": "aTexCoords",
        "position_var": "FragPos", "normal_var": "Normal", "uv_var": "TexCoords",
        "model": "model", "view": "view", "projection": "projection", "eye": "viewPos",
        "kd": "material.diffuse", "ks": "material.specular", "shininess": "material.shininess",
        "light_position": "lightPos", "light_color": "lightColor", "object_color": "objectColor",
    },
)
