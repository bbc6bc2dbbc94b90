"""The OpenGL Shading Language Cookbook's names: ``VertexPosition``, ``ModelViewMatrix``,
``Material.Kd``, ``lights[i]`` (eye-space positions, w = 0 for a directional light) ...
and its vertex stage."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from server.geometry.transforms import normal_matrix
from server.scene.schema import DirectionalLight, Scene, SpotLight
from server.shading.dialects.dialect import NORMAL, POSITION, TANGENT, UV, Dialect
from server.shading.dialects.tables import (
    MAX_LIGHTS,
    diffuse_sampler,
    first_of,
    lights_of,
    matrices,
    normal_sampler,
    unit,
)

if TYPE_CHECKING:
    from server.shading.features import FeatureKey


def uniforms(scene: Scene, key: FeatureKey) -> dict[str, object]:
    M, V, P = matrices(scene)
    MV = V @ M
    m = scene.material
    u: dict[str, object] = {
        "ModelViewMatrix": MV, "NormalMatrix": normal_matrix(MV), "ProjectionMatrix": P, "MVP": P @ MV,
        "ModelMatrix": M, "ViewMatrix": V,
        "Material.Ka": m.ambient, "Material.Kd": m.diffuse, "Material.Ks": m.specular, "Material.Shininess": m.shininess,
        "Ka": m.ambient, "Kd": m.diffuse, "Ks": m.specular, "Shininess": m.shininess,
        "Tex1#sampler": diffuse_sampler(scene), "ColorTex#sampler": diffuse_sampler(scene),
        "NormalMapTex#sampler": normal_sampler(scene),
    }

    def eye_position(light) -> np.ndarray:
        # The Cookbook's w = 0 marks a directional light, whose xyz points towards it.
        if isinstance(light, DirectionalLight):
            return np.append(V[:3, :3] @ -unit(light.direction), 0.0)
        return V @ np.append(np.asarray(light.position, dtype=np.float64), 1.0)

    def light_fields(prefix: str, light) -> dict[str, object]:
        return {f"{prefix}.Position": eye_position(light), f"{prefix}.La": light.ambient, f"{prefix}.Ld": light.diffuse,
                f"{prefix}.Ls": light.specular, f"{prefix}.L": light.diffuse, f"{prefix}.Intensity": light.diffuse}

    lights = lights_of(scene)
    if lights:
        u.update(light_fields("Light", lights[0]))
        first = light_fields("Light", lights[0])
        u.update({"LightPosition": first["Light.Position"], "LightIntensity": lights[0].diffuse,
                  "La": lights[0].ambient, "Ld": lights[0].diffuse, "Ls": lights[0].specular})
    for i in range(MAX_LIGHTS):
        if i < len(lights):
            u.update(light_fields(f"lights[{i}]", lights[i]))
        else:
            u.update({f"lights[{i}].{k}": (0.0, 0.0, 0.0) for k in ("La", "Ld", "Ls", "L", "Intensity")})
            u[f"lights[{i}].Position"] = (0.0, 0.0, 1.0, 0.0)
    spot = first_of(scene, SpotLight)
    if spot is not None:
        pos = (V @ np.append(np.asarray(spot.position, dtype=np.float64), 1.0))[:3]
        axis = unit(V[:3, :3] @ unit(spot.direction))
        u.update({  # the third edition's fields (radians), then the second's (degrees)
            "Spot.Position": pos, "Spot.L": spot.diffuse, "Spot.La": spot.ambient, "Spot.Direction": axis,
            "Spot.Exponent": spot.exponent, "Spot.Cutoff": math.radians(spot.cutoff_deg),
            "Spot.position": np.append(pos, 1.0), "Spot.intensity": spot.diffuse, "Spot.direction": axis,
            "Spot.exponent": spot.exponent, "Spot.cutoff": spot.cutoff_deg,
        })
    return u


DIALECT = Dialect(
    "glsl_cookbook", "the OpenGL Shading Language Cookbook",
    attributes={"VertexPosition": POSITION, "VertexNormal": NORMAL, "VertexTexCoord": UV, "VertexTangent": TANGENT},
    locations={0: POSITION, 1: NORMAL, 2: UV, 3: TANGENT},
    uniforms=uniforms,
    vertex="dialects/glsl_cookbook.vert",
    concepts={
        "position_in": "VertexPosition", "normal_in": "VertexNormal", "uv_in": "VertexTexCoord",
        "position_var": "Position", "normal_var": "Normal", "uv_var": "TexCoord",
        "model": "ModelViewMatrix", "normal_matrix": "NormalMatrix", "projection": "ProjectionMatrix",
        "kd": "Material.Kd", "ks": "Material.Ks", "shininess": "Material.Shininess",
        "light_position": "Light.Position",
    },
)
